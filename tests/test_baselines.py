"""The baselines decide a batch (``reproduce_many``) exactly as scene by scene."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from imitrec.errors import InputError
from imitrec.evaluation.trials import make_estimator, subset, subset_indices
from imitrec.sim import get_scenario

SCENARIOS = ["place_on_coaster", "reach_red_cup", "set_table_no_fork", "new_red_cup"]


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
@pytest.mark.parametrize("name", SCENARIOS)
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
