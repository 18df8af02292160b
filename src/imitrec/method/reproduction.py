"""Reproduction, Eq. (12): the nearest demonstration, mapped into the chosen frames.

1. :func:`nearest_demonstration` -- the demonstration whose start is nearest to the
   new start under the distance over the chosen candidate's dimensions, each
   weighted by ``exp(-H_i)`` (the confidence of Eq. 8) and normalised by that
   feature's spread over the demonstrations' starts.
2. :func:`frame_mappings_matrix` -- for each frame ``F`` of the candidate, the rigid
   motion ``M_F = T_F(scene) T_F(demo end)^-1`` that carries the demonstration's end
   state, seen from ``F``, into the new scene.
3. :func:`map_goal_matrix` -- the end-effector goal (and the held object's) mapped by
   every frame's motion and fused with the frames' confidences; when the template is
   about the held object, its goal is mapped and the gripper's follows from the
   grasp seen in the new scene.
4. :func:`map_trajectories_matrix` -- the demonstration's samples mapped the same way
   and warped to begin at the current end-effector pose and end at the goal.
5. :func:`smooth_track_matrix` (an improvement, not in the paper) -- the teacher's
   jitter filtered out of the mapped track, its first and last poses kept exactly.

Steps 2-5 work on homogeneous matrices ``(..., 4, 4)`` with leading axes of scenes
(and demonstrations): a decision converts its poses once, and a single scene is a
batch of one.  :func:`warp` and :func:`smooth_track` take pose arrays ``(T, 7)`` for
the callers that hold poses (the baselines, the task layer's approach).
"""

from __future__ import annotations

import warnings

import numpy as np

from ..poses import (
    invert_matrix,
    matrices_of_quats,
    matrix_from_pose,
    matrix_from_rotvec,
    pose_from_matrix,
    quats_of_matrices,
    relative_pose,
    rotvec_from_matrix,
    weighted_mean_matrix,
    wrap_angle,
)
from .features import ANGLE, CATEGORY


def start_spread(start: np.ndarray, kinds: np.ndarray, floor: np.ndarray) -> np.ndarray:
    """Spread of each feature's start values over the demonstrations.

    The standard deviation (of the wrapped deviations from the circular mean for
    angles), floored at ``floor`` (one bin width) so that a feature that never
    varied does not divide by zero.

    Parameters
    ----------
    start : ndarray, shape (D, L)
    kinds : ndarray of str, shape (L,)
    floor : ndarray, shape (L,)

    Returns
    -------
    ndarray, shape (L,)
    """
    with warnings.catch_warnings():  # a feature no demonstration saw: NaN, floored below
        warnings.simplefilter("ignore", RuntimeWarning)
        return _start_spread(np.asarray(start, dtype=float), np.asarray(kinds), floor)


def _start_spread(start: np.ndarray, kinds: np.ndarray, floor: np.ndarray) -> np.ndarray:
    centred = start - np.nanmean(start, axis=0)
    angle = kinds == ANGLE
    if angle.any():
        mean = np.arctan2(
            np.nanmean(np.sin(start[:, angle]), axis=0), np.nanmean(np.cos(start[:, angle]), axis=0)
        )
        centred[:, angle] = wrap_angle(start[:, angle] - mean)
    with np.errstate(invalid="ignore"):
        spread = np.sqrt(np.nanmean(centred**2, axis=0))
    spread = np.where(kinds == CATEGORY, 1.0, spread)
    return np.fmax(np.nan_to_num(spread, nan=0.0), floor)


def demonstration_distances(
    start: np.ndarray,
    query: np.ndarray,
    kinds: np.ndarray,
    entropies: np.ndarray,
    spread: np.ndarray,
) -> np.ndarray:
    """The distance of Eq. (12) from the new start to every demonstration's start.

    .. math:: d_k = \\sqrt{\\sum_i e^{-H_i} ((s_{k,i} - s^*_i) / \\sigma_i)^2}

    with angle differences on the circle and category differences 0 or 1.

    Parameters
    ----------
    start : ndarray, shape (D, L)
    query : ndarray, shape (..., L)
        One new start, or several (a leading axis of scenes).
    kinds : ndarray of str, shape (L,)
    entropies : ndarray, shape (..., L)
        The entropies of ``query``'s scene(s).
    spread : ndarray, shape (L,)

    Returns
    -------
    ndarray, shape (..., D)
        ``inf`` for a demonstration missing one of the dimensions.
    """
    kinds = np.asarray(kinds)
    query = np.asarray(query, dtype=float)
    diff = np.asarray(start, dtype=float) - query[..., None, :]
    angle = kinds == ANGLE
    diff[..., angle] = wrap_angle(diff[..., angle])
    category = kinds == CATEGORY
    cat = diff[..., category]
    diff[..., category] = np.where(np.isnan(cat), np.nan, (cat != 0).astype(float))
    weights = np.exp(-np.asarray(entropies, dtype=float))[..., None, :]
    # summed in C order: a scene's distances are then the same in any batch
    squared = np.ascontiguousarray(weights * (diff / spread) ** 2).sum(axis=-1)
    return np.where(np.isnan(squared), np.inf, np.sqrt(squared))


