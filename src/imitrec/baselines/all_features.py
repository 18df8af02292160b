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

from collections.abc import Callable

import numpy as np

from ..method.features import ANGLE, Feature, FeatureTable
from ..method.histograms import DEFAULT_BIN_ANGLE, DEFAULT_BIN_LENGTH, Quantisation
from ..method.reproduction import demonstration_distances, nearest_demonstration, start_spread
from ..poses import invert_matrix, matrix_from_pose, pose_from_matrix, pose_is_missing, wrap_angle
from .common import Baseline

POSE_COMPONENTS = ("x", "y", "z", "yaw")


def end_spread(end: np.ndarray, kinds: np.ndarray) -> np.ndarray:
    """Spread of end values ``(D, F)`` per feature, circular for angles (no floor)."""
    return start_spread(end, kinds, np.zeros(end.shape[1]))


class AllFeatures(Baseline):
    name = "all-features"

    def __init__(
        self, *, bin_length: float = DEFAULT_BIN_LENGTH, bin_angle: float = DEFAULT_BIN_ANGLE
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

    def goals(self, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The nearest demonstrations ``(M,)`` under the constraint features and the goals
        ``(M, 7)`` that best satisfy the constraints, for ``M`` scenes at once."""
        query = self.table_.values(poses)  # (M, F)
        usable = ~np.isnan(query)
        nearest = self.nearest_in_robot_frame_many(poses)  # where no constraint is seen
        names = [d.name for d in self.demonstrations_.demonstrations]
        patterns: dict[bytes, list[int]] = {}
        for i, mask in enumerate(usable):
            if mask.any():
                patterns.setdefault(mask.tobytes(), []).append(i)
        for members in patterns.values():
            mask = usable[members[0]]
            distances = demonstration_distances(
                self.start_values_[:, mask],
                query[members][:, mask],
                self.kinds_[mask],
                np.zeros(mask.sum()),
                self.spread_[mask],
            )
            for i, row in zip(members, distances, strict=True):
                nearest[i] = nearest_demonstration(row, names)
        initial = self.end_poses_[nearest, self.entity_index_[self.gripper_]]
        return nearest, self._constrained_goals(poses, initial, usable)

    def _constrained_goals(self, poses, initial, usable) -> np.ndarray:
        """The gripper goals ``(M, 7)`` minimising the constraints' squared residuals
        (in bin widths) over the gripper's position and a turn about z, from ``initial``
        ``(M, 7)``; every scene's least squares solved in one batch
        (:func:`least_squares_many`)."""
        goals = np.array(initial, dtype=float)
        keep = usable[:, self.goal_columns_]  # (M, K): the constraints each scene shows
        todo = np.flatnonzero(keep.any(axis=1))
        if not len(todo):
            return goals
        keep = keep[todo]
        g = self.entity_index_[self.gripper_]
        held = self.held_.get(self.gripper_)
        scene = matrix_from_pose(poses[todo])  # (N, E, 4, 4)
        base = matrix_from_pose(initial[todo])[:, :3, :3]
        h, carries = None, np.zeros(len(todo), dtype=bool)
        if held is not None:
            h = self.entity_index_[held]
            carries = ~np.isnan(scene[:, h, 0, 3])
            # the held object's pose in the gripper frame, as the scene shows it
            grasp = invert_matrix(scene[:, g]) @ scene[:, h]
        columns = self.goal_columns_
        angle = self.kinds_[columns] == ANGLE
        target, widths = self.target_[columns], self.widths_[columns]

        def gripper_of(params, rows):
            """Grippers ``(P, 4, 4)`` at ``params[:, :3]``, turned by ``params[:, 3]`` about z."""
            c, s = np.cos(params[:, 3]), np.sin(params[:, 3])
            turn = np.zeros((len(params), 3, 3))
            turn[:, 0, 0], turn[:, 0, 1], turn[:, 1, 0], turn[:, 1, 1] = c, -s, s, c
            turn[:, 2, 2] = 1.0
            out = np.zeros((len(params), 4, 4))
            out[:, :3, :3] = turn @ base[rows]
            out[:, :3, 3] = params[:, :3]
            out[:, 3, 3] = 1.0
            return out

        def residuals_of(params, rows):
            """Residuals ``(P, K)`` of parameter vectors ``(P, 4)`` of scenes ``rows``."""
            trial = scene[rows]
            trial[:, g] = gripper_of(params, rows)
            if h is not None:
                moved = carries[rows]
                trial[moved, h] = trial[moved, g] @ grasp[rows[moved]]
            diff = self.goal_table_.values_from_matrices(trial) - target
            diff[:, angle] = wrap_angle(diff[:, angle])
            diff /= widths
            diff[np.isnan(diff) | ~keep[rows]] = 0.0
            return diff

        start = np.concatenate([initial[todo, :3], np.zeros((len(todo), 1))], axis=1)
        solved = gripper_of(least_squares_many(residuals_of, start), np.arange(len(todo)))
        found = pose_from_matrix(solved)
        missing = pose_is_missing(found)
        goals[todo] = np.where(missing[:, None], goals[todo], found)
        return goals


def least_squares_many(
    residuals: Callable[[np.ndarray, np.ndarray], np.ndarray],
    start: np.ndarray,
    tolerance: float = 1e-12,
    max_iterations: int = 200,
) -> np.ndarray:
    """Minimise ``0.5 |r_i(x_i)|^2`` for ``N`` problems at once (Levenberg-Marquardt).

    Every problem's iteration is Marquardt's: the step solves
    ``(J^T J + lambda diag(J^T J)) dx = -J^T r`` with ``J`` by central differences;
    a step that lowers the cost is taken and ``lambda`` shrinks tenfold, one that
    does not is refused and ``lambda`` grows tenfold.  A problem is done when a taken
    step changes its cost by at most ``tolerance`` times the cost or its parameters
    by at most ``tolerance`` times their size, when its gradient vanishes, or when no
    step lowers its cost.  The residuals of all unfinished problems are evaluated in
    one call per step (and one for the Jacobian's ``2 n`` points).  A parameter
    whose Jacobian column is nothing but rounding (``diag(J^T J)`` at most ``1e-12``
    of the largest) is held where it is.

    Parameters
    ----------
    residuals : callable
        ``residuals(x, rows)``: residuals ``(P, K)`` of parameter vectors ``x``
        ``(P, n)`` of problems ``rows`` ``(P,)`` (indices into ``start``).
    start : ndarray, shape (N, n)
        Every problem's initial parameters.

    Returns
    -------
    ndarray, shape (N, n)
        The parameters found.
    """
    x = np.array(start, dtype=float)
    count, n = x.shape
    every = np.arange(count)
    r = residuals(x, every)
    cost = 0.5 * (r**2).sum(axis=1)
    damping = np.full(count, 1e-3)
    active = cost > 0
    fresh = np.ones(count, dtype=bool)  # the Jacobian must be evaluated at x
    jacobian = np.zeros((count, r.shape[1], n))
    offsets = np.concatenate([np.eye(n), -np.eye(n)])  # (2n, n)
    for _ in range(max_iterations):
        if not active.any():
            break
        new = np.flatnonzero(active & fresh)
        if len(new):
            step = np.finfo(float).eps ** (1 / 3) * np.maximum(1.0, np.abs(x[new]))  # (A, n)
            points = x[new, None, :] + step[:, None, :] * offsets[None]  # (A, 2n, n)
            values = residuals(points.reshape(-1, n), np.repeat(new, 2 * n))
            values = values.reshape(len(new), 2 * n, -1)
            jacobian[new] = np.swapaxes(values[:, :n] - values[:, n:], 1, 2) / (2 * step[:, None])
            fresh[new] = False
        rows = np.flatnonzero(active)
        J = jacobian[rows]
        # a parameter no residual depends on (its column rounding noise only: the lift
        # of a cube constrained along x alone) stays put; under the 1e-12 floor below,
        # its noise had moved it by metres a step
        squares = (J**2).sum(axis=1)  # (A, n): diag(J^T J)
        J = np.where((squares <= 1e-12 * squares.max(axis=1, keepdims=True))[:, None], 0.0, J)
        normal = np.swapaxes(J, 1, 2) @ J  # (A, n, n)
        gradient = (np.swapaxes(J, 1, 2) @ r[rows][..., None])[..., 0]  # (A, n)
        flat = np.abs(gradient).max(axis=1) <= tolerance * np.maximum(1.0, cost[rows])
        diagonal = np.maximum(np.diagonal(normal, axis1=1, axis2=2), 1e-12)
        system = normal + damping[rows, None, None] * (diagonal[:, :, None] * np.eye(n))
        dx = -np.linalg.solve(system, gradient[..., None])[..., 0]
        trial = x[rows] + dx
        r_trial = residuals(trial, rows)
        cost_trial = 0.5 * (r_trial**2).sum(axis=1)
        better = cost_trial < cost[rows]
        taken = rows[better]
        change = cost[taken] - cost_trial[better]
        small = (change <= tolerance * cost[taken]) | (
            np.linalg.norm(dx[better], axis=1)
            <= tolerance * (tolerance + np.linalg.norm(x[taken], axis=1))
        )
        x[taken], r[taken], cost[taken] = trial[better], r_trial[better], cost_trial[better]
        fresh[taken] = True
        damping[taken] = np.maximum(damping[taken] / 10.0, 1e-15)
        refused = rows[~better]
        damping[refused] *= 10.0
        active[taken[small]] = False
        active[refused[damping[refused] > 1e12]] = False
        active[rows[flat & ~better]] = False
        active &= cost > 0
    return x
