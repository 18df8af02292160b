"""Stage 7, the goal estimator: the goal mapped from the nearest demonstration (Eq. 12),
or from every one that agrees with it.

Each frame of the chosen candidate carries a demonstration's end into the new scene
(:func:`~imitrec.method.reproduction.frame_mappings_matrix`); the goals it gives are
fused with the frames' confidences (:func:`~imitrec.method.reproduction.map_goal_matrix`).
The paper maps the nearest demonstration's goal; with ``neighbours`` the goal combines
those of the demonstrations whose goal lands within two length bins of the nearest
one's, and with ``regression`` their positions are regressed on the start features
(:mod:`~imitrec.method.regression`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...poses import (
    invert_matrix,
    matrix_from_pose,
    pose_is_missing,
    rotation_angle,
    weighted_mean_matrix,
)
from ..regression import regress_goals
from ..reproduction import frame_mappings_matrix, map_goal_matrix
from .feature_model import Features
from .nearest import DecisionArrays

#: Neighbours' goal rotations are averaged only within this angle (radians) of the
#: nearest demonstration's: half a quarter turn, the smallest symmetry of the usual
#: objects (a square block; a fork or a box turn by half a turn).  A symmetric object
#: grasped in two of its equivalent ways gives goals a symmetry apart, whose mean
#: rotation lies between them and matches neither (a fork taken across its handle).
ROTATION_AGREEMENT = np.pi / 4


@dataclass(frozen=True)
class MappedGoals:
    """The goals of a group of ``G`` scenes (one candidate).

    Attributes
    ----------
    gripper : ndarray, shape (G, 4, 4)
    held : ndarray, shape (G, 4, 4) or None
        The held object's goal (None: no held object seen).
    mappings : ndarray, shape (K, G, 4, 4)
        Every frame's motion of the nearest demonstration into each scene.
    sources : list of list of int
        Per scene, the demonstrations whose goals were combined.
    penalties : list of float or None
        Per scene, the regression's penalty (``lambda / N``; ``inf``: their mean; None:
        not regressed).
    """

    gripper: np.ndarray
    held: np.ndarray | None
    mappings: np.ndarray
    sources: list
    penalties: list


@dataclass(frozen=True)
class Goals:
    """The result of the goal estimator: the settings and what it maps from.

    Attributes
    ----------
    neighbours : int or None
    regression : bool
    ends : ndarray, shape (D, E, 4, 4)
        Every demonstration's end poses, the identity for unseen ones (a demonstration
        lacking a pose the candidate needs is never mapped -- its distance is ``inf`` --
        but a batch maps all).
    start_values : ndarray, shape (D, F)
        The regressors.
    bin_length : float
    """

    neighbours: int | None
    regression: bool
    ends: np.ndarray
    start_values: np.ndarray
    bin_length: float

    @property
    def combines(self) -> bool:
        """Whether more than the nearest demonstration's goal may count."""
        return self.neighbours is None or self.neighbours > 1

    def map(self, a: DecisionArrays, weights, ranked, finite, matrices, ids, grasp, query):
        """The goals of ``G`` scenes for one candidate (:class:`DecisionArrays` ``a``).

        Parameters
        ----------
        weights : ndarray, shape (G, K)
            The frames' confidences.
        ranked, finite : ndarray, shapes (G, D)
            Every scene's demonstrations nearest first, and where their distance is finite.
        matrices : ndarray, shape (G, E, 4, 4)
            The scenes' poses.
        ids : tuple of int
            The gripper's and the held object's entity indices.
        grasp : ndarray, shape (G, 4, 4) or None
            The held object in the gripper's frame (None: not seen).
        query : ndarray, shape (G, F)
            The scenes' start features (the regression's).

        Returns
        -------
        MappedGoals
        """
        gripper, held = ids
        uses_held = a.moves_held and grasp is not None
        js = ranked if self.combines else ranked[:, :1]  # (G, n) demonstrations mapped
        scene_frames = matrices[:, a.frames]  # (G, K, 4, 4)
        mappings = np.moveaxis(
            frame_mappings_matrix(self.ends[js][:, :, a.frames], scene_frames[:, None]), 2, 0
        )  # (K, G, n, 4, 4)
        gripper_goals, held_goals = map_goal_matrix(
            mappings,
            weights.T[:, :, None],
            self.ends[js, gripper],
            self.ends[js, held] if uses_held else None,
            None if grasp is None else grasp[:, None],
        )  # (G, n, 4, 4) each
        gripper_goal, held_goal = gripper_goals[:, 0], None
        if held_goals is not None:
            held_goal = held_goals[:, 0]
        sources = [[j] for j in ranked[:, 0].tolist()]
        penalties: list = [None] * len(matrices)
        if self.combines:
            moved = held_goals if uses_held else gripper_goals
            mean, sources, penalties = self.combine(a, js, finite, moved, query)
            if uses_held:
                gripper_goal, held_goal = mean @ invert_matrix(grasp), mean
            else:
                gripper_goal = mean
                if grasp is not None:
                    held_goal = gripper_goal @ grasp
        return MappedGoals(gripper_goal, held_goal, mappings[:, :, 0], sources, penalties)

    def combine(self, a: DecisionArrays, js, finite, goals, query):
        """The goal from up to ``neighbours`` nearest demonstrations, ``(G, 4, 4)``.

        ``js`` ``(G, D)`` are every scene's demonstrations in order of distance (ties by
        name), ``finite`` those with a finite distance, and ``goals`` ``(G, D, 4, 4)``
        their goals mapped into the scene (the held object's when the template moves
        it, else the gripper's); the first is the nearest one's.  A demonstration
        counts only if its goal lands within two length bins of the nearest one's, so
        that the two sides of a two-sided goal are never averaged.  Their rotations
        are averaged only over those within :data:`ROTATION_AGREEMENT` of the nearest
        one's, so that two grasps a symmetry apart are never averaged either.  With
        ``regression`` their positions are regressed on the candidate's start features
        ``query`` ``(G, F)`` (:func:`~imitrec.method.regression.regress_goals`).  Scenes
        combining as many goals are combined at once.

        Returns
        -------
        mean : ndarray, shape (G, 4, 4)
        sources : list of list of int
            Per scene, the demonstrations combined.
        penalties : list of float or None
            Per scene, the regression's penalty.
        """
        anchor = goals[:, 0]
        agree = finite & (
            np.linalg.norm(goals[..., :3, 3] - anchor[:, None, :3, 3], axis=-1)
            <= 2 * self.bin_length
        )
        if self.neighbours is not None:
            agree &= np.cumsum(agree, axis=1) <= self.neighbours
        mean = np.empty_like(anchor)
        sources: list = [None] * len(goals)
        penalties: list = [None] * len(goals)
        cols, angle = a.regressors
        counts = agree.sum(axis=1)
        for n in np.unique(counts).tolist():  # scenes combining as many goals go together
            alike = np.flatnonzero(counts == n)
            agreeing = goals[alike][agree[alike]].reshape(len(alike), n, 4, 4)
            members = js[alike][agree[alike]].reshape(len(alike), n)
            mean[alike] = weighted_mean_matrix(np.moveaxis(agreeing, 1, 0), np.ones(n))
            mean[alike, :3, :3] = agreeing_rotation(anchor[alike], agreeing, mean[alike])
            for i, s in enumerate(alike.tolist()):
                sources[s] = members[i].tolist()
            if self.regression and n >= 3:
                positions, penalty = regress_goals(
                    self.start_values[members][..., cols],
                    agreeing[:, :, :3, 3],
                    query[alike][:, cols],
                    angle=angle,
                )
                mean[alike, :3, 3] = positions
                for i, s in enumerate(alike.tolist()):
                    penalties[s] = float(penalty[i])
        return mean, sources, penalties


