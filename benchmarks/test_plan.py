"""What planning a whole task costs against its single decisions (target: docs/whole-tasks.md).

A 3-step task (reach the cup, carry it onto the coaster, withdraw; 5 demonstrations,
``tests/taskfactory.py``).  Target: a plan costs no more than its 3 single
decisions plus 20 %.  Both sides read every decision whole (trajectory and
candidates, as a robot's loop does), and the "document" pair also builds the JSON
document that ``imitrec reproduce`` writes.  The single decisions are those of the
plan's own steps, on the scenes the plan predicted for them, so that both sides
do the same work but the prediction and the plan's bookkeeping.
"""

from __future__ import annotations

import itertools
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parents[1] / "tests"))

from taskfactory import pick_and_place, pick_and_place_scene  # noqa: E402

from imitrec.task import Task  # noqa: E402

METHODS = ["paper", "robust"]


def read_whole(decision):
    dict(decision.trajectory)
    list(decision.candidates)
    return decision


@pytest.fixture(scope="module", params=METHODS)
def planned(request):
    """A fitted task, test scenes, and per scene the scenes its steps start from."""
    rng = np.random.default_rng(2014)
    task = Task(request.param).fit(pick_and_place(rng, n=5))
    scenes = [pick_and_place_scene(rng) for _ in range(50)]
    step_scenes = [[s.scene for s in task.reproduce(scene).steps] for scene in scenes]
    return request.param, task, scenes, step_scenes


def plan_whole(task, scene):
    plan = task.reproduce(scene)
    for step in plan.steps:
        read_whole(step.decision)
    return plan


def three_decisions(task, scenes):
    return [read_whole(m.reproduce(s)) for m, s in zip(task.steps_, scenes, strict=True)]


def test_plan_of_three_steps(benchmark, planned):
    """One plan of 3 steps; target: <= 1.2 x test_three_single_decisions."""
    method, task, scenes, _ = planned
    benchmark.extra_info["method"] = method
    cycle = itertools.cycle(scenes)
    benchmark.pedantic(lambda: plan_whole(task, next(cycle)), rounds=200, warmup_rounds=10)


def test_three_single_decisions(benchmark, planned):
    """The plan's 3 step estimators, each on the scene its step starts from."""
    method, task, _, step_scenes = planned
    benchmark.extra_info["method"] = method
    cycle = itertools.cycle(step_scenes)
    benchmark.pedantic(lambda: three_decisions(task, next(cycle)), rounds=200, warmup_rounds=10)


def test_plan_document(benchmark, planned):
    """A plan and its JSON document (what ``imitrec reproduce`` writes per scene)."""
    method, task, scenes, _ = planned
    benchmark.extra_info["method"] = method
    cycle = itertools.cycle(scenes)
    benchmark.pedantic(lambda: task.reproduce(next(cycle)).to_dict(), rounds=200, warmup_rounds=10)


def test_three_decision_documents(benchmark, planned):
    """The 3 single decisions and their JSON documents."""
    method, task, _, step_scenes = planned
    benchmark.extra_info["method"] = method
    cycle = itertools.cycle(step_scenes)

    def documents():
        scenes = next(cycle)
        return [m.reproduce(s).to_dict() for m, s in zip(task.steps_, scenes, strict=True)]

    benchmark.pedantic(documents, rounds=200, warmup_rounds=10)
