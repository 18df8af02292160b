"""The demonstrated approach (imitrec.task.approach): a reaching step comes down onto the object."""

from __future__ import annotations

import numpy as np
import pytest

from imitrec.poses import continuous_quaternions, pose_from_xyz_yaw
from imitrec.scene import Demonstration, DemonstrationSet, Entity
from imitrec.task.approach import CLIMB, Approach, approach_start


def _reach(rng, start, grasp, above=0.07, samples=(20, 30, 15)) -> np.ndarray:
    """Positions ``(T, 3)``: up 7 cm from ``start``, a diagonal to ``above`` the grasp,
    straight down; 1 mm of tremble."""
    rise = start + [0.0, 0.0, 0.07]
    pre = grasp + [0.0, 0.0, above]
    parts = [
        np.linspace(start, rise, samples[0]),
        np.linspace(rise, pre, samples[1])[1:],
        np.linspace(pre, grasp, samples[2])[1:],
    ]
    return np.concatenate(parts) + rng.normal(0.0, 0.001, (sum(samples) - 2, 3))


def test_the_approach_starts_where_the_path_turns_down():
    rng = np.random.default_rng(0)
    path = _reach(rng, np.array([0.4, 0.2, -0.2]), np.array([0.6, 0.0, -0.18]))
    a = approach_start(path)
    assert 47 <= a <= 49  # the pre-grasp is sample 48
    assert approach_start(path[:2]) == 1 or approach_start(path[:2]) == 0


def _demos(rng, n=5, side=False) -> DemonstrationSet:
    entities = {"gripper": Entity("gripper", "end_effector"), "cup": Entity("cup", "object")}
    demos = []
    for d in range(n):
        grasp = np.array([rng.uniform(0.55, 0.7), rng.uniform(-0.2, 0.2), -0.18])
        start = np.array([0.45, rng.uniform(-0.3, 0.3), -0.2])
        path = _reach(rng, start, grasp)
        if side:  # each demonstration comes in from another side, horizontally
            turn = rng.uniform(-np.pi, np.pi)
            pre = grasp + 0.07 * np.array([np.cos(turn), np.sin(turn), 0.0])
            path[-14:] = np.linspace(pre, grasp, 14)
        yaw = rng.uniform(-0.5, 0.5)
        gripper = np.array([pose_from_xyz_yaw(p, yaw) for p in path])
        cup = np.tile(pose_from_xyz_yaw(grasp - [0.0, 0.0, 0.07], 0.0), (len(path), 1))
        demos.append(
            Demonstration(f"d{d}", np.arange(len(path)) * 0.1, {"gripper": gripper, "cup": cup})
        )
    return DemonstrationSet("reach", "torso", entities, demos, grasped={"gripper": "cup"})


def test_demonstrations_that_agree_give_their_approach_and_others_none():
    approach = Approach.learn(_demos(np.random.default_rng(1)), "gripper")
    assert approach is not None
    # straight within 20 degrees: the stretch takes in the diagonal's last centimetres
    np.testing.assert_allclose(approach.offset, [0.0, 0.0, 0.07], atol=0.01)
    assert approach.share == pytest.approx(14 / 64, abs=0.05)
    assert Approach.learn(_demos(np.random.default_rng(1), side=True), "gripper") is None
    assert Approach.learn(_demos(np.random.default_rng(1)), "hand") is None


def test_the_path_comes_over_at_the_approach_height_and_down_to_the_goal():
    approach = Approach("gripper", np.array([0.0, 0.0, 0.07]), 0.25)
    times = np.arange(41) * 0.1
    start = pose_from_xyz_yaw([0.45, -0.13, -0.25], 0.3)
    goal = pose_from_xyz_yaw([0.6, 0.0, -0.18], -0.2)
    # a path that comes in low: a straight line from the start to the goal
    track = np.array([pose_from_xyz_yaw(start[:3] + s * (goal[:3] - start[:3]), 0.0) for s in
                      np.linspace(0.0, 1.0, len(times))])  # fmt: skip
    track[0], track[-1] = start, goal
    out = approach.reshaped(track, times, goal)
    assert out.shape == track.shape
    np.testing.assert_array_equal(out[0], start)
    np.testing.assert_array_equal(out[-1], goal)
    a = int(np.searchsorted(times, times[-1] - 0.25 * times[-1]))
    pre = goal[:3] + [0.0, 0.0, 0.07]
    np.testing.assert_allclose(out[a, :3], pre, atol=1e-9)
    # the approach: straight down from the pre-grasp, the goal's orientation held
    np.testing.assert_allclose(out[a:, :2], np.tile(goal[:2], (len(out) - a, 1)), atol=1e-9)
    assert np.all(np.diff(out[a:, 2]) <= 1e-12)
    np.testing.assert_allclose(np.abs(out[a:, 3:] @ goal[3:]), 1.0, atol=1e-9)
    # the transit is at the pre-grasp's height from CLIMB of the way on, never above it
    climbed = (times[: a + 1] - times[0]) / (times[a] - times[0]) >= CLIMB
    assert np.all(out[: a + 1][climbed, 2] >= pre[2] - 1e-9)
    assert np.all(out[: a + 1, 2] <= pre[2] + 1e-9)