def agreeing_rotation(anchor, agreeing, mean) -> np.ndarray:
    """The goals' rotation ``(A, 3, 3)``: their mean's (``mean`` ``(A, 4, 4)``), or, where
    some of the ``n`` goals ``agreeing`` ``(A, n, 4, 4)`` turn more than
    :data:`ROTATION_AGREEMENT` from the nearest one's ``anchor`` ``(A, 4, 4)``, the mean
    over those in its turn only (the nearest one's alone where none is)."""
    n = agreeing.shape[1]
    rotation = mean[:, :3, :3].copy()
    same_turn = rotation_angle(anchor[:, None], agreeing) <= ROTATION_AGREEMENT
    turns = same_turn.sum(axis=1)
    split = turns < n  # the rotation from the goals in the nearest one's turn only
    for m in np.unique(turns[split]).tolist():
        some = np.flatnonzero(split & (turns == m))
        if m == 0:
            rotation[some] = anchor[some, :3, :3]
        else:
            turned = agreeing[some][same_turn[some]].reshape(len(some), m, 4, 4)
            rotation[some] = weighted_mean_matrix(np.moveaxis(turned, 1, 0), np.ones(m))[:, :3, :3]
    return rotation


@dataclass(frozen=True)
class GoalEstimator:
    """Stage 7's settings (the options ``neighbours``, ``regression``)."""

    neighbours: int | None
    regression: bool

    def fit(self, features: Features) -> Goals:
        ends = features.end_poses
        unseen = pose_is_missing(ends)[..., None, None]
        safe = np.where(unseen, np.eye(4), matrix_from_pose(ends))
        return Goals(
            self.neighbours, self.regression, safe, features.start_values, features.bin_length
        )
