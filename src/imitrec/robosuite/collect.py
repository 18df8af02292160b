"""``imitrec robosuite collect``: demonstrations recorded by robosuite's own wrapper and script.

The teacher (:mod:`.teacher`) acts in an environment wrapped in robosuite's
``DataCollectionWrapper``, which writes every episode's states, actions and model
to a folder; robosuite's ``gather_demonstrations_as_hdf5`` (of its
``collect_human_demonstrations.py``) then gathers the successful ones into
robosuite's ``demo.hdf5`` -- the file a person at the keyboard would have made.
Only demonstrations robosuite judges successful are kept; an attempt that does not
hold success for 10 steps within :data:`~.teacher.MAX_STEPS` steps is dropped and
another made, up to :data:`MAX_ATTEMPTS` per demonstration asked for.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from .simulation import make_env
from .teacher import Teacher

#: attempts allowed per demonstration asked for before collect gives up.
MAX_ATTEMPTS = 4

#: the most demonstrations one collect makes.
MAX_DEMOS = 500


@dataclass
class Collected:
    """What ``collect`` did.

    Attributes
    ----------
    path : Path
    demonstrations : int
        Written to the file.
    attempts : int
        Episodes the teacher demonstrated (the unsuccessful ones left out).
    steps : int
        Control steps recorded in the file.
    """

    path: Path
    demonstrations: int
    attempts: int
    steps: int


def collect(
    environment: str,
    demos: int,
    output: Path,
    *,
    robot: str = "Panda",
    seed: int = 0,
    progress: Callable[[int, int], None] | None = None,
) -> Collected:
    """Record ``demos`` successful demonstrations of ``environment`` into ``output``.

    Parameters
    ----------
    environment : str
        A robosuite environment imitrec knows (``Lift``, ``Stack``, ...).
    demos : int
        How many successful demonstrations to keep (1 to :data:`MAX_DEMOS`).
    output : Path
        The ``demo.hdf5`` to write (replaced whole, only once every demonstration is in).
    robot : {"Panda", "Sawyer"}
    seed : int
        robosuite's seed for the start states and the teacher's.
    progress : callable, optional
        ``progress(kept, attempts)`` after every attempt.

    Raises
    ------
    InputError
        For a bad name or count, or if the teacher fails too often.
    """
    if not 1 <= demos <= MAX_DEMOS:
        raise InputError("imitrec robosuite collect", "--demos", f"must be 1 to {MAX_DEMOS}")
    env = make_env(environment, robot, seed, source="imitrec robosuite collect")
    from robosuite.scripts.collect_human_demonstrations import gather_demonstrations_as_hdf5
    from robosuite.wrappers import DataCollectionWrapper

    rng = np.random.default_rng(seed)
    output = Path(output)
    with tempfile.TemporaryDirectory(prefix="imitrec-collect-", dir=output.parent) as work:
        raw = Path(work) / "raw"
        # robosuite prints a line per episode folder and per demonstration gathered
        with contextlib.redirect_stdout(io.StringIO()):
            wrapped = DataCollectionWrapper(env, str(raw))
            kept = attempts = 0
            dropped = []
            while kept < demos:
                if attempts >= MAX_ATTEMPTS * demos:
                    raise InputError(
                        "imitrec robosuite collect",
                        environment,
                        f"the teacher succeeded in {kept} of {attempts} attempts; gave up",
                    )
                wrapped.reset()
                done = Teacher(wrapped, rng).demonstrate()
                attempts += 1
                kept += done
                if not done:
                    dropped.append(wrapped.ep_directory)
                if progress:
                    progress(kept, attempts)
            wrapped.close()
            for folder in dropped:  # robosuite's flag is success at any step; ours is held
                if folder is not None:
                    shutil.rmtree(folder, ignore_errors=True)
            info = {
                "env_name": environment,
                "robots": robot,
                "controller_configs": env.robots[0].composite_controller_config,
            }
            gather_demonstrations_as_hdf5(str(raw), work, json.dumps(info, default=str))
        steps = _steps(Path(work) / "demo.hdf5")
        os.replace(Path(work) / "demo.hdf5", output)
    return Collected(output, demos, attempts, steps)


def _steps(path: Path) -> int:
    import h5py

    with h5py.File(path, "r") as file:
        return sum(len(group["actions"]) for group in file["data"].values())
