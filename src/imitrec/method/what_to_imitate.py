"""The paper's method end to end: :class:`WhatToImitate` (``--method paper``).

``fit(D)`` does everything that depends on the demonstrations only: held-object
detection, candidate instantiation, the rating matrix (Eq. 9) and ``Theta``, the
start/end feature values and their bins (Eq. 5-6).  ``reproduce(scene)`` does what
depends on the new start state, vectorised over every feature of ``Theta``: the
conditional entropies (Eq. 6-7), likelihoods (Eq. 8), scores and choice (Eq. 10-11)
and the reproduction from the nearest demonstration (Eq. 12).
"""

from __future__ import annotations

import warnings

import numpy as np

from ..errors import InputError, place
from ..estimator import Estimator
from ..poses import (
    invert_matrix,
    matrix_from_pose,
    pose_from_matrix,
    pose_is_missing,
    rotation_angle,
    weighted_mean_matrix,
    wrap_angle,
)
from ..scene import DemonstrationSet, Scene, scene_poses
from .decision import CandidateScore, Decision, FeatureScore, LazyCandidates, LazyTrajectory
from .denoising import denoise
from .experts import ExpertContext, rating_matrix
from .features import ANGLE, CATEGORY, LENGTH, Feature, FeatureTable
from .held import HeldDetection, demonstrated_grasps
from .held import grasp_prior as estimate_grasp_prior
from .histograms import (
    DEFAULT_BIN_ANGLE,
    DEFAULT_BIN_LENGTH,
    Quantisation,
    conditional_column,
    conditional_entropy,
    same_bin_matrix,
    smoothed_weights,
    unseen_as_outcomes,
    weighted_entropy,
)
from .library import Library
from .property_roles import held_rule, learn_rules, resolve, with_rule_entities
from .regression import regress_goal
from .reproduction import (
    demonstration_distances,
    frame_mappings_matrix,
    grasp_in_scene,
    map_goal_matrix,
    map_trajectory_matrix,
    nearest_demonstration,
    seen_samples,
    start_spread,
)
from .round_objects import RoundObjects, round_objects, scene_unoriented_problem, without_headings
from .selection import DEFAULT_ALPHA, model_selection_score, ranking
from .templates import Candidate, in_grasped_frames, instantiate, with_tilt

POSE_KINDS = ("x", "y", "z", "yaw")

#: Neighbours' goal rotations are averaged only within this angle (radians) of the
#: nearest demonstration's: half a quarter turn, the smallest symmetry of the usual
#: objects (a square block; a fork or a box turn by half a turn).  A symmetric object
#: grasped in two of its equivalent ways gives goals a symmetry apart, whose mean
#: rotation lies between them and matches neither (a fork taken across its handle).
ROTATION_AGREEMENT = np.pi / 4


