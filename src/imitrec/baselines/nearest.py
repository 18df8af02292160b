"""``nearest``: the nearest demonstration replayed in the robot frame.

The demonstration whose start is nearest (sum of squared start positions of every
entity the scene shows, robot frame) is replayed as it was: its end-effector goal
is its end pose in the robot frame; the trajectory is warped to begin at the
current end-effector pose.
"""

from __future__ import annotations

import numpy as np

from .common import Baseline


class NearestDemonstration(Baseline):
    name = "nearest"

    def __init__(self):
        pass

    def goals(self, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The nearest demonstrations ``(M,)`` and their gripper end poses ``(M, 7)``."""
        nearest = self.nearest_in_robot_frame_many(poses)
        return nearest, self.end_poses_[nearest, self.entity_index_[self.gripper_]]
