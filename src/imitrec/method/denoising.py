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
    relative_pose,
    weighted_mean_matrix,
)
from ..scene import Demonstration, DemonstrationSet
from .held import HeldDetection


def mean_pose(track: np.ndarray) -> np.ndarray:
    """Mean ``(7,)`` of the observed rows of a ``(T, 7)`` track (rotations: chordal mean)."""
    seen = track[~pose_is_missing(track)]
    matrices = matrix_from_pose(seen)
    return pose_from_matrix(weighted_mean_matrix(matrices, np.ones(len(seen))))


def denoise(
    demos: DemonstrationSet, held: dict[str, str | None], detection: HeldDetection
) -> DemonstrationSet:
    """A copy of ``demos`` with static objects averaged and held objects re-attached."""
    held_objects = {obj: gripper for gripper, obj in held.items() if obj is not None}
    out = []
    for demo in demos.demonstrations:
        poses = {}
        for name, track in demo.poses.items():
            entity = demos.entities[name]
            seen = ~pose_is_missing(track)
            poses[name] = track
            if entity.kind != "object" or seen.sum() < 2:
                continue
            if name in held_objects:
                gripper = demo.poses[held_objects[name]]
                both = seen & ~pose_is_missing(gripper)
                if both.sum() >= 2:
                    grasp = mean_pose(relative_pose(track[both], gripper[both]))
                    fixed = track.copy()
                    fixed[both] = compose(gripper[both], grasp)
                    poses[name] = fixed
                continue
            positions = track[seen, :3]
            rms = np.sqrt(((positions - positions.mean(axis=0)) ** 2).sum(axis=1).mean())
            travel = np.linalg.norm(positions[-1] - positions[0])
            if rms < detection.tolerance_length and travel < detection.min_travel:
                fixed = track.copy()
                fixed[seen] = mean_pose(track)
                poses[name] = fixed
        out.append(Demonstration(demo.name, demo.times, poses, demo.openings))
    return DemonstrationSet(demos.action, demos.frame, demos.entities, out, demos.source)
