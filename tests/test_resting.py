"""Resting heights (imitrec.task.resting): objects on one surface, their heights fused."""

from __future__ import annotations

import numpy as np
import pytest

from imitrec.scene import Demonstration, DemonstrationSet, Entity, Scene
from imitrec.task.resting import RestingHeights

#: Heights above the table of the objects' centres (a plate, a fork, a cup).
ON_TABLE = {"plate": 0.01, "fork": 0.005, "cup": 0.05}
NOISE = 0.003


def _pose(x, y, z):
    return np.array([x, y, z, 0.0, 0.0, 0.0, 1.0])


def _demos(rng, n=5, samples=40, box=True) -> DemonstrationSet:
    """Objects lying on a table at -0.25, and (``box``) a block on a box whose height
    changes from one demonstration to the next; every reading with 3 mm of noise."""
    entities = {"gripper": Entity("gripper", "end_effector")}
    entities |= {name: Entity(name, "object") for name in ON_TABLE}
    if box:
        entities["block"] = Entity("block", "object")
    demos = []
    for d in range(n):
        heights = {name: -0.25 + h for name, h in ON_TABLE.items()}
        if box:
            heights["block"] = -0.25 + rng.uniform(0.03, 0.12)
        poses = {"gripper": np.tile(_pose(0.5, 0.0, 0.0), (samples, 1))}
        for name, z in heights.items():
            track = np.tile(_pose(*rng.uniform(0.5, 0.7, 2), z), (samples, 1))
            track[:, :3] += rng.normal(0.0, NOISE, (samples, 3))
            poses[name] = track
        demos.append(Demonstration(f"d{d}", np.arange(samples) * 0.1, poses))
    return DemonstrationSet("set", "torso", entities, demos)


def _scene(rng, table, lifted=None) -> tuple[Scene, dict[str, float]]:
    truth = {name: table + h for name, h in ON_TABLE.items()}
    if lifted:
        truth[lifted] += 0.06  # put on something 6 cm tall
    poses = {"gripper": _pose(0.4, 0.0, 0.1)}
    for name, z in truth.items():
        poses[name] = _pose(0.6, 0.0, z + rng.normal(0.0, NOISE))
    return Scene("torso", poses), truth


def test_objects_on_the_table_rest_together_an_object_on_a_box_does_not():
    rest = RestingHeights.learn(_demos(np.random.default_rng(0)))
    assert rest is not None and rest.names == ("plate", "fork", "cup")
    relative = {name: h - np.mean(list(ON_TABLE.values())) for name, h in ON_TABLE.items()}
    np.testing.assert_allclose(rest.offsets, [relative[n] for n in rest.names], atol=0.001)
    np.testing.assert_allclose(rest.noise, NOISE, rtol=0.2)
    assert (rest.spread < NOISE / 2).all()
    # the held object of a step is left out when asked; one object alone rests with nothing
    rest = RestingHeights.learn(_demos(np.random.default_rng(0)), exclude={"cup"})
    assert rest.names == ("plate", "fork")
    assert RestingHeights.learn(_demos(np.random.default_rng(0)), {"cup", "fork"}) is None


def test_fused_heights_are_nearer_the_truth_on_a_table_of_another_height():
    rng = np.random.default_rng(1)
    rest = RestingHeights.learn(_demos(rng))
    read, fused = [], []
    for _ in range(400):
        scene, truth = _scene(rng, table=rng.uniform(-0.30, -0.20))
        after = rest.fuse(scene)
        for name, z in truth.items():
            read.append(scene.poses[name][2] - z)
            fused.append(after.poses[name][2] - z)
        # only heights change
        for name in scene.poses:
            np.testing.assert_array_equal(after.poses[name][:2], scene.poses[name][:2])
            np.testing.assert_array_equal(after.poses[name][3:], scene.poses[name][3:])
    rms_read, rms_fused = np.sqrt(np.mean(np.square(read))), np.sqrt(np.mean(np.square(fused)))
    assert rms_read == pytest.approx(NOISE, rel=0.15)
    # three objects: the error of each height shrinks by about sqrt(3)
    assert rms_fused < rms_read / 1.5


def test_an_object_put_on_something_is_left_as_read():
    rng = np.random.default_rng(2)
    rest = RestingHeights.learn(_demos(rng))
    scene, truth = _scene(rng, table=-0.22, lifted="cup")
    after = rest.fuse(scene)
    assert after.poses["cup"][2] == scene.poses["cup"][2]
    for name in ("plate", "fork"):  # the two left agree, and are fused
        assert after.poses[name][2] != scene.poses[name][2]
        assert abs(after.poses[name][2] - truth[name]) < 0.01


def test_a_scene_showing_one_member_is_unchanged():
    rng = np.random.default_rng(3)
    rest = RestingHeights.learn(_demos(rng))
    scene, _ = _scene(rng, table=-0.25)
    alone = Scene("torso", {"gripper": scene.poses["gripper"], "fork": scene.poses["fork"]})
    assert rest.fuse(alone) is alone


def test_the_fork_is_grasped_in_every_case_with_its_height_fused():
    """task_set_table, five demonstrations: one marker reading of the fork's height
    (3 mm of noise) against a grasp that closes within 6 mm of it."""
    from imitrec.evaluation.trials import draw, subset, subset_indices
    from imitrec.sim import get_scenario
    from imitrec.task import Task

    scenario = get_scenario("task_set_table")
    pool, cases = draw(scenario, 60, 0)
    misses = {}
    for fused in (True, False):
        missed = 0
        for j in range(3):
            demos = subset(pool, subset_indices(0, scenario.pool_size, 5, j))
            task = Task("robust", resting_heights=fused).fit(demos)
            chosen = cases[j::3]
            plans = task.reproduce_many([c.scene for c in chosen])
            for case, plan in zip(chosen, plans, strict=True):
                goal = plan.steps[0].decision.goal["gripper"]
                missed += scenario.apply(case.truth, goal, "close").held != "fork"
        misses[fused] = missed
    assert misses[True] == 0
    assert misses[False] > 0


def test_fused_heights_are_the_weighted_level_plus_each_offset_to_the_bit():
    """fuse (arrays of the members seen at once) sets each member to the level of the
    module docstring, weighted by 1 / (sigma^2 + s^2), plus its offset."""
    rest = RestingHeights(
        ("plate", "fork", "cup"),
        np.array([0.01, -0.004, 0.04]),
        np.array([0.0005, 0.001, 0.0008]),
        np.array([0.003, 0.002, 0.004]),
    )
    heights = {"plate": -0.24, "fork": -0.255, "cup": -0.21}
    poses = {
        name: np.array([0.5, 0.1 * i, z, 0.0, 0.0, 0.0, 1.0])
        for i, (name, z) in enumerate(heights.items())
    }
    poses["gripper"] = np.array([0.4, 0.0, 0.1, 0.0, 0.0, 0.0, 1.0])
    scene = Scene("torso", poses)
    after = rest.fuse(scene)
    variance = rest.noise**2 + rest.spread**2
    levels = np.array([poses[n][2] for n in rest.names]) - rest.offsets
    weights = 1.0 / variance
    level = float((weights * levels).sum() / weights.sum())
    for i, name in enumerate(rest.names):
        assert after.poses[name][2] == level + rest.offsets[i]
        np.testing.assert_array_equal(after.poses[name][[0, 1, 3, 4, 5, 6]],
                                      poses[name][[0, 1, 3, 4, 5, 6]])  # fmt: skip
    assert after.poses["gripper"] is poses["gripper"]
    assert scene.poses["plate"][2] == -0.24  # the scene given is left as it was
