"""The fitted model: what ``fit`` learnt, stage by stage -- the public read of a fitted
:class:`~imitrec.method.what_to_imitate.WhatToImitate` (its ``fitted_``).

The report, ``--explain`` and the drawings read a fitted model here, by the names
below and those of the stages' results (:mod:`imitrec.method.stages`); nothing else
of the estimator's state is theirs to read.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..scene import DemonstrationSet, Scene
from .stages import Stages
from .stages.candidates import CandidateSet
from .stages.entropy import Entropies
from .stages.feature_model import Features
from .stages.goal import Goals
from .stages.nearest import DecisionArrays, Nearest
from .stages.preprocessing import Prepared
from .stages.selection import CandidateScoring, Ranks, ScoredBatch
from .stages.trajectory import Trajectories


@dataclass(frozen=True)
class FittedModel:
    """Every stage's result, in the order ``fit`` made them.

    Attributes
    ----------
    stages : Stages
        The settings.
    prepared : Prepared
        The demonstrations as preprocessed, the held objects, the roles, the grasps,
        the round objects (``prepared.demonstrations``, ``prepared.held``...).
    candidates : CandidateSet
        Every candidate, the rating matrix (Eq. 9), ``Theta`` (``candidates.theta``).
    features : Features
        ``Theta``'s features, their values at every start and end (Eq. 5), their bins
        (Eq. 6): ``features.names``, ``features.start_bins``, ``features.quantisation``...
    entropies : Entropies
    ranks : Ranks
        What the selection ranks by (``L`` of Eq. 10, the contact distances).
    nearest : Nearest
    goals : Goals
    trajectories : Trajectories
    """

    stages: Stages
    prepared: Prepared
    candidates: CandidateSet
    features: Features
    entropies: Entropies
    ranks: Ranks
    nearest: Nearest
    goals: Goals
    trajectories: Trajectories
    _arrays: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def demonstrations(self) -> DemonstrationSet:
        """The demonstrations as the stages saw them (``prepared.demonstrations``)."""
        return self.prepared.demonstrations

    @property
    def theta(self) -> list:
        """``Theta``, the recommended candidates (``candidates.theta``); a decision's
        candidate index ``c`` is a position in it."""
        return self.candidates.theta

    @property
    def n_demonstrations(self) -> int:
        return len(self.features.start_values)

    @cached_property
    def scoring(self) -> CandidateScoring:
        """What a scene's candidate scores are made of (built when first read)."""
        return CandidateScoring.of(
            self.prepared, self.features, self.theta, self.candidates.experts
        )

    def score(self, scenes: Sequence[Scene], check_grasps: bool = False):
        """:meth:`Selection.score <imitrec.method.stages.selection.Selection.score>` of
        ``scenes``: the batch (None: no scene could be scored) and every scene's row or
        error."""
        selection = self.stages.selection
        return selection.score(
            scenes, self.prepared, self.features, self.entropies, self.ranks, check_grasps
        )

    def decision_arrays(self, c: int) -> DecisionArrays:
        """What deciding candidate ``c`` reads (:class:`~.stages.nearest.DecisionArrays`),
        gathered the first time ``c`` is chosen and kept."""
        arrays = self._arrays.get(c)
        if arrays is None:
            arrays = self._arrays[c] = DecisionArrays.of(
                c, self.theta[c], self.prepared, self.features, self.nearest
            )
        return arrays

    def frame_weights(self, c: int, entropy: np.ndarray) -> np.ndarray:
        """Each frame's confidence ``(N, K)`` for candidate ``c`` from ``N`` scenes'
        entropies ``(N, F)``: the mean ``exp(-H_i)`` of the features expressed in it."""
        a = self.decision_arrays(c)
        confidence = np.exp(-entropy[:, a.columns])
        weights = np.ones((len(entropy), len(a.frames)))
        for j, mine in enumerate(a.frame_features):
            if mine:
                weights[:, j] = np.ascontiguousarray(confidence[:, mine]).mean(axis=-1)
        return np.where(weights.sum(axis=-1, keepdims=True) > 0, weights, 1.0)

    def distances(self, c: int, batch: ScoredBatch, rows) -> np.ndarray:
        """Eq. (12)'s distances ``(N, D)`` of candidate ``c`` for rows ``rows`` of ``batch``."""
        return self.nearest.distances(
            self.decision_arrays(c), batch.query[rows], batch.entropy[rows], batch.matrices[rows]
        )
