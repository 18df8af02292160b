"""Stage 5, selection: every candidate of ``Theta`` scored in new scenes, one chosen (Eq. 8-11).

A batch of scenes is laid out on the demonstrations' entities (NaN where a scene shows
none), its start features and their entropies computed at once, every candidate's
log-likelihood summed over its features (Eq. 8) and scored (Eq. 10); the choice is the
best candidate the scene can instantiate (Eq. 11) -- or, for the oracle, the true one
(:class:`ForcedSelection`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np

from ...errors import InputError, place
from ...poses import matrix_from_pose, pose_is_missing
from ...scene import Scene
from ..contact import by_contact, contact_distances
from ..decision import CandidateRows, CandidateScore
from ..selection import model_selection_score, ranking
from .candidates import CandidateSet, added_tilts
from .entropy import Entropies
from .feature_model import Features
from .preprocessing import Prepared


@dataclass(frozen=True)
class ScoredBatch:
    """The scores of ``M`` scenes: what :class:`Selection` makes of a batch.

    Attributes
    ----------
    poses : ndarray, shape (M, E, 7)
        The scenes' poses in fit order (round objects re-framed, rule entities resolved).
    matrices : ndarray, shape (M, E, 4, 4)
    present : ndarray of bool, shape (M, E)
    query : ndarray, shape (M, F)
        The start features (Eq. 5).
    entropy : ndarray, shape (M, F)
        Eq. (7).
    fallback : ndarray of bool, shape (M, F)
    log_likelihood : ndarray, shape (M, C)
        Eq. (8); NaN for candidates the scene cannot instantiate.
    beta : ndarray, shape (M, C)
        Eq. (10).
    ranking : ndarray of int, shape (M, C)
        Every candidate, best first (a single row's: only those it can instantiate).
    valid : ndarray of bool, shape (M, C) or None
        The candidates each scene can instantiate (None in a single row).
    resolved : list of dict
        Per scene, rule entity -> the object it took.
    """

    poses: np.ndarray
    matrices: np.ndarray
    present: np.ndarray
    query: np.ndarray
    entropy: np.ndarray
    fallback: np.ndarray
    log_likelihood: np.ndarray
    beta: np.ndarray
    ranking: np.ndarray
    valid: np.ndarray | None
    resolved: list

    def row(self, row: int) -> ScoredBatch:
        """Scene ``row`` alone, without its leading axis (``ranking``: the candidates it can
        instantiate, best first) -- what :meth:`WhatToImitate.score
        <imitrec.method.what_to_imitate.WhatToImitate.score>` returns."""
        order = self.ranking[row]
        if self.valid is not None:
            order = order[self.valid[row][order]]
        arrays = [getattr(self, name)[row] for name in ROW_FIELDS]
        return ScoredBatch(*arrays, ranking=order, valid=None, resolved=self.resolved[row])

    def as_batch(self) -> ScoredBatch:
        """A single row (:meth:`row`) as a batch of one (its ranking: valid candidates only)."""
        lead = {name: getattr(self, name)[None] for name in (*ROW_FIELDS, "ranking")}
        return replace(self, **lead, resolved=[self.resolved or {}])


#: The arrays of a :class:`ScoredBatch` with a row per scene, in its order (before ``ranking``).
ROW_FIELDS = (
    "poses",
    "matrices",
    "present",
    "query",
    "entropy",
    "fallback",
    "log_likelihood",
    "beta",
)


@dataclass(frozen=True)
class Ranks:
    """What ranking reads of ``Theta``, fitted once (:meth:`Selection.fit`).

    Attributes
    ----------
    rewarded : ndarray of int, shape (C,)
        ``L`` of Eq. (10): every candidate's features, less the tilts ``tilt`` added
        unless ``tilt_reward``.
    contact : ndarray, shape (C,) or None
        How far each candidate's frames are from its mover at the demonstrations' ends
        (:func:`~imitrec.method.contact.contact_distances`; ``contact_ties``), None
        without.
    """

    rewarded: np.ndarray
    contact: np.ndarray | None


@dataclass(frozen=True)
class Selection:
    """Stage 5's settings (the options ``alpha``, ``tilt_reward``, ``contact_ties``) and
    what it scores with."""

    alpha: float
    tilt_reward: bool = True
    contact_ties: bool = False

    #: Whether a scene whose held object is not in its gripper is refused before scoring.
    checks_grasps: ClassVar[bool] = True

    def fit(self, prepared: Prepared, features: Features, candidates: CandidateSet) -> Ranks:
        """The ranks of ``Theta`` (of ``candidates``)."""
        rewarded = features.layout.dimensions
        if not self.tilt_reward:  # L of Eq. (10) without the tilts with_tilt added
            rewarded = rewarded - added_tilts(candidates.theta_arrays()).sum(axis=1)
        if features.uninformative is not None:  # nor the features within a bin everywhere
            layout = features.layout
            counted = layout.column_mask & ~features.uninformative[layout.column_matrix]
            rewarded = np.minimum(rewarded, counted.sum(axis=1))
        contact = None
        if self.contact_ties:  # ties of Eq. (10) to the frames nearest where the mover ends
            contact = contact_distances(
                candidates.theta,
                prepared.held,
                prepared.entity_index,
                features.end_poses,
                prepared.demonstrations.frame,
            )
        return Ranks(rewarded, contact)

    def score(
        self,
        scenes: Sequence[Scene],
        prepared: Prepared,
        features: Features,
        entropies: Entropies,
        ranks: Ranks,
        check_grasps: bool = False,
    ) -> tuple[ScoredBatch | None, list]:
        """Score ``scenes``: the batch of those that could be scored (None: no scene), and
        per scene its row in the batch or the :class:`~imitrec.errors.InputError` why not
        (``check_grasps``: also check that every held object is in its gripper)."""
        rows: list = [None] * len(scenes)
        if check_grasps:
            for grasp in prepared.grasps:
                check_grasp(grasp, scenes, rows)
        own, resolved, properties = [], [], []
        for i, scene in enumerate(scenes):
            if rows[i] is not None:
                continue
            try:
                own.append(prepared.validated_poses(scene))
                resolved.append(prepared.resolve_rules(scene))
            except InputError as error:
                rows[i] = error
                continue
            rows[i] = len(own) - 1
            properties.append({n: dict(e.properties) for n, e in scene.entities.items()})
        kept = [i for i, r in enumerate(rows) if not isinstance(r, InputError)]
        if not kept:
            return None, rows
        poses = scene_layout(prepared, [scenes[i] for i in kept], own, resolved)
        present = ~pose_is_missing(poses)
        matrices = matrix_from_pose(poses)
        query = features.table.values_from_matrices(matrices)
        for row, declared in enumerate(properties):
            if declared:  # the scene's own declarations override the demonstrations'
                query[row] = features.table.values_from_matrices(matrices[row], declared)
        entropy, fallback = entropies.of(query)
        layout = features.layout
        # C order: a scene's sum over its features is then the same in any batch
        per_candidate = np.ascontiguousarray(
            np.where(layout.column_mask, entropy[:, layout.column_matrix], 0.0)
        )
        query_ok = np.where(layout.column_mask, ~np.isnan(query[:, layout.column_matrix]), True)
        valid = (
            (layout.entity_mask <= present[:, None, :]).all(axis=-1)
            & query_ok.all(axis=-1)
            & ~np.isnan(per_candidate).any(axis=-1)
        )
        for c, roles in layout.rule_candidates:  # two roles may not take one object
            for row in range(len(kept)):
                objects = [resolved[row].get(n, n) for n in roles]
                if len(set(objects)) < len(objects):
                    valid[row, c] = False
        log_likelihood = np.where(valid, -per_candidate.sum(axis=-1), np.nan)
        n_demonstrations = len(features.start_values)
        beta = model_selection_score(log_likelihood, ranks.rewarded, n_demonstrations, self.alpha)
        order = ranking(beta, ranks.rewarded, layout.order)
        if ranks.contact is not None:
            order = by_contact(
                order, log_likelihood, layout.dimensions, ranks.contact, n_demonstrations
            )
        scored = (poses, matrices, present, query, entropy, fallback, log_likelihood, beta, order)
        return ScoredBatch(*scored, valid, resolved), rows

    def choose(self, batch: ScoredBatch) -> tuple[np.ndarray, np.ndarray]:
        """Eq. (11): per scene the chosen candidate ``(M,)``, and whether the scene can
        instantiate it ``(M,)`` (else no candidate explains it)."""
        first = batch.ranking[:, 0]
        return first, np.take_along_axis(batch.valid, first[:, None], axis=1)[:, 0]

    def unexplained(self, scene: Scene, prepared: Prepared, theta: list) -> InputError:
        """The error for a scene no candidate of ``theta`` can explain, naming what it lacks."""
        needed = sorted({e for c in theta for e in c.entities} - set(scene.poses))
        frame = prepared.demonstrations.frame
        needed = [n for n in needed if n != frame and n not in prepared.roles.rules]
        return InputError(
            scene.source,
            place(scene.where, "poses"),
            "no candidate can explain this scene"
            + (f" (missing: {', '.join(needed)})" if needed else ""),
        )


@dataclass(frozen=True)
class ForcedSelection(Selection):
    """The oracle's selection: the true candidate ``candidate`` (an index into ``Theta``,
    of the template ``template``), whatever the scores.  It decides every scene the
    candidate explains, without checking the grasp first."""

    candidate: int = 0
    template: str = ""

    checks_grasps: ClassVar[bool] = False

    def choose(self, batch: ScoredBatch) -> tuple[np.ndarray, np.ndarray]:
        chosen = np.full(len(batch.beta), self.candidate)
        return chosen, batch.valid[:, self.candidate]

    def unexplained(self, scene: Scene, prepared: Prepared, theta: list) -> InputError:
        return InputError(
            scene.source,
            place(scene.where, "poses"),
            f"the oracle's candidate {self.template} cannot explain this scene",
        )


def scene_layout(prepared: Prepared, scenes: list, own: list, resolved: list) -> np.ndarray:
    """The scenes' poses ``(M, E, 7)`` in fit order: their own (``own``, validated), round
    objects re-framed, rule entities the objects they resolved to."""
    names, idx = prepared.entity_names, prepared.entity_index
    poses = np.stack(own)
    found = prepared.round
    if found.axes:
        starts = {g: poses[:, idx[g]] for g in set(found.gripper.values())}
        poses = found.frame_poses(poses, names, starts)
    for row, scene in enumerate(scenes):
        for name, obj in resolved[row].items():
            poses[row, idx[name]] = scene.poses[obj] if obj is not None else np.nan
    return poses


def check_grasp(grasp, scenes: Sequence[Scene], rows: list) -> None:
    """Put the error of ``grasp.check`` in ``rows`` for every scene without one yet."""
    shown = [
        i
        for i, scene in enumerate(scenes)
        if rows[i] is None and grasp.gripper in scene.poses and grasp.held in scene.poses
    ]
    if not shown:
        return
    stacked = np.array(
        [(scenes[i].poses[grasp.gripper], scenes[i].poses[grasp.held]) for i in shown],
        dtype=float,
    )
    matrices = matrix_from_pose(stacked)
    offsets = grasp.offsets(matrices[:, 0], matrices[:, 1]).tolist()
    for i, off in zip(shown, offsets, strict=True):
        rows[i] = grasp.error(scenes[i], off)


@dataclass(frozen=True)
class CandidateScoring:
    """A scene's candidate scores (the decision's ``candidates``), from what every
    candidate's :class:`~imitrec.method.decision.CandidateScore` holds in every scene.

    Attributes
    ----------
    names : list of str
        The feature names.
    parts : list of tuple
        Per candidate of ``Theta``: ``(template name, binding or None, dimensions,
        feature columns, experts)``; the binding is None where a rule binds a role (it
        depends on the scene).
    theta : list of Candidate
    roles : Roles
    """

    names: list
    parts: list
    theta: list
    roles: object

    @classmethod
    def of(cls, prepared: Prepared, features: Features, theta: list, experts: list):
        roles = prepared.roles
        dimensions = features.layout.dimensions.tolist()
        columns = features.layout.columns
        parts = [
            (
                candidate.template.name,
                None
                if roles.binds_by_rule(candidate)
                else roles.binding_in_scene(candidate, {})[0],
                dimensions[c],
                columns[c].tolist(),
                experts[c],
            )
            for c, candidate in enumerate(theta)
        ]
        return cls(features.names, parts, theta, roles)

    def scores(self, scored: ScoredBatch) -> list[CandidateScore]:
        """Every candidate one scene (a :meth:`ScoredBatch.row`) ranks, scored, best first."""
        return self.rows(scored).scores()

    def rows(self, scored: ScoredBatch) -> CandidateRows:
        """:meth:`scores` as the arrays they are listed from."""
        return CandidateRows(
            self.names,
            scored.entropy,
            scored.fallback,
            scored.beta,
            scored.log_likelihood,
            scored.ranking,
            self.parts,
            lambda c: self.roles.binding_in_scene(self.theta[c], scored.resolved or {}),
        )
