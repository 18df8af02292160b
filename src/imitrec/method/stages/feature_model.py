"""Stage 3, the feature model: ``Theta``'s features at every start and end, and their bins.

The features of every candidate of ``Theta`` are the columns of one
:class:`~imitrec.method.features.FeatureTable`; their values at every demonstration's
start and end are Eq. (5); the bins are Eq. (6)'s quantisation, of fixed width
(``bin_length``, ``bin_angle``: the paper) or, with ``bin_scale``, length bins scaled
to the data.  Every candidate's features are laid out as columns of that table
(:class:`Layout`), so that a scene's entropies are summed per candidate at once.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ..features import LENGTH, FeatureTable
from ..histograms import Quantisation
from ..reproduction import start_spread
from ..selection import uninformative_features
from ..templates import CandidateArrays
from .candidates import CandidateSet
from .preprocessing import Prepared


@dataclass(frozen=True)
class Layout:
    """``Theta``'s candidates as columns of the feature table.

    Attributes
    ----------
    column_mask : ndarray of bool, shape (C, W)
        Which of the ``W`` slots of each candidate hold a feature.
    column_matrix : ndarray of int, shape (C, W)
        The feature column in each slot (0 where empty).
    columns : list of ndarray of int
        Per candidate, its feature columns in its order.
    dimensions : ndarray of int, shape (C,)
        ``L`` of Eq. (10).
    entity_mask : ndarray of bool, shape (C, E)
        The entities each candidate binds.
    rule_candidates : list of (int, list of str)
        The candidates with a rule entity, and their object roles' entities.
    order : ndarray of int, shape (C,)
        The candidates' order (ties of Eq. 10 go to the earlier one).
    """

    column_mask: np.ndarray
    column_matrix: np.ndarray
    columns: list
    dimensions: np.ndarray
    entity_mask: np.ndarray
    rule_candidates: list
    order: np.ndarray


@dataclass(frozen=True)
class Features:
    """The result of the feature model.

    Attributes
    ----------
    features : list of Feature
        Every feature dimension used by ``Theta`` (the columns below).
    names : list of str
    table : FeatureTable
    kinds : ndarray of str, shape (F,)
    start_poses, end_poses : ndarray, shape (D, E, 7)
        Every demonstration's first and last poses (NaN: unseen).
    start_values, end_values : ndarray, shape (D, F)
        Eq. (5).
    bin_length : float
        The length bins' width (``bin_length``, or scaled with ``bin_scale``).
    quantisation : Quantisation
    valid : ndarray of bool, shape (D, F)
        Seen at both the start and the end.
    start_bins, end_bins : ndarray of int, shape (D, F)
    spread : ndarray, shape (F,)
        Every feature's spread over the starts, floored at one bin (Eq. 12's distance).
    layout : Layout
    uninformative : ndarray of bool, shape (F,), or None
        The features within a bin in every frame
        (:func:`~imitrec.method.selection.uninformative_features`): neither in ``L`` of
        Eq. (10) nor regressors of the goal; None with ``uninformative_reward``.
    """

    features: list
    names: list
    table: FeatureTable
    kinds: np.ndarray
    start_poses: np.ndarray
    end_poses: np.ndarray
    start_values: np.ndarray
    end_values: np.ndarray
    bin_length: float
    quantisation: Quantisation
    valid: np.ndarray
    start_bins: np.ndarray
    end_bins: np.ndarray
    spread: np.ndarray
    layout: Layout
    uninformative: np.ndarray | None = None


@dataclass(frozen=True)
class FeatureModel:
    """Stage 3's settings (the options ``bin_length``, ``bin_angle``, ``bin_scale``,
    ``uninformative_reward``)."""

    bin_length: float
    bin_angle: float
    bin_scale: float | None
    uninformative_reward: bool = True

    def fit(self, prepared: Prepared, candidates: CandidateSet) -> Features:
        """The features of ``Theta`` (of ``candidates``) on ``prepared``."""
        demos = prepared.demonstrations
        theta = candidates.theta_arrays()
        ids = theta.feature_ids()
        features = theta.index.features(ids)
        properties = {n: dict(e.properties) for n, e in demos.entities.items()}
        table = FeatureTable(features, prepared.entity_names, properties)
        kinds = table.kind_array
        start_poses, end_poses = demos.stacked(0), demos.stacked(-1)
        start_values, end_values = table.values(start_poses), table.values(end_poses)
        bin_length = self.bin_length
        if self.bin_scale:  # None or 0: the fixed bins of the paper
            scale = length_scale(features, kinds, start_values, end_values, prepared.roles.rules)
            if np.isfinite(scale) and scale > 0:
                bin_length = self.bin_scale * scale
        quantisation = Quantisation(bin_length, self.bin_angle)
        names = [f.name(demos.frame) for f in features]
        poses = (start_poses, end_poses, start_values, end_values)
        valid = ~np.isnan(start_values) & ~np.isnan(end_values)
        bins = quantisation.bins(start_values, kinds), quantisation.bins(end_values, kinds)
        spread = start_spread(start_values, kinds, quantisation.widths(kinds))
        shape = layout(theta, candidates.theta, ids, prepared)
        uninformative = None
        if not self.uninformative_reward:
            widths = quantisation.widths(kinds)
            uninformative = uninformative_features(features, start_values, end_values, widths)
        return Features(
            features,
            names,
            table,
            kinds,
            *poses,
            bin_length,
            quantisation,
            valid,
            *bins,
            spread,
            shape,
            uninformative,
        )


def length_scale(features, kinds, start_values, end_values, rules) -> float:
    """The median spread of the varying length features' start and end values (NaN: none
    varies); a rule entity repeats the objects it picks, so its features are not counted."""
    length = kinds == LENGTH
    length &= np.array(
        [f.entity not in rules and f.reference not in rules for f in features], dtype=bool
    )
    with warnings.catch_warnings():  # a feature no demonstration saw has no spread
        warnings.simplefilter("ignore", RuntimeWarning)
        pooled = np.concatenate([start_values, end_values])[:, length]
        spread = np.nanstd(pooled, axis=0)
    # features that never vary (a table height) say nothing about the scale
    spread = spread[np.isfinite(spread) & (spread > 1e-9 * np.nanmax(spread, initial=0))]
    return float(np.median(spread)) if len(spread) else np.nan


def layout(theta: CandidateArrays, candidates: list, ids: np.ndarray, prepared: Prepared) -> Layout:
    """Every candidate of ``theta`` (``candidates``, as arrays) as columns of the features
    ``ids`` (in ``ids``' order)."""
    order = np.argsort(ids)
    found = order[np.searchsorted(ids[order], theta.features).clip(0, len(ids) - 1)]
    dimensions = theta.dimensions
    width = int(dimensions.max())
    mask = theta.present[:, :width]
    matrix = np.where(mask, found[:, :width], 0)
    index, roles = prepared.entity_index, prepared.roles
    to_fit = np.array([index[n] for n in theta.index.entity_names], dtype=int)
    entity_mask = np.zeros((len(theta), len(prepared.entity_names)), dtype=bool)
    entity_mask[:, to_fit] = theta.bound()
    ruled = [n in roles.rules or n in roles.aliases for n in theta.index.entity_names]
    rule_candidates = [  # candidates with a rule entity and another object role
        (c, [n for r, n in candidates[c].binding.items() if r not in ("gripper", "robot")])
        for c in np.flatnonzero(theta.bound()[:, np.array(ruled, dtype=bool)].any(axis=1)).tolist()
    ]
    return Layout(
        column_mask=mask,
        column_matrix=matrix,
        columns=[row[:n] for row, n in zip(matrix, dimensions.tolist(), strict=True)],
        dimensions=mask.sum(axis=1),
        entity_mask=entity_mask,
        rule_candidates=rule_candidates,
        order=np.arange(len(theta)),
    )
