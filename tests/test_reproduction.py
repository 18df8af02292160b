"""Reproduction, Eq. (12): the nearest demonstration, frames, fusion and the warp."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from imitrec.method.features import ANGLE, CATEGORY, LENGTH
from imitrec.method.reproduction import (
    demonstration_distances,
    fade_weights,
    filter_samples,
    frame_mappings_matrix,
    grasp_in_scene,
    map_goal_matrix,
    map_seen_track,
    map_trajectories_matrix,
    nearest_demonstration,
    smooth_track,
    smooth_track_matrix,
    start_spread,
    warp,
)
from imitrec.poses import (
    compose,
    matrix_from_pose,
    pose_from_matrix,
    pose_from_xyz_yaw,
    relative_pose,
    yaw_of,
)

LENGTHS = np.array([LENGTH, LENGTH])
NAMES = ["A", "B", "C"]


def frame_mappings(demo_frames_end, scene_frames):
    """The frames' motions ``(K, 1, 4, 4)`` of one demonstration into one scene (a batch of
    one), from poses ``(K, 7)``."""
    mappings = frame_mappings_matrix(
        matrix_from_pose(demo_frames_end), matrix_from_pose(scene_frames)
    )
    return mappings[:, None]


def map_goal(mappings, weights, gripper_end, held_end, grasp):
    """:func:`map_goal_matrix` of one scene, poses in and out."""
    as_matrix = [
        None if p is None else matrix_from_pose(p)[None] for p in (gripper_end, held_end, grasp)
    ]
    gripper, held = map_goal_matrix(mappings, weights, *as_matrix)
    return pose_from_matrix(gripper[0]), None if held is None else pose_from_matrix(held[0])


def map_trajectory(mappings, weights, times, track, current, goal, smoothing=0.0):
    """:func:`map_trajectories_matrix` of one scene (a batch of one), poses in and out."""
    times, tracks = map_trajectories_matrix(
        matrix_from_pose(mappings)[:, None],
        weights[None],
        times,
        matrix_from_pose(track),
        matrix_from_pose(current)[None],
        matrix_from_pose(goal)[None],
        smoothing,
    )
    return times, pose_from_matrix(tracks[0])


def angle_between(q1, q2) -> float:
    return (Rotation.from_quat(q1).inv() * Rotation.from_quat(q2)).magnitude()


# ------------------------------------------------------------------- Eq. (12)


def test_start_spread_by_hand():
    start = np.array([[0.0, 0.3], [0.2, 0.0], [1.0, 1.0]])
    spread = start_spread(start, LENGTHS, np.array([0.02, 0.02]))
    # feature 0: mean 0.4, deviations -0.4, -0.2, 0.6; feature 1: mean 1.3/3
    m = 1.3 / 3
    expected = [
        np.sqrt((0.16 + 0.04 + 0.36) / 3),
        np.sqrt(((0.3 - m) ** 2 + m**2 + (1 - m) ** 2) / 3),
    ]
    np.testing.assert_allclose(spread, expected)


def test_start_spread_of_angles_is_on_the_circle_and_floored():
    start = np.radians([[170.0, 1.0, 3.0], [-170.0, 1.0, 3.0]])
    kinds = np.array([ANGLE, LENGTH, CATEGORY])
    spread = start_spread(start, kinds, np.array([np.radians(10), 0.02, 1.0]))
    # circular mean 180 deg, deviations +-10 deg -> 10 deg, not 170 deg
    assert spread[0] == pytest.approx(np.radians(10))
    assert spread[1] == 0.02  # never varied: floored at one bin
    assert spread[2] == 1.0  # categories


def test_the_weights_exp_minus_h_change_the_nearest_demonstration():
    # three demonstrations, two length features; the new start is at the origin
    start = np.array([[0.0, 0.3], [0.2, 0.0], [1.0, 1.0]])
    query = np.array([0.0, 0.0])
    spread = start_spread(start, LENGTHS, np.array([0.02, 0.02]))
    s0, s1 = spread
    plain = demonstration_distances(start, query, LENGTHS, np.zeros(2), spread)
    np.testing.assert_allclose(plain, [0.3 / s1, 0.2 / s0, np.sqrt((1 / s0) ** 2 + (1 / s1) ** 2)])
    assert nearest_demonstration(plain, NAMES) == 1  # B: 0.46 < A: 0.72
    # feature 1 is uncertain (H = 2): its weight exp(-2) makes A the nearest
    weighted = demonstration_distances(start, query, LENGTHS, np.array([0.0, 2.0]), spread)
    np.testing.assert_allclose(
        weighted,
        [
            np.sqrt(np.exp(-2) * (0.3 / s1) ** 2),
            0.2 / s0,
            np.sqrt((1 / s0) ** 2 + np.exp(-2) * (1 / s1) ** 2),
        ],
    )
    assert nearest_demonstration(weighted, NAMES) == 0


def test_the_spread_normalisation_changes_the_nearest_demonstration():
    # feature 0 hardly varies over the demonstrations, feature 1 a lot
    start = np.array([[0.03, 0.0], [0.0, 0.1], [0.0, 1.0]])
    query = np.zeros(2)
    raw = np.sqrt(((start - query) ** 2).sum(axis=1))
    assert np.argmin(raw) == 0  # unnormalised, A (0.03) beats B (0.1)
    spread = start_spread(start, LENGTHS, np.array([0.001, 0.001]))
    distances = demonstration_distances(start, query, LENGTHS, np.zeros(2), spread)
    np.testing.assert_allclose(distances[:2], [0.03 / spread[0], 0.1 / spread[1]])
    assert nearest_demonstration(distances, NAMES) == 1


def test_distances_wrap_angles_and_count_categories():
    start = np.array([[np.radians(175), 0.0], [np.radians(-170), 1.0]])
    query = np.array([np.radians(-175), 0.0])
    kinds = np.array([ANGLE, CATEGORY])
    d = demonstration_distances(start, query, kinds, np.zeros(2), np.array([np.radians(10), 1.0]))
    np.testing.assert_allclose(d, [1.0, np.sqrt(0.5**2 + 1.0)])


def test_a_demonstration_missing_a_dimension_is_infinitely_far():
    start = np.array([[0.0, np.nan], [0.5, 1.0], [0.1, 0.0]])
    kinds = np.array([LENGTH, CATEGORY])
    d = demonstration_distances(start, np.zeros(2), kinds, np.zeros(2), np.ones(2))
    assert d[0] == np.inf
    np.testing.assert_allclose(d[1:], [np.sqrt(0.25 + 1.0), 0.1])


def test_ties_go_to_the_smallest_name():
    assert nearest_demonstration(np.array([0.5, 0.2, 0.2]), ["c", "b", "a"]) == 2
    assert nearest_demonstration(np.array([0.2, 0.2 + 1e-14, 0.5]), ["b", "a", "c"]) == 1


# --------------------------------------------------------- frames and goals


def test_a_goal_mapped_into_a_frame_rotated_90_degrees():
    # at the demonstration's end the coaster is at (0.5, 0, 0), yaw 0, and the gripper
    # 10 cm past it and 10 cm up, yaw 20 deg
    coaster_end = pose_from_xyz_yaw([0.5, 0.0, 0.0], 0.0)
    gripper_end = pose_from_xyz_yaw([0.6, 0.0, 0.1], np.radians(20))
    # in the new scene the coaster is at (1, 2, 0) turned 90 deg
    coaster_now = pose_from_xyz_yaw([1.0, 2.0, 0.0], np.radians(90))
    mappings = frame_mappings(coaster_end[None], coaster_now[None])
    goal, held = map_goal(mappings, np.ones(1), gripper_end, None, None)
    assert held is None
    # (0.1, 0, 0.1) in the coaster frame -> (0, 0.1, 0.1) turned -> (1, 2.1, 0.1)
    np.testing.assert_allclose(goal[:3], [1.0, 2.1, 0.1], atol=1e-12)
    assert yaw_of(goal[3:]) == pytest.approx(np.radians(110))


def test_two_frames_are_fused_with_their_weights():
    gripper_end = pose_from_xyz_yaw([0.2, 0.0, 0.1], 0.0)
    frames_end = np.stack([pose_from_xyz_yaw([0.0, 0.0, 0.0]), pose_from_xyz_yaw([0.4, 0.0, 0.0])])
    # frame 1 has not moved; frame 2 moved by (0.4, 0.8, 0) and turned 90 deg about itself
    frames_now = np.stack(
        [pose_from_xyz_yaw([0.0, 0.0, 0.0]), pose_from_xyz_yaw([0.8, 0.8, 0.0], np.pi / 2)]
    )
    mappings = frame_mappings(frames_end, frames_now)
    # through frame 1 the goal stays (0.2, 0, 0.1) yaw 0; through frame 2 the gripper,
    # (-0.2, 0, 0.1) from it, lands at (0.8, 0.6, 0.1) yaw 90 deg
    one, _ = map_goal(mappings[1:], np.ones(1), gripper_end, None, None)
    np.testing.assert_allclose(one[:3], [0.8, 0.6, 0.1], atol=1e-12)
    goal, _ = map_goal(mappings, np.array([1.0, 3.0]), gripper_end, None, None)
    np.testing.assert_allclose(goal[:3], [(0.2 + 3 * 0.8) / 4, 3 * 0.6 / 4, 0.1], atol=1e-12)
    assert yaw_of(goal[3:]) == pytest.approx(np.arctan2(3.0, 1.0))


def test_the_held_objects_goal_is_mapped_and_the_gripper_follows_the_grasp():
    coaster_end = pose_from_xyz_yaw([0.5, 0.0, 0.0])
    cup_end = pose_from_xyz_yaw([0.5, 0.0, 0.06])
    gripper_end = pose_from_xyz_yaw([0.5, 0.0, 0.13])
    coaster_now = pose_from_xyz_yaw([0.7, -0.2, 0.0], np.pi / 2)
    # in the new scene the cup hangs 8 cm below the gripper and 1 cm aside
    gripper_now = pose_from_xyz_yaw([0.3, 0.3, 0.3])
    cup_now = pose_from_xyz_yaw([0.31, 0.3, 0.22])
    grasp = grasp_in_scene(gripper_now, cup_now)
    np.testing.assert_allclose(grasp[:3], [0.01, 0.0, -0.08], atol=1e-12)
    mappings = frame_mappings(coaster_end[None], coaster_now[None])
    gripper_goal, cup_goal = map_goal(mappings, np.ones(1), gripper_end, cup_end, grasp)
    np.testing.assert_allclose(cup_goal[:3], [0.7, -0.2, 0.06], atol=1e-12)
    np.testing.assert_allclose(relative_pose(cup_goal, gripper_goal), grasp, atol=1e-12)
    np.testing.assert_allclose(gripper_goal[:3], [0.7, -0.21, 0.14], atol=1e-12)
    # without the held object's own goal, the cup rides along with the gripper
    gripper_only, cup = map_goal(mappings, np.ones(1), gripper_end, None, grasp)
    np.testing.assert_allclose(gripper_only[:3], [0.7, -0.2, 0.13], atol=1e-12)
    np.testing.assert_allclose(cup, compose(gripper_only, grasp))


# ---------------------------------------------------------------- trajectory


def test_the_warp_begins_at_the_current_pose_and_ends_at_the_goal(rng):
    times = np.linspace(0.0, 2.0, 9)
    track = pose_from_xyz_yaw(
        np.linspace([0.0, 0.0, 0.3], [0.5, 0.2, 0.1], 9), np.linspace(0.0, 1.0, 9)
    )
    begin = np.concatenate([[0.1, -0.1, 0.35], Rotation.random(rng=rng).as_quat()])
    end = pose_from_xyz_yaw([0.7, 0.1, 0.12], -0.5)
    out = warp(track, times, begin, end)
    assert out.shape == track.shape
    np.testing.assert_allclose(out[0, :3], begin[:3], atol=1e-12)
    np.testing.assert_allclose(out[-1, :3], end[:3], atol=1e-12)
    assert angle_between(out[0, 3:], begin[3:]) < 1e-9
    assert angle_between(out[-1, 3:], end[3:]) < 1e-9
    # in the middle, both corrections blend: halfway through, half of each
    mid = out[4, :3] - track[4, :3]
    np.testing.assert_allclose(
        mid, 0.5 * (begin[:3] - track[0, :3]) + 0.5 * (end[:3] - track[-1, :3])
    )
    # a track already from begin to end is left alone
    same = warp(track, times, track[0], track[-1])
    np.testing.assert_allclose(same[:, :3], track[:, :3], atol=1e-12)


def test_map_trajectory_maps_warps_and_drops_unseen_samples():
    times = np.array([1.0, 1.5, 2.0, 3.0])
    track = pose_from_xyz_yaw(
        np.array([[0.0, 0, 0.3], [0.1, 0, 0.3], [0.2, 0, 0.2], [0.3, 0, 0.1]])
    )
    track[1] = np.nan
    mapping = pose_from_xyz_yaw([1.0, 0.0, 0.0], np.pi / 2)[None]
    current = pose_from_xyz_yaw([1.0, 0.05, 0.3], np.pi / 2)
    goal = pose_from_xyz_yaw([1.0, 0.3, 0.1], np.pi / 2)
    out_times, out = map_trajectory(mapping, np.ones(1), times, track, current, goal)
    np.testing.assert_allclose(out_times, [0.0, 1.0, 2.0])
    np.testing.assert_allclose(out[0], current, atol=1e-12)
    np.testing.assert_allclose(out[-1, :3], goal[:3], atol=1e-12)
    # the middle sample, (0.2, 0, 0.2) mapped to (1, 0.2, 0.2), plus the blended corrections
    s = 0.5
    w = s**3 * (10 - 15 * s + 6 * s**2)
    expected = np.array([1.0, 0.2, 0.2]) + (1 - w) * np.array([0, 0.05, 0]) + w * np.zeros(3)
    np.testing.assert_allclose(out[1, :3], expected, atol=1e-12)


# ------------------------------------------------------- smoothing (robust)
def jittery_track(rng, samples=41, rate=10.0):
    """A smooth reach with 2-3 mm zig-zags and a few degrees of wobble, sign flips too."""
    times = np.arange(samples) / rate
    s = times / times[-1]
    blend = s**3 * (10 - 15 * s + 6 * s**2)
    xyz = np.array([0.3, 0.1, 0.2]) + blend[:, None] * np.array([0.2, -0.3, -0.1])
    zigzag = 0.0025 * np.where(np.arange(samples) % 2 == 0, 1.0, -1.0)
    xyz += zigzag[:, None] * np.array([1.0, -1.0, 1.0]) + rng.normal(0, 0.0005, xyz.shape)
    yaw = 0.8 * blend + np.radians(3) * rng.normal(size=samples)
    track = pose_from_xyz_yaw(xyz, yaw)
    track[1::3, 3:] *= -1  # the same rotations, quaternions of the other sign
    return times, track


def roughness(track):
    """Mean size (m) of the second difference of the positions: zig-zags are large."""
    return float(np.linalg.norm(np.diff(track[:, :3], 2, axis=0), axis=1).mean())


def test_smoothing_keeps_both_ends_exactly(rng):
    for _ in range(20):
        times, track = jittery_track(rng, samples=int(rng.integers(5, 60)))
        smoothed = smooth_track(track, times, float(rng.uniform(0.05, 0.5)))
        assert smoothed.shape == track.shape
        np.testing.assert_array_equal(smoothed[0], track[0])
        np.testing.assert_array_equal(smoothed[-1], track[-1])


def test_smoothing_removes_the_zigzag_and_keeps_the_path(rng):
    times, track = jittery_track(rng)
    smoothed = smooth_track(track, times, 0.15)
    assert roughness(smoothed) < 0.25 * roughness(track)
    # the path stays where it was: within the jitter's size of the input
    assert np.abs(smoothed[:, :3] - track[:, :3]).max() < 0.006
    np.testing.assert_allclose(np.linalg.norm(smoothed[:, 3:], axis=1), 1.0, atol=1e-12)


def test_smoothing_rotations_ignores_the_quaternions_sign(rng):
    times, track = jittery_track(rng)
    flipped = track.copy()
    flipped[:, 3:] *= np.where(np.arange(len(track)) % 2 == 0, 1.0, -1.0)[:, None]
    a, b = smooth_track(track, times, 0.2), smooth_track(flipped, times, 0.2)
    for q1, q2 in zip(a[1:-1, 3:], b[1:-1, 3:], strict=True):
        assert angle_between(q1, q2) < 1e-9
    # and the wobble is gone: neighbours turn less than in the input
    steps_in = [angle_between(p, q) for p, q in zip(track[:-1, 3:], track[1:, 3:], strict=True)]
    steps_out = [angle_between(p, q) for p, q in zip(a[:-1, 3:], a[1:, 3:], strict=True)]
    assert np.mean(steps_out) < 0.5 * np.mean(steps_in)


def test_no_smoothing_and_short_tracks_are_unchanged(rng):
    times, track = jittery_track(rng)
    np.testing.assert_array_equal(smooth_track(track, times, 0.0), track)
    np.testing.assert_array_equal(smooth_track(track[:2], times[:2], 0.3), track[:2])


def test_map_trajectory_smoothing_keeps_start_and_goal(rng):
    times, track = jittery_track(rng)
    mappings = np.array([pose_from_xyz_yaw([0.05, 0.02, 0.0], 0.4)])
    current, goal = pose_from_xyz_yaw([0.2, 0.3, 0.25], 0.1), pose_from_xyz_yaw([0.5, 0.0, 0.1])
    _, plain = map_trajectory(mappings, np.ones(1), times, track, current, goal)
    _, smooth = map_trajectory(mappings, np.ones(1), times, track, current, goal, smoothing=0.15)
    np.testing.assert_array_equal(smooth[[0, -1]], plain[[0, -1]])
    assert roughness(smooth) < 0.25 * roughness(plain)


def test_a_replay_s_kept_shares_and_filter_width_give_the_plain_bits(rng):
    """The trajectory stage computes a replayed demonstration's warp shares and filter
    width once (:class:`~imitrec.method.stages.trajectory.Replay`): mapping with them gives
    :func:`map_trajectories_matrix`'s own bits, smoothed or not, for several scenes."""
    times, track = jittery_track(rng, samples=37)
    track[[3, 20]] = np.nan  # unseen samples are dropped
    matrices = matrix_from_pose(track)
    seen = ~np.isnan(track).any(axis=1)
    k, g = 2, 3
    mappings = matrix_from_pose(
        pose_from_xyz_yaw(rng.uniform(-0.1, 0.1, (k, g, 3)), rng.uniform(-1, 1, (k, g)))
    )
    weights = rng.uniform(0.2, 1.0, (g, k))
    current = matrix_from_pose(pose_from_xyz_yaw(rng.uniform(0.2, 0.4, (g, 3)), 0.3))
    goal = matrix_from_pose(pose_from_xyz_yaw(rng.uniform(0.4, 0.6, (g, 3)), -0.2))
    fade = fade_weights(times[seen])
    for smoothing in (0.0, 0.15):
        _, plain = map_trajectories_matrix(
            mappings, weights, times, matrices, current, goal, smoothing
        )
        fast = map_seen_track(mappings, weights, matrices[seen], current, goal, fade)
        samples = filter_samples(times[seen], smoothing)
        if samples > 0:
            fast = smooth_track_matrix(fast, times[seen], smoothing, samples, fade)
        np.testing.assert_array_equal(fast, plain)
    assert filter_samples(times, 0.0) == 0.0 and filter_samples(times[:2], 0.3) == 0.0
