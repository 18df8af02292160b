"""Stage 6, the nearest demonstration (Eq. 12), with context.

The demonstration reproduced is the one whose start is nearest to the new start over
the chosen candidate's features, each weighted by its confidence ``exp(-H_i)`` and
normalised by its spread (:func:`~imitrec.method.reproduction.demonstration_distances`).
With ``context_weight`` the distance also counts the *context*: every other object's
start pose relative to the candidate's frames, in bins, so that the demonstration was
made in the same arrangement (the fork on the same side).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...poses import pose_is_missing, wrap_angle
from ..features import ANGLE, CATEGORY, FeatureTable
from ..reproduction import demonstration_distances
from ..templates import CandidateArrays
from .candidates import CandidateSet
from .feature_model import Features
from .preprocessing import Prepared

POSE_KINDS = ("x", "y", "z", "yaw")


@dataclass(frozen=True)
class Context:
    """The context features: every other object's pose relative to each candidate's frames.

    Attributes
    ----------
    table : FeatureTable
        Their union, over every candidate.
    columns : list of ndarray of int
        Per candidate of ``Theta``, its context's columns of :attr:`table`.
    start : ndarray, shape (D, Lc)
        Their values at every demonstration's start.
    widths : ndarray, shape (Lc,)
        Their bin widths.
    kinds : ndarray of str, shape (Lc,)
    """

    table: FeatureTable
    columns: list
    start: np.ndarray
    widths: np.ndarray
    kinds: np.ndarray


@dataclass(frozen=True)
class DecisionArrays:
    """What deciding candidate ``c`` reads of the fitted stages, gathered once.

    Attributes
    ----------
    columns : ndarray of int, shape (L,)
        The candidate's feature columns.
    start, kinds, spread : ndarray, shapes (D, L), (L,), (L,)
        Those columns' start values, kinds and spreads (Eq. 12).
    unusable : ndarray of bool, shape (D,)
        The demonstrations lacking the candidate's features or frames at their end.
    context : tuple or None
        The table of the candidate's context features, their start values ``(D, Lc)``,
        which are angles ``(Lc,)`` and their bin widths ``(Lc,)``; None without a context.
    frames : list of int
        The frames' entity indices.
    frame_features : list of list of int
        Per frame, the candidate's features expressed in it (positions in ``columns``).
    moves_held : bool
        The template constrains the held object.
    regressors : tuple of ndarray
        The columns the goal is regressed on (all but categories) and which are angles.
    """

    columns: np.ndarray
    start: np.ndarray
    kinds: np.ndarray
    spread: np.ndarray
    unusable: np.ndarray
    context: tuple | None
    frames: list
    frame_features: list
    moves_held: bool
    regressors: tuple

    @classmethod
    def of(cls, c: int, candidate, prepared: Prepared, features: Features, nearest: Nearest):
        cols = features.layout.columns[c]
        kinds = features.kinds
        context = None
        ctx = nearest.context
        if ctx is not None and len(ctx.columns[c]):
            own = ctx.columns[c]
            context = (
                ctx.table.take(own),
                ctx.start[:, own],
                ctx.kinds[own] == ANGLE,
                ctx.widths[own],
            )
        regressors = cols[kinds[cols] != CATEGORY]
        if features.uninformative is not None:  # noise under a bin in every frame
            regressors = regressors[~features.uninformative[regressors]]
        index = prepared.entity_index
        needed = [index[n] for n in candidate.entities if n in index]
        unusable = np.isnan(features.end_values[:, cols]).any(axis=1) | pose_is_missing(
            features.end_poses[:, needed]
        ).any(axis=1)
        return cls(
            columns=cols,
            start=features.start_values[:, cols],
            kinds=kinds[cols],
            spread=features.spread[cols],
            unusable=unusable,
            context=context,
            frames=[index[f] for f in candidate.frames],
            frame_features=[
                [k for k, f in enumerate(candidate.features) if f.reference == frame]
                for frame in candidate.frames
            ],
            moves_held=candidate.template.moves_held,
            regressors=(regressors, kinds[regressors] == ANGLE),
        )


@dataclass(frozen=True)
class Nearest:
    """The result of the nearest-demonstration stage.

    Attributes
    ----------
    context_weight : float
    context : Context or None
        None without a context (``context_weight`` 0).
    names : list of str
        The demonstrations' names (ties of Eq. 12 go to the first by name).
    rank : ndarray of int, shape (D,)
        Each demonstration's rank by name.
    """

    context_weight: float
    context: Context | None
    names: list
    rank: np.ndarray

    def distances(self, a: DecisionArrays, query, entropy, matrices) -> np.ndarray:
        """The distances ``(N, D)`` of Eq. (12) for one candidate (:class:`DecisionArrays`
        ``a``) from ``N`` scenes' start features ``query`` ``(N, F)`` (entropies
        ``(N, F)``; their poses as matrices ``(N, E, 4, 4)`` for the context, of which
        only the candidate's columns are computed) to every demonstration's start;
        ``inf`` for a demonstration lacking the candidate's features or frames at its
        end (it cannot be mapped)."""
        cols = a.columns
        distances = demonstration_distances(
            a.start, query[:, cols], a.kinds, entropy[:, cols], a.spread
        )
        if a.context is not None:
            table, start, angle, widths = a.context
            diff = start - table.values_from_matrices(matrices)[:, None]
            diff[..., angle] = wrap_angle(diff[..., angle])
            squared = np.nansum(np.ascontiguousarray((diff / widths) ** 2), axis=-1)
            distances = np.sqrt(distances**2 + self.context_weight * squared)
        return np.where(a.unusable, np.inf, distances)

    def ranked(self, distances: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Every scene's demonstrations ``(N, D)`` nearest first (ties by name), and where
        their distance is finite."""
        rounded = np.round(distances, 12)
        ranked = np.lexsort((np.broadcast_to(self.rank, rounded.shape), rounded))
        return ranked, np.isfinite(np.take_along_axis(distances, ranked, axis=1))


