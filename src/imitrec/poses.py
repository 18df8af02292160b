"""Poses as arrays and as :class:`scipy.spatial.transform.RigidTransform`.

Convention used throughout imitrec: a pose is a ``(..., 7)`` float array
``[x, y, z, qx, qy, qz, qw]`` -- metres, unit quaternion, scalar last (the ROS
``geometry_msgs/Pose`` order).  A missing pose is a row of NaN.  Rigid-body
algebra is done on homogeneous ``(..., 4, 4)`` matrices, batched by numpy; quaternions
only come in and go out, through scipy's ``Rotation`` (:func:`matrix_from_quat`,
:func:`quat_from_matrix`); there is no hand-written quaternion algebra.

Names follow a ``x_from_y`` grammar: :func:`transform_from_pose` turns a pose array
into a transform, :func:`pose_from_transform` turns it back.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import RigidTransform, Rotation

try:  # the compiled kernels scipy's Rotation hands numpy arrays of (N, 4) and (N, 3, 3) to
    from scipy.spatial.transform import _rotation_cy as _kernels
except ImportError:  # pragma: no cover - another scipy: its public calls, the same numbers
    _kernels = None


def _kernels_agree() -> bool:
    """Whether scipy's private kernels are there and give Rotation's own bits.

    They are not scipy's public interface: a scipy whose kernels are missing, take
    other arguments or give other numbers makes :func:`unit_quats` and the conversions
    below use Rotation's public calls instead (checked once, at import, on a small
    batch).
    """
    if _kernels is None:
        return False
    quat = np.array([[0.1, -0.7, 0.3, 0.6], [0.0, 0.0, 0.0, 2.0], [0.5, 0.5, -0.5, 0.5]])
    try:
        rotation = Rotation.from_quat(quat)
        unit = _kernels.from_quat(quat, normalize=True, copy=True, scalar_first=False)
        matrix = _kernels.as_matrix(unit)
        pairs = [
            (unit, rotation.as_quat()),
            (matrix, rotation.as_matrix()),
            (
                _kernels.as_quat(
                    _kernels.from_matrix(matrix, assume_valid=True),
                    canonical=False,
                    scalar_first=False,
                ),
                Rotation.from_matrix(matrix, assume_valid=True).as_quat(),
            ),
            (
                _kernels.as_rotvec(_kernels.from_matrix(matrix, assume_valid=True), degrees=False),
                Rotation.from_matrix(matrix, assume_valid=True).as_rotvec(),
            ),
            (
                _kernels.as_matrix(_kernels.from_rotvec(rotation.as_rotvec(), degrees=False)),
                Rotation.from_rotvec(rotation.as_rotvec()).as_matrix(),
            ),
        ]
        return all(np.array_equal(np.asarray(a), b) for a, b in pairs)
    except Exception:  # noqa: BLE001 - any failure of a private call means: do not use it
        return False


_KERNELS = _kernels_agree()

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
# homogeneous ``(..., 4, 4)`` matrices, which numpy multiplies in batches; every
# conversion to and from quaternions, rotation vectors and means of rotations is
# scipy's Rotation (one call per batch, never one per pose).  Products of rotation
# matrices are orthonormal to rounding, so they are converted with
# ``assume_valid=True`` (no re-orthogonalisation: 9 us instead of 38 us a call).


# scipy's Rotation, given a float64 numpy array of one batch of quaternions ``(N, 4)``,
# matrices ``(N, 3, 3)`` or rotation vectors ``(N, 3)``, promotes it (a no-op for these),
# picks its compiled backend (``_rotation_cy``) and calls that backend's functions, for
# about 15 us of array-API dispatch around 1-5 us of arithmetic.  A decision makes 10-20
# conversions; the four functions below call the same backend functions with the same
# arguments, so they give the same bits (tested against Rotation's calls), or, where
# that backend is not there (another scipy), Rotation's public calls.


def unit_quats(quat: np.ndarray, normalize: bool = True) -> np.ndarray:
    """Quaternions ``(N, 4)`` (scalar last) as ``Rotation(quat, normalize).as_quat()`` holds
    them: normalised (unless ``normalize`` is False), a new array."""
    if not _KERNELS:
        return Rotation(quat, normalize=normalize).as_quat()
    return _kernels.from_quat(quat, normalize=normalize, copy=True, scalar_first=False)


def matrices_of_quats(quat: np.ndarray, normalize: bool = True) -> np.ndarray:
    """``Rotation(quat, normalize).as_matrix()``: rotation matrices ``(N, 3, 3)`` of
    quaternions ``(N, 4)`` (float64, scalar last, no NaN)."""
    if not _KERNELS:
        return Rotation(quat, normalize=normalize, copy=normalize).as_matrix()
    # normalised in a copy (as Rotation.from_quat does): ``quat`` may be the caller's
    unit = _kernels.from_quat(quat, normalize=normalize, copy=normalize, scalar_first=False)
    return _kernels.as_matrix(unit)


def quats_of_matrices(matrix: np.ndarray, assume_valid: bool = True) -> np.ndarray:
    """``Rotation.from_matrix(matrix, assume_valid=assume_valid).as_quat()``: quaternions
    ``(N, 4)`` of rotation matrices ``(N, 3, 3)`` (float64, no NaN)."""
    if not _KERNELS:
        return Rotation.from_matrix(matrix, assume_valid=assume_valid).as_quat()
    quat = _kernels.from_matrix(matrix, assume_valid=assume_valid)
    return _kernels.as_quat(quat, canonical=False, scalar_first=False)


def rotvecs_of_matrices(matrix: np.ndarray) -> np.ndarray:
    """``Rotation.from_matrix(matrix, assume_valid=True).as_rotvec()`` ``(N, 3)``."""
    if not _KERNELS:
        return Rotation.from_matrix(matrix, assume_valid=True).as_rotvec()
    return _kernels.as_rotvec(_kernels.from_matrix(matrix, assume_valid=True), degrees=False)


def matrices_of_rotvecs(rotvec: np.ndarray) -> np.ndarray:
    """``Rotation.from_rotvec(rotvec).as_matrix()`` ``(N, 3, 3)`` of rotation vectors ``(N, 3)``."""
    if not _KERNELS:
        return Rotation.from_rotvec(rotvec).as_matrix()
    return _kernels.as_matrix(_kernels.from_rotvec(rotvec, degrees=False))


def _batch(values: np.ndarray, width: tuple, fill: np.ndarray):
    """``values`` as a flat ``(N, *width)`` batch, missing (NaN) rows replaced by ``fill``."""
    flat = values.reshape((-1,) + width)
    missing = np.isnan(flat).reshape(len(flat), -1).any(axis=1)
    if missing.any():
        flat = flat.copy()
        flat[missing] = fill
    return flat, missing


def matrix_from_quat(quat: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` of quaternions ``(..., 4)``, scalar last; NaN stays."""
    q = np.asarray(quat, dtype=float)
    flat, missing = _batch(q, (4,), np.array([0.0, 0.0, 0.0, 1.0]))
    out = matrices_of_quats(flat)
    out[missing] = np.nan
    return out.reshape(q.shape[:-1] + (3, 3))


