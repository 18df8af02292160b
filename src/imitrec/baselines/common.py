"""What the baselines share: the scene in fit order, the nearest start, the decision.

Every baseline decides a batch of scenes at once (``reproduce_many``): the scenes are
validated and laid out as one array ``(M, E, 7)`` (:meth:`Baseline.scene_poses_many`),
the subclass computes every scene's nearest demonstration and gripper goal from it
(:meth:`Baseline.goals`), and :meth:`Baseline.decide_many` builds the decisions, the
held object's goals in one batch.  ``reproduce`` is the batch of one scene, so the
two give the same decisions.
"""

from __future__ import annotations

from contextlib import AbstractContextManager

import numpy as np

from ..errors import InputError, place
from ..estimator import Estimator
from ..method.decision import Decision, LazyTrajectory
from ..method.grasps import demonstrated_grasps
from ..method.held import HeldDetection
from ..method.reproduction import grasp_in_scene, warp
from ..method.sharing import SharedResults
from ..poses import compose, matrix_from_pose, pose_is_missing
from ..scene import DemonstrationSet, Scene, scene_poses

#: The held objects and grasps of the last set :func:`held_and_grasps` looked at within
#: :func:`one_detection`.
_DETECTED = SharedResults(1)


def one_detection() -> AbstractContextManager[None]:
    """Within the block (a context manager), the baselines fitted one after another on
    the same set (the evaluation fits every method on one subset, without changing it)
    detect its held objects and grasps once (:func:`held_and_grasps`)."""
    return _DETECTED.block()


def held_and_grasps(demos: DemonstrationSet) -> tuple[dict[str, str | None], list]:
    """The held object of every end effector (:meth:`HeldDetection.detect`) and the
    demonstrated grasps (:func:`demonstrated_grasps`; none for a whole task's step).

    Within :func:`one_detection`, the last set's are kept and given again (as copies)
    for the same object.
    """
    kept = _DETECTED.get(demos)
    if kept is not None:
        held, grasps = kept
    else:
        detection = HeldDetection()
        held = detection.detect(demos)
        grasps = [] if demos.has_openings else demonstrated_grasps(demos, held, detection)
        _DETECTED.keep(demos, None, (held, grasps))
    return dict(held), list(grasps)