@dataclass(frozen=True)
class NearestDemonstration:
    """Stage 6's settings (the option ``context_weight``).

    ``frames_in_context``: the candidate's own frames are context too (the oracle's: the
    fork relative to the plate, for a cup placed relative to both); else only the
    objects the candidate does not bind are.
    """

    context_weight: float
    frames_in_context: bool = False

    def fit(self, prepared: Prepared, features: Features, candidates: CandidateSet) -> Nearest:
        names = [d.name for d in prepared.demonstrations.demonstrations]
        rank = np.argsort(np.argsort(np.array(names, dtype=object)))
        context = None
        if self.context_weight > 0:
            context = self.context(prepared, features, candidates.theta_arrays())
        return Nearest(self.context_weight, context, names, rank)

    def context(self, prepared: Prepared, features: Features, theta: CandidateArrays) -> Context:
        """Context features: every other object's pose relative to each candidate frame."""
        demos, rules = prepared.demonstrations, prepared.roles.rules
        index = theta.index
        objects = [n for n, e in demos.entities.items() if e.kind == "object" and n not in rules]
        # the frames, by name; every candidate's frames as their positions (-1 beyond)
        framed = np.unique(theta.frames[theta.frames >= 0])
        frames = sorted(index.entity_names[f] for f in framed.tolist())
        frame_of = np.full(len(index.entity_names) + 1, -1)
        frame_of[[index.entity[f] for f in frames]] = np.arange(len(frames))
        candidate_frames = frame_of[theta.frames]  # (C, K); -1 indexes the last: -1
        # per candidate, the objects that are not its entities (the context)
        excluded = theta.bound() & ~theta.framed() if self.frames_in_context else theta.bound()
        others = ~excluded[:, [index.entity[o] for o in objects]]
        member = np.zeros((len(theta), len(frames)), dtype=int)
        rows, k = np.nonzero(candidate_frames >= 0)
        member[rows, candidate_frames[rows, k]] = 1
        used = (member.T @ others.astype(int)) > 0  # (frames, objects)
        frame, obj = np.nonzero(used)
        kind = np.array([index.function[k] for k in POSE_KINDS])
        ids = index.ids(
            kind,
            np.array([index.entity[o] for o in objects])[obj][:, None],
            np.array([index.entity[f] for f in frames])[frame][:, None],
        ).ravel()
        union_ids = index.in_order(ids)
        # column of (frame, object, kind) in the union; a candidate's columns in the order
        # frame, object, kind
        grid = np.full((len(frames), len(objects), len(POSE_KINDS)), -1, dtype=int)
        by_id = np.argsort(union_ids)
        position = by_id[np.searchsorted(union_ids[by_id], ids)]
        grid[frame, obj] = position.reshape(len(frame), len(POSE_KINDS))
        columns = grid[candidate_frames.clip(0)]  # (C, K, O, kinds)
        chosen = (candidate_frames >= 0)[:, :, None, None] & others[:, None, :, None]
        chosen = np.broadcast_to(chosen, columns.shape)
        counts = chosen.reshape(len(theta), -1).sum(axis=1)
        flat, ends = columns[chosen], np.cumsum(counts).tolist()
        table = FeatureTable.of_ids(index, union_ids, prepared.entity_names, {})
        return Context(
            table=table,
            columns=[flat[a:b] for a, b in zip([0, *ends[:-1]], ends, strict=True)],
            start=table.values(features.start_poses),
            widths=features.quantisation.widths(table.kind_array),
            kinds=table.kind_array,
        )
