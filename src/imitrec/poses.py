"""Poses as arrays and as :class:`scipy.spatial.transform.RigidTransform`.

Convention used throughout imitrec: a pose is a ``(..., 7)`` float array
``[x, y, z, qx, qy, qz, qw]`` -- metres, unit quaternion, scalar last (the ROS
``geometry_msgs/Pose`` order).  A missing pose is a row of NaN.  Rigid-body
algebra is done on homogeneous ``(..., 4, 4)`` matrices, batched by numpy; quaternions
only come in and go out (:func:`matrix_from_quat`, :func:`quat_from_matrix`, checked
against scipy's ``Rotation`` in the tests); nothing here multiplies quaternions.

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
# homogeneous ``(..., 4, 4)`` matrices, which numpy multiplies in batches.  The
# conversions between quaternions and matrices are the closed forms below: one call
# into scipy's Rotation costs 20-50 us, more than the algebra of a whole decision.

# _CROSS[k] is the cross-product matrix of the k-th unit vector: [v]_x = sum_k v_k _CROSS[k]
_CROSS = np.array(
    [
        [[0.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]],
        [[0.0, 0.0, 1.0], [0.0, 0.0, 0.0], [-1.0, 0.0, 0.0]],
        [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]],
    ]
)
_W = 3  # index of the scalar part of a quaternion


def _rodrigues_form() -> np.ndarray:
    """``C`` of shape ``(4, 4, 3, 3)`` with ``R = sum_ij q_i q_j C[i, j]`` for a unit ``q``.

    The Euler-Rodrigues formula ``R = (w^2 - |v|^2) I + 2 v v^T + 2 w [v]_x`` for
    ``q = (v, w)``, written as a quadratic form of ``q``.
    """
    c = np.zeros((4, 4, 3, 3))
    for a in range(3):
        c[_W, _W, a, a] += 1.0
        c[_W, a] += 2.0 * _CROSS[a]
        for k in range(3):
            c[k, k, a, a] -= 1.0
            c[a, k, a, k] += 2.0
    return c


def _shepperd_map() -> tuple[np.ndarray, np.ndarray]:
    """``A`` ``(3, 3, 4, 4)`` and ``b`` ``(4, 4)`` with ``4 q q^T = sum_ij R_ij A[i, j] + b``.

    For a unit ``q = (v, w)`` of a rotation ``R``: ``4 v_i v_j = R_ij + R_ji`` off the
    diagonal, ``4 v_i^2 = 1 + 2 R_ii - tr R``, ``4 w^2 = 1 + tr R`` and
    ``4 v_i w = R_kj - R_jk`` for ``(i, j, k)`` a cyclic order of ``(0, 1, 2)``.
    """
    a, b = np.zeros((3, 3, 4, 4)), np.zeros((4, 4))
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        for m in range(3):
            a[i, m, i, m] += 1.0
            a[m, i, i, m] += 1.0
            a[m, m, i, i] -= 1.0
        a[i, i, _W, _W] += 1.0
        a[k, j, i, _W] = a[k, j, _W, i] = 1.0
        a[j, k, i, _W] = a[j, k, _W, i] = -1.0
    b[range(4), range(4)] = 1.0
    return a, b


_RODRIGUES = _rodrigues_form().reshape(16, 9)
_SHEPPERD, _SHEPPERD_OFFSET = (m.reshape(-1, 16) for m in _shepperd_map())
_SHEPPERD_OFFSET = _SHEPPERD_OFFSET[0]


def cross_matrix(v: np.ndarray) -> np.ndarray:
    """Cross-product matrices ``[v]_x`` ``(..., 3, 3)`` of vectors ``(..., 3)``."""
    v = np.asarray(v, dtype=float)
    return (v @ _CROSS.reshape(3, 9)).reshape(v.shape[:-1] + (3, 3))


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.sqrt((v * v).sum(axis=-1, keepdims=True))


def matrix_from_quat(quat: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` of quaternions ``(..., 4)`` (scalar last).

    The Euler-Rodrigues formula (:func:`_rodrigues_form`), quadratic in ``q`` and
    divided by ``|q|^2``, so that ``q`` need not be normalised first.
    """
    q = np.asarray(quat, dtype=float)
    products = (q[..., :, None] * q[..., None, :]).reshape(q.shape[:-1] + (16,))
    r = (products @ _RODRIGUES) / (q * q).sum(axis=-1, keepdims=True)
    return r.reshape(q.shape[:-1] + (3, 3))


def quat_from_matrix(matrix: np.ndarray) -> np.ndarray:
    """Quaternions ``(..., 4)`` (scalar last) of rotation matrices ``(..., 3|4, 3|4)``.

    Shepperd's method: ``4 q q^T`` is linear in ``R`` (:func:`_shepperd_map`); its row
    with the largest diagonal entry is ``4 q_c q``, the best-conditioned estimate of
    ``q``, whose largest component ``q_c`` comes out positive -- as from scipy's
    ``Rotation.from_matrix``.
    """
    matrix = np.asarray(matrix, dtype=float)
    shape = matrix.shape[:-2]
    r = matrix[..., :3, :3].reshape(shape + (9,))
    outer = (r @ _SHEPPERD + _SHEPPERD_OFFSET).reshape(shape + (4, 4))
    squares = outer.reshape(shape + (16,))[..., ::5]
    # the row of the largest q_c^2 (the sum of the rows if several tie: each is a
    # positive multiple of q)
    largest = (squares == squares.max(axis=-1, keepdims=True)).astype(float)
    return _unit((outer @ largest[..., None])[..., 0])