def test_the_decision_keeps_its_goal_and_times():
    from imitrec.method.decision import Decision

    times = np.arange(11) * 0.1
    goal = pose_from_xyz_yaw([0.6, 0.0, -0.18], 0.0)
    track = np.array([pose_from_xyz_yaw([0.45 + 0.015 * k, 0.0, -0.2], 0.0) for k in range(11)])
    track[-1] = goal
    decision = Decision("robust", "t", {"gripper": "gripper"}, 1.0, "d0", {"gripper": goal},
                        times, {"gripper": track}, [])  # fmt: skip
    shaped = Approach("gripper", np.array([0.0, 0.0, 0.07]), 0.3).shape(decision)
    assert shaped.goal is decision.goal and shaped.times is decision.times
    assert not np.allclose(shaped.trajectory["gripper"], track)
    np.testing.assert_array_equal(shaped.trajectory["gripper"][-1], goal)


def test_the_transit_is_the_methods_warp_to_the_pre_grasp_to_the_bit():
    """reshaped converts the quaternions once, yet its transit is exactly
    :func:`imitrec.method.reproduction.warp` from the start to the pre-grasp (the goal's
    orientation), raised to its floor: the same bits as the warp of the poses."""
    from imitrec.method.reproduction import warp
    from imitrec.task.approach import _rotation

    rng = np.random.default_rng(5)
    approach = Approach("gripper", np.array([0.01, -0.02, 0.07]), 0.3)
    times = np.sort(rng.uniform(0.0, 4.0, 37))
    track = np.array([pose_from_xyz_yaw(rng.uniform(-0.3, 0.3, 3), rng.uniform(-3, 3))
                      for _ in times])  # fmt: skip
    track[:, 3:] = rng.normal(size=(len(times), 4))
    track[:, 3:] /= np.linalg.norm(track[:, 3:], axis=1, keepdims=True)
    goal = track[-1].copy()
    out = approach.reshaped(track, times, goal)
    a = int(np.searchsorted(times, times[-1] - 0.3 * (times[-1] - times[0])))
    pre = goal.copy()
    pre[:3] = goal[:3] + _rotation(goal[3:]) @ approach.offset
    transit = warp(track[: a + 1], times[: a + 1], track[0], pre)
    np.testing.assert_array_equal(out[1:a, 3:], transit[1:a, 3:])
    np.testing.assert_array_equal(out[1:a, :2], transit[1:a, :2])
    assert np.all(out[1:a, 2] >= transit[1:a, 2])
    raised = out[1:a, 2] > transit[1:a, 2]
    assert not raised.all()
    np.testing.assert_array_equal(out[1:a, 2][~raised], transit[1:a, 2][~raised])


def test_a_batch_is_shaped_as_each_decision_alone_and_only_when_read():
    from imitrec.method.decision import Decision, LazyTrajectory

    rng = np.random.default_rng(7)
    approach = Approach("gripper", np.array([0.0, 0.01, 0.07]), 0.3)
    reads = []

    def decision(n):
        times = np.arange(n) * 0.1
        goal = pose_from_xyz_yaw([0.6, rng.uniform(-0.1, 0.1), -0.18], rng.uniform(-1, 1))
        track = np.array([pose_from_xyz_yaw(rng.uniform(-0.3, 0.3, 3), rng.uniform(-3, 3))
                          for _ in times])  # fmt: skip
        track[-1] = goal

        def build():
            reads.append(n)
            return {"gripper": track}

        return Decision("robust", "t", {"gripper": "gripper"}, 1.0, "d0", {"gripper": goal},
                        times, LazyTrajectory(build), [])  # fmt: skip

    batch = [decision(n) for n in (11, 25, 4, 40)]
    shaped = approach.shape_many(batch)
    assert reads == []  # nothing is built before a trajectory is read
    alone = [approach.reshaped(np.asarray(d.trajectory["gripper"]), d.times, d.goal["gripper"])
             for d in batch]  # fmt: skip
    for d, expected in zip(shaped, alone, strict=True):
        np.testing.assert_array_equal(d.trajectory["gripper"], continuous_quaternions(expected))
