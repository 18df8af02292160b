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
    pose, frame = np.broadcast_arrays(np.asarray(pose, float), np.asarray(frame, float))
    out = pose_from_transform(transform_from_pose(frame).inv() * transform_from_pose(pose))
    missing = pose_is_missing(pose) | pose_is_missing(frame)
    out[missing] = np.nan
    return out


def compose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``T_a T_b`` for broadcastable pose arrays ``(..., 7)``; NaN where either is missing."""
    a, b = np.broadcast_arrays(np.asarray(a, float), np.asarray(b, float))
    out = pose_from_transform(transform_from_pose(a) * transform_from_pose(b))
    out[pose_is_missing(a) | pose_is_missing(b)] = np.nan
    return out


def inverse(pose: np.ndarray) -> np.ndarray:
    """``T^-1`` of pose array(s) ``(..., 7)``."""
    out = pose_from_transform(transform_from_pose(pose).inv())
    out[pose_is_missing(pose)] = np.nan
    return out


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
    weights = np.asarray(weights, dtype=float)
    if poses.shape[0] == 1:
        return poses[0].copy()
    weights = weights / weights.sum()
    flat = poses.reshape(poses.shape[0], -1, 7)
    position = np.einsum("k,kni->ni", weights, flat[..., :3])
    quats = np.empty((flat.shape[1], 4))
    for n in range(flat.shape[1]):
        quats[n] = Rotation.from_quat(flat[:, n, 3:]).mean(weights=weights).as_quat()
    return np.concatenate([position, quats], axis=-1).reshape(poses.shape[1:])
