"""``all-features``: every feature, no selection -- after Abdo et al. (ICRA 2013).

The paper's baseline (section V): the action is described by every feature of the
scene, with no templates and no experts.  Features whose end values vary little
over the demonstrations are taken as the action's *constraints* (effects): a
feature is a constraint when the spread of its end values (standard deviation,
circular for angles) is below one bin width of the quantisation (2 cm, 10 deg by
default).  Reproduction picks the demonstration nearest to the new start under the
constraint features (spread-normalised distance of Eq. 12, all weights 1) and
computes the goal that best satisfies every constraint involving the gripper or
the held object: a least-squares fit of the gripper's position and yaw, starting
from the nearest demonstration's end pose.  Constraints that the new scene makes
contradictory (the gripper's height in the robot frame and relative to a target
on a lower table) are balanced, not chosen between -- the failure the paper
reports for this method when start states differ much from the demonstrations.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares

from ..method.features import ANGLE, Feature, FeatureTable
from ..method.histograms import DEFAULT_BIN_ANGLE, DEFAULT_BIN_LENGTH, Quantisation
from ..method.reproduction import demonstration_distances, start_spread
from ..methods import register
from ..poses import matrix_from_pose, pose_from_matrix, pose_is_missing, wrap_angle
from ..scene import Scene
from .common import Baseline

POSE_COMPONENTS = ("x", "y", "z", "yaw")


def end_spread(end: np.ndarray, kinds: np.ndarray) -> np.ndarray:
    """Spread of end values ``(D, F)`` per feature, circular for angles (no floor)."""
    return start_spread(end, kinds, np.zeros(end.shape[1]))


@register("all-features", "baseline after Abdo et al. 2013: every feature, no selection")
class AllFeatures(Baseline):
    name = "all-features"

    def __init__(
        self, bin_length: float = DEFAULT_BIN_LENGTH, bin_angle: float = DEFAULT_BIN_ANGLE
    ):
        self.bin_length = bin_length
        self.bin_angle = bin_angle

    def _fit(self) -> None:
        names = self.entity_names_
        features = [
            Feature(c, a, b) for a in names[1:] for b in names if a != b for c in POSE_COMPONENTS
        ]
        properties = {n: dict(e.properties) for n, e in self.demonstrations_.entities.items()}
        table = FeatureTable(features, names, properties)
        kinds = table.kind_array
        start = table.values(self.start_poses_)
        end = table.values(self.end_poses_)
        quantisation = Quantisation(self.bin_length, self.bin_angle)
        widths = quantisation.widths(kinds)
        spread = end_spread(end, kinds)
        seen = ~np.isnan(end).any(axis=0) & ~np.isnan(start).any(axis=0)
        constraint = seen & (spread < widths)
        self.features_ = [f for f, c in zip(features, constraint, strict=True) if c]
        self.table_ = FeatureTable(self.features_, names, properties)
        self.kinds_ = kinds[constraint]
        self.widths_ = widths[constraint]
        self.start_values_ = start[:, constraint]
        self.target_ = np.where(
            self.kinds_ == ANGLE,
            np.arctan2(np.sin(end[:, constraint]).mean(0), np.cos(end[:, constraint]).mean(0)),
            end[:, constraint].mean(0),
        )
        self.spread_ = start_spread(self.start_values_, self.kinds_, self.widths_)
        held = self.held_.get(self.gripper_)
        moving = {self.gripper_} | ({held} if held else set())
        self.goal_columns_ = np.array(
            [
                i
                for i, f in enumerate(self.features_)
                if f.entity in moving or f.reference in moving
            ],
            dtype=int,
        )
        # the least-squares fit evaluates only the constraints on the moving entities
        self.goal_table_ = FeatureTable(
            [self.features_[i] for i in self.goal_columns_], names, properties
        )

    def reproduce(self, scene: Scene):
        poses = self.scene_poses(scene)
        query = self.table_.values(poses)
        usable = ~np.isnan(query)
        if usable.any():
            distances = demonstration_distances(
                self.start_values_[:, usable],
                query[usable],
                self.kinds_[usable],
                np.zeros(usable.sum()),
                self.spread_[usable],
            )
            names = [d.name for d in self.demonstrations_.demonstrations]
            from ..method.reproduction import nearest_demonstration

            k = nearest_demonstration(distances, names)
        else:
            k = self.nearest_in_robot_frame(poses)
        g = self.entity_index_[self.gripper_]
        initial = self.end_poses_[k, g]
        goal = self._constrained_goal(poses, initial, usable)
        return self.decide(scene, poses, k, goal)

    def _constrained_goal(self, poses, initial, usable) -> np.ndarray:
        keep = usable[self.goal_columns_]
        columns = self.goal_columns_[keep]
        if len(columns) == 0:
            return initial
        g = self.entity_index_[self.gripper_]
        held, grasp = self.held_grasp(poses)
        h = None if held is None else self.entity_index_[held]
        # the residuals run many times per goal: on matrices, converted once, and for
        # every finite-difference step of the Jacobian in one batch (``workers``)
        scene = matrix_from_pose(poses)
        base = matrix_from_pose(initial)[:3, :3]
        grasp = None if grasp is None else matrix_from_pose(grasp)
        angle = self.kinds_[columns] == ANGLE

        def gripper_of(params):
            """Grippers ``(N, 4, 4)`` at ``params[:, :3]``, turned by ``params[:, 3]`` about z."""
            c, s = np.cos(params[:, 3]), np.sin(params[:, 3])
            turn = np.zeros((len(params), 3, 3))
            turn[:, 0, 0], turn[:, 0, 1], turn[:, 1, 0], turn[:, 1, 1] = c, -s, s, c
            turn[:, 2, 2] = 1.0
            out = np.zeros((len(params), 4, 4))
            out[:, :3, :3] = turn @ base
            out[:, :3, 3] = params[:, :3]
            out[:, 3, 3] = 1.0
            return out

        def residuals_of(params):
            """Residuals ``(N, K)`` of parameter vectors ``(N, 4)``."""
            trial = np.repeat(scene[None], len(params), axis=0)
            trial[:, g] = gripper_of(params)
            if h is not None:
                trial[:, h] = trial[:, g] @ grasp
            values = self.goal_table_.values_from_matrices(trial)[:, keep]
            diff = values - self.target_[columns]
            diff[:, angle] = wrap_angle(diff[:, angle])
            diff /= self.widths_[columns]
            diff[np.isnan(diff)] = 0.0
            return diff

        fit = least_squares(
            lambda params: residuals_of(params[None])[0],
            np.concatenate([initial[:3], [0.0]]),
            x_scale="jac",
            workers=lambda _, steps: list(residuals_of(np.array(list(steps)))),
        )
        goal = pose_from_matrix(gripper_of(fit.x[None])[0])
        return initial if pose_is_missing(goal) else goal
