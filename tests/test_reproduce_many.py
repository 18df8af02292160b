"""Deciding in batches: ``reproduce_many`` gives the decisions ``reproduce`` gives, scene by scene.

For every method (the baselines by their plain loop) and for the task layer; the
error contract of a batch (the first bad scene's error, its index).
"""

from __future__ import annotations

import copy
import functools
from dataclasses import replace

import numpy as np
import pytest
from factories import place_on_coaster, place_scene
from taskfactory import pick_and_place, pick_and_place_scene

from imitrec.encoding import candidate_document
from imitrec.errors import InputError
from imitrec.methods import make_method, method_names
from imitrec.sim import SCENARIOS, TASK_SCENARIOS
from imitrec.task import Task


def same_decision(a, b) -> None:
    """Two decisions are the same: choice, binding, demonstration, goal to the last bit."""
    assert (a.method, a.template, a.binding, a.rules) == (b.method, b.template, b.binding, b.rules)
    assert a.demonstration == b.demonstration
    assert a.goal_sources == b.goal_sources
    assert np.array_equal(a.score, b.score, equal_nan=True)
    assert a.goal_penalty == b.goal_penalty or (
        a.goal_penalty is not None and np.isnan(a.goal_penalty) and np.isnan(b.goal_penalty)
    )
    assert list(a.goal) == list(b.goal)
    for name in a.goal:
        assert np.array_equal(a.goal[name], b.goal[name]), name
    assert np.array_equal(a.times, b.times)


def same_trajectory(a, b) -> None:
    assert list(a.trajectory) == list(b.trajectory)
    for name in a.trajectory:
        assert np.array_equal(a.trajectory[name], b.trajectory[name]), name
    assert [candidate_document(c) for c in a.candidates] == [
        candidate_document(c) for c in b.candidates
    ]


def place_problem(seed: int = 0, scenes: int = 12):
    rng = np.random.default_rng(seed)
    return place_on_coaster(rng, 6), [place_scene(rng) for _ in range(scenes)]


def unknown_entity(scene):
    return replace(scene, poses={**scene.poses, "teapot": scene.poses["cup"]}, where="line 3")


@pytest.mark.parametrize("name", method_names())
def test_every_method_decides_a_batch_as_scene_by_scene(name):
    demos, scenes = place_problem()
    estimator = make_method(name).fit(demos)
    many = estimator.reproduce_many(scenes)
    assert len(many) == len(scenes)
    for scene, decision in zip(scenes, many, strict=True):
        one = estimator.reproduce(scene)
        same_decision(decision, one)
        same_trajectory(decision, one)


def test_an_empty_batch_is_an_empty_list():
    demos, _ = place_problem()
    assert make_method("robust").fit(demos).reproduce_many([]) == []
    assert Task("paper").fit(pick_and_place(np.random.default_rng(1))).reproduce_many([]) == []


@pytest.mark.parametrize("name", ["paper", "robust", "nearest"])
def test_the_first_bad_scene_raises_its_own_error_with_its_index(name):
    demos, scenes = place_problem()
    estimator = make_method(name).fit(demos)
    scenes[7] = unknown_entity(scenes[7])
    scenes[4] = replace(scenes[4], frame="base")
    with pytest.raises(InputError) as single:
        estimator.reproduce(scenes[4])
    with pytest.raises(InputError) as batch:
        estimator.reproduce_many(scenes)
    assert batch.value.index == 4
    assert str(batch.value) == str(single.value)
    assert "frame 'base'" in str(batch.value)
    # the scenes before it decide
    assert len(estimator.reproduce_many(scenes[: batch.value.index])) == 4


@pytest.mark.parametrize("name", ["paper", "robust", "nearest"])
def test_errors_return_puts_each_error_in_its_scene_s_place(name):
    demos, scenes = place_problem()
    estimator = make_method(name).fit(demos)
    scenes[7] = unknown_entity(scenes[7])
    scenes[4] = replace(scenes[4], frame="base")
    out = estimator.reproduce_many(scenes, errors="return")
    assert [i for i, r in enumerate(out) if isinstance(r, InputError)] == [4, 7]
    assert out[7].index == 7 and "line 3: poses.teapot: unknown entity 'teapot'" in str(out[7])
    for i in (0, 5, 11):
        same_decision(out[i], estimator.reproduce(scenes[i]))


def test_errors_must_be_raise_or_return():
    demos, scenes = place_problem()
    with pytest.raises(ValueError, match="errors must be"):
        make_method("paper").fit(demos).reproduce_many(scenes, errors="ignore")


