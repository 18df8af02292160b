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


def denoise(
    demos: DemonstrationSet,
    held: dict[str, str | None],
    detection: HeldDetection,
    collected: dict[str, Segments] | None = None,
) -> DemonstrationSet:
    """A copy of ``demos`` with static objects averaged and held objects re-attached.

    Every track of the same number of samples is averaged in the same batch.
    ``collected``: end effector -> ``Segments.collect(demos, [held object], it)``, for
    those already collected.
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
