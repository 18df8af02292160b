"""Poses as arrays and as :class:`scipy.spatial.transform.RigidTransform`.

Convention used throughout imitrec: a pose is a ``(..., 7)`` float array
``[x, y, z, qx, qy, qz, qw]`` -- metres, unit quaternion, scalar last (the ROS
``geometry_msgs/Pose`` order).  A missing pose is a row of NaN.  All rigid-body
algebra is delegated to scipy; nothing here multiplies quaternions by hand.

Names follow a ``x_from_y`` grammar: :func:`transform_from_pose` turns a pose array
into a transform, :func:`pose_from_transform` turns it back.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import RigidTransform, Rotation

IDENTITY_POSE = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])


def transform_from_pose(pose: np.ndarray) -> RigidTransform:
    """Rigid transform(s) from pose array(s) of shape ``(..., 7)``.

    NaN rows (missing poses) become identities; mask them yourself with
    :func:`pose_is_missing`.
    """
    pose = np.asarray(pose, dtype=float)
    pose = np.where(np.isnan(pose).any(axis=-1, keepdims=True), IDENTITY_POSE, pose)
    return RigidTransform.from_components(pose[..., :3], Rotation.from_quat(pose[..., 3:]))


def pose_from_transform(transform: RigidTransform) -> np.ndarray:
    """Pose array(s) ``(..., 7)`` from rigid transform(s)."""
    translation, rotation = transform.as_components()
    return np.concatenate([translation, rotation.as_quat()], axis=-1)


def pose_is_missing(pose: np.ndarray) -> np.ndarray:
    """Boolean mask of shape ``(...)``: True where a ``(..., 7)`` pose is NaN."""
    return np.isnan(np.asarray(pose, dtype=float)).any(axis=-1)


# The functions below compose many small transforms per decision.  They work on
# homogeneous ``(..., 4, 4)`` matrices, which numpy multiplies in batches, and use
# scipy's Rotation only to convert quaternions (building a RigidTransform costs
# ~0.1 ms, far more than the algebra itself).


def matrix_from_pose(pose: np.ndarray) -> np.ndarray:
    """Homogeneous matrices ``(..., 4, 4)`` from poses ``(..., 7)``; missing -> NaN."""
    pose = np.asarray(pose, dtype=float)
    missing = pose_is_missing(pose)
    safe = np.where(missing[..., None], IDENTITY_POSE, pose)
    out = np.zeros(pose.shape[:-1] + (4, 4))
    rotation = Rotation.from_quat(safe[..., 3:].reshape(-1, 4)).as_matrix()
    out[..., :3, :3] = rotation.reshape(pose.shape[:-1] + (3, 3))
    out[..., :3, 3] = safe[..., :3]
    out[..., 3, 3] = 1.0
    out[missing] = np.nan
    return out


def pose_from_matrix(matrix: np.ndarray) -> np.ndarray:
    """Poses ``(..., 7)`` from homogeneous matrices ``(..., 4, 4)``; NaN stays NaN."""
    matrix = np.asarray(matrix, dtype=float)
    shape = matrix.shape[:-2]
    missing = np.isnan(matrix).any(axis=(-1, -2))
    rotation = np.where(missing[..., None, None], np.eye(3), matrix[..., :3, :3])
    quat = Rotation.from_matrix(rotation.reshape(-1, 3, 3)).as_quat().reshape(shape + (4,))
    out = np.concatenate([matrix[..., :3, 3], quat], axis=-1)
    out[missing] = np.nan
    return out


def invert_matrix(matrix: np.ndarray) -> np.ndarray:
    """Inverse of rigid homogeneous matrices ``(..., 4, 4)``: ``[R^T, -R^T t]``."""
    matrix = np.asarray(matrix, dtype=float)
    out = np.zeros_like(matrix)
    rt = np.swapaxes(matrix[..., :3, :3], -1, -2)
    out[..., :3, :3] = rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", rt, matrix[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def relative_pose(pose: np.ndarray, frame: np.ndarray) -> np.ndarray:
    """Pose of ``pose`` expressed in the frame ``frame``: ``T_frame^-1 T_pose``.

    Parameters
    ----------
    pose, frame : ndarray, shape (..., 7)
        Broadcastable pose arrays in a common reference frame.

    Returns
    -------
    ndarray, shape (..., 7)
        NaN wherever either input is missing.
    """
    return pose_from_matrix(invert_matrix(matrix_from_pose(frame)) @ matrix_from_pose(pose))


def compose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``T_a T_b`` for broadcastable pose arrays ``(..., 7)``; NaN where either is missing."""
    return pose_from_matrix(matrix_from_pose(a) @ matrix_from_pose(b))