def _from_matrix(matrix: np.ndarray, convert, width: int) -> np.ndarray:
    """``convert(matrices (N, 3, 3))`` ``(..., width)`` of rotation matrices ``(..., 3|4, 3|4)``."""
    matrix = np.asarray(matrix, dtype=float)
    shape = matrix.shape[:-2]
    flat, missing = _batch(matrix[..., :3, :3], (3, 3), np.eye(3))
    out = convert(flat)
    out[missing] = np.nan
    return out.reshape(shape + (width,))


def quat_from_matrix(matrix: np.ndarray) -> np.ndarray:
    """Quaternions ``(..., 4)`` (scalar last) of rotation matrices ``(..., 3|4, 3|4)``."""
    return _from_matrix(matrix, quats_of_matrices, 4)


def rotvec_from_matrix(matrix: np.ndarray) -> np.ndarray:
    """Rotation vectors ``(..., 3)`` (axis times angle, in ``[0, pi]``) of rotation matrices."""
    return _from_matrix(matrix, rotvecs_of_matrices, 3)


def rotation_angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The angle (radians, in ``[0, pi]``) of the rotation from ``a`` to ``b``.

    ``a`` and ``b`` are rotation (or rigid) matrices ``(..., 3|4, 3|4)`` that broadcast.
    """
    a = np.asarray(a, dtype=float)[..., :3, :3]
    b = np.asarray(b, dtype=float)[..., :3, :3]
    return np.linalg.norm(rotvec_from_matrix(np.swapaxes(a, -1, -2) @ b), axis=-1)


def matrix_from_rotvec(rotvec: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` of rotation vectors ``(..., 3)``."""
    rotvec = np.asarray(rotvec, dtype=float)
    return matrices_of_rotvecs(rotvec.reshape(-1, 3)).reshape(rotvec.shape + (3,))


def matrix_from_pose(pose: np.ndarray) -> np.ndarray:
    """Homogeneous matrices ``(..., 4, 4)`` from poses ``(..., 7)``; missing -> NaN."""
    pose = np.asarray(pose, dtype=float)
    flat = pose.reshape(-1, 7)
    missing = np.isnan(flat).any(axis=1)
    lost = missing.any()
    quat = np.where(missing[:, None], IDENTITY_POSE[3:], flat[:, 3:]) if lost else flat[:, 3:]
    out = np.zeros((len(flat), 4, 4))
    out[:, :3, :3] = matrices_of_quats(quat)
    out[:, :3, 3] = flat[:, :3]
    out[:, 3, 3] = 1.0
    if lost:
        out[missing] = np.nan
    return out.reshape(pose.shape[:-1] + (4, 4))


