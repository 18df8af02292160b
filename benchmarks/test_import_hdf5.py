"""``imitrec import-hdf5`` on a large file: 200 demonstrations of 200 steps each.

Target: under 10 s on 2 cores, from observation keys and from MuJoCo states (forward
kinematics of every step, the model XML of every demonstration compiled once).
Runs the installed ``imitrec`` in a subprocess, as a user does.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("h5py")
pytest.importorskip("mujoco")

sys.path.insert(0, str(Path(__file__).parents[1] / "tests"))

import hdf5factory as hf  # noqa: E402
from test_recordings_hdf5 import OBS_MAP, STATES_MAP  # noqa: E402

SCRIPT = Path(sys.executable).parent / "imitrec"
DEMONSTRATIONS, STEPS = 200, 200


def run(*argv) -> float:
    """Seconds the command took; it must succeed."""
    started = time.perf_counter()
    subprocess.run([str(SCRIPT), *map(str, argv)], check=True, capture_output=True)
    return time.perf_counter() - started


@pytest.fixture(scope="module")
def large(tmp_path_factory):
    """The file (observations, states and a model_file per demonstration) and both maps."""
    where = tmp_path_factory.mktemp("hdf5")
    rng = np.random.default_rng(0)
    truths = [hf.demonstration(rng, steps=STEPS) for _ in range(DEMONSTRATIONS)]
    file = hf.write(where / "large.hdf5", truths)
    for name, data in (("obs", OBS_MAP), ("states", STATES_MAP)):
        (where / f"{name}.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    return where, file


@pytest.mark.parametrize("source", ["obs", "states"])
def test_import_200_demonstrations_of_200_steps(benchmark, large, source):
    """Target: under 10 s (40,000 steps, 2 entities and an opening)."""
    where, file = large
    benchmark.extra_info["target"] = "< 10 s"
    out = where / f"{source}.json"
    benchmark.pedantic(
        run, args=("import-hdf5", file, "-m", where / f"{source}.yaml", "-o", out), rounds=3
    )