def inverse(pose: np.ndarray) -> np.ndarray:
    """``T^-1`` of pose array(s) ``(..., 7)``."""
    return pose_from_matrix(invert_matrix(matrix_from_pose(pose)))


def yaw_of_matrix(matrix: np.ndarray) -> np.ndarray:
    """Yaw (radians) of rotation or homogeneous matrices ``(..., 3|4, 3|4)``, as :func:`yaw_of`."""
    return np.arctan2(matrix[..., 1, 0], matrix[..., 0, 0])


def yaw_of(quaternion: np.ndarray) -> np.ndarray:
    """Yaw in radians, ``(-pi, pi]``, of quaternions ``(..., 4)`` (scalar last).

    The yaw is the first angle of the intrinsic ``ZYX`` Euler decomposition: the
    rotation about the reference frame's z axis (the table normal).
    """
    q = np.asarray(quaternion, dtype=float)
    # atan2 of the rotated x axis' projection, which is what ZYX yaw is, without
    # the gimbal-lock warning Euler decomposition prints for upright-flipped frames.
    x_axis = Rotation.from_quat(q.reshape(-1, 4)).apply([1.0, 0.0, 0.0])
    return np.arctan2(x_axis[:, 1], x_axis[:, 0]).reshape(q.shape[:-1])


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Angles wrapped into ``[-pi, pi)``."""
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi


def pose_from_xyz_yaw(xyz, yaw=0.0) -> np.ndarray:
    """A pose ``(..., 7)`` from positions ``(..., 3)`` and yaws ``(...)`` (radians)."""
    xyz = np.asarray(xyz, dtype=float)
    yaw = np.broadcast_to(np.asarray(yaw, dtype=float), xyz.shape[:-1])
    quat = Rotation.from_euler("z", yaw.reshape(-1, 1)).as_quat().reshape(*yaw.shape, 4)
    return np.concatenate([xyz, quat], axis=-1)


def weighted_mean_pose(poses: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Weighted mean of ``K`` poses ``(K, ..., 7)`` with weights ``(K,)``.

    Positions are averaged linearly, rotations with :meth:`Rotation.mean` (the
    chordal L2 mean), independently for every trailing index.
    """
    poses = np.asarray(poses, dtype=float)
    if poses.shape[0] == 1:
        return poses[0].copy()
    return pose_from_matrix(weighted_mean_matrix(matrix_from_pose(poses), weights))


def weighted_mean_matrix(matrices: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Weighted mean of ``K`` rigid matrices ``(K, ..., 4, 4)``, as :func:`weighted_mean_pose`."""
    matrices = np.asarray(matrices, dtype=float)
    if matrices.shape[0] == 1:
        return matrices[0].copy()
    weights = np.asarray(weights, dtype=float)
    weights = weights / weights.sum()
    out = np.zeros(matrices.shape[1:])
    out[..., :3, 3] = np.einsum("k,k...i->...i", weights, matrices[..., :3, 3])
    rotations = Rotation.from_matrix(matrices[..., :3, :3])
    shaped = np.broadcast_to(weights.reshape((-1,) + (1,) * (matrices.ndim - 3)), rotations.shape)
    out[..., :3, :3] = rotations.mean(weights=shaped, axis=0).as_matrix()
    out[..., 3, 3] = 1.0
    return out