def pose_from_matrix(matrix: np.ndarray) -> np.ndarray:
    """Poses ``(..., 7)`` from homogeneous matrices ``(..., 4, 4)``; NaN stays NaN."""
    matrix = np.asarray(matrix, dtype=float)
    flat = matrix.reshape(-1, 4, 4)
    missing = np.isnan(flat[:, :3]).any(axis=(1, 2))
    lost = missing.any()
    rotation = np.where(missing[:, None, None], np.eye(3), flat[:, :3, :3]) if lost else flat
    out = np.empty((len(flat), 7))
    out[:, :3] = flat[:, :3, 3]
    out[:, 3:] = quats_of_matrices(rotation[:, :3, :3])
    if lost:
        out[missing] = np.nan
    return out.reshape(matrix.shape[:-2] + (7,))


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


def quaternion_product(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton products ``a b`` of broadcastable quaternions ``(..., 4)`` ``[x, y, z, w]``."""
    x1, y1, z1, w1 = np.moveaxis(a, -1, 0)
    x2, y2, z2, w2 = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        ],
        axis=-1,
    )


def turned_about_z(poses: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Poses ``(..., 7)`` turned by ``angles`` ``(...)`` (radians) about their own z axes,
    ``T R_z(angle)``: the positions stay, NaN stays NaN."""
    poses = np.asarray(poses, dtype=float)
    half = np.asarray(angles, dtype=float) / 2
    zeros = np.zeros_like(half)
    turn = np.stack([zeros, zeros, np.sin(half), np.cos(half)], axis=-1)
    out = poses.copy()
    out[..., 3:] = quaternion_product(poses[..., 3:], np.broadcast_to(turn, poses[..., 3:].shape))
    return out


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

    Positions are averaged linearly, rotations with :meth:`Rotation.mean` (the
    chordal L2 mean) along the first axis, independently for every trailing index.
    """
    poses = np.asarray(poses, dtype=float)
    if poses.shape[0] == 1:
        return poses[0].copy()
    weights = np.asarray(weights, dtype=float)
    weights = weights / weights.sum()
    flat = poses.reshape((len(weights), -1, 7))
    position = np.einsum("k,kni->ni", weights, flat[..., :3])
    unit = unit_quats(flat[..., 3:].reshape(-1, 4))
    shaped = np.broadcast_to(weights[:, None], flat.shape[:2])
    quat = stacked_rotation_means(unit.reshape(flat.shape[:2] + (4,)), shaped)
    return np.concatenate([position, quat], axis=-1).reshape(poses.shape[1:])


def stacked_rotation_means(quat: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """:meth:`Rotation.mean` along the first axis of a stack: ``(K, N, 4)`` -> ``(N, 4)``.

    ``quat`` are unit quaternions (scalar last) as scipy holds them, ``weights`` ``(K, N)``
    non-negative.  The result is, for every ``n``, the chordal L2 mean of the ``K``
    rotations ``quat[:, n]``: the eigenvector of the largest eigenvalue of
    :math:`K_n = \\frac{1}{K} \\sum_k w_{kn} q_{kn} q_{kn}^T`.

    Why not scipy's own call, ``Rotation(quat).mean(weights=weights, axis=0)``: a
    two-dimensional :class:`Rotation` lives in scipy's array-API backend, whose mean
    spends about 100 us in type promotion and dispatch around 20 us of arithmetic (a
    decision of ``robust`` makes two to four of them).  This evaluates that backend's
    own formula for numpy arrays, operation for operation (the weighted outer products
    by ``matmul``, their mean over ``K``, ``numpy.linalg.eigh``), so that it gives
    scipy's bits (tested against scipy's call).  Not normalised again (neither is
    scipy's mean).  :func:`rotation_means` is the mean of a one-dimensional
    :class:`Rotation` (another evaluation, other bits).
    """
    q = quat[..., None, :]  # (K, N, 1, 4)
    weighted = np.asarray(weights, dtype=float)[..., None, None] * q
    outer = np.matmul(np.swapaxes(weighted, -1, -2), q)  # (K, N, 4, 4)
    stacked = np.reshape(np.moveaxis(outer, (1, 0), (0, 1)), (outer.shape[1], -1, 4, 4))
    _, vectors = np.linalg.eigh(np.mean(stacked, axis=-3))
    return vectors[..., -1]


def rotation_means(quat: np.ndarray) -> np.ndarray:
    """:meth:`Rotation.mean` of every stack of ``N`` rotations: ``(..., N, 4)`` -> ``(..., 4)``.

    ``quat`` are the unit quaternions (scalar last) as scipy holds them
    (:meth:`Rotation.as_quat` of a :class:`Rotation` built from them); the result is
    the chordal L2 mean of each stack: the eigenvector of the largest eigenvalue of
    :math:`K = Q^T Q`, ``Q`` the stack's ``(N, 4)`` quaternions.

    Why not scipy's own call on the stack: scipy evaluates exactly this formula (by
    ``Q.T @ Q`` and ``numpy.linalg.eigh``) for the mean of a one-dimensional
    :class:`Rotation` (``Rotation.from_quat(q).mean()``), but the mean of a stack
    (``mean(axis=...)``) takes another path (the outer products averaged), whose
    results differ in the last bits and, for some stacks, in the quaternion's sign --
    which would change the decisions' last bits.  The fit needs the means of
    thousands of stacks (every object's grasp in every demonstration, every spread of
    the round-object test) that were each one ``mean()`` call; this evaluates the same
    formula once over the stack (``K`` by ``matmul``, ``eigh`` batched), so that it
    gives, stack by stack, scipy's ``mean().as_quat()`` (tested to 1e-15; bit for bit
    with numpy's LAPACK here).  The result is not normalised again (neither is
    scipy's): wrap it as ``Rotation(mean, normalize=False)`` to compose with it as
    with scipy's mean.
    """
    quat = np.asarray(quat, dtype=float)
    _, vectors = np.linalg.eigh(np.swapaxes(quat, -1, -2) @ quat)
    return vectors[..., -1]


def weighted_mean_matrix(matrices: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Weighted mean of ``K`` rigid matrices ``(K, ..., 4, 4)``, as :func:`weighted_mean_pose`.

    Positions are averaged linearly; rotations by :meth:`Rotation.mean` (the chordal
    L2 mean) along the first axis, independently for every trailing index.
    ``weights`` are ``(K,)``, shared by every trailing index, or ``(K, ...)``, one set
    per trailing index (several scenes at once).
    """
    matrices = np.asarray(matrices, dtype=float)
    if matrices.shape[0] == 1:
        return matrices[0].copy()
    weights = np.asarray(weights, dtype=float)
    trailing = matrices.shape[1:-2]
    k = len(weights)
    if weights.ndim == 1:
        weights = weights / weights.sum()
        out = np.zeros(matrices.shape[1:])
        out[..., :3, 3] = np.einsum("k,k...i->...i", weights, matrices[..., :3, 3])
        shaped = np.broadcast_to(weights[:, None], (k, math.prod(trailing)))
    else:
        weights = np.broadcast_to(weights, (k, *trailing))
        weights = weights / weights.sum(axis=0)
        out = np.zeros(matrices.shape[1:])
        out[..., :3, 3] = (weights[..., None] * matrices[..., :3, 3]).sum(axis=0)
        shaped = weights.reshape(k, -1)
    unit = quats_of_matrices(matrices[..., :3, :3].reshape((-1, 3, 3)))
    mean = stacked_rotation_means(unit.reshape((k, -1, 4)), shaped)
    matrix = matrices_of_quats(mean, normalize=False)
    out[..., :3, :3] = matrix.reshape(trailing + (3, 3))
    out[..., 3, 3] = 1.0
    return out


