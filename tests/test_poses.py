"""Pose arrays ``[x, y, z, qx, qy, qz, qw]`` and their algebra."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import imitrec.poses as poses_module
from imitrec.poses import (
    compose,
    inverse,
    matrices_of_quats,
    matrices_of_rotvecs,
    pose_from_transform,
    pose_from_xyz_yaw,
    pose_is_missing,
    quats_of_matrices,
    relative_pose,
    rotvecs_of_matrices,
    transform_from_pose,
    unit_quats,
    weighted_mean_pose,
    wrap_angle,
    yaw_of,
)

SQRT_HALF = np.sqrt(0.5)


def test_pose_from_xyz_yaw_is_scalar_last():
    pose = pose_from_xyz_yaw([1.0, 2.0, 3.0], np.pi / 2)
    np.testing.assert_allclose(pose, [1.0, 2.0, 3.0, 0.0, 0.0, SQRT_HALF, SQRT_HALF], atol=1e-12)


def test_transform_round_trip(rng):
    poses = np.concatenate([rng.normal(size=(20, 3)), Rotation.random(20, rng=rng).as_quat()], 1)
    back = pose_from_transform(transform_from_pose(poses))
    np.testing.assert_allclose(back[:, :3], poses[:, :3], atol=1e-12)
    # q and -q are the same rotation
    dots = np.abs(np.sum(back[:, 3:] * poses[:, 3:], axis=1))
    np.testing.assert_allclose(dots, 1.0, atol=1e-12)


def test_relative_pose_in_a_frame_rotated_90_degrees():
    frame = pose_from_xyz_yaw([1.0, 2.0, 0.5], np.pi / 2)
    pose = pose_from_xyz_yaw([0.5, 2.3, 0.7], np.radians(120))
    rel = relative_pose(pose, frame)
    # world offset (-0.5, 0.3, 0.2) seen from a frame turned +90 deg: (0.3, 0.5, 0.2)
    np.testing.assert_allclose(rel[:3], [0.3, 0.5, 0.2], atol=1e-12)
    assert yaw_of(rel[3:]) == pytest.approx(np.radians(30))


def test_compose_and_inverse_hand_computed():
    a = pose_from_xyz_yaw([1.0, 0.0, 0.0], np.pi / 2)
    b = pose_from_xyz_yaw([1.0, 0.0, 0.0], 0.0)
    ab = compose(a, b)
    np.testing.assert_allclose(ab[:3], [1.0, 1.0, 0.0], atol=1e-12)
    assert yaw_of(ab[3:]) == pytest.approx(np.pi / 2)
    a_inv = inverse(a)
    np.testing.assert_allclose(a_inv[:3], [0.0, 1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(compose(a, a_inv)[:3], 0.0, atol=1e-12)


def test_missing_poses_propagate_as_nan():
    missing = np.full(7, np.nan)
    here = pose_from_xyz_yaw([1.0, 0.0, 0.0])
    assert pose_is_missing(relative_pose(missing, here))
    assert pose_is_missing(relative_pose(here, missing))
    assert pose_is_missing(compose(here, missing))
    assert pose_is_missing(inverse(missing))
    np.testing.assert_array_equal(pose_is_missing(np.stack([here, missing])), [False, True])


def test_yaw_of_is_about_the_reference_z_axis():
    assert yaw_of(Rotation.from_euler("z", 170, degrees=True).as_quat()) == pytest.approx(
        np.radians(170)
    )
    # pitching and rolling do not change the yaw
    q = Rotation.from_euler("ZYX", [40, 20, -30], degrees=True).as_quat()
    assert yaw_of(q) == pytest.approx(np.radians(40))
    # the half-turn is +pi, never -pi
    assert yaw_of(Rotation.from_euler("z", 180, degrees=True).as_quat()) == pytest.approx(np.pi)


def test_wrap_angle_is_half_open_at_plus_pi():
    np.testing.assert_allclose(
        wrap_angle(np.radians([-190.0, -180.0, 0.0, 180.0, 190.0, 540.0])),
        np.radians([170.0, -180.0, 0.0, -180.0, -170.0, -180.0]),
        atol=1e-12,
    )


def test_weighted_mean_pose_fuses_two_frames_with_weights():
    a = pose_from_xyz_yaw([0.0, 0.0, 0.0], 0.0)
    b = pose_from_xyz_yaw([0.4, 0.8, 0.0], np.pi / 2)
    fused = weighted_mean_pose(np.stack([a, b]), np.array([1.0, 3.0]))
    np.testing.assert_allclose(fused[:3], [0.3, 0.6, 0.0], atol=1e-12)
    # the chordal mean of rotations about z: atan2(sum w sin, sum w cos) = atan2(3, 1)
    assert yaw_of(fused[3:]) == pytest.approx(np.arctan2(3.0, 1.0))
    equal = weighted_mean_pose(np.stack([a, b]), np.array([2.0, 2.0]))
    assert yaw_of(equal[3:]) == pytest.approx(np.pi / 4)


def test_weighted_mean_pose_of_one_pose_is_that_pose():
    pose = pose_from_xyz_yaw([0.1, 0.2, 0.3], 0.4)
    np.testing.assert_array_equal(weighted_mean_pose(pose[None], np.array([0.7])), pose)


# ------------------------------------------- closed-form conversions vs scipy


def test_quaternion_matrix_conversions_match_scipy(rng):
    from imitrec.poses import matrix_from_quat, quat_from_matrix

    rotations = Rotation.random(2000, rng=rng)
    # about the axes and half-turns too: where Shepperd's method changes its row
    special = Rotation.from_euler(
        "xyz", [[180, 0, 0], [0, 180, 0], [0, 0, 180], [0, 0, 90]], degrees=True
    )
    rotations = Rotation.concatenate([rotations, special, Rotation.identity()])
    np.testing.assert_allclose(
        matrix_from_quat(rotations.as_quat()), rotations.as_matrix(), atol=1e-14
    )
    # unnormalised quaternions are normalised
    np.testing.assert_allclose(
        matrix_from_quat(3.0 * rotations.as_quat()), rotations.as_matrix(), atol=1e-14
    )
    # the same quaternion as scipy's, sign included (the largest component positive)
    quat = quat_from_matrix(rotations.as_matrix())
    np.testing.assert_allclose(
        quat, Rotation.from_matrix(rotations.as_matrix()).as_quat(), atol=1e-14
    )


def test_rotation_vector_conversions_match_scipy(rng):
    from imitrec.poses import matrix_from_rotvec, rotvec_from_matrix

    rotations = Rotation.random(2000, rng=rng)
    np.testing.assert_allclose(
        rotvec_from_matrix(rotations.as_matrix()), rotations.as_rotvec(), atol=1e-12
    )
    np.testing.assert_allclose(
        matrix_from_rotvec(rotations.as_rotvec()), rotations.as_matrix(), atol=1e-14
    )
    tiny = rng.normal(size=(20, 3)) * 1e-10
    np.testing.assert_allclose(
        matrix_from_rotvec(tiny), Rotation.from_rotvec(tiny).as_matrix(), atol=1e-15
    )
    np.testing.assert_allclose(
        rotvec_from_matrix(Rotation.from_rotvec(tiny).as_matrix()), tiny, atol=1e-15
    )
    np.testing.assert_array_equal(matrix_from_rotvec(np.zeros(3)), np.eye(3))


def test_weighted_mean_matches_scipys_chordal_mean(rng):
    from imitrec.poses import matrix_from_pose, weighted_mean_matrix

    for spread in (0.1, 1.0, 3.0):
        rotations = Rotation.from_rotvec(rng.normal(size=(3, 5, 3)) * spread)
        poses = np.concatenate([rng.normal(size=(3, 5, 3)), rotations.as_quat()], axis=-1)
        weights = rng.random(3)
        mean = weighted_mean_matrix(matrix_from_pose(poses), weights)
        expected = rotations.mean(weights=np.repeat(weights[:, None], 5, axis=1), axis=0)
        np.testing.assert_allclose(mean[..., :3, :3], expected.as_matrix(), atol=1e-12)
        np.testing.assert_allclose(
            mean[..., :3, 3], np.einsum("k,kji->ji", weights / weights.sum(), poses[..., :3])
        )


def test_weighted_means_have_the_bits_of_scipys_stacked_mean(rng):
    """The stack converted flat and wrapped for the mean gives scipy's own stacked calls'
    bits (``from_matrix``/``from_quat`` of the stack, ``mean(axis=0)``, ``as_matrix``)."""
    from imitrec.poses import matrix_from_pose, weighted_mean_matrix

    for k, trailing in ((2, (1,)), (3, (4,)), (10, (2, 3)), (50, (1,))):
        rotations = Rotation.random(k * int(np.prod(trailing)), rng=rng)
        rotations = rotations * Rotation.from_rotvec(rng.normal(size=(len(rotations), 3)) * 0.1)
        quat = rotations.as_quat().reshape((k, *trailing, 4))
        poses = np.concatenate([rng.normal(size=(k, *trailing, 3)), quat], axis=-1)
        matrices = matrix_from_pose(poses) @ matrix_from_pose(poses[::-1])  # products
        for weights in (rng.random(k), rng.random((k, *trailing))):
            mean = weighted_mean_matrix(matrices, weights)
            w = np.broadcast_to(
                weights.reshape((k, -1)) if weights.ndim > 1 else weights[:, None],
                (k, int(np.prod(trailing))),
            )
            w = w / w.sum(axis=0)
            stack = Rotation.from_matrix(
                matrices[..., :3, :3].reshape((k, -1, 3, 3)), assume_valid=True
            )
            expected = stack.mean(weights=w, axis=0).as_matrix().reshape(trailing + (3, 3))
            np.testing.assert_array_equal(mean[..., :3, :3], expected)
        weights = rng.random(k)
        w = np.broadcast_to((weights / weights.sum())[:, None], (k, int(np.prod(trailing))))
        expected = Rotation.from_quat(poses[..., 3:].reshape((k, -1, 4))).mean(weights=w, axis=0)
        mean = weighted_mean_pose(poses, weights)
        np.testing.assert_array_equal(mean[..., 3:].reshape(-1, 4), expected.as_quat())


def test_continuous_quaternions_only_flips_signs():
    rng = np.random.default_rng(3)
    from scipy.spatial.transform import Rotation

    from imitrec.poses import continuous_quaternions

    # a slow rotation sampled finely, with random signs thrown in
    quats = Rotation.from_euler("z", np.linspace(0, 3, 40)[:, None]).as_quat()
    signs = rng.choice([-1.0, 1.0], size=40)
    track = np.concatenate([rng.normal(size=(40, 3)), quats * signs[:, None]], axis=1)
    track[7] = np.nan
    out = continuous_quaternions(track)
    seen = ~np.isnan(out).any(axis=1)
    assert np.isnan(out[7]).all()
    np.testing.assert_array_equal(out[seen, :3], track[seen, :3])
    # the same rotations ...
    np.testing.assert_allclose(np.abs((out[seen, 3:] * track[seen, 3:]).sum(axis=1)), 1.0)
    # ... with no sign jump between observed neighbours, the first sample untouched
    q = out[seen, 3:]
    assert ((q[1:] * q[:-1]).sum(axis=1) > 0).all()
    np.testing.assert_array_equal(out[0], track[0])


def test_rotation_means_are_scipys_mean_of_each_stack(rng):
    from imitrec.poses import rotation_means

    for spread in (0.05, 0.5, 3.0):
        centres = Rotation.random(7, rng=rng).as_quat()
        noise = Rotation.from_rotvec(rng.normal(size=(7, 30, 3)) * spread)
        raw = (Rotation.from_quat(centres[:, None]) * noise).as_quat()
        raw *= rng.uniform(0.5, 2, (7, 30, 1))  # not unit: scipy normalises them
        quat = Rotation.from_quat(raw.reshape(-1, 4)).as_quat().reshape(raw.shape)
        means = rotation_means(quat)  # (7, 4)
        for g in range(7):
            expected = Rotation.from_quat(raw[g]).mean().as_quat()
            np.testing.assert_allclose(means[g], expected, rtol=0, atol=1e-15)
    assert rotation_means(quat[None]).shape == (1, 7, 4)


def test_stacked_rotation_means_are_scipys_mean_along_the_first_axis(rng):
    from imitrec.poses import stacked_rotation_means

    for k, n in ((2, 1), (2, 40), (7, 3), (50, 5)):
        quat = Rotation.random(k * n, rng=rng).as_quat().reshape(k, n, 4)
        weights = rng.random((k, n))
        weights[0, 0] = 0.0
        expected = Rotation(quat, normalize=False).mean(weights=weights, axis=0).as_quat()
        np.testing.assert_array_equal(stacked_rotation_means(quat, weights), expected)


def test_the_conversions_give_rotations_bits_and_leave_their_input_alone():
    rng = np.random.default_rng(11)
    quat = rng.normal(size=(200, 4)) * rng.uniform(0.1, 10.0, (200, 1))  # not normalised
    strided = np.repeat(quat, 2, axis=1)[:, ::2]  # the same numbers, not contiguous
    before = strided.copy()
    matrices = Rotation.from_quat(quat).as_matrix()
    assert np.array_equal(matrices_of_quats(strided), matrices)
    assert np.array_equal(strided, before)  # normalised in a copy
    assert np.array_equal(unit_quats(quat), Rotation.from_quat(quat).as_quat())
    unit = Rotation.from_quat(quat).as_quat()
    assert np.array_equal(
        matrices_of_quats(unit, normalize=False), Rotation(unit, normalize=False).as_matrix()
    )
    products = matrices @ matrices[::-1]  # orthonormal to rounding, as the method's are
    expected = Rotation.from_matrix(products, assume_valid=True)
    assert np.array_equal(quats_of_matrices(products), expected.as_quat())
    assert np.array_equal(rotvecs_of_matrices(products), expected.as_rotvec())
    rotvec = rng.normal(size=(200, 3)) * 2.0
    assert np.array_equal(matrices_of_rotvecs(rotvec), Rotation.from_rotvec(rotvec).as_matrix())


@pytest.mark.parametrize("kernels", [True, False])
def test_the_conversions_are_the_same_with_or_without_scipys_private_kernels(monkeypatch, kernels):
    """Without the kernels (another scipy) the public calls give the same numbers."""
    import imitrec.poses as poses

    monkeypatch.setattr(poses, "_KERNELS", kernels and poses._KERNELS)
    quat = np.random.default_rng(3).normal(size=(50, 4))
    matrices = Rotation.from_quat(quat).as_matrix()
    assert np.array_equal(matrices_of_quats(quat), matrices)
    assert np.array_equal(unit_quats(quat), Rotation.from_quat(quat).as_quat())
    assert np.array_equal(
        quats_of_matrices(matrices), Rotation.from_matrix(matrices, assume_valid=True).as_quat()
    )
    rotvec = Rotation.from_quat(quat).as_rotvec()
    assert np.array_equal(matrices_of_rotvecs(rotvec), Rotation.from_rotvec(rotvec).as_matrix())


def test_private_kernels_that_changed_are_not_used(monkeypatch):
    """A scipy whose private kernels take other arguments is noticed at import."""
    import imitrec.poses as poses

    class Changed:
        @staticmethod
        def from_quat(quat):  # another signature
            return quat

    monkeypatch.setattr(poses, "_kernels", Changed)
    assert poses._kernels_agree() is False
    monkeypatch.setattr(poses, "_kernels", None)
    assert poses._kernels_agree() is False


def test_turned_about_z_is_the_pose_composed_with_a_yaw():
    rng = np.random.default_rng(3)
    poses = np.concatenate([rng.normal(size=(6, 3)), Rotation.random(6, rng=4).as_quat()], 1)
    angles = rng.uniform(-np.pi, np.pi, 6)
    turned = poses_module.turned_about_z(poses, angles)
    expected = poses_module.compose(poses, poses_module.pose_from_xyz_yaw(np.zeros((6, 3)), angles))
    np.testing.assert_array_equal(turned[:, :3], poses[:, :3])
    assert np.all(
        poses_module.rotation_angle(
            poses_module.matrix_from_quat(turned[:, 3:]),
            poses_module.matrix_from_quat(expected[:, 3:]),
        )
        < 1e-9
    )
    poses[2] = np.nan
    assert np.isnan(poses_module.turned_about_z(poses, angles)[2]).all()
