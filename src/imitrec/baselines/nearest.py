"""``nearest``: the nearest demonstration replayed in the robot frame.

The demonstration whose start is nearest (sum of squared start positions of every
entity the scene shows, robot frame) is replayed as it was: its end-effector goal
is its end pose in the robot frame; the trajectory is warped to begin at the
current end-effector pose.
"""

from __future__ import annotations

from ..methods import register
from ..scene import Scene
from .common import Baseline


@register("nearest", "baseline: the nearest demonstration replayed in the robot frame")
class NearestDemonstration(Baseline):
    name = "nearest"

    def __init__(self):
        pass

    def reproduce(self, scene: Scene):
        poses = self.scene_poses(scene)
        k = self.nearest_in_robot_frame(poses)
        return self.decide(scene, poses, k, self.end_poses_[k, self.entity_index_[self.gripper_]])
