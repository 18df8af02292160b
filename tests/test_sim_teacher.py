"""The simulated teacher: minimum-jerk paths, hand imprecision, grasps."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from imitrec.poses import pose_from_xyz_yaw, relative_pose, wrap_angle, yaw_of
from imitrec.sim.teacher import Grasp, Teacher, carried, minimum_jerk, minimum_jerk_phase


def _derivatives(path, tau):
    velocity = np.gradient(path, tau, axis=0)
    return velocity, np.gradient(velocity, tau, axis=0)


def test_minimum_jerk_phase_hand_computed():
    assert minimum_jerk_phase([0.0, 0.5, 1.0]) == pytest.approx([0.0, 0.5, 1.0])
    # 10/8 - 15/16 + 6/32 at tau = 0.5 is 0.5; at 0.25: 10/64 - 15/256 + 6/1024
    assert minimum_jerk_phase(0.25) == pytest.approx(10 / 64 - 15 / 256 + 6 / 1024)


def test_minimum_jerk_straight_rests_at_both_ends():
    tau = np.linspace(0.0, 1.0, 2001)
    start, goal = np.array([0.1, -0.2, 0.3]), np.array([0.5, 0.2, -0.1])
    path = minimum_jerk(start, goal, tau)
    assert path[0] == pytest.approx(start) and path[-1] == pytest.approx(goal)
    velocity, acceleration = _derivatives(path, tau)
    assert np.abs(velocity[[0, -1]]).max() < 1e-3
    assert np.abs(acceleration[[1, -2]]).max() < 0.05
    # on the straight line
    direction = (goal - start) / np.linalg.norm(goal - start)
    offsets = (path - start) - ((path - start) @ direction)[:, None] * direction
    assert np.abs(offsets).max() < 1e-12


@pytest.mark.parametrize("via_time", [0.3, 0.5, 0.7])
def test_minimum_jerk_through_a_via_point(via_time):
    tau = np.linspace(0.0, 1.0, 4001)
    start, goal = np.array([0.0, 0.0, 0.0]), np.array([0.4, 0.1, -0.1])
    via = np.array([0.25, 0.0, 0.12])
    path = minimum_jerk(start, goal, tau, via, via_time)
    assert path[0] == pytest.approx(start, abs=1e-12) and path[-1] == pytest.approx(goal)
    assert minimum_jerk(start, goal, np.array([via_time]), via, via_time)[0] == pytest.approx(via)
    velocity, acceleration = _derivatives(path, tau)
    assert np.abs(velocity[[0, -1]]).max() < 1e-3
    # smooth through the via-point: no jump in velocity or acceleration
    jumps = np.abs(np.diff(acceleration[5:-5], axis=0)).max()
    assert jumps < 0.1


def test_via_point_on_the_line_gives_the_straight_path():
    tau = np.linspace(0.0, 1.0, 101)
    start, goal = np.zeros(3), np.array([1.0, 2.0, 3.0])
    straight = minimum_jerk(start, goal, tau)
    through = minimum_jerk(start, goal, tau, (start + goal) / 2, 0.5)
    assert through == pytest.approx(straight, abs=1e-12)


def test_path_timing_ends_and_lift():
    teacher = Teacher()
    rng = np.random.default_rng(4)
    start = pose_from_xyz_yaw([0.5, 0.1, 0.0], 0.3)
    goal = pose_from_xyz_yaw([0.65, -0.1, -0.15], -0.1)
    for lifted in (True, False):
        for _ in range(30):
            times, poses = teacher.path(start, goal, rng, lifted)
            assert 3.0 - 1e-9 <= times[-1] <= 5.0 + 1e-9
            assert np.diff(times) == pytest.approx(np.full(len(times) - 1, 0.1))
            assert poses[0] == pytest.approx(start) and poses[-1] == pytest.approx(goal)
            phase = minimum_jerk_phase(times / times[-1])
            line = start[:3] + phase[:, None] * (goal[:3] - start[:3])
            lift = poses[:, 2] - line[:, 2]
            if lifted:
                assert 0.075 < lift.max() < 0.12  # the via-point is 8-10 cm up at mid-time
            else:
                assert np.abs(lift).max() < 1e-9
            # the lateral wobble stays small
            planar = (goal[:2] - start[:2]) / np.linalg.norm(goal[:2] - start[:2])
            side = np.array([-planar[1], planar[0]])
            assert np.abs((poses[:, :2] - start[:2]) @ side).max() < 0.05
            # yaw-only, going from the start yaw to the goal yaw
            assert np.abs(poses[:, 3:5]).max() < 1e-12
            yaws = yaw_of(poses[:, 3:])
            assert yaws.min() >= -0.1 - 1e-9 and yaws.max() <= 0.3 + 1e-9


def test_imprecision_statistics():
    teacher = Teacher()
    rng = np.random.default_rng(5)
    goal = pose_from_xyz_yaw([0.6, 0.0, -0.1], 0.2)
    ends = np.array([teacher.imprecise(goal, rng) for _ in range(4000)])
    assert np.std(ends[:, :3] - goal[:3], axis=0) == pytest.approx([0.003] * 3, rel=0.1)
    yaw_error = np.rad2deg(wrap_angle(yaw_of(ends[:, 3:]) - 0.2))
    assert np.std(yaw_error) == pytest.approx(2.0, rel=0.1)
    assert Rotation.from_quat(ends[:, 3:]).apply([0, 0, 1])[:, 2] == pytest.approx(1.0)


def test_comfortable_yaw_range():
    rng = np.random.default_rng(6)
    yaws = np.rad2deg([Teacher().choose_yaw(rng) for _ in range(2000)])
    assert yaws.min() >= -10 and yaws.max() <= 10 and yaws.std() > 5


def test_grasp_jitter_and_rigid_carrying():
    rng = np.random.default_rng(7)
    grasps = np.array([Grasp().sample(rng) for _ in range(3000)])
    assert grasps[:, :3].mean(axis=0) == pytest.approx([0, 0, -0.07], abs=3e-4)
    assert grasps[:, :3].std(axis=0) == pytest.approx([0.003, 0.003, 0.002], rel=0.1)
    assert np.rad2deg(yaw_of(grasps[:, 3:])).std() == pytest.approx(3.0, rel=0.1)
    gripper = np.array([pose_from_xyz_yaw([0.5, 0.1 * k, 0.02 * k], 0.2 * k) for k in range(5)])
    held = carried(gripper, grasps[0])
    assert relative_pose(held, gripper) == pytest.approx(np.tile(grasps[0], (5, 1)), abs=1e-12)