def nearest_demonstration(distances: np.ndarray, names: list[str]) -> int:
    """Index of the nearest demonstration; ties (to 1e-12) go to the smallest name."""
    distances = np.asarray(distances, dtype=float)
    rounded = np.round(distances, 12)
    best = rounded.min()
    tied = [k for k in range(len(names)) if rounded[k] == best]
    return min(tied, key=lambda k: names[k])


def frame_mappings_matrix(demo_frames_end: np.ndarray, scene_frames: np.ndarray) -> np.ndarray:
    """``M_F = T_F(scene) T_F(demo end)^-1`` for each frame, on matrices ``(..., K, 4, 4)``.

    Parameters
    ----------
    demo_frames_end : ndarray, shape (..., K, 4, 4)
        Each frame's pose at a demonstration's end (several demonstrations, scenes:
        leading axes).
    scene_frames : ndarray, shape (..., K, 4, 4)
        Each frame's pose in the new scene (broadcast against the first).

    Returns
    -------
    ndarray, shape (..., K, 4, 4)
    """
    return scene_frames @ invert_matrix(demo_frames_end)


def map_goal_matrix(
    mappings: np.ndarray,
    weights: np.ndarray,
    demo_gripper_end: np.ndarray,
    demo_held_end: np.ndarray | None,
    grasp: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray | None]:
    """The goal of the gripper (and of the held object) in new scenes, on matrices.

    Parameters
    ----------
    mappings : ndarray, shape (K, ..., 4, 4)
        From :func:`frame_mappings_matrix`, the frames first; the leading ``...``
        (scenes, demonstrations) broadcast against the ends below.
    weights : ndarray, shape (K,) or (K, ...)
        The frames' confidences (shared, or per trailing index).
    demo_gripper_end : ndarray, shape (..., 4, 4)
        The gripper at the demonstration's end.
    demo_held_end : ndarray, shape (..., 4, 4) or None
        The held object at the demonstration's end, if the template constrains it:
        its goal is then mapped and the gripper's follows from ``grasp``.
    grasp : ndarray, shape (..., 4, 4) or None
        The held object in the gripper frame, as seen in the new scene.

    Returns
    -------
    gripper_goal : ndarray, shape (..., 4, 4)
    held_goal : ndarray, shape (..., 4, 4) or None
    """
    if demo_held_end is not None and grasp is not None:
        held = weighted_mean_matrix(mappings @ demo_held_end, weights)
        return held @ invert_matrix(grasp), held
    gripper = weighted_mean_matrix(mappings @ demo_gripper_end, weights)
    return gripper, (None if grasp is None else gripper @ grasp)


def _smoothstep(s: np.ndarray) -> np.ndarray:
    """Minimum-jerk blend ``10 s^3 - 15 s^4 + 6 s^5`` from 0 to 1."""
    return s**3 * (10 - 15 * s + 6 * s**2)


