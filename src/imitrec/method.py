"""The paper's method end to end: :class:`WhatToImitate` (``--method paper``).

``fit(D)`` does everything that depends on the demonstrations only: held-object
detection, candidate instantiation, the rating matrix (Eq. 9) and ``Theta``, the
start/end feature values and their bins (Eq. 5-6).  ``reproduce(scene)`` does what
depends on the new start state, vectorised over every feature of ``Theta``: the
conditional entropies (Eq. 6-7), likelihoods (Eq. 8), scores and choice (Eq. 10-11)
and the reproduction from the nearest demonstration (Eq. 12).
"""

from __future__ import annotations

import numpy as np

from .decision import CandidateScore, Decision, FeatureScore
from .errors import InputError
from .experts import ExpertContext, rating_matrix
from .features import FeatureTable
from .held import HeldDetection
from .histograms import (
    DEFAULT_BIN_ANGLE,
    DEFAULT_BIN_LENGTH,
    Quantisation,
    conditional_column,
    conditional_entropy,
    same_bin_matrix,
)
from .library import Library
from .poses import compose, pose_is_missing
from .reproduction import (
    demonstration_distances,
    frame_mappings,
    grasp_in_scene,
    map_goal,
    map_trajectory,
    nearest_demonstration,
    start_spread,
)
from .scene import DemonstrationSet, Scene, scene_poses
from .selection import DEFAULT_ALPHA, model_selection_score, ranking
from .templates import Candidate, instantiate