class Baseline(Estimator):
    """Base of the baselines: validation, the held object, and decisions.

    Subclasses implement :meth:`goals` and set :attr:`name`.
    """

    name = "baseline"

    def fit(self, demonstrations: DemonstrationSet):
        demos = demonstrations
        if len(demos.demonstrations) < 2:
            raise InputError(demos.source, "demonstrations", "too few demonstrations (need 2)")
        self.demonstrations_ = demos
        self.entity_names_ = demos.entity_names
        self.entity_index_ = {n: i for i, n in enumerate(self.entity_names_)}
        self.held_, self.grasps_ = held_and_grasps(demos)
        self.gripper_ = next(n for n, e in demos.entities.items() if e.kind == "end_effector")
        names = [d.name for d in demos.demonstrations]
        #: Each demonstration's place among the names sorted (ties go to the smallest).
        self.name_rank_ = np.argsort(np.argsort(np.array(names, dtype=object), kind="stable"))
        self.start_poses_ = demos.stacked(0)
        self.end_poses_ = demos.stacked(-1)
        self._fit()
        return self

    def _fit(self) -> None:
        """Hook for what a subclass learns from the demonstrations."""

    def reproduce(self, scene: Scene) -> Decision:
        """The decision for a new start state (the batch of one scene).

        Raises :class:`~imitrec.errors.InputError` for a scene that cannot be decided
        (a held object out of the gripper, an unknown entity, no end effector).
        """
        (result,) = self._reproduce_each([scene])
        if isinstance(result, InputError):
            raise result
        return result

    def _reproduce_each(self, scenes: list[Scene]) -> list[Decision | InputError]:
        poses, rows = self.scene_poses_many(scenes)
        g = self.entity_index_[self.gripper_]
        results: list = list(rows)
        kept = []
        for i, row in enumerate(rows):
            if isinstance(row, InputError):
                continue
            if pose_is_missing(poses[row, g]):
                where = place(scenes[i].where, "poses")
                results[i] = InputError(
                    scenes[i].source, where, f"no pose for the end effector {self.gripper_!r}"
                )
            else:
                kept.append(i)
        if kept:
            mine = poses[[rows[i] for i in kept]]
            nearest, goals = self.goals(mine)
            decided = self.decide_many([scenes[i] for i in kept], mine, nearest, goals)
            for i, decision in zip(kept, decided, strict=True):
                results[i] = decision
        return results

    def goals(self, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Every scene's demonstration to replay and gripper goal.

        Parameters
        ----------
        poses : ndarray, shape (M, E, 7)
            ``M`` scenes' poses in fit order (each shows the end effector).

        Returns
        -------
        nearest : ndarray of int, shape (M,)
            The demonstration each scene reproduces.
        goals : ndarray, shape (M, 7)
            The end effector's goal in each scene (robot frame).
        """
        raise NotImplementedError

    def scene_poses(self, scene: Scene) -> np.ndarray:
        """The scene's poses ``(E, 7)`` in fit order, validated like the paper's method does
        (a held object out of the gripper included)."""
        poses, (row,) = self.scene_poses_many([scene])
        if isinstance(row, InputError):
            raise row
        return poses[row]

    def scene_poses_many(self, scenes: list[Scene]) -> tuple[np.ndarray, list]:
        """:meth:`scene_poses` of many scenes: poses ``(M, E, 7)`` of the ``M`` scenes that
        are valid, and per scene its row in them or its :class:`InputError`.

        Every held object is checked against its demonstrated grasp first (one batch
        per grasp), then the scene against the demonstrations, as :meth:`scene_poses`
        does scene by scene.
        """
        rows: list = [None] * len(scenes)
        for grasp in self.grasps_:
            shown = [
                i
                for i, scene in enumerate(scenes)
                if rows[i] is None and grasp.gripper in scene.poses and grasp.held in scene.poses
            ]
            if not shown:
                continue
            pairs = [(scenes[i].poses[grasp.gripper], scenes[i].poses[grasp.held]) for i in shown]
            matrices = matrix_from_pose(np.array(pairs, dtype=float))
            offsets = grasp.offsets(matrices[:, 0], matrices[:, 1]).tolist()
            for i, off in zip(shown, offsets, strict=True):
                rows[i] = grasp.error(scenes[i], off)
        own = []
        for i, scene in enumerate(scenes):
            if rows[i] is not None:
                continue
            try:
                own.append(scene_poses(self.demonstrations_, scene))
            except InputError as error:
                rows[i] = error
                continue
            rows[i] = len(own) - 1
        poses = np.stack(own) if own else np.empty((0, len(self.entity_names_), 7))
        return poses, rows

    def nearest_in_robot_frame(self, poses: np.ndarray, among: np.ndarray | None = None) -> int:
        """The demonstration whose start positions (of every entity the scene shows) are nearest.

        Parameters
        ----------
        poses : ndarray, shape (E, 7)
            The scene's poses in fit order.
        among : ndarray of bool, shape (D,), optional
            Only these demonstrations; all if omitted or if it holds none.
        """
        return int(self.nearest_in_robot_frame_many(poses[None], among)[0])

    def nearest_in_robot_frame_many(
        self, poses: np.ndarray, among: np.ndarray | None = None
    ) -> np.ndarray:
        """:meth:`nearest_in_robot_frame` of ``M`` scenes' poses ``(M, E, 7)``: ``(M,)``.

        The distance is the sum over the entities a scene shows of the squared
        distances of their start positions; ties (to 1e-12) go to the smallest name.
        """
        present = ~pose_is_missing(poses)  # (M, E)
        diff = self.start_poses_[None, :, :, :3] - poses[:, None, :, :3]  # (M, D, E, 3)
        squared = np.where(present[:, None, :], (diff**2).sum(axis=-1), np.nan)
        distance = np.nansum(squared, axis=-1)  # (M, D)
        if among is not None and among.any():
            distance = np.where(among, distance, np.inf)
        rounded = np.round(distance, 12)
        tied = rounded == rounded.min(axis=1, keepdims=True)
        return np.where(tied, self.name_rank_, len(self.name_rank_)).argmin(axis=1)

    def decide(self, scene: Scene, poses: np.ndarray, k: int, gripper_goal: np.ndarray) -> Decision:
        """A decision reproducing demonstration ``k`` towards ``gripper_goal``."""
        (decision,) = self.decide_many([scene], poses[None], np.array([k]), gripper_goal[None])
        return decision

    def decide_many(
        self, scenes: list[Scene], poses: np.ndarray, nearest: np.ndarray, goals: np.ndarray
    ) -> list[Decision]:
        """The decisions reproducing demonstration ``nearest[i]`` towards ``goals[i]``.

        Parameters
        ----------
        scenes : list of Scene
        poses : ndarray, shape (M, E, 7)
            The scenes' poses in fit order; each shows the end effector.
        nearest : ndarray of int, shape (M,)
        goals : ndarray, shape (M, 7)
            The end effector's goals; the held object's follow from its grasp in the
            scene (where the scene shows it), in one batch.
        """
        g = self.entity_index_[self.gripper_]
        held = self.held_.get(self.gripper_)
        grasps: list = [None] * len(scenes)
        held_goals: list = [None] * len(scenes)
        if held is not None:
            h = self.entity_index_[held]
            shown = np.flatnonzero(~pose_is_missing(poses[:, h]))
            if len(shown):
                grasp = grasp_in_scene(poses[shown, g], poses[shown, h])
                goal = compose(goals[shown], grasp)
                for s, i in enumerate(shown.tolist()):
                    grasps[i], held_goals[i] = grasp[s], goal[s]
        return [
            self._decision(poses[i, g], int(nearest[i]), goals[i], grasps[i], held_goals[i])
            for i in range(len(scenes))
        ]

    def _decision(self, current, k: int, gripper_goal, grasp, held_goal) -> Decision:
        demo = self.demonstrations_.demonstrations[k]
        track = demo.poses[self.gripper_]
        seen = ~pose_is_missing(track)
        times = demo.times[seen]
        goal = {self.gripper_: gripper_goal}
        held = self.held_.get(self.gripper_)
        if grasp is not None:
            goal[held] = held_goal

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
