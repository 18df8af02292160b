"""The demonstrated approach: a reaching step's path ends coming down onto the object.

A reaching step's trajectory is the nearest demonstration's, mapped into the
scene and warped to start at the gripper (:func:`~imitrec.method.reproduction.warp`):
the correction of the start fades out along the whole step, so from a start low
beside the object (the gripper has just let something go on the table) the path
comes in low and sideways, and the fingers push the object away before they close.
The demonstrators came down onto the object: the step ends with a straight
approach, the same in every demonstration relative to the grasp.

Learnt per step that ends with a grasp (:class:`Approach`, from the step's samples):

1. In each demonstration the approach is the longest final straight stretch of the
   gripper's path: the earliest sample from which every later sample farther than a
   quarter of the way from the end lies within :data:`STRAIGHT` degrees of the line
   from the end to it.  Its start, the *pre-grasp*, is an offset from the gripper's
   last pose, in that pose's own frame (so that a round object's arbitrary yaw does
   not matter); its share of the step's time is kept too.
2. The demonstrations must agree: the mean of their offsets' directions has a
   length of at least :data:`AGREEMENT`; otherwise nothing is learnt.  The
   approach is the mean offset and the median share.

Applied to the step's decision (:meth:`Approach.shape`; the goal is not changed):

* the pre-grasp is the goal composed with the offset;
* **transit** -- the decision's trajectory up to the approach's share of the time is
  warped to end at the pre-grasp (with the goal's orientation), and raised where it
  is lower than a floor that climbs from the start's height to the pre-grasp's over
  the first :data:`CLIMB` of the transit (never above the pre-grasp; "height" is
  ``z`` of the file's frame): the hand gets to the approach's height before it
  comes over the object, as a person's would;
* **approach** -- from the pre-grasp straight to the goal, along a minimum-jerk
  profile, the goal's orientation held.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from ..method.decision import Decision, LazyTrajectory
from ..method.reproduction import warp_matrix
from ..poses import matrix_from_quat, pose_from_matrix
from ..scene import DemonstrationSet

STRAIGHT = 20.0
"""Degrees off the line from the end that a sample of the approach may lie."""
NEAR_END = 0.25
"""Samples nearer the end than this share of the approach's length are not judged
(the hand's tremble while the fingers close)."""
AGREEMENT = 0.9
"""The demonstrations' approach directions must have a mean of at least this length."""
CLIMB = 0.5
"""Share of the transit over which its height floor climbs to the pre-grasp's."""


def _rotation(quat: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_quat(quat).as_matrix()


def approach_start(positions: np.ndarray) -> int:
    """The sample ``(T, 3)`` positions' final straight stretch starts at (see step 1
    of the module docstring); ``T - 1`` if none is longer than one sample."""
    end = positions[-1]
    rel = positions - end
    length = np.linalg.norm(rel, axis=1)
    cos_straight = np.cos(np.deg2rad(STRAIGHT))
    start = len(positions) - 1
    for t in range(len(positions) - 2, -1, -1):
        if length[t] <= 0:
            continue
        later = rel[t + 1 : -1]
        far = np.linalg.norm(later, axis=1)
        judged = far >= NEAR_END * length[t]
        cos = (later[judged] @ rel[t]) / (far[judged] * length[t])
        if np.all(cos >= cos_straight) and np.all(far <= length[t] * (1 + 1e-9)):
            start = t
    return start


@dataclass(frozen=True)
class Approach:
    """The approach a reaching step ends with, as the demonstrations show it.

    Attributes
    ----------
    gripper : str
        The end effector that closes.
    offset : ndarray, shape (3,)
        The pre-grasp in the frame of the gripper's last pose (the file's length unit).
    share : float
        The approach's share of the step's duration, in (0, 1).
    """

    gripper: str
    offset: np.ndarray
    share: float

    @classmethod
    def learn(cls, demonstrations: DemonstrationSet, gripper: str) -> Approach | None:
        """The approach ``gripper`` ends every demonstration of one step with, or None
        if the demonstrations do not agree (or show none)."""
        offsets, shares = [], []
        for demo in demonstrations.demonstrations:
            track = demo.poses.get(gripper)
            if track is None:
                return None
            seen = np.isfinite(track).all(axis=1)
            track, times = track[seen], demo.times[seen]
            if len(track) < 3 or times[-1] <= times[0]:
                return None
            a = approach_start(track[:, :3])
            if a >= len(track) - 1:
                return None
            rotation = _rotation(track[-1, 3:])
            offsets.append(rotation.T @ (track[a, :3] - track[-1, :3]))
            shares.append((times[-1] - times[a]) / (times[-1] - times[0]))
        offsets_arr = np.array(offsets)
        directions = offsets_arr / np.linalg.norm(offsets_arr, axis=1, keepdims=True)
        if np.linalg.norm(directions.mean(axis=0)) < AGREEMENT:
            return None
        share = float(np.median(shares))
        if not 0 < share < 1:
            return None
        return cls(gripper, offsets_arr.mean(axis=0), share)

    def shape(self, decision: Decision) -> Decision:
        """``decision`` whose gripper trajectory ends with this approach (see the module
        docstring); the goal, the times and everything else as they were.  The new
        trajectory is built when it is read."""
        return self.shape_many([decision])[0]

    def shape_many(self, decisions: Sequence[Decision]) -> list[Decision]:
        """:meth:`shape` of every decision.  Their trajectories are built together when
        the first of them is read (every transit's quaternions converted in one call,
        and back in one): reading one plan's trajectory of a batch builds the batch's."""
        out = list(decisions)
        shaped = [i for i, decision in enumerate(decisions) if self.gripper in decision.goal]
        built: dict[int, dict[str, np.ndarray]] = {}
        done: list[bool] = []

        def build_all() -> None:
            jobs = []
            for i in shaped:
                decision = decisions[i]
                built[i] = dict(decision.trajectory)
                track = built[i].get(self.gripper)
                times = np.asarray(decision.times, dtype=float)
                if track is None or len(track) < 3 or len(track) != len(times):
                    continue
                goal = np.asarray(decision.goal[self.gripper], dtype=float)
                jobs.append((i, np.asarray(track, dtype=float), times, goal))
            for (i, *_), track in zip(jobs, self.reshaped_many([j[1:] for j in jobs]), strict=True):
                built[i][self.gripper] = track
            done.append(True)

        def builder(i: int):
            def build() -> dict[str, np.ndarray]:
                if not done:
                    build_all()
                return built.pop(i)

            return build

        for i in shaped:
            out[i] = replace(decisions[i], trajectory=LazyTrajectory(builder(i)))
        return out

    def reshaped(self, track: np.ndarray, times: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """The gripper's poses ``(T, 7)``: ``track``'s transit, then the approach to ``goal``."""
        return self.reshaped_many([(track, times, goal)])[0]

    def reshaped_many(
        self, jobs: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray]]
    ) -> list[np.ndarray]:
        """:meth:`reshaped` of every ``(track, times, goal)``: each ``track`` ``(T, 7)``
        with its ``times`` ``(T,)`` and ``goal`` ``(7,)``."""
        if not jobs:
            return []
        cuts = []
        for track, times, _ in jobs:
            duration = times[-1] - times[0]
            a = int(np.searchsorted(times, times[-1] - self.share * duration))
            cuts.append(min(max(a, 1), len(track) - 2))
        # one conversion of every transit's and goal's quaternions: the transit's
        # matrices (its first one is where the warp begins), the goal's rotation (the
        # pre-grasp's, the frame its offset is in); :func:`~imitrec.method.reproduction.warp`
        # on them, without converting its begin and end poses again, then one back
        rotations = matrix_from_quat(
            np.concatenate(
                [
                    np.concatenate([track[: a + 1, 3:], goal[None, 3:]])
                    for (track, _, goal), a in zip(jobs, cuts, strict=True)
                ]
            )
        )
        pres, warped, first = [], [], 0
        for (track, times, goal), a in zip(jobs, cuts, strict=True):
            pre = goal.copy()
            pre[:3] = goal[:3] + rotations[first + a + 1] @ self.offset
            matrices = np.zeros((a + 2, 4, 4))
            matrices[:, :3, :3] = rotations[first : first + a + 2]
            matrices[: a + 1, :3, 3] = track[: a + 1, :3]
            matrices[-1, :3, 3] = pre[:3]
            matrices[:, 3, 3] = 1.0
            warped.append(warp_matrix(matrices[: a + 1], times[: a + 1], matrices[0], matrices[-1]))
            pres.append(pre)
            first += a + 2
        # transit j has cuts[j] + 1 samples
        bounds = np.cumsum(cuts)[:-1] + np.arange(1, len(cuts))
        transits = np.split(pose_from_matrix(np.concatenate(warped)), bounds)
        return [
            self._ends(track, times, goal, a, pre, transit)
            for (track, times, goal), a, pre, transit in zip(
                jobs, cuts, pres, transits, strict=True
            )
        ]

    @staticmethod
    def _ends(track, times, goal, a, pre, transit) -> np.ndarray:
        """The transit ``(a + 1, 7)`` raised to its floor, then the approach to ``goal``."""
        s = (times[: a + 1] - times[0]) / max(times[a] - times[0], 1e-12)
        climb = np.clip(s / CLIMB, 0.0, 1.0)
        climb = climb**3 * (10 - 15 * climb + 6 * climb**2)
        z0 = track[0, 2]
        floor = np.minimum(pre[2], z0 + climb * (pre[2] - z0))
        transit[:, 2] = np.maximum(transit[:, 2], floor)
        transit[0] = track[0]
        u = (times[a:] - times[a]) / max(times[-1] - times[a], 1e-12)
        u = u**3 * (10 - 15 * u + 6 * u**2)
        approach = np.repeat(goal[None, :], len(u), axis=0)
        approach[:, :3] = pre[:3] + u[:, None] * (goal[:3] - pre[:3])
        out = np.concatenate([transit[:-1], approach])
        out[-1] = goal
        return out