class WhatToImitate:
    """Infer what to imitate and reproduce it: the method of Abdo et al. (ICRA 2014).

    Parameters
    ----------
    alpha : float
        Weight of the reward for more features in Eq. (10).
    bin_length : float
        Bin width of length features (metres), Eq. (6).
    bin_angle : float
        Bin width of angle features (degrees), Eq. (6).
    library : Library, optional
        Templates and experts; the shipped defaults if omitted.
    held_detection : HeldDetection, optional
        Tolerances of the held-object test.

    Attributes
    ----------
    held_ : dict of str to str or None
        End effector -> the object it holds throughout the demonstrations.
    all_candidates_ : list of Candidate
        Every instantiated candidate (rows of the rating matrix).
    rating_matrix_ : ndarray of bool, shape (len(all_candidates_), len(experts))
        Eq. (9).
    candidates_ : list of Candidate
        ``Theta``: the recommended candidates.
    features_ : list of Feature
        Every feature dimension used by ``Theta`` (the columns below).
    start_values_, end_values_ : ndarray, shape (D, F)
        Eq. (5): the features at every demonstration's start and end.
    """

    name = "paper"

    def __init__(
        self,
        alpha: float = DEFAULT_ALPHA,
        bin_length: float = DEFAULT_BIN_LENGTH,
        bin_angle: float = DEFAULT_BIN_ANGLE,
        library: Library | None = None,
        held_detection: HeldDetection | None = None,
    ):
        self.alpha = alpha
        self.bin_length = bin_length
        self.bin_angle = bin_angle
        self.library = library
        self.held_detection = held_detection

    # ------------------------------------------------------------------ fit

    def fit(self, demonstrations: DemonstrationSet) -> WhatToImitate:
        """Learn ``Theta`` and everything about ``D`` that reproduction needs; returns self."""
        if not np.isfinite(self.alpha):
            raise ValueError(f"alpha must be a finite number, got {self.alpha}")
        demos = demonstrations
        if len(demos.demonstrations) < 2:
            raise InputError(demos.source, "demonstrations", "too few demonstrations (need 2)")
        library = self.library or Library.default()
        self.library_ = library
        self.quantisation_ = Quantisation(self.bin_length, self.bin_angle)
        self.demonstrations_ = demos
        self.entity_names_ = demos.entity_names
        self.entity_index_ = {n: i for i, n in enumerate(self.entity_names_)}
        self.held_ = (self.held_detection or HeldDetection()).detect(demos)

        end_effectors = [n for n, e in demos.entities.items() if e.kind == "end_effector"]
        objects = [n for n, e in demos.entities.items() if e.kind == "object"]
        candidates: list[Candidate] = []
        for template in library.templates:
            candidates += instantiate(template, end_effectors, objects, self.held_, demos.frame)
        self.all_candidates_ = candidates
        self.expert_names_ = [e.name for e in library.experts]
        context = ExpertContext(demos, self.held_)
        self.rating_matrix_ = rating_matrix(candidates, list(library.experts), context)
        recommended = self.rating_matrix_.any(axis=1)
        self.candidates_ = [c for c, r in zip(candidates, recommended, strict=True) if r]
        self.candidate_experts_ = [
            [self.expert_names_[e] for e in np.flatnonzero(row)]
            for row in self.rating_matrix_[recommended]
        ]
        if not self.candidates_:
            raise InputError(
                demos.source, "", "no expert recommends any template for these demonstrations"
            )
        self._fit_features()
        return self

    def _fit_features(self) -> None:
        demos = self.demonstrations_
        features = sorted({f for c in self.candidates_ for f in c.features})
        self.features_ = features
        self.feature_names_ = [f.name(demos.frame) for f in features]
        properties = {n: dict(e.properties) for n, e in demos.entities.items()}
        self.table_ = FeatureTable(features, self.entity_names_, properties)
        self.kinds_ = self.table_.kind_array
        self.start_poses_ = demos.stacked(0)
        self.end_poses_ = demos.stacked(-1)
        self.start_values_ = self.table_.values(self.start_poses_)
        self.end_values_ = self.table_.values(self.end_poses_)
        self.start_bins_ = self.quantisation_.bins(self.start_values_, self.kinds_)
        self.end_bins_ = self.quantisation_.bins(self.end_values_, self.kinds_)
        self.same_end_ = same_bin_matrix(self.end_bins_)
        self.spread_ = start_spread(
            self.start_values_, self.kinds_, self.quantisation_.widths(self.kinds_)
        )
        column = {f: i for i, f in enumerate(features)}
        self.candidate_columns_ = [np.array([column[f] for f in c.features]) for c in self.candidates_]
        width = max(len(c) for c in self.candidate_columns_)
        self.column_matrix_ = np.zeros((len(self.candidates_), width), dtype=int)
        self.column_mask_ = np.zeros((len(self.candidates_), width), dtype=bool)
        for c, cols in enumerate(self.candidate_columns_):
            self.column_matrix_[c, : len(cols)] = cols
            self.column_mask_[c, : len(cols)] = True
        self.dimensions_ = self.column_mask_.sum(axis=1)
        self.entity_mask_ = np.zeros((len(self.candidates_), len(self.entity_names_)), dtype=bool)
        for c, candidate in enumerate(self.candidates_):
            for name in candidate.entities:
                self.entity_mask_[c, self.entity_index_[name]] = True
        self.order_ = np.arange(len(self.candidates_))
        self.n_demonstrations_ = len(demos.demonstrations)
        self.demo_names_ = [d.name for d in demos.demonstrations]

    # ------------------------------------------------------------ reproduce

    def check_scene(self, scene: Scene) -> np.ndarray:
        """Validate ``scene`` against the demonstrations; its poses ``(E, 7)`` in fit order."""
        return scene_poses(self.demonstrations_, scene)

    def entropies(self, query_values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Conditional entropies ``H_i`` (Eq. 6-7) of every feature for a new start.

        Parameters
        ----------
        query_values : ndarray, shape (F,)

        Returns
        -------
        entropy : ndarray, shape (F,)
        fallback : ndarray of bool, shape (F,)
        """
        query_bins = self.quantisation_.bins(query_values, self.kinds_)
        members, fallback = conditional_column(self.start_bins_, self.end_bins_, query_bins)
        return conditional_entropy(members, self.same_end_), fallback

    def score(self, scene: Scene):
        """Entropies and scores of every candidate of ``Theta`` for a new scene.

        Returns
        -------
        dict with ``poses`` (E, 7), ``query`` (F,), ``entropy`` (F,), ``fallback`` (F,),
        ``log_likelihood`` (C,), ``beta`` (C,) -- NaN for candidates the scene cannot
        instantiate -- and ``ranking`` (C,), best first.
        """
        poses = self.check_scene(scene)
        present = ~pose_is_missing(poses)
        properties = {n: dict(e.properties) for n, e in scene.entities.items()}
        query = self.table_.values(poses, properties=properties or None)
        entropy, fallback = self.entropies(query)
        per_candidate = np.where(self.column_mask_, entropy[self.column_matrix_], 0.0)
        query_ok = np.where(self.column_mask_, ~np.isnan(query[self.column_matrix_]), True)
        valid = (
            (self.entity_mask_ <= present).all(axis=1)
            & query_ok.all(axis=1)
            & ~np.isnan(per_candidate).any(axis=1)
        )
        log_likelihood = np.where(valid, -per_candidate.sum(axis=1), np.nan)
        beta = model_selection_score(
            log_likelihood, self.dimensions_, self.n_demonstrations_, self.alpha
        )
        order = ranking(beta, self.dimensions_, self.order_)
        order = order[valid[order]]
        return {
            "poses": poses,
            "present": present,
            "query": query,
            "entropy": entropy,
            "fallback": fallback,
            "log_likelihood": log_likelihood,
            "beta": beta,
            "ranking": order,
        }

    def reproduce(self, scene: Scene) -> Decision:
        """The decision for a new start state (Eq. 8-12)."""
        scored = self.score(scene)
        order = scored["ranking"]
        if len(order) == 0:
            needed = sorted({e for c in self.candidates_ for e in c.entities} - set(scene.poses))
            needed = [n for n in needed if n != self.demonstrations_.frame]
            raise InputError(
                scene.source,
                ".".join(p for p in (scene.where, "poses") if p),
                "no candidate can explain this scene"
                + (f" (missing: {', '.join(needed)})" if needed else ""),
            )
        return self.reproduce_candidate(scene, scored, int(order[0]))

    def candidate_scores(self, scored) -> list[CandidateScore]:
        out = []
        for c in scored["ranking"]:
            candidate = self.candidates_[c]
            cols = self.candidate_columns_[c]
            out.append(
                CandidateScore(
                    template=candidate.template.name,
                    binding={k: v for k, v in candidate.binding.items() if k != "robot"},
                    score=float(scored["beta"][c]),
                    log_likelihood=float(scored["log_likelihood"][c]),
                    dimensions=int(self.dimensions_[c]),
                    features=[
                        FeatureScore(
                            self.feature_names_[i],
                            float(scored["entropy"][i]),
                            bool(scored["fallback"][i]),
                        )
                        for i in cols
                    ],
                    experts=self.candidate_experts_[c],
                )
            )
        return out

    def nearest(self, c: int, scored) -> tuple[int, np.ndarray]:
        """Eq. (12): index of the nearest demonstration for candidate ``c``, and all distances."""
        cols = self.candidate_columns_[c]
        distances = demonstration_distances(
            self.start_values_[:, cols],
            scored["query"][cols],
            self.kinds_[cols],
            scored["entropy"][cols],
            self.spread_[cols],
        )
        if not np.isfinite(distances).any():
            raise InputError(
                self.demonstrations_.source, "", "no demonstration has every feature of the choice"
            )
        return nearest_demonstration(distances, self.demo_names_), distances

    def frame_weights(self, c: int, scored) -> np.ndarray:
        """Each frame's confidence: the mean ``exp(-H_i)`` of the features expressed in it."""
        candidate = self.candidates_[c]
        cols = self.candidate_columns_[c]
        confidence = np.exp(-scored["entropy"][cols])
        weights = []
        for frame in candidate.frames:
            mine = [k for k, f in enumerate(candidate.features) if f.reference == frame]
            weights.append(confidence[mine].mean() if mine else 1.0)
        weights = np.asarray(weights, dtype=float)
        return weights if weights.sum() > 0 else np.ones_like(weights)

    def reproduce_candidate(self, scene: Scene, scored, c: int) -> Decision:
        """Reproduce candidate ``c`` (an index into ``candidates_``) in ``scene``."""
        candidate = self.candidates_[c]
        k, _ = self.nearest(c, scored)
        demo = self.demonstrations_.demonstrations[k]
        poses = scored["poses"]
        idx = self.entity_index_
        gripper_name = candidate.binding["gripper"]
        gripper = poses[idx[gripper_name]]
        if pose_is_missing(gripper):
            where = ".".join(p for p in (scene.where, "poses") if p)
            raise InputError(scene.source, where, f"no pose for the end effector {gripper_name!r}")
        held_name = self.held_.get(gripper_name)
        grasp = None
        if held_name is not None and not pose_is_missing(poses[idx[held_name]]):
            grasp = grasp_in_scene(gripper, poses[idx[held_name]])
        frames = [idx[f] for f in candidate.frames]
        mappings = frame_mappings(self.end_poses_[k, frames], poses[frames])
        weights = self.frame_weights(c, scored)
        demo_held = (
            self.end_poses_[k, idx[held_name]]
            if candidate.template.moves_held and grasp is not None
            else None
        )
        gripper_goal, held_goal = map_goal(
            mappings, weights, self.end_poses_[k, idx[gripper_name]], demo_held, grasp
        )
        times, track = map_trajectory(
            mappings, weights, demo.times, demo.poses[gripper_name], gripper, gripper_goal
        )
        goal = {gripper_name: gripper_goal}
        trajectory = {gripper_name: track}
        if held_goal is not None:
            goal[held_name] = held_goal
            trajectory[held_name] = compose(track, grasp)
        candidates = self.candidate_scores(scored)
        return Decision(
            method=self.name,
            template=candidate.template.name,
            binding={k_: v for k_, v in candidate.binding.items() if k_ != "robot"},
            score=float(scored["beta"][c]),
            demonstration=demo.name,
            goal=goal,
            times=times,
            trajectory=trajectory,
            candidates=candidates,
        )
