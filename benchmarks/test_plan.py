"""What planning a whole task costs against its single decisions (target: docs/whole-tasks.md).

Every whole-task scenario of the simulator (``task_pick_place``, ``task_stack_blocks``,
``task_set_table``, ``task_hand_over``), ``paper`` and ``robust``, 5 demonstrations of
the pool of seed 0 and test scenes of seed 1.  Target (issue 11): a plan of S steps
costs no more than its S single decisions plus 20 %.

* **plan** -- ``Task.reproduce(scene)``: every step of one scene (resting heights
  fused, the approach given to the trajectory, the next scene predicted);
* **single decisions** -- each step's own fitted method, ``reproduce`` on the scene
  that step starts from in the plan (``Step.scene``, as given or predicted): what
  the same decisions cost as single actions;
* **batched** -- ``Task.reproduce_many(scenes)`` against each step's
  ``reproduce_many`` on the scenes its step starts from, per scene.

Both sides read every decision whole (trajectory and candidates, as a robot's loop
does).  Only the scenes whose whole plan can be made are used.

``pytest benchmarks/test_plan.py --benchmark-only`` times each side alone;
``python benchmarks/test_plan.py [ROUNDS] [SCENES]`` prints the ratios: the CPU time
of this process (``time.process_time``, less sensitive to a shared machine's load
than the wall clock), the sides measured alternately round by round so that what
load there is falls on all of them, each the best round's time per scene.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from functools import cache

import numpy as np
import pytest

from imitrec.errors import InputError
from imitrec.evaluation.trials import subset
from imitrec.sim import get_scenario
from imitrec.task import Task

SCENARIOS = ["task_pick_place", "task_stack_blocks", "task_set_table", "task_hand_over"]
METHODS = ["paper", "robust"]
DEMOS = 5
TARGET = 1.2


@dataclass
class Workload:
    """A fitted task, the test scenes it can plan, and per scene its steps' scenes."""

    scenario: str
    method: str
    task: Task
    scenes: list
    step_scenes: list[list]

    def plan(self) -> None:
        for scene in self.scenes:
            for step in self.task.reproduce(scene).steps:
                read_whole(step.decision)

    def single(self) -> None:
        for scenes in self.step_scenes:
            for estimator, scene in zip(self.task.steps_, scenes, strict=True):
                read_whole(estimator.reproduce(scene))

    def plan_batched(self) -> None:
        for plan in self.task.reproduce_many(self.scenes):
            for step in plan.steps:
                read_whole(step.decision)

    def single_batched(self) -> None:
        for k, estimator in enumerate(self.task.steps_):
            for decision in estimator.reproduce_many([s[k] for s in self.step_scenes]):
                read_whole(decision)


def read_whole(decision):
    dict(decision.trajectory)
    list(decision.candidates)
    return decision


@cache
def workload(scenario: str, method: str, scenes: int = 30) -> Workload:
    """``scenario``'s task fitted by ``method``, and its first ``scenes`` test scenes."""
    spec = get_scenario(scenario)
    pool = spec.demonstration_pool(np.random.default_rng([0, 0]))
    task = Task(method).fit(subset(pool, range(DEMOS)))
    kept, step_scenes = [], []
    for case in spec.test_cases(np.random.default_rng([0, 1]), scenes):
        try:
            plan = task.reproduce(case.scene)
        except InputError:
            continue
        kept.append(case.scene)
        step_scenes.append([step.scene for step in plan.steps])
    return Workload(scenario, method, task, kept, step_scenes)


@pytest.fixture(scope="module", params=[(s, m) for s in SCENARIOS for m in METHODS],
                ids=lambda p: f"{p[0]}-{p[1]}")  # fmt: skip
def planned(request) -> Workload:
    return workload(*request.param)


def _run(benchmark, work: Workload, side) -> None:
    benchmark.extra_info.update(scenario=work.scenario, method=work.method,
                                steps=len(work.task.steps_), scenes=len(work.scenes))  # fmt: skip
    benchmark.pedantic(side, rounds=5, warmup_rounds=1)


def test_plan(benchmark, planned):
    """All the scenes' plans, one ``reproduce`` each; target: <= 1.2 x test_single."""
    _run(benchmark, planned, planned.plan)


def test_single(benchmark, planned):
    """The plans' steps decided as single actions by the steps' estimators."""
    _run(benchmark, planned, planned.single)


def test_plan_batched(benchmark, planned):
    """All the scenes' plans in one ``reproduce_many``; target: <= 1.2 x test_single_batched."""
    _run(benchmark, planned, planned.plan_batched)


def test_single_batched(benchmark, planned):
    """Each step's estimator's ``reproduce_many`` on the scenes its step starts from."""
    _run(benchmark, planned, planned.single_batched)


def ratios(work: Workload, rounds: int) -> dict[str, float]:
    """Best-round CPU ms per scene of the four sides, measured alternately."""
    sides = {
        "plan": work.plan,
        "single": work.single,
        "plan_batched": work.plan_batched,
        "single_batched": work.single_batched,
    }
    best = dict.fromkeys(sides, np.inf)
    for side in sides.values():  # warm up
        side()
    for _ in range(rounds):
        for name, side in sides.items():
            start = time.process_time()
            side()
            best[name] = min(best[name], time.process_time() - start)
    out = {name: 1e3 * t / len(work.scenes) for name, t in best.items()}
    for name, side in sides.items():
        out[f"{name} calls"] = calls(side) / len(work.scenes)
    return out


def calls(side) -> int:
    """The function calls (Python and built-in) ``side()`` makes, counted by cProfile:
    what the load of the machine does not change."""
    import cProfile
    import pstats

    profile = cProfile.Profile()
    profile.runcall(side)
    return pstats.Stats(profile).total_calls


def main(rounds: int = 5, scenes: int = 30) -> None:
    print(f"{DEMOS} demonstrations, best of {rounds} rounds, CPU ms per scene "
          f"(target: plan <= {TARGET} x its single decisions)")  # fmt: skip
    print("| scenario (steps) | method | scenes | plan | single | ratio | calls ratio "
          "| plan batched | single batched | ratio | calls ratio |")  # fmt: skip
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for scenario in SCENARIOS:
        for method in METHODS:
            work = workload(scenario, method, scenes)
            ms = ratios(work, rounds)
            print(
                f"| `{scenario}` ({len(work.task.steps_)}) | {method} | {len(work.scenes)} "
                f"| {ms['plan']:.1f} | {ms['single']:.1f} | {ms['plan'] / ms['single']:.2f} "
                f"| {ms['plan calls'] / ms['single calls']:.2f} "
                f"| {ms['plan_batched']:.1f} | {ms['single_batched']:.1f} "
                f"| {ms['plan_batched'] / ms['single_batched']:.2f} "
                f"| {ms['plan_batched calls'] / ms['single_batched calls']:.2f} |",
                flush=True,
            )


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:3]))