def fade_weights(times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The shares ``(1 - w, w)``, each ``(T, 1)``, with which :func:`warp_matrix` fades its
    corrections along ``times`` ``(T,)``: ``w`` the minimum-jerk blend of normalised time.
    They depend on the times only, so a replayed demonstration's are computed once."""
    times = np.asarray(times, dtype=float)
    s = (times - times[0]) / max(times[-1] - times[0], 1e-12)
    w = _smoothstep(s)[:, None]
    return 1 - w, w


def warp_matrix(
    track: np.ndarray,
    times: np.ndarray,
    begin: np.ndarray,
    end: np.ndarray,
    fade: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """:func:`warp` on matrices: ``track`` ``(..., T, 4, 4)``, ``begin`` and ``end``
    ``(..., 4, 4)`` (leading axes: several tracks of the same times at once); ``fade``:
    :func:`fade_weights` of ``times`` where already known."""
    out_share, in_share = fade_weights(times) if fade is None else fade
    out = np.empty_like(track)
    out[..., :3, 3] = (
        track[..., :3, 3]
        + out_share * (begin[..., None, :3, 3] - track[..., :1, :3, 3])
        + in_share * (end[..., None, :3, 3] - track[..., -1:, :3, 3])
    )
    rotations = track[..., :3, :3]
    # log(R_b R_0^-1) and log(R_e R_T^-1), then their fading shares at every sample
    fixes = rotvec_from_matrix(
        np.stack(
            [
                begin[..., :3, :3] @ np.swapaxes(rotations[..., 0, :, :], -1, -2),
                end[..., :3, :3] @ np.swapaxes(rotations[..., -1, :, :], -1, -2),
            ]
        )
    )
    fade_out, fade_in = matrix_from_rotvec(
        np.stack([out_share * fixes[0][..., None, :], in_share * fixes[1][..., None, :]])
    )
    out[..., :3, :3] = fade_out @ fade_in @ rotations
    out[..., 3, :] = (0.0, 0.0, 0.0, 1.0)
    return out


def warp(track: np.ndarray, times: np.ndarray, begin: np.ndarray, end: np.ndarray) -> np.ndarray:
    """Warp a pose track so it begins at ``begin`` and ends at ``end``.

    The correction at the start (``begin`` vs the track's first pose) fades out and
    the one at the end fades in along a minimum-jerk blend ``w(s)`` of normalised
    time ``s``: positions ``p'(t) = p(t) + (1 - w) (p_b - p_0) + w (p_e - p_T)``;
    rotations ``R'(t) = exp((1 - w) log(R_b R_0^-1)) exp(w log(R_e R_T^-1)) R(t)``.

    Parameters
    ----------
    track : ndarray, shape (T, 7)
    times : ndarray, shape (T,)
    begin, end : ndarray, shape (7,)

    Returns
    -------
    ndarray, shape (T, 7)
    """
    return pose_from_matrix(
        warp_matrix(matrix_from_pose(track), times, matrix_from_pose(begin), matrix_from_pose(end))
    )


def filter_samples(times: np.ndarray, sigma: float) -> float:
    """``sigma`` seconds as samples of ``times`` ``(T,)`` (the median step): the width of
    :func:`smooth_track_matrix`'s filter; 0 where there is nothing to filter."""
    times = np.asarray(times, dtype=float)
    if sigma <= 0 or len(times) < 3:
        return 0.0
    step = float(np.median(np.diff(times)))
    samples = sigma / step if step > 0 else 0.0
    return samples if samples > 0 else 0.0


def smooth_track_matrix(
    track: np.ndarray,
    times: np.ndarray,
    sigma: float,
    samples: float | None = None,
    fade: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """:func:`smooth_track` on matrices ``(..., T, 4, 4)`` (leading axes: several tracks of
    the same times at once, each filtered on its own); ``samples`` (:func:`filter_samples`)
    and ``fade`` (:func:`fade_weights`) of ``times`` where already known."""
    from scipy.ndimage import gaussian_filter1d

    track = np.asarray(track, dtype=float)
    if samples is None:
        samples = filter_samples(times, sigma) if track.shape[-3] >= 3 else 0.0
    if not samples > 0:
        return track.copy()
    out = np.empty_like(track)
    out[..., :3, 3] = gaussian_filter1d(track[..., :3, 3], samples, axis=-2, mode="nearest")
    rotations = track[..., :3, :3]
    # products of rotation matrices (the warp): orthonormal to rounding, far inside scipy's
    # 1e-12 test, so its check (ten times the conversion) is skipped: the same bits
    quats = quats_of_matrices(rotations.reshape(-1, 3, 3))
    quats = quats.reshape(rotations.shape[:-2] + (4,))
    turns = np.einsum("...ij,...ij->...i", quats[..., 1:, :], quats[..., :-1, :]) < 0
    flips = np.cumsum(turns, axis=-1) % 2 == 1
    quats[..., 1:, :] *= np.where(flips, -1.0, 1.0)[..., None]  # sign-continuous: q and -q are one
    filtered = gaussian_filter1d(quats, samples, axis=-2, mode="nearest")
    # normalised by Rotation
    matrices = matrices_of_quats(filtered.reshape(-1, 4))
    out[..., :3, :3] = matrices.reshape(rotations.shape)
    out[..., 3, :] = (0.0, 0.0, 0.0, 1.0)
    # the filter moved the ends: fade the corrections in and out (Eq. of :func:`warp`)
    first, last = track[..., 0, :, :], track[..., -1, :, :]
    out = warp_matrix(out, times, first, last, fade)
    out[..., 0, :, :], out[..., -1, :, :] = first, last  # exactly, not to rounding
    return out


def smooth_track(track: np.ndarray, times: np.ndarray, sigma: float) -> np.ndarray:
    """A pose track with its jitter filtered out and its two ends kept exactly.

    Positions go through a Gaussian filter of standard deviation ``sigma`` seconds
    (:func:`scipy.ndimage.gaussian_filter1d`, edges repeated); rotations through the
    same filter on their quaternions made sign-continuous (``q`` and ``-q`` are one
    rotation) and renormalised by :class:`scipy.spatial.transform.Rotation` -- the
    weighted chordal mean of the rotations around each sample.  The filter moves the
    ends; :func:`warp` carries them back (the corrections fade along the track), and
    the first and last poses are then the input's, bit for bit: the start pose and
    the goal do not move.

    Parameters
    ----------
    track : ndarray, shape (T, 7)
        Poses ``[x, y, z, qx, qy, qz, qw]``, every sample seen.
    times : ndarray, shape (T,)
        Seconds, increasing; the filter assumes the median sampling step.
    sigma : float
        Seconds; 0 returns the track unchanged.

    Returns
    -------
    ndarray, shape (T, 7)
    """
    track = np.array(track, dtype=float)
    if sigma <= 0 or len(track) < 3:
        return track
    out = pose_from_matrix(smooth_track_matrix(matrix_from_pose(track), times, sigma))
    out[0], out[-1] = track[0], track[-1]
    return out


def map_trajectories_matrix(
    mappings: np.ndarray,
    weights: np.ndarray,
    times: np.ndarray,
    gripper_track: np.ndarray,
    current_gripper: np.ndarray,
    gripper_goal: np.ndarray,
    smoothing: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """A demonstration's gripper track mapped into ``G`` new scenes and warped.

    Samples where the gripper was not seen are dropped.  Each frame's mapped track
    is fused sample by sample with the frames' confidences, then warped to begin at
    ``current_gripper`` and end at ``gripper_goal`` (:func:`warp_matrix`); with
    ``smoothing`` (seconds, 0 in the paper) its jitter is then filtered out, the two
    ends kept (:func:`smooth_track_matrix`).  A scene is a batch of one.

    Parameters
    ----------
    mappings : ndarray, shape (K, G, 4, 4)
    weights : ndarray, shape (G, K)
    times : ndarray, shape (T,)
    gripper_track : ndarray, shape (T, 4, 4)
        NaN where unseen.
    current_gripper, gripper_goal : ndarray, shape (G, 4, 4)
    smoothing : float

    Returns
    -------
    times : ndarray, shape (T',)
        Seconds from the start of the reproduction.
    tracks : ndarray, shape (G, T', 4, 4)
    """
    seen = seen_samples(gripper_track)
    times, gripper_track = times[seen], gripper_track[seen]
    tracks = map_seen_track(
        mappings, weights, gripper_track, current_gripper, gripper_goal, fade_weights(times)
    )
    if smoothing > 0:
        tracks = smooth_track_matrix(tracks, times, smoothing)
    return times - times[0], tracks


def map_seen_track(
    mappings: np.ndarray,
    weights: np.ndarray,
    gripper_track: np.ndarray,
    current_gripper: np.ndarray,
    gripper_goal: np.ndarray,
    fade: tuple[np.ndarray, np.ndarray],
) -> np.ndarray:
    """:func:`map_trajectories_matrix` of a track ``(T, 4, 4)`` seen at every sample, without
    the smoothing: mapped, fused and warped into ``G`` scenes ``(G, T, 4, 4)``; ``fade``:
    :func:`fade_weights` of its times (a replayed demonstration's, computed once)."""
    if len(mappings) == 1:  # one frame: its mapping of every sample, for every scene at once
        fused = mappings[0][:, None] @ gripper_track[None]
    else:
        fused = np.stack(
            [
                weighted_mean_matrix(mappings[:, g, None] @ gripper_track[None], weights[g])
                for g in range(mappings.shape[1])
            ]
        )
    return warp_matrix(fused, None, current_gripper, gripper_goal, fade)


def seen_samples(track: np.ndarray) -> np.ndarray:
    """The samples ``(T,)`` of a track of matrices ``(T, 4, 4)`` where the entity was seen."""
    return ~np.isnan(track[:, :3, 3]).any(axis=1)


def grasp_in_scene(gripper: np.ndarray, held: np.ndarray) -> np.ndarray:
    """The held object's pose in the gripper frame, ``(7,)``."""
    return relative_pose(held, gripper)