class WhatToImitate(Estimator):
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
    smoothing : float
        Improvement, 0 in the paper: pseudo-count of the marginal end distribution
        mixed into every column of Eq. (6) (:func:`~imitrec.method.histograms.smoothed_weights`).
    bin_scale : float, optional
        Improvement, None (or 0) in the paper: length bins of ``bin_scale`` times the
        median spread of the (varying) length features' start and end values,
        instead of ``bin_length`` -- bins in the data's own units.
    context_weight : float
        Improvement, 0 in the paper: weight of the *context* in the distance of
        Eq. (12) -- every other object's start pose relative to the candidate's
        frames, in bins -- so that the demonstration chosen was made in the same
        arrangement (the fork on the same side).
    neighbours : int or None
        Improvement, 1 in the paper: the goal is the mean of the goals mapped from
        up to this many nearest demonstrations (None: every one) -- those whose goal
        lands within two length bins of the nearest one's (so the two sides of a
        two-sided goal are never averaged).
    denoise : bool
        Improvement, off in the paper: static objects' poses averaged over each
        demonstration and held objects re-attached to the gripper with their mean
        grasp (:mod:`imitrec.method.denoising`).
    drop_unobserved_yaw : bool
        Improvement, off in the paper: an entity whose orientation is the same at
        every sample of every demonstration (a tracked point, such as a drawn
        cursor) has no measured yaw; its ``yaw`` features are dropped instead of
        mirroring the reference frame's rotation.
    grasp_prior : bool
        Improvement, off in the paper: the held object's grasp in the new scene is
        one noisy observation; it is fused with the grasps of the demonstrations,
        each weighted by its precision (:class:`~imitrec.method.held.GraspPrior`).
    round_objects : bool
        Improvement, off in the paper: objects whose heading the demonstrations show
        to mean nothing (a bowl: the relation turns one for one with its yaw) are
        found (:func:`~imitrec.method.round_objects.detect_round`); their frames take
        their position with the robot's axes (or the gripper's heading) and their yaw
        is no feature.  Objects *declared* round (property ``round: true``) and
        entities given without orientation are treated so by every method.
    tilt : bool
        Improvement, off in the paper (whose features are x, y, z, yaw): every
        candidate also sees the ``roll`` and ``pitch`` of each pose whose ``yaw`` it
        sees (:func:`~imitrec.method.templates.with_tilt`), so that pouring, a tilted
        placing and an upright carry are told apart.
    regression : bool
        Improvement, off in the paper: the goal position is regressed on the
        candidate's start features over the agreeing demonstrations, the ridge
        penalty chosen by their leave-one-out error (:mod:`imitrec.method.regression`; the
        mean when no dependence predicts clearly better).  It needs three agreeing
        demonstrations, so ``neighbours`` None or at least 3; with fewer it does
        nothing.
    trajectory_smoothing : float
        Improvement, 0 in the paper: the reproduced trajectory replays the nearest
        demonstration's jitter; it is filtered with a Gaussian of this many seconds,
        its start and its goal kept exactly (:func:`~imitrec.method.reproduction.smooth_track`).
        The goal, and so every success rate, does not depend on it.
    fair_support : bool
        Improvement, off in the paper: every feature's entropy rests on all ``D``
        demonstrations -- one where the feature was not seen counts as an end of its
        own (:func:`~imitrec.method.histograms.unseen_as_outcomes`) -- so that a
        relation to an object missing from some demonstrations cannot look certain by
        its small support alone (an entropy from 2 demonstrations is at most ln 2).
    property_roles : bool
        Improvement, off in the paper: roles may also be bound by a rule over the
        declared properties ("the object whose color is red") learnt from the
        demonstrations -- one that picks exactly one present object in each of them
        (:mod:`imitrec.method.property_roles`) -- competing with the bindings by
        name in model selection; the held role too when the gripper holds a
        different object from one demonstration to the next.  In a new scene a rule
        takes the one object it picks, declared by the demonstrations or by the
        scene itself.
    grasped_frame : bool
        Improvement, off in the paper: an action that ends with the gripper closing on
        an object (a reaching step of a whole task, whose grasped object the task
        layer knows from the next step: :attr:`~imitrec.scene.DemonstrationSet.grasped`)
        is reproduced in that object's frame alone -- ``Theta`` keeps only the
        gripper's candidates whose every frame is the grasped object
        (:func:`~imitrec.method.templates.in_grasped_frames`).  Nothing changes for
        demonstrations without a grasp at their end.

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
        smoothing: float = 0.0,
        bin_scale: float | None = None,
        context_weight: float = 0.0,
        neighbours: int | None = 1,
        denoise: bool = False,
        drop_unobserved_yaw: bool = False,
        grasp_prior: bool = False,
        regression: bool = False,
        trajectory_smoothing: float = 0.0,
        round_objects: bool = False,
        tilt: bool = False,
        fair_support: bool = False,
        property_roles: bool = False,
        grasped_frame: bool = False,
    ):
        self.alpha = alpha
        self.bin_length = bin_length
        self.bin_angle = bin_angle
        self.library = library
        self.held_detection = held_detection
        self.smoothing = smoothing
        self.bin_scale = bin_scale
        self.context_weight = context_weight
        self.neighbours = neighbours
        self.denoise = denoise
        self.drop_unobserved_yaw = drop_unobserved_yaw
        self.grasp_prior = grasp_prior
        self.regression = regression
        self.trajectory_smoothing = trajectory_smoothing
        self.round_objects = round_objects
        self.tilt = tilt
        self.fair_support = fair_support
        self.property_roles = property_roles
        self.grasped_frame = grasped_frame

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
        self.demonstrations_ = demos
        self.entity_names_ = demos.entity_names
        self.entity_index_ = {n: i for i, n in enumerate(self.entity_names_)}
        detection = self.held_detection or HeldDetection()
        self.held_ = detection.detect(demos)
        self.declared_entities_ = dict(demos.entities)
        self.rules_, self.rule_objects_, self.held_objects_ = {}, {}, set()
        self.aliases_ = {}
        if self.property_roles:
            demos = self._bind_by_properties(demos, detection)
            self.demonstrations_ = demos
            self.entity_names_ = demos.entity_names
            self.entity_index_ = {n: i for i, n in enumerate(self.entity_names_)}
        self.grasps_ = (
            [] if demos.has_openings else demonstrated_grasps(demos, self.held_, detection)
        )
        self.grasp_priors_ = {}
        if self.grasp_prior:
            for gripper, obj in self.held_.items():
                if obj is not None:
                    self.grasp_priors_[gripper] = estimate_grasp_prior(demos, gripper, obj)
        if self.denoise:
            demos = denoise(demos, self.held_, detection)
        self.round_: RoundObjects = round_objects(demos, self.held_, detect=self.round_objects)
        demos = self.round_.demonstrations(demos)
        self.demonstrations_ = demos

        end_effectors = [n for n, e in demos.entities.items() if e.kind == "end_effector"]
        objects = [n for n, e in demos.entities.items() if e.kind == "object"]
        candidates: list[Candidate] = []
        for template in library.templates:
            candidates += instantiate(template, end_effectors, objects, self.held_, demos.frame)
        if self.rules_:
            candidates = [c for c in candidates if self._distinct_objects(c)]
        if self.drop_unobserved_yaw:
            candidates = without_unobserved_yaw(candidates, demos)
        if self.tilt:
            candidates = with_tilt(candidates)
        candidates = without_headings(candidates, self.round_)
        if self.grasped_frame and demonstrations.grasped:
            candidates = in_grasped_frames(candidates, demonstrations.grasped)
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

    def _bind_by_properties(self, demos: DemonstrationSet, detection) -> DemonstrationSet:
        """``demos`` with a rule entity for every rule learnt (``property_roles``)."""
        rules = []
        for gripper, entity in demos.entities.items():
            if entity.kind != "end_effector":
                continue
            each = detection.held_in_each(demos, gripper)
            others = {h for g, h in self.held_.items() if g != gripper and h is not None}
            rule = held_rule(demos, each, others)
            if rule is not None and all(rule.name != r.name for r, _ in rules):
                rules.append((rule, each))
                self.held_[gripper] = rule.name
                self.held_objects_ |= set(each)
            elif self.held_[gripper] is not None:
                self.held_objects_.add(self.held_[gripper])
        for rule, chosen in learn_rules(demos, self.held_objects_, {r.name for r, _ in rules}):
            if len(set(chosen)) > 1:
                rules.append((rule, chosen))
            else:  # the same object every time: the rule describes it, standing in when absent
                self.aliases_.setdefault(chosen[0], rule)
        self.rules_ = {rule.name: rule for rule, _ in rules}
        self.rule_objects_ = {rule.name: chosen for rule, chosen in rules}
        return with_rule_entities(demos, rules)

    def _distinct_objects(self, candidate: Candidate) -> bool:
        """A candidate's roles take distinct objects in every demonstration, and a free
        role never an object held in some demonstration."""
        n = len(self.demonstrations_.demonstrations)
        taken = []
        for role, name in candidate.binding.items():
            if role in ("gripper", "robot"):
                continue
            if role != "held" and name in self.held_objects_:
                return False
            taken.append(self.rule_objects_.get(name, [name] * n))
        return all(len({t[d] for t in taken}) == len(taken) for d in range(n))

    def resolve_rules(self, scene: Scene) -> dict[str, str | None]:
        """Rule entity -> the object of ``scene`` it takes (None: it picks none or several).

        Held rules first; the free roles' rules never take a held object.  An object
        the demonstrations always used that is absent from ``scene`` is looked for by
        its alias, the simplest rule that picked it in every demonstration.
        """
        if not self.rules_ and not self.aliases_:
            return {}
        entities = self.declared_entities_ | dict(scene.entities)
        held_rules = {h for h in self.held_.values() if h in self.rules_}
        out: dict[str, str | None] = {}
        for name in held_rules:
            out[name] = resolve(self.rules_[name], scene.poses, entities)
        taken = {h for h in self.held_.values() if h is not None and h not in self.rules_}
        taken |= {v for v in out.values() if v is not None}
        for name, rule in self.rules_.items():
            if name not in out:
                out[name] = resolve(rule, scene.poses, entities, taken)
        for name, rule in self.aliases_.items():
            if name not in scene.poses:
                found = resolve(rule, scene.poses, entities, taken)
                if found is not None:
                    out[name] = found
        return out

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
        self.end_matrices_ = matrix_from_pose(self.end_poses_)
        self.tracks_ = {  # end effector -> its track in every demonstration, as matrices
            name: [matrix_from_pose(d.poses[name]) for d in demos.demonstrations]
            for name, e in demos.entities.items()
            if e.kind == "end_effector"
        }
        self.start_values_ = self.table_.values(self.start_poses_)
        self.end_values_ = self.table_.values(self.end_poses_)
        self.bin_length_ = self.bin_length
        if self.bin_scale:  # None or 0: the fixed bins of the paper
            length = self.kinds_ == LENGTH
            # a rule entity repeats the objects it picks: their spread is counted once
            length &= np.array(
                [f.entity not in self.rules_ and f.reference not in self.rules_ for f in features],
                dtype=bool,
            )
            with warnings.catch_warnings():  # a feature no demonstration saw has no spread
                warnings.simplefilter("ignore", RuntimeWarning)
                pooled = np.concatenate([self.start_values_, self.end_values_])[:, length]
                spread = np.nanstd(pooled, axis=0)
            # features that never vary (a table height) say nothing about the scale
            spread = spread[np.isfinite(spread) & (spread > 1e-9 * np.nanmax(spread, initial=0))]
            scale = float(np.median(spread)) if len(spread) else np.nan
            if np.isfinite(scale) and scale > 0:
                self.bin_length_ = self.bin_scale * scale
        self.quantisation_ = Quantisation(self.bin_length_, self.bin_angle)
        self.valid_ = ~np.isnan(self.start_values_) & ~np.isnan(self.end_values_)
        self.start_bins_ = self.quantisation_.bins(self.start_values_, self.kinds_)
        self.end_bins_ = self.quantisation_.bins(self.end_values_, self.kinds_)
        self.same_end_ = same_bin_matrix(self.end_bins_)
        self.support_, self.same_support_ = self.valid_, self.same_end_
        if self.fair_support:
            self.support_, self.same_support_ = unseen_as_outcomes(self.valid_, self.same_end_)
        self.spread_ = start_spread(
            self.start_values_, self.kinds_, self.quantisation_.widths(self.kinds_)
        )
        column = {f: i for i, f in enumerate(features)}
        self.candidate_columns_ = [
            np.array([column[f] for f in c.features]) for c in self.candidates_
        ]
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
        self.rule_candidates_ = [  # candidates with a rule entity and another object role
            (c, [n for r, n in candidate.binding.items() if r not in ("gripper", "robot")])
            for c, candidate in enumerate(self.candidates_)
            if any(n in self.rules_ or n in self.aliases_ for n in candidate.binding.values())
        ]
        self.n_demonstrations_ = len(demos.demonstrations)
        self.demo_names_ = [d.name for d in demos.demonstrations]
        if self.context_weight > 0:
            self._fit_context()

    def _context_exclusions(self, candidate: Candidate) -> list[str]:
        """The entities left out of ``candidate``'s context: its own (the context is
        the arrangement of the *other* objects)."""
        return list(candidate.entities)

    def _fit_context(self) -> None:
        """Context features: every other object's pose relative to each candidate frame."""
        demos = self.demonstrations_
        objects = [
            n for n, e in demos.entities.items() if e.kind == "object" and n not in self.rules_
        ]
        object_index = {o: i for i, o in enumerate(objects)}
        frames = sorted({f for c in self.candidates_ for f in c.frames})
        frame_index = {f: i for i, f in enumerate(frames)}
        # per candidate: its frames, and the objects that are not its entities
        candidate_frames = [[frame_index[f] for f in c.frames] for c in self.candidates_]
        others = np.ones((len(self.candidates_), len(objects)), dtype=bool)
        for c, candidate in enumerate(self.candidates_):
            mine = self._context_exclusions(candidate)
            others[c, [object_index[n] for n in mine if n in object_index]] = False
        used = np.zeros((len(frames), len(objects)), dtype=bool)
        for c, mine in enumerate(candidate_frames):
            used[mine] |= others[c]
        union = sorted(
            Feature(kind, objects[o], frames[f])
            for f, o in np.argwhere(used)
            for kind in POSE_KINDS
        )
        # column of (frame, object, kind) in the union; a candidate's columns in the order
        # frame, object, kind
        grid = np.full((len(frames), len(objects), len(POSE_KINDS)), -1, dtype=int)
        for i, f in enumerate(union):
            grid[frame_index[f.reference], object_index[f.entity], POSE_KINDS.index(f.function)] = i
        self.context_features_ = union
        self.context_columns_ = [
            grid[mine][:, others[c]].ravel() for c, mine in enumerate(candidate_frames)
        ]
        self.context_table_ = FeatureTable(union, self.entity_names_, {})
        self.context_start_ = self.context_table_.values(self.start_poses_)
        self.context_widths_ = self.quantisation_.widths(self.context_table_.kind_array)
        self.context_kinds_ = self.context_table_.kind_array

    # ------------------------------------------------------------ reproduce

    def check_scene(self, scene: Scene) -> np.ndarray:
        """Validate ``scene`` against the demonstrations; its poses ``(E, 7)`` in fit order.

        Round objects take the axes of their frames (:mod:`~imitrec.method.round_objects`).
        """
        poses = scene_poses(self.demonstrations_, scene)
        if scene.unoriented:
            name = scene_unoriented_problem(scene, self.round_, self.demonstrations_)
            if name is not None:
                where = place(scene.where, "poses", name)
                raise InputError(
                    scene.source,
                    where,
                    f"no orientation, but the demonstrations give {name!r} one that matters"
                    " (give it one, or declare it round)",
                )
        return self.round_.scene(poses, self.entity_names_)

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
        if self.fair_support:  # the fallback is the end distribution over every demonstration
            members = np.where(fallback[..., None, :], self.support_, members)
        if self.smoothing > 0 or self.fair_support:
            weights = smoothed_weights(members, self.support_, self.smoothing)
            entropy = np.where(
                self.valid_.any(axis=0), weighted_entropy(weights, self.same_support_), np.nan
            )
            return entropy, fallback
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
        resolved = self.resolve_rules(scene)
        for name, obj in resolved.items():
            poses[self.entity_index_[name]] = scene.poses[obj] if obj is not None else np.nan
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
        for c, names in self.rule_candidates_:  # two roles may not take one object
            objects = [resolved.get(n, n) for n in names]
            if len(set(objects)) < len(objects):
                valid[c] = False
        log_likelihood = np.where(valid, -per_candidate.sum(axis=1), np.nan)
        beta = model_selection_score(
            log_likelihood, self.dimensions_, self.n_demonstrations_, self.alpha
        )
        order = ranking(beta, self.dimensions_, self.order_)
        order = order[valid[order]]
        if self.context_weight > 0:
            context = self.context_table_.values(poses)
        else:
            context = None
        return {
            "context": context,
            "poses": poses,
            "present": present,
            "query": query,
            "entropy": entropy,
            "fallback": fallback,
            "log_likelihood": log_likelihood,
            "beta": beta,
            "ranking": order,
            "resolved": resolved,
        }

    def reproduce(self, scene: Scene) -> Decision:
        """The decision for a new start state (Eq. 8-12).

        Raises :class:`~imitrec.errors.InputError` for a scene that cannot be right: among
        others, for demonstrations of a single motion (no openings), a held object that
        is not in the gripper (:meth:`~imitrec.method.held.DemonstratedGrasp.check`).
        """
        for grasp in self.grasps_:
            grasp.check(scene)
        scored = self.score(scene)
        order = scored["ranking"]
        if len(order) == 0:
            needed = sorted({e for c in self.candidates_ for e in c.entities} - set(scene.poses))
            needed = [n for n in needed if n != self.demonstrations_.frame and n not in self.rules_]
            raise InputError(
                scene.source,
                place(scene.where, "poses"),
                "no candidate can explain this scene"
                + (f" (missing: {', '.join(needed)})" if needed else ""),
            )
        return self.reproduce_candidate(scene, scored, int(order[0]))

    def candidate_scores(self, scored) -> list[CandidateScore]:
        # one FeatureScore per feature, shared by every candidate that has the feature
        features = [
            FeatureScore(name, entropy, fallback)
            for name, entropy, fallback in zip(
                self.feature_names_,
                scored["entropy"].tolist(),
                scored["fallback"].tolist(),
                strict=True,
            )
        ]
        beta, log_likelihood = scored["beta"].tolist(), scored["log_likelihood"].tolist()
        dimensions = self.dimensions_.tolist()
        out = []
        for c in scored["ranking"].tolist():
            candidate = self.candidates_[c]
            binding, rules = self.binding_in_scene(candidate, scored)
            out.append(
                CandidateScore(
                    template=candidate.template.name,
                    binding=binding,
                    rules=rules,
                    score=beta[c],
                    log_likelihood=log_likelihood[c],
                    dimensions=dimensions[c],
                    features=[features[i] for i in self.candidate_columns_[c].tolist()],
                    experts=self.candidate_experts_[c],
                )
            )
        return out

    def binding_in_scene(self, candidate: Candidate, scored) -> tuple[dict, dict]:
        """The candidate's roles -> the scene's objects, and the roles bound by rule -> rule."""
        resolved = scored.get("resolved") or {}
        binding, rules = {}, {}
        for role, name in candidate.binding.items():
            if role == "robot":
                continue
            if name in self.rules_:
                rules[role] = name
                name = resolved.get(name) or name
            elif name in self.aliases_ and resolved.get(name) is not None:
                rules[role] = self.aliases_[name].name
                name = resolved[name]
            binding[role] = name
        return binding, rules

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
        if self.context_weight > 0 and len(self.context_columns_[c]):
            ctx = self.context_columns_[c]
            diff = self.context_start_[:, ctx] - scored["context"][ctx]
            angle = self.context_kinds_[ctx] == ANGLE
            diff[:, angle] = wrap_angle(diff[:, angle])
            squared = np.nansum((diff / self.context_widths_[ctx]) ** 2, axis=1)
            distances = np.sqrt(distances**2 + self.context_weight * squared)
        # a demonstration lacking the choice's features or frames at its end cannot be mapped
        candidate = self.candidates_[c]
        needed = [self.entity_index_[n] for n in candidate.entities if n in self.entity_index_]
        unusable = np.isnan(self.end_values_[:, cols]).any(axis=1) | pose_is_missing(
            self.end_poses_[:, needed]
        ).any(axis=1)
        distances = np.where(unusable, np.inf, distances)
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

    def neighbour_goal(self, c, scored, goals_from, distances, gripper_goal, held_goal, grasp):
        """The goal from up to ``neighbours`` nearest demonstrations (``robust``).

        Demonstrations are taken in order of ``distances`` (ties by name); one counts
        only if its goal lands within two length bins of the nearest one's, so that
        the two sides of a two-sided goal are never averaged.  Their rotations are
        averaged only over those within :data:`ROTATION_AGREEMENT` of the nearest
        one's, so that two grasps a symmetry apart are never averaged either.  With ``grasp`` (the
        template moves the held object) the held object's goals are combined and the
        gripper follows; otherwise the gripper's.  They are averaged, or with
        ``regression`` their positions are regressed on candidate ``c``'s start
        features (:func:`~imitrec.method.regression.regress_goal`).  ``goals_from(js)``
        maps the demonstrations ``js`` ``(n,)`` into the scene: ``(mappings,
        (gripper (n, 4, 4), held (n, 4, 4) or None))``.  Matrices ``(4, 4)`` in and
        out, then the indices of the demonstrations combined and the regression's
        penalty (``lambda / N``; ``inf``: their mean; None: not regressed).
        """
        moved = 1 if grasp is not None else 0
        anchor = (held_goal if grasp is not None else gripper_goal)[:3, 3]
        finite = np.flatnonzero(np.isfinite(distances))
        rounded = np.round(distances, 12).tolist()
        ranked = np.array(sorted(finite.tolist(), key=lambda j: (rounded[j], self.demo_names_[j])))
        goals = goals_from(ranked)[1][moved]
        agree = np.linalg.norm(goals[:, :3, 3] - anchor, axis=1) <= 2 * self.bin_length_
        members, agreeing = ranked[agree][: self.neighbours], goals[agree][: self.neighbours]
        mean = weighted_mean_matrix(agreeing, np.ones(len(agreeing)))
        anchor_rotation = (held_goal if grasp is not None else gripper_goal)[:3, :3]
        same_turn = rotation_angle(anchor_rotation, agreeing) <= ROTATION_AGREEMENT
        if not same_turn.all():  # the rotation from the goals in the nearest one's turn only
            turned = agreeing[same_turn] if same_turn.any() else anchor_rotation[None]
            mean[:3, :3] = weighted_mean_matrix(turned, np.ones(len(turned)))[:3, :3]
        penalty = None
        if self.regression and len(members) >= 3:
            cols = self.candidate_columns_[c]
            cols = cols[self.kinds_[cols] != CATEGORY]
            mean[:3, 3], penalty = regress_goal(
                self.start_values_[members][:, cols],
                agreeing[:, :3, 3],
                scored["query"][cols],
                angle=self.kinds_[cols] == ANGLE,
            )
        if grasp is not None:
            return mean @ invert_matrix(grasp), mean, members, penalty
        return mean, held_goal, members, penalty

    def reproduce_candidate(self, scene: Scene, scored, c: int) -> Decision:
        """Reproduce candidate ``c`` (an index into ``candidates_``) in ``scene``."""
        candidate = self.candidates_[c]
        k, distances = self.nearest(c, scored)
        demo = self.demonstrations_.demonstrations[k]
        poses = scored["poses"]
        idx = self.entity_index_
        gripper_name = candidate.binding["gripper"]
        gripper = poses[idx[gripper_name]]
        if pose_is_missing(gripper):
            where = place(scene.where, "poses")
            raise InputError(scene.source, where, f"no pose for the end effector {gripper_name!r}")
        held_name = self.held_.get(gripper_name)
        grasp = None
        if held_name is not None and not pose_is_missing(poses[idx[held_name]]):
            grasp = grasp_in_scene(gripper, poses[idx[held_name]])
            prior = self.grasp_priors_.get(gripper_name)
            if prior is not None:
                grasp = prior.fuse(grasp)
        frames = [idx[f] for f in candidate.frames]
        weights = self.frame_weights(c, scored)
        uses_held = candidate.template.moves_held and grasp is not None
        # the algebra below is on matrices (..., 4, 4); poses come back at the end
        scene_matrices = matrix_from_pose(poses)
        grasp = None if grasp is None else matrix_from_pose(grasp)
        ends = self.end_matrices_

        def goals_from(js):  # (n,) demonstrations -> mappings (K, n, 4, 4) and their goals
            mapping = np.moveaxis(
                frame_mappings_matrix(ends[js][:, frames], scene_matrices[frames]), 1, 0
            )
            held_end = ends[js, idx[held_name]] if uses_held else None
            goals = map_goal_matrix(mapping, weights, ends[js, idx[gripper_name]], held_end, grasp)
            return mapping, goals

        mappings, (gripper_goal, held_goal) = goals_from(np.array([k]))
        mappings, gripper_goal = mappings[:, 0], gripper_goal[0]
        held_goal = None if held_goal is None else held_goal[0]
        sources, penalty = [k], None
        if self.neighbours is None or self.neighbours > 1:
            moved_grasp = grasp if uses_held else None
            gripper_goal, held_goal, sources, penalty = self.neighbour_goal(
                c, scored, goals_from, distances, gripper_goal, held_goal, moved_grasp
            )
            if not uses_held and held_goal is not None:
                held_goal = gripper_goal @ grasp
        goal = {gripper_name: pose_from_matrix(gripper_goal)}
        held_object = (scored.get("resolved") or {}).get(held_name) or held_name
        if held_goal is not None:
            goal[held_object] = pose_from_matrix(held_goal)
        demo_track = self.tracks_[gripper_name][k]
        times = demo.times[seen_samples(demo_track)]

        def trajectory():  # built when it is read (the evaluation only judges goals)
            current = scene_matrices[idx[gripper_name]]
            _, track = map_trajectory_matrix(
                mappings,
                weights,
                demo.times,
                demo_track,
                current,
                gripper_goal,
                float(self.trajectory_smoothing or 0.0),
            )
            out = {gripper_name: pose_from_matrix(track)}
            if held_goal is not None:
                out[held_object] = pose_from_matrix(track @ grasp)
            return out

        candidates = LazyCandidates(lambda: self.candidate_scores(scored))
        binding, rules = self.binding_in_scene(candidate, scored)
        return Decision(
            method=self.name,
            template=candidate.template.name,
            binding=binding,
            rules=rules,
            score=float(scored["beta"][c]),
            demonstration=demo.name,
            goal=goal,
            times=times - times[0],
            trajectory=LazyTrajectory(trajectory),
            candidates=candidates,
            goal_sources=[self.demo_names_[j] for j in sources],
            goal_penalty=None if penalty is None else float(penalty),
        )


def without_unobserved_yaw(candidates: list[Candidate], demos: DemonstrationSet) -> list[Candidate]:
    """The candidates without yaw features of entities whose orientation never changes."""
    frozen = set()
    for name in demos.entities:
        quats = [d.poses[name][:, 3:] for d in demos.demonstrations if name in d.poses]
        quats = np.concatenate(quats) if quats else np.empty((0, 4))
        quats = quats[~np.isnan(quats).any(axis=1)]
        if len(quats) > 1 and np.ptp(quats, axis=0).max() < 1e-12:
            frozen.add(name)
    if not frozen:
        return candidates
    out = []
    for candidate in candidates:
        kept = tuple(
            f for f in candidate.features if not (f.function == "yaw" and f.entity in frozen)
        )
        if kept:
            out.append(Candidate(candidate.template, candidate.binding, kept, candidate.frames))
    return out
