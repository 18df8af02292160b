"""Stage 4, the entropy model: every feature's conditional entropy for a new start (Eq. 6-7).

The column of Eq. (6) for a new start is the set of demonstrations whose start falls
in its bin (:func:`~imitrec.method.histograms.conditional_column`); its entropy is that
of their end bins.  The paper's estimate counts them; with ``smoothing`` the column is
mixed with the end distribution of every demonstration, and with ``fair_support`` a
demonstration that did not see a feature counts as an end of its own
(:func:`~imitrec.method.histograms.unseen_as_outcomes`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..histograms import (
    conditional_column,
    conditional_entropy,
    end_bin_labels,
    smoothed_weights,
    unseen_as_outcomes,
    weighted_entropy,
)
from .feature_model import Features


@dataclass(frozen=True)
class Entropies:
    """The result of the entropy model: what a new start's entropies are computed from
    (its settings ``model``, the ``features``) and three arrays of the demonstrations:

    Attributes
    ----------
    support : ndarray of bool, shape (D, F)
        The demonstrations each feature's entropy rests on.
    labels : ndarray of int, shape (D, F)
        The end bins as labels (:func:`~imitrec.method.histograms.end_bin_labels`; with
        ``fair_support``, an unseen end is an outcome of its own).
    seen : ndarray of bool, shape (F,)
        The features some demonstration saw.
    """

    model: EntropyModel
    features: Features
    support: np.ndarray
    labels: np.ndarray
    seen: np.ndarray

    def of(self, query_values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Conditional entropies ``H_i`` (Eq. 6-7) of every feature for new starts.

        Parameters
        ----------
        query_values : ndarray, shape (..., F)
            One scene's start features, or several scenes' (leading axes).

        Returns
        -------
        entropy : ndarray, shape (..., F)
        fallback : ndarray of bool, shape (..., F)
            The column was empty: the end distribution of every demonstration was taken.
        """
        model, features = self.model, self.features
        query_bins = features.quantisation.bins(query_values, features.kinds)
        members, fallback = conditional_column(features.start_bins, features.end_bins, query_bins)
        if model.fair_support:  # the fallback is the end distribution over every demonstration
            members = np.where(fallback[..., None, :], self.support, members)
        if model.smoothed:
            weights = smoothed_weights(members, self.support, model.smoothing)
            entropy = np.where(self.seen, weighted_entropy(weights, self.labels), np.nan)
            return entropy, fallback
        return conditional_entropy(members, self.labels), fallback


@dataclass(frozen=True)
class EntropyModel:
    """Stage 4's settings (the options ``smoothing``, ``fair_support``)."""

    smoothing: float
    fair_support: bool

    @property
    def smoothed(self) -> bool:
        """Whether the columns are weighted (smoothed, or resting on every demonstration)."""
        return self.smoothing > 0 or self.fair_support

    def fit(self, features: Features) -> Entropies:
        labels = end_bin_labels(features.end_bins)
        support = features.valid
        if self.fair_support:
            support, labels = unseen_as_outcomes(features.valid, labels)
        return Entropies(self, features, support, labels, features.valid.any(axis=0))
