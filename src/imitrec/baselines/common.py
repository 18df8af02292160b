"""What the baselines share: the scene in fit order, the nearest start, the decision."""

from __future__ import annotations

import numpy as np

from ..errors import InputError, place
from ..estimator import Estimator
from ..method.decision import Decision, LazyTrajectory
from ..method.held import HeldDetection, demonstrated_grasps
from ..method.reproduction import grasp_in_scene, warp
from ..poses import compose, pose_is_missing
from ..scene import DemonstrationSet, Scene, scene_poses


class Baseline(Estimator):
    """Base of the baselines: validation, the held object, and decisions.

    Subclasses implement :meth:`goal` and set :attr:`name`.
    """

    name = "baseline"

    def fit(self, demonstrations: DemonstrationSet):
        demos = demonstrations
        if len(demos.demonstrations) < 2:
            raise InputError(demos.source, "demonstrations", "too few demonstrations (need 2)")
        self.demonstrations_ = demos
        self.entity_names_ = demos.entity_names
        self.entity_index_ = {n: i for i, n in enumerate(self.entity_names_)}
        detection = HeldDetection()
        self.held_ = detection.detect(demos)
        self.grasps_ = (
            [] if demos.has_openings else demonstrated_grasps(demos, self.held_, detection)
        )
        self.gripper_ = next(n for n, e in demos.entities.items() if e.kind == "end_effector")
        self.start_poses_ = demos.stacked(0)
        self.end_poses_ = demos.stacked(-1)
        self._fit()
        return self

    def _fit(self) -> None:
        """Hook for what a subclass learns from the demonstrations."""

    def scene_poses(self, scene: Scene) -> np.ndarray:
        """The scene's poses ``(E, 7)`` in fit order, validated like the paper's method does
        (a held object out of the gripper included)."""
        for grasp in self.grasps_:
            grasp.check(scene)
        return scene_poses(self.demonstrations_, scene)

    def nearest_in_robot_frame(self, poses: np.ndarray, among: np.ndarray | None = None) -> int:
        """The demonstration whose start positions (of every entity the scene shows) are nearest.

        Parameters
        ----------
        poses : ndarray, shape (E, 7)
            The scene's poses in fit order.
        among : ndarray of bool, shape (D,), optional
            Only these demonstrations; all if omitted or if it holds none.
        """
        present = ~pose_is_missing(poses)
        diff = self.start_poses_[:, present, :3] - poses[None, present, :3]
        distance = np.nansum((diff**2).sum(axis=-1), axis=1)
        if among is not None and among.any():
            distance = np.where(among, distance, np.inf)
        names = [d.name for d in self.demonstrations_.demonstrations]
        best = np.round(distance, 12).min()
        return min(
            (k for k in range(len(names)) if round(distance[k], 12) == best), key=lambda k: names[k]
        )

    def decide(self, scene: Scene, poses: np.ndarray, k: int, gripper_goal: np.ndarray) -> Decision:
        """A decision reproducing demonstration ``k`` towards ``gripper_goal``."""
        g = self.entity_index_[self.gripper_]
        current = poses[g]
        if pose_is_missing(current):
            where = place(scene.where, "poses")
            raise InputError(scene.source, where, f"no pose for the end effector {self.gripper_!r}")
        demo = self.demonstrations_.demonstrations[k]
        track = demo.poses[self.gripper_]
        seen = ~pose_is_missing(track)
        times = demo.times[seen]
        goal = {self.gripper_: gripper_goal}
        held = self.held_.get(self.gripper_)
        grasp = None
        if held is not None and not pose_is_missing(poses[self.entity_index_[held]]):
            grasp = grasp_in_scene(current, poses[self.entity_index_[held]])
            goal[held] = compose(gripper_goal, grasp)

        def trajectory():  # built when it is read (the evaluation only judges goals)
            moved = warp(track[seen], times, current, gripper_goal)
            out = {self.gripper_: moved}
            if grasp is not None:
                out[held] = compose(moved, grasp)
            return out

        return Decision(
            method=self.name,
            template=self.name,
            binding={"gripper": self.gripper_},
            score=0.0,
            demonstration=demo.name,
            goal=goal,
            times=times - times[0],
            trajectory=LazyTrajectory(trajectory),
            candidates=[],
        )

    def held_grasp(self, poses: np.ndarray) -> tuple[str | None, np.ndarray | None]:
        """The held object and its grasp in the scene, if both are known."""
        held = self.held_.get(self.gripper_)
        if held is None or pose_is_missing(poses[self.entity_index_[held]]):
            return None, None
        g = self.entity_index_[self.gripper_]
        return held, grasp_in_scene(poses[g], poses[self.entity_index_[held]])