def rotvec_from_matrix(matrix: np.ndarray) -> np.ndarray:
    """Rotation vectors ``(..., 3)`` (axis times angle, in ``[0, pi]``) of rotation matrices."""
    q = quat_from_matrix(matrix)
    q = np.where(q[..., 3:] < 0, -q, q)
    sine = np.sqrt((q[..., :3] ** 2).sum(axis=-1, keepdims=True))  # sin(angle / 2)
    angle = 2.0 * np.arctan2(sine, q[..., 3:])
    scale = np.divide(angle, sine, out=angle * 0.0 + 2.0, where=sine > 0)
    return scale * q[..., :3]


def matrix_from_rotvec(rotvec: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` of rotation vectors ``(..., 3)``, via their quaternion."""
    rotvec = np.asarray(rotvec, dtype=float)
    angle = np.sqrt((rotvec * rotvec).sum(axis=-1, keepdims=True))
    # sin(angle / 2) / angle, 1/2 in the limit of 0
    scale = np.divide(np.sin(angle / 2.0), angle, out=angle * 0.0 + 0.5, where=angle > 0)
    return matrix_from_quat(np.concatenate([scale * rotvec, np.cos(angle / 2.0)], axis=-1))


def matrix_from_pose(pose: np.ndarray) -> np.ndarray:
    """Homogeneous matrices ``(..., 4, 4)`` from poses ``(..., 7)``; missing -> NaN."""
    pose = np.asarray(pose, dtype=float)
    out = np.zeros(pose.shape[:-1] + (4, 4))
    out[..., :3, :3] = matrix_from_quat(pose[..., 3:])
    out[..., :3, 3] = pose[..., :3]
    out[..., 3, 3] = 1.0
    missing = np.isnan(pose).any(axis=-1)
    if missing.any():
        out[missing] = np.nan
    return out


def pose_from_matrix(matrix: np.ndarray) -> np.ndarray:
    """Poses ``(..., 7)`` from homogeneous matrices ``(..., 4, 4)``; NaN stays NaN."""
    matrix = np.asarray(matrix, dtype=float)
    out = np.concatenate([matrix[..., :3, 3], quat_from_matrix(matrix)], axis=-1)
    missing = np.isnan(out).any(axis=-1)
    if missing.any():
        out[missing] = np.nan
    return out


def invert_matrix(matrix: np.ndarray) -> np.ndarray:
    """Inverse of rigid homogeneous matrices ``(..., 4, 4)``: ``[R^T, -R^T t]``."""
    matrix = np.asarray(matrix, dtype=float)
    out = np.zeros_like(matrix)
    rt = np.swapaxes(matrix[..., :3, :3], -1, -2)
    out[..., :3, :3] = rt
    out[..., :3, 3] = -(rt @ matrix[..., :3, 3, None])[..., 0]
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
    # atan2 of the rotated x axis' projection, which is what ZYX yaw is, without
    # the gimbal-lock warning Euler decomposition prints for upright-flipped frames.
    return yaw_of_matrix(matrix_from_quat(quaternion))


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

    Positions are averaged linearly, rotations by their chordal L2 mean (as
    scipy's ``Rotation.mean``), independently for every trailing index.
    """
    poses = np.asarray(poses, dtype=float)
    if poses.shape[0] == 1:
        return poses[0].copy()
    return pose_from_matrix(weighted_mean_matrix(matrix_from_pose(poses), weights))


def weighted_mean_matrix(matrices: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Weighted mean of ``K`` rigid matrices ``(K, ..., 4, 4)``, as :func:`weighted_mean_pose`.

    The chordal L2 mean of the rotations is the rotation of the unit quaternion
    maximising ``sum_k w_k (q . q_k)^2``: the eigenvector of the largest eigenvalue
    of ``sum_k w_k q_k q_k^T`` (its sign does not matter).
    """
    matrices = np.asarray(matrices, dtype=float)
    if matrices.shape[0] == 1:
        return matrices[0].copy()
    weights = np.asarray(weights, dtype=float)
    weights = weights / weights.sum()
    out = np.zeros(matrices.shape[1:])
    out[..., :3, 3] = np.einsum("k,k...i->...i", weights, matrices[..., :3, 3])
    q = quat_from_matrix(matrices)
    scatter = np.einsum("k,k...i,k...j->...ij", weights, q, q)
    mean = np.linalg.eigh(scatter)[1][..., :, -1]
    out[..., :3, :3] = matrix_from_quat(mean)
    out[..., 3, 3] = 1.0
    return out
