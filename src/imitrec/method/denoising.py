"""Marker noise removed from demonstrations where rigidity makes it possible.

An improvement (``--method robust``), never used by the paper's method.  Marker
noise is independent from sample to sample, while two things in a tabletop
demonstration do not move at all:

* an object at rest stays at rest: its pose is replaced, at every sample, by the
  mean of its observed poses (when their RMS deviation stays within the held-object
  position tolerance and it travels less than the held test's ``min_travel``);
* the held object keeps its grasp: its pose is replaced by the gripper's pose
  (forward kinematics, far more precise than a marker) composed with the mean
  grasp over the demonstration.

With ``T`` samples the noise of those poses drops by about ``sqrt(T)``.

An object *pushed* without being held (the fingers nudge a cube 1-2 cm before they
close on it, as people teleoperating a robot often do) passes both tolerances, but
it is not at rest: its mean lies between where it stood and where it was grasped,
and a grasp learnt relative to that mean misses the object.  With ``nudges`` (the
``robust`` option of that name) a track whose rest position shifts between its first
and its last quarter by more than its own sample-to-sample noise allows
(:func:`shifted`) is left as recorded.
"""

from __future__ import annotations

import numpy as np

from ..poses import (
    compose,
    matrix_from_pose,
    pose_from_matrix,
    pose_is_missing,
    weighted_mean_matrix,
)
from ..scene import Demonstration, DemonstrationSet
from .held import HeldDetection, Segments


def mean_pose(track: np.ndarray) -> np.ndarray:
    """Mean ``(7,)`` of the observed rows of a ``(T, 7)`` track (rotations: chordal mean)."""
    return mean_poses(track[~pose_is_missing(track)][None])[0]


def mean_poses(tracks: np.ndarray) -> np.ndarray:
    """Mean ``(G, 7)`` of each of ``G`` tracks of ``N`` seen poses ``(G, N, 7)``.

    Positions averaged, rotations by :meth:`Rotation.mean` (chordal L2 mean), in one
    :func:`~imitrec.poses.weighted_mean_matrix` call for every track.
    """
    matrices = matrix_from_pose(np.swapaxes(tracks, 0, 1))  # (N, G, 4, 4)
    return pose_from_matrix(weighted_mean_matrix(matrices, np.ones(len(matrices))))


#: :func:`shifted`'s threshold on the chi-square (3 degrees of freedom) of the shift:
#: of 100,000 tracks at rest with Gaussian noise of 3 mm, 1 of 60 samples and 13 of 20
#: samples exceed it (they are then only left as recorded, the paper's treatment); a
#: push halfway through 60 samples is found 78 times in 100 at 1 cm, always at 1.5 cm.
SHIFT_CHI2 = 60.0


def shifted(positions: np.ndarray) -> np.ndarray:
    """Tracks ``(G, N, 3)`` whose rest position moves: ``(G,)`` bool.

    The mean positions of the first and the last quarter of the samples are compared
    with the noise of one sample, estimated from the differences between successive
    samples (``1.4826 * median |p[t+1] - p[t]| / sqrt 2`` per axis: a push of a few
    samples barely moves the median).  A track is shifted when the squared
    difference of the two means, over its variance, exceeds :data:`SHIFT_CHI2`; a
    track without noise (a simulator's exact poses) is shifted when the two differ at
    all.  Tracks of fewer than 4 samples are never shifted.
    """
    positions = np.asarray(positions, dtype=float)
    g, n = positions.shape[:2]
    if n < 4:
        return np.zeros(g, dtype=bool)
    m = n // 4
    shift = positions[:, -m:].mean(axis=1) - positions[:, :m].mean(axis=1)  # (G, 3)
    steps = np.abs(np.diff(positions, axis=1))
    sigma = 1.4826 * np.median(steps, axis=1) / np.sqrt(2.0)  # (G, 3) one sample's noise
    variance = 2.0 * sigma**2 / m  # of the difference of two means of m samples, per axis
    squared = shift**2
    noisy = variance > 0
    # per axis shift^2 / variance; an axis without noise counts as infinite if it moved
    still = np.where(squared > 0, np.inf, 0.0)
    ratio = np.where(noisy, squared / np.where(noisy, variance, 1.0), still)
    return ratio.sum(axis=-1) > SHIFT_CHI2


def denoise(
    demos: DemonstrationSet,
    held: dict[str, str | None],
    detection: HeldDetection,
    collected: dict[str, Segments] | None = None,
    nudges: bool = False,
) -> DemonstrationSet:
    """A copy of ``demos`` with static objects averaged and held objects re-attached.

    Every track of the same number of samples is averaged in the same batch.
    ``collected``: end effector -> ``Segments.collect(demos, [held object], it)``, for
    those already collected.  ``nudges``: objects pushed without being held
    (:func:`shifted`) are not averaged.
    """
    held_objects = {obj: gripper for gripper, obj in held.items() if obj is not None}
    poses = [dict(demo.poses) for demo in demos.demonstrations]
    for obj, gripper in held_objects.items():  # the held object follows the gripper
        samples = (collected or {}).get(gripper) or Segments.collect(demos, [obj], gripper)
        for segments, rows in samples.groups(min_count=2):
            for s, grasp in zip(segments.tolist(), mean_poses(rows), strict=True):
                d = int(samples.demo[s])
                track, hand = poses[d][obj], poses[d][gripper]
                both = ~pose_is_missing(track) & ~pose_is_missing(hand)
                fixed = track.copy()
                fixed[both] = compose(hand[both], grasp)
                poses[d][obj] = fixed
    resting = [  # every other object: averaged where it stays at rest
        n for n, e in demos.entities.items() if e.kind == "object" and n not in held_objects
    ]
    samples = Segments.collect(demos, resting)
    shorter = samples.travels_less(detection.min_travel)
    still_segments, means = [], []
    for segments, rows in samples.groups(min_count=2):
        positions = rows[..., :3]
        centred = positions - positions.mean(axis=1, keepdims=True)
        rms = np.sqrt((centred**2).sum(axis=-1).mean(axis=-1))
        still = (rms < detection.tolerance_length) & shorter[segments]
        if nudges:
            still &= ~shifted(positions)
        if still.any():
            still_segments.append(segments[still])
            means.append(mean_poses(rows[still]))
    if still_segments:  # every still track replaced by its mean where it is seen, per demo
        still_segments, means = np.concatenate(still_segments), np.concatenate(means)
        for d in np.unique(samples.demo[still_segments]).tolist():
            mine = np.flatnonzero(samples.demo[still_segments] == d)
            names = [samples.objects[o] for o in samples.obj[still_segments[mine]].tolist()]
            tracks = np.stack([poses[d][name] for name in names])  # (k, T, 7)
            fixed = np.where(pose_is_missing(tracks)[..., None], tracks, means[mine, None, :])
            for name, track in zip(names, fixed, strict=True):
                poses[d][name] = track
    out = [
        Demonstration(demo.name, demo.times, poses[d], demo.openings)
        for d, demo in enumerate(demos.demonstrations)
    ]
    return DemonstrationSet(demos.action, demos.frame, demos.entities, out, demos.source)
