"""The baselines decide a batch (``reproduce_many``) exactly as scene by scene."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from imitrec.errors import InputError
from imitrec.evaluation.trials import make_estimator, subset, subset_indices
from imitrec.sim import get_scenario

SCENARIOS = ["place_on_coaster", "reach_red_cup", "set_table_no_fork", "new_red_cup"]
#: make test checks the batches on the coaster and the table (the other objects' context);
#: CI on every scenario (slow)
BATCH_SCENARIOS = [
    s if s in ("place_on_coaster", "set_table_no_fork") else pytest.param(s, marks=pytest.mark.slow)
    for s in SCENARIOS
]


def _drawn(name: str, trials: int = 12):
    scenario = get_scenario(name)
    pool = scenario.demonstration_pool(np.random.default_rng([0, 0]))
    cases = [scenario.test_case(np.random.default_rng([0, 1, t])) for t in range(trials)]
    return scenario, pool, cases


def assert_same_decision(batched, single) -> None:
    """Two decisions (or two errors) are the same to the bit."""
    if isinstance(single, InputError):
        assert isinstance(batched, InputError)
        assert str(batched) == str(single)
        return
    assert not isinstance(batched, InputError), str(batched)
    assert batched.template == single.template
    assert batched.binding == single.binding
    assert batched.demonstration == single.demonstration
    assert batched.score == single.score or (np.isnan(batched.score) and np.isnan(single.score))
    assert batched.goal.keys() == single.goal.keys()
    for name, pose in single.goal.items():
        np.testing.assert_array_equal(batched.goal[name], pose)
    np.testing.assert_array_equal(batched.times, single.times)
    for name, track in single.trajectory.items():
        np.testing.assert_array_equal(batched.trajectory[name], track)


@pytest.mark.parametrize("method", ["nearest", "all-features", "tpgmm", "oracle"])
@pytest.mark.parametrize("name", BATCH_SCENARIOS)
def test_reproduce_many_is_reproduce_scene_by_scene(method, name):
    scenario, pool, cases = _drawn(name)
    demos = subset(pool, subset_indices(0, scenario.pool_size, scenario.demo_counts[0], 0))
    try:
        estimator = make_estimator(method, scenario, {}).fit(demos)
    except InputError:  # the oracle's candidate is not in this subset
        pytest.skip("no oracle candidate in this subset")
    scenes = [case.scene for case in cases]
    # scenes to refuse among the others: no end effector; a held object out of the gripper
    gone = {k: v for k, v in scenes[3].poses.items() if k != "gripper"}
    scenes.insert(3, replace(scenes[3], poses=gone))
    if "cup" in scenes[5].poses and scenario.held == "cup":
        moved = dict(scenes[5].poses, cup=scenes[5].poses["cup"] + [0.3, 0, 0, 0, 0, 0, 0])
        scenes.insert(5, replace(scenes[5], poses=moved))
    batched = estimator.reproduce_many(scenes, errors="return")
    for scene, decision in zip(scenes, batched, strict=True):
        try:
            single = estimator.reproduce(scene)
        except InputError as error:
            single = error
        assert_same_decision(decision, single)


def test_least_squares_many_solves_each_problem_alone():
    """Linear problems (the exact answer known) and a curved one, in one batch."""
    from imitrec.baselines.all_features import least_squares_many

    rng = np.random.default_rng(3)
    design = rng.normal(size=(5, 9, 3))
    truth = rng.normal(size=(5, 3))
    observed = np.einsum("nkj,nj->nk", design, truth) + 0.1 * rng.normal(size=(5, 9))

    def linear(x, rows):
        return np.einsum("pkj,pj->pk", design[rows], x) - observed[rows]

    found = least_squares_many(linear, np.zeros((5, 3)))
    for n in range(5):
        exact = np.linalg.lstsq(design[n], observed[n], rcond=None)[0]
        np.testing.assert_allclose(found[n], exact, atol=1e-7)

    def rosenbrock(x, rows):  # minimum at (a, a^2), a per problem
        a = 1.0 + rows[:, None] * np.array([[0.5]])
        return np.column_stack([a[:, 0] - x[:, 0], 10.0 * (x[:, 1] - x[:, 0] ** 2)])

    found = least_squares_many(rosenbrock, np.array([[-1.2, 1.0], [0.0, 0.0], [3.0, -2.0]]))
    a = 1.0 + 0.5 * np.arange(3)
    np.testing.assert_allclose(found, np.column_stack([a, a**2]), atol=1e-7)


def test_least_squares_many_keeps_a_parameter_no_residual_depends_on():
    """A residual of x alone, whose rounding varies with y and z (the lift of
    robosuite's cube constrained along x only): y and z stay where they start.  Their
    columns' noise over the 1e-12 floor had moved them thousands of kilometres."""
    from imitrec.baselines.all_features import least_squares_many

    turn = np.array([[0.6, -0.8, 0.0], [0.8, 0.6, 0.0], [0.0, 0.0, 1.0]])

    def residuals(x, rows):  # x through a turn and back: y, z enter as rounding only
        there = x @ turn.T + 1e3
        return ((there - 1e3) @ turn)[:, :1] / 0.02 - 5.0

    start = np.array([[0.55, 0.02, -0.09], [0.6, -0.1, 0.3]])
    found = least_squares_many(residuals, start)
    np.testing.assert_allclose(found[:, 0], 0.1, atol=1e-9)
    np.testing.assert_array_equal(found[:, 1:], start[:, 1:])


@pytest.mark.parametrize("name", ["place_on_coaster", "set_table"])
def test_oracle_from_a_fitted_robust_decides_as_an_oracle_fitted_alone(name):
    from imitrec.baselines.oracle import Oracle

    scenario, pool, cases = _drawn(name)
    demos = subset(pool, subset_indices(0, scenario.pool_size, scenario.demo_counts[-1], 0))
    scenes = [case.scene for case in cases]
    robust = make_estimator("robust", scenario, {}).fit(demos)
    before = robust.reproduce_many(scenes, errors="return")
    derived = Oracle.from_fitted(robust, *scenario.oracle)
    alone = make_estimator("oracle", scenario, {}).fit(demos)
    for a, b in zip(
        derived.reproduce_many(scenes, errors="return"),
        alone.reproduce_many(scenes, errors="return"),
        strict=True,
    ):
        assert_same_decision(a, b)
    for a, b in zip(robust.reproduce_many(scenes, errors="return"), before, strict=True):
        assert_same_decision(a, b)  # robust is not changed by its oracle


def test_the_oracle_of_a_rule_bound_object_finds_its_candidate():
    """new_red_cup's true binding names the rule (``X`` = "color=red"): the oracle finds
    the candidate bound to the demonstrated red cup by that rule, and decides."""
    scenario, pool, cases = _drawn("new_red_cup", trials=4)
    demos = subset(pool, subset_indices(0, scenario.pool_size, scenario.demo_counts[0], 0))
    oracle = make_estimator("oracle", scenario, {}).fit(demos)
    decision = oracle.reproduce(cases[0].scene)
    assert decision.rules == {"X": "color=red"}
    assert scenario.success(cases[0], decision.goal)


def test_baselines_on_one_set_detect_its_held_objects_once(monkeypatch):
    """Within one_detection the baselines fitted on one set share its held objects and
    grasps (detected once), the same as each fitted alone; outside, every fit detects."""
    from imitrec.baselines import common
    from imitrec.method.held import HeldDetection

    scenario = get_scenario("place_on_coaster")
    pool = scenario.demonstration_pool(np.random.default_rng([0, 0]))
    demos = subset(pool, subset_indices(0, scenario.pool_size, 5, 0))
    methods = ("nearest", "tpgmm", "all-features")
    alone = [make_estimator(m, scenario, {}).fit(demos) for m in methods]
    calls = []
    detect = HeldDetection.detect
    monkeypatch.setattr(HeldDetection, "detect", lambda *a, **k: calls.append(1) or detect(*a, **k))
    with common.one_detection():
        shared = [make_estimator(m, scenario, {}).fit(demos) for m in methods]
    assert len(calls) == 1
    for a, b in zip(alone, shared, strict=True):
        assert a.held_ == b.held_ == {"gripper": "cup"}
        assert len(a.grasps_) == len(b.grasps_) >= 1
        for x, y in zip(a.grasps_, b.grasps_, strict=True):
            assert repr(x) == repr(y)
    make_estimator("nearest", scenario, {}).fit(demos)
    make_estimator("nearest", scenario, {}).fit(demos)
    assert len(calls) == 3