def continuous_quaternions(track: np.ndarray) -> np.ndarray:
    """A pose track ``(T, 7)`` whose quaternions never flip sign between samples.

    ``q`` and ``-q`` are the same rotation; a controller interpolating a trajectory's
    quaternions wants neighbours on the same side.  Each quaternion's sign is chosen
    so that its dot product with the previous one is not negative; the first keeps
    its own.  Missing (NaN) samples are left as they are and do not break the chain
    of signs across them.  ``track`` may have leading axes (``(..., T, 7)``: several
    tracks, each on its own).
    """
    track = np.array(track, dtype=float, copy=True)
    if track.ndim > 2:
        if np.isnan(track).any():
            return np.stack([continuous_quaternions(t) for t in track])
        quats = track[..., 3:]  # every sample seen: every track at once
        flips = (quats[..., 1:, :] * quats[..., :-1, :]).sum(axis=-1) < 0
        track[..., 1:, 3:] *= np.where(np.cumsum(flips, axis=-1) % 2 == 1, -1.0, 1.0)[..., None]
        return track
    seen = np.flatnonzero(~np.isnan(track).any(axis=1))
    if len(seen) < 2:
        return track
    quats = track[seen, 3:]
    flips = (quats[1:] * quats[:-1]).sum(axis=1) < 0
    signs = np.concatenate([[1.0], np.where(np.cumsum(flips) % 2 == 1, -1.0, 1.0)])
    track[seen, 3:] = quats * signs[:, None]
    return track