# ------------------------------------------------------------------ the task layer


def task_problem(method: str, scenes: int = 8):
    rng = np.random.default_rng(5)
    return Task(method).fit(pick_and_place(rng)), [pick_and_place_scene(rng) for _ in range(scenes)]


@pytest.mark.parametrize("method", ["paper", "robust", "nearest"])
@pytest.mark.parametrize("step", [1, 2])
def test_a_task_plans_a_batch_as_scene_by_scene(method, step):
    task, scenes = task_problem(method)
    if step > 1:  # the scenes predicted before the step (as observed when closing the loop)
        scenes = [task.reproduce(s).steps[step - 1].scene for s in scenes]
    plans = task.reproduce_many(scenes, step=step, errors="return")
    for scene, plan in zip(scenes, plans, strict=True):
        try:
            one = task.reproduce(scene, step=step)
        except InputError as error:  # the baseline's predicted scene may not hold the cup
            assert isinstance(plan, InputError) and str(plan) == str(error)
            continue
        assert plan.method == one.method
        assert [s.number for s in plan.steps] == [s.number for s in one.steps]
        for a, b in zip(plan.steps, one.steps, strict=True):
            assert (a.held, a.grip) == (b.held, b.grip)
            same_decision(a.decision, b.decision)
            assert a.scene.poses.keys() == b.scene.poses.keys()
            for name in a.scene.poses:
                assert np.array_equal(a.scene.poses[name], b.scene.poses[name])


def test_a_task_s_batch_error_names_the_step_and_the_scene():
    task, scenes = task_problem("robust")
    scenes[3] = unknown_entity(scenes[3])
    with pytest.raises(InputError) as single:
        task.reproduce(scenes[3])
    with pytest.raises(InputError) as batch:
        task.reproduce_many(scenes)
    assert batch.value.index == 3 and str(batch.value) == str(single.value)
    assert "(step 1)" in str(batch.value)
    out = task.reproduce_many(scenes, errors="return")
    assert isinstance(out[3], InputError) and out[3].index == 3
    assert all(not isinstance(p, InputError) for i, p in enumerate(out) if i != 3)
    with pytest.raises(ValueError, match="step must be between"):
        task.reproduce_many(scenes, step=9)


# ------------------------------------------------------------------ every simulator scenario


def scenario_problem(name: str, scenes: int):
    """Six demonstrations of scenario ``name`` and ``scenes`` test scenes (a copy of each)."""
    return copy.deepcopy(_scenario_problem(name, scenes))


@functools.cache  # drawn once for both methods (a distractors pool and its cases take 2 s)
def _scenario_problem(name: str, scenes: int):
    from imitrec.evaluation.trials import subset
    from imitrec.sim import get_scenario

    scenario = get_scenario(name)
    pool = scenario.demonstration_pool(np.random.default_rng([3, 0]))
    cases = [scenario.test_case(np.random.default_rng([3, 1, t])) for t in range(scenes)]
    return subset(pool, range(min(6, len(pool.demonstrations)))), [c.scene for c in cases]


# both methods of a scenario one after the other: one worker draws its problem once
@pytest.mark.parametrize("method", ["paper", "robust"])
@pytest.mark.parametrize("name", list(SCENARIOS))
def test_a_batch_of_every_scenario_decides_to_the_last_bit_as_scene_by_scene(name, method):
    demos, scenes = scenario_problem(name, 10)
    estimator = make_method(method).fit(demos)
    many = estimator.reproduce_many(scenes, errors="return")
    for i, (scene, decision) in enumerate(zip(scenes, many, strict=True)):
        try:
            one = estimator.reproduce(scene)
        except InputError as error:
            assert isinstance(decision, InputError) and str(decision) == str(error)
            continue
        same_decision(decision, one)
        if i < 2:
            same_trajectory(decision, one)


@pytest.mark.parametrize("method", ["paper", "robust"])
@pytest.mark.parametrize("name", list(TASK_SCENARIOS))
def test_a_batch_of_every_whole_task_plans_as_scene_by_scene(name, method):
    demos, scenes = scenario_problem(name, 5)
    task = Task(method).fit(demos)
    plans = task.reproduce_many(scenes, errors="return")
    for scene, plan in zip(scenes, plans, strict=True):
        try:
            one = task.reproduce(scene)
        except InputError as error:
            assert isinstance(plan, InputError) and str(plan) == str(error)
            continue
        assert len(plan.steps) == len(one.steps)
        for a, b in zip(plan.steps, one.steps, strict=True):
            same_decision(a.decision, b.decision)
