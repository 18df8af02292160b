"""Stage 8, the trajectory: the nearest demonstration's track, mapped and warped (Eq. 12).

The chosen demonstration's end-effector track is mapped by every frame's motion,
fused with the frames' confidences and warped to begin at the current end-effector
pose and end at the goal (:func:`~imitrec.method.reproduction.map_trajectories_matrix`);
with ``trajectory_smoothing`` its jitter is filtered out.  Trajectories are built when
a decision's trajectory is first read (the evaluation judges goals only).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from ...poses import continuous_quaternions, matrix_from_pose, pose_from_matrix
from ...scene import DemonstrationSet
from ..reproduction import (
    fade_weights,
    filter_samples,
    map_seen_track,
    seen_samples,
    smooth_track_matrix,
)


class Replay(NamedTuple):
    """What replaying one demonstration's track reads, whatever the scene: its samples
    where the end effector was seen, their times, the warp's shares along them
    (:func:`~imitrec.method.reproduction.fade_weights`) and the smoothing filter's
    width in samples (:func:`~imitrec.method.reproduction.filter_samples`; 0: none)."""

    track: np.ndarray  # (T', 4, 4)
    times: np.ndarray  # (T',), seconds
    fade: tuple
    samples: float


@dataclass(frozen=True)
class Trajectories:
    """The result of the trajectory stage: the demonstrations' tracks and the smoothing.

    Attributes
    ----------
    smoothing : float
        Seconds of the Gaussian filter (0: none).
    demonstrations : DemonstrationSet
    tracks : dict of str to list of ndarray, shape (T_k, 4, 4)
        End effector -> its track in every demonstration, as matrices.
    """

    smoothing: float
    demonstrations: DemonstrationSet
    tracks: dict
    _times: dict = field(default_factory=dict, repr=False, compare=False)
    _replays: dict = field(default_factory=dict, repr=False, compare=False)

    def times(self, gripper: str, k: int) -> np.ndarray:
        """Seconds ``(T',)`` from the start of demonstration ``k``'s samples where
        ``gripper`` was seen (the times of the reproduced trajectory); a new array."""
        key = (gripper, k)
        if key not in self._times:
            times = self.replay(gripper, k).times
            self._times[key] = times - times[0]
        return self._times[key].copy()

    def replay(self, gripper: str, k: int) -> Replay:
        """:class:`Replay` of ``gripper``'s track in demonstration ``k``, made when first
        asked for and kept (read only: never written to)."""
        key = (gripper, k)
        if key not in self._replays:
            track = self.tracks[gripper][k]
            seen = seen_samples(track)
            times = self.demonstrations.demonstrations[k].times[seen]
            self._replays[key] = Replay(
                track[seen], times, fade_weights(times), filter_samples(times, self.smoothing)
            )
        return self._replays[key]


@dataclass(frozen=True)
class TrajectoryModel:
    """Stage 8's settings (the option ``trajectory_smoothing``)."""

    smoothing: float

    def fit(self, demonstrations: DemonstrationSet) -> Trajectories:
        tracks = {
            name: [matrix_from_pose(d.poses[name]) for d in demonstrations.demonstrations]
            for name, e in demonstrations.entities.items()
            if e.kind == "end_effector"
        }
        return Trajectories(float(self.smoothing or 0.0), demonstrations, tracks)


class GroupTrajectories:
    """The trajectories of a group of decisions (one candidate, ``G`` scenes), built
    together when the first is read.

    Scene ``s`` replays demonstration ``nearest[s]``'s track of ``gripper`` mapped by
    ``mappings[:, s]`` ``(K, 4, 4)`` with the frames' ``weights[s]`` ``(K,)``, warped
    from ``current[s]`` to ``goal[s]`` ``(4, 4)``; the held object follows by
    ``grasps[s]`` ``(4, 4)`` (None: no held object in the goals).  The scenes replaying
    the same demonstration are mapped at once
    (:func:`~imitrec.method.reproduction.map_trajectories_matrix`) and converted to
    sign-continuous poses (:func:`~imitrec.poses.continuous_quaternions`) in one call.
    """

    def __init__(self, stage, gripper, nearest, mappings, weights, current, goal, grasps):
        self.stage: Trajectories = stage
        self.gripper = gripper
        self.nearest, self.mappings, self.weights = nearest, mappings, weights
        self.current, self.goal, self.grasps = current, goal, grasps
        self._tracks: list | None = None

    def get(self, s: int, held_object: str) -> dict[str, np.ndarray]:
        """Scene ``s``'s trajectory: entity -> poses ``(T, 7)`` (the held one named
        ``held_object``)."""
        if self._tracks is None:
            self._tracks = self._build()
        gripper, held = self._tracks[s]  # copies: no decision shares its arrays with another
        if held is None:
            return {self.gripper: gripper.copy()}
        return {self.gripper: gripper.copy(), held_object: held.copy()}

    def _build(self) -> list:
        stage = self.stage
        out: list = [None] * len(self.nearest)
        groups = (
            [(int(self.nearest[0]), slice(None))]  # a group of one scene (or of one replay)
            if len(self.nearest) == 1
            else [(k, np.flatnonzero(self.nearest == k)) for k in np.unique(self.nearest).tolist()]
        )
        for k, members in groups:
            replay = stage.replay(self.gripper, k)
            tracks = map_seen_track(
                self.mappings[:, members],
                self.weights[members],
                replay.track,
                self.current[members],
                self.goal[members],
                replay.fade,
            )
            if replay.samples > 0:
                tracks = smooth_track_matrix(
                    tracks, replay.times, stage.smoothing, replay.samples, replay.fade
                )
            scenes = range(len(out)) if isinstance(members, slice) else members.tolist()
            if self.grasps is None:
                poses = continuous_quaternions(pose_from_matrix(tracks))
                for g, s in enumerate(scenes):
                    out[s] = (poses[g], None)
            else:  # the held object's track too, in the same conversion
                held = tracks @ self.grasps[members][:, None]
                poses = continuous_quaternions(pose_from_matrix(np.stack([tracks, held])))
                for g, s in enumerate(scenes):
                    out[s] = (poses[0, g], poses[1, g])
        return out
