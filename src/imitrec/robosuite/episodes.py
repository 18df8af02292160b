"""``imitrec robosuite run``: new episodes, each method and demonstration count, a table.

A *cell* is one method fitted on the first ``n`` demonstrations of a file, run for
``K`` episodes.  Episode ``i`` of every cell starts from the same state: the
``i``-th ``env.reset()`` of an environment made with the run's seed (robosuite
draws its start states from that seed alone), so methods and counts are compared
on the same episodes.  The success rate of a cell comes with its 95 % Wilson
score interval.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..scene import DemonstrationSet
from .done import as_done
from .execute import Episode, Executor
from .simulation import make_env

#: the z of a two-sided 95 % interval.
Z95 = 1.959963984540054

#: the most episodes a cell runs.
MAX_EPISODES = 10_000

#: the task options an environment's cells fit with, for every method: a nut goes onto its
#: peg as a peg into a hole, the carry ending with the demonstrations' straight approach
#: down the peg (``Task(place_approach=True)``; measured on the nut environments only).
ENVIRONMENT_TASK_OPTIONS: dict[str, dict[str, bool]] = {
    "NutAssemblySquare": {"place_approach": True},
    "NutAssemblyRound": {"place_approach": True},
}


def wilson_interval(successes: int, trials: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval ``(low, high)`` of a success rate.

    ``(p + z²/2n ± z sqrt(p(1-p)/n + z²/4n²)) / (1 + z²/n)`` with ``p = successes / trials``.
    """
    if trials <= 0:
        return (0.0, 1.0)
    p = successes / trials
    denominator = 1.0 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denominator
    half = z * np.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denominator
    # the bounds hold the rate itself: in floating point, 0 of n gave a low bound of 1e-17
    return (min(max(0.0, float(centre - half)), p), max(min(1.0, float(centre + half)), p))


@dataclass
class Cell:
    """One method on one demonstration count: its episodes.

    Attributes
    ----------
    environment, robot, method : str
    demonstrations : int
    episodes : list of Episode
    fit_seconds : float
        CPU seconds of fitting the task.
    """

    environment: str
    robot: str
    method: str
    demonstrations: int
    episodes: list[Episode] = field(default_factory=list)
    fit_seconds: float = 0.0

    @property
    def successes(self) -> int:
        return sum(e.success for e in self.episodes)

    @property
    def rate(self) -> float:
        return self.successes / len(self.episodes) if self.episodes else 0.0

    @property
    def interval(self) -> tuple[float, float]:
        return wilson_interval(self.successes, len(self.episodes))

    def failures(self) -> dict[str, int]:
        """``"step k: reason"`` -> how many episodes failed so."""
        out: dict[str, int] = {}
        for e in self.episodes:
            if not e.success:
                key = f"step {e.failed_step}: {e.reason.split(':')[0]}"
                out[key] = out.get(key, 0) + 1
        return out

    def plan_milliseconds(self) -> float:
        """The median CPU time of one plan (``reproduce`` of one step), ms."""
        times = [t for e in self.episodes for t in e.plan_seconds]
        return float(np.median(times) * 1000) if times else float("nan")

    def to_dict(self) -> dict:
        low, high = self.interval
        return {
            "environment": self.environment,
            "robot": self.robot,
            "method": self.method,
            "demonstrations": self.demonstrations,
            "episodes": len(self.episodes),
            "successes": self.successes,
            "rate": self.rate,
            "interval95": [low, high],
            "fit_seconds": self.fit_seconds,
            "plan_ms_median": self.plan_milliseconds(),
            "episode_seconds_mean": float(np.mean([e.seconds for e in self.episodes]))
            if self.episodes
            else None,
            "control_steps_mean": float(np.mean([e.control_steps for e in self.episodes]))
            if self.episodes
            else None,
            "failures": self.failures(),
            "per_episode": [
                {
                    "episode": i,
                    "success": e.success,
                    "failed_step": e.failed_step,
                    "reason": e.reason,
                    "control_steps": e.control_steps,
                    "seconds": e.seconds,
                }
                for i, e in enumerate(self.episodes)
            ],
        }


def first(demos: DemonstrationSet, count: int) -> DemonstrationSet:
    """The first ``count`` demonstrations of ``demos``."""
    return replace(demos, demonstrations=list(demos.demonstrations[:count]))


def run_cell(
    environment: str,
    demos: DemonstrationSet,
    method: str,
    count: int,
    episodes: int,
    *,
    robot: str = "Panda",
    seed: int = 1000,
    on_episode: Callable[[int, Episode], None] | None = None,
    on_frame_for: Callable[[int], Callable | None] | None = None,
) -> Cell:
    """Fit ``method`` on the first ``count`` demonstrations and run ``episodes`` episodes.

    Parameters
    ----------
    on_episode : callable, optional
        ``on_episode(i, episode)`` after each.
    on_frame_for : callable, optional
        ``on_frame_for(i)``: the frame callback of episode ``i`` (pictures), or None.
        An environment with an offscreen renderer is made when it is given.
    """
    from ..task import Task

    cell = Cell(environment, robot, method, count)
    began = time.process_time()
    try:
        options = ENVIRONMENT_TASK_OPTIONS.get(environment, {})
        task = Task(method, **options).fit(as_done(first(demos, count)))
    except InputError as error:
        raise InputError(
            error.source, error.where, f"{method} on {count} demonstrations: {error.what}"
        ) from None
    cell.fit_seconds = time.process_time() - began
    env = make_env(environment, robot, seed, camera=on_frame_for is not None)
    try:
        for i in range(episodes):
            env.reset()
            frame = on_frame_for(i) if on_frame_for else None
            episode = Executor(env, task, frame).run()
            cell.episodes.append(episode)
            if on_episode:
                on_episode(i, episode)
    finally:
        env.close()
    return cell


def check_counts(counts: Sequence[int], available: int, source: str) -> list[int]:
    """The demonstration counts asked for, each 2 to ``available``."""
    out = []
    for n in counts:
        if not 2 <= n <= available:
            raise InputError(
                source,
                "--demos",
                f"{n} demonstrations asked for; the file holds {available} (give 2 to {available})",
            )
        out.append(n)
    return out


def table_lines(cells: Sequence[Cell]) -> list[str]:
    """A plain-text table: environment, method, demonstrations, success and its interval."""
    head = (
        f"{'environment':<18} {'method':<8} {'demos':>5} {'success':>9} {'95 % interval':>15} "
        f"{'plan ms':>8} {'episode s':>9}"
    )
    lines = [head, "-" * len(head)]
    for c in cells:
        low, high = c.interval
        seconds = np.mean([e.seconds for e in c.episodes]) if c.episodes else float("nan")
        lines.append(
            f"{c.environment:<18} {c.method:<8} {c.demonstrations:>5} "
            f"{c.successes:>4}/{len(c.episodes):<4} {f'{low:.0%}-{high:.0%}':>15} "
            f"{c.plan_milliseconds():>8.1f} {seconds:>9.2f}"
        )
    return lines


def write_results(cells: Sequence[Cell], path: Path) -> None:
    """Every cell (and its episodes) as JSON."""
    import json

    path.write_text(json.dumps([c.to_dict() for c in cells], indent=1) + "\n")
