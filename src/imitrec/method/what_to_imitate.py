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
from collections.abc import Sequence
from dataclasses import dataclass
from functools import partial

import numpy as np

from ..errors import InputError, place
from ..estimator import Estimator
from ..poses import (
    continuous_quaternions,
    invert_matrix,
    matrix_from_pose,
    pose_from_matrix,
    pose_is_missing,
    rotation_angle,
    weighted_mean_matrix,
    wrap_angle,
)
from ..scene import DemonstrationSet, Scene, scene_poses
from .contact import by_contact, contact_distances
from .decision import CandidateScore, Decision, FeatureScore, LazyCandidates, LazyTrajectory
from .denoising import denoise
from .experts import ExpertContext, rating_matrix
from .features import ANGLE, CATEGORY, LENGTH, FeatureTable
from .held import HeldDetection, demonstrated_grasps
from .held import grasp_prior as estimate_grasp_prior
from .histograms import (
    DEFAULT_BIN_ANGLE,
    DEFAULT_BIN_LENGTH,
    Quantisation,
    conditional_column,
    conditional_entropy,
    end_bin_labels,
    smoothed_weights,
    unseen_as_outcomes,
    weighted_entropy,
)
from .library import Library
from .property_roles import held_rule, learn_rules, resolve, with_rule_entities
from .regression import regress_goals
from .reproduction import (
    demonstration_distances,
    frame_mappings_matrix,
    map_goal_matrix,
    map_trajectories_matrix,
    nearest_demonstration,
    seen_samples,
    start_spread,
)
from .round_objects import RoundObjects, round_objects, scene_unoriented_problem, without_headings
from .selection import DEFAULT_ALPHA, model_selection_score, ranking
from .templates import (
    Candidate,
    CandidateArrays,
    added_tilts,
    in_grasped_frames,
    instantiate_all,
    with_tilt,
)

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
    tilt_reward : bool
        True (every feature counts in ``L`` of Eq. 10, as in the paper, and in
        ``robust`` for now); False: the ``roll`` and ``pitch`` that ``tilt`` adds
        (:func:`~imitrec.method.templates.added_tilts`) count in the likelihood but not
        in ``L``.  For everything standing upright they are constant in every frame,
        so rewarding them rewarded templates for their number of poses alone (a cup
        opposite a knife was placed in the robot's frame at 10 demonstrations).
    nudges : bool
        Improvement, off in the paper (which does not denoise): with ``denoise``, an
        object pushed without being held -- its rest position shifts beyond its noise
        (:func:`~imitrec.method.denoising.shifted`), a cube nudged before the grasp --
        is left as recorded instead of averaged, so that its end pose is where it
        was grasped.
    contact_ties : bool
        Improvement, off in the paper (whose ties go by the library's and the
        declarations' order): candidates that explain the demonstrations equally
        (the same entropy per feature as the best candidate's, to 1e-9: Eq. 10 then
        prefers one only for its number of features) are ranked by how near their frames
        are to where the mover -- the held object, or the gripper -- ends in the
        demonstrations (:mod:`imitrec.method.contact`): the peg the nut ends on before
        the other nut or the robot.

    Attributes
    ----------
    held_ : dict of str to str or None
        End effector -> the object it holds throughout the demonstrations.
    all_candidates_ : list of Candidate
        Every instantiated candidate (rows of the rating matrix).
    candidate_arrays_ : CandidateArrays
        The same as index arrays (row ``c`` is ``all_candidates_[c]``, whose ``row`` is ``c``).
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
        tilt_reward: bool = True,
        nudges: bool = False,
        contact_ties: bool = False,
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
        self.tilt_reward = tilt_reward
        self.nudges = nudges
        self.contact_ties = contact_ties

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
        movable = detection.movable(demos)
        rigidity = {  # every object's rigidity in every end effector's frame, computed once
            name: detection.rigidity(demos, name, movable)
            for name, e in demos.entities.items()
            if e.kind == "end_effector"
        }
        self.held_ = detection.detect(demos, rigidity)
        self.declared_entities_ = dict(demos.entities)
        self.rules_, self.rule_objects_, self.held_objects_ = {}, {}, set()
        self.aliases_ = {}
        if self.property_roles:
            demos = self._bind_by_properties(demos, detection, rigidity)
            self.demonstrations_ = demos
            self.entity_names_ = demos.entity_names
            self.entity_index_ = {n: i for i, n in enumerate(self.entity_names_)}
        # the held objects' samples in their grippers' frames, as the rigidity collected them
        collected = {
            gripper: found
            for gripper, obj in self.held_.items()
            if obj is not None
            and demos is demonstrations
            and (found := rigidity[gripper].grasps(obj)) is not None
        }
        self.grasps_ = (
            []
            if demos.has_openings
            else demonstrated_grasps(demos, self.held_, detection, collected)
        )
        self.grasp_priors_ = {}
        if self.grasp_prior:
            for gripper, obj in self.held_.items():
                if obj is not None:
                    self.grasp_priors_[gripper] = estimate_grasp_prior(
                        demos, gripper, obj, collected.get(gripper)
                    )
        if self.denoise:
            demos = denoise(demos, self.held_, detection, collected, nudges=self.nudges)
        self.round_: RoundObjects = round_objects(demos, self.held_, detect=self.round_objects)
        demos = self.round_.demonstrations(demos)
        self.demonstrations_ = demos

        end_effectors = [n for n, e in demos.entities.items() if e.kind == "end_effector"]
        objects = [n for n, e in demos.entities.items() if e.kind == "object"]
        arrays = instantiate_all(
            list(library.templates), end_effectors, objects, self.held_, demos.frame
        )
        if self.rules_:
            arrays = arrays.take(self._distinct_objects(arrays))
        if self.drop_unobserved_yaw:
            arrays = without_unobserved_yaw(arrays, demos)
        if self.tilt:
            arrays = with_tilt(arrays)
        arrays = without_headings(arrays, self.round_)
        if self.grasped_frame and demonstrations.grasped:
            arrays = in_grasped_frames(arrays, demonstrations.grasped)
        self.candidate_arrays_ = arrays
        candidates = self.all_candidates_ = arrays.candidates()
        self.expert_names_ = [e.name for e in library.experts]
        context = ExpertContext(demos, self.held_)
        self.rating_matrix_ = rating_matrix(arrays, list(library.experts), context)
        recommended = self.rating_matrix_.any(axis=1)
        self.candidates_ = [c for c, r in zip(candidates, recommended, strict=True) if r]
        self.candidate_experts_ = [
            [name for name, r in zip(self.expert_names_, row, strict=True) if r]
            for row in self.rating_matrix_[recommended].tolist()
        ]
        if not self.candidates_:
            raise InputError(
                demos.source, "", "no expert recommends any template for these demonstrations"
            )
        self._fit_features()
        return self

    def _bind_by_properties(
        self, demos: DemonstrationSet, detection, rigidity: dict
    ) -> DemonstrationSet:
        """``demos`` with a rule entity for every rule learnt (``property_roles``);
        ``rigidity``: end effector -> :meth:`~imitrec.method.held.HeldDetection.rigidity`."""
        rules = []
        for gripper, entity in demos.entities.items():
            if entity.kind != "end_effector":
                continue
            each = detection.held_in_each(demos, gripper, rigidity[gripper])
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

    def _distinct_objects(self, candidates: CandidateArrays) -> np.ndarray:
        """Per candidate ``(N,)``: its roles take distinct objects in every demonstration,
        and a free role never an object held in some demonstration."""
        n = len(self.demonstrations_.demonstrations)
        names = candidates.index.entity_names
        # every entity's object in every demonstration (a rule's choice, or itself), numbered
        code: dict = {}
        taken = np.array(
            [
                [code.setdefault(o, len(code)) for o in self.rule_objects_.get(name, [name] * n)]
                for name in names
            ]
        ).reshape(len(names), n)
        held = np.array([name in self.held_objects_ for name in names], dtype=bool)
        keep = np.ones(len(candidates), dtype=bool)
        for k, template in enumerate(candidates.templates):
            rows = np.flatnonzero(candidates.template == k)
            roles = [
                (r, role)
                for r, role in enumerate(template.roles)
                if role not in ("gripper", "robot")
            ]
            bound = candidates.roles[rows][:, [r for r, _ in roles]]  # (n_k, R')
            free = np.array([role != "held" for _, role in roles], dtype=bool)
            ok = ~(held[bound] & free).any(axis=1)
            objects = taken[bound]  # (n_k, R', D)
            for a in range(len(roles)):
                for b in range(a):
                    ok &= ~(objects[:, a] == objects[:, b]).any(axis=1)
            keep[rows] = ok
        return keep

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

    def _theta_arrays(self) -> CandidateArrays:
        """``Theta`` (:attr:`candidates_`) as rows of :attr:`candidate_arrays_`, in its order
        (an oracle adds its true candidate to ``Theta``, so it is taken anew each time)."""
        return self.candidate_arrays_.take(np.array([c.row for c in self.candidates_], dtype=int))

    def _fit_features(self) -> None:
        demos = self.demonstrations_
        theta = self._theta_arrays()
        ids = theta.feature_ids()
        features = theta.index.features(ids)
        self.features_ = features
        self.feature_names_ = [f.name(demos.frame) for f in features]
        properties = {n: dict(e.properties) for n, e in demos.entities.items()}
        self.table_ = FeatureTable(features, self.entity_names_, properties)
        self.kinds_ = self.table_.kind_array
        self.start_poses_ = demos.stacked(0)
        self.end_poses_ = demos.stacked(-1)
        self.end_matrices_ = matrix_from_pose(self.end_poses_)
        # the ends with identities for unseen poses: demonstrations lacking a pose a
        # candidate needs are never mapped (their distance is inf), but a batch maps all
        unseen = pose_is_missing(self.end_poses_)[..., None, None]
        self.end_safe_ = np.where(unseen, np.eye(4), self.end_matrices_)
        self._times: dict[tuple[str, int], np.ndarray] = {}  # (end effector, k) -> times
        self._arrays: dict[int, DecisionArrays] = {}  # c -> what deciding c reads, on first use
        self._parts: list[tuple] | None = None  # see _score_parts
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
        self.end_labels_ = end_bin_labels(self.end_bins_)
        self.support_ = self.valid_
        self.seen_ = self.valid_.any(axis=0)  # the features some demonstration saw
        if self.fair_support:
            self.support_, self.end_labels_ = unseen_as_outcomes(self.valid_, self.end_labels_)
        self.spread_ = start_spread(
            self.start_values_, self.kinds_, self.quantisation_.widths(self.kinds_)
        )
        # every candidate's features as columns of the feature table, in its order
        order = np.argsort(ids)
        found = order[np.searchsorted(ids[order], theta.features).clip(0, len(ids) - 1)]
        dimensions = theta.dimensions
        width = int(dimensions.max())
        self.column_mask_ = theta.present[:, :width]
        self.column_matrix_ = np.where(self.column_mask_, found[:, :width], 0)
        self.candidate_columns_ = [
            row[:n] for row, n in zip(self.column_matrix_, dimensions.tolist(), strict=True)
        ]
        self.dimensions_ = self.column_mask_.sum(axis=1)
        # L of Eq. (10): without the tilts with_tilt added, unless they are rewarded too
        self.rewarded_dimensions_ = self.dimensions_
        if not self.tilt_reward:
            self.rewarded_dimensions_ = self.dimensions_ - added_tilts(theta).sum(axis=1)
        to_fit = np.array([self.entity_index_[n] for n in theta.index.entity_names], dtype=int)
        self.entity_mask_ = np.zeros((len(self.candidates_), len(self.entity_names_)), dtype=bool)
        self.entity_mask_[:, to_fit] = theta.bound()
        self.order_ = np.arange(len(self.candidates_))
        # ties of Eq. (10) to the frames nearest where the mover ends (contact_ties)
        self.contact_ = contact_distances(self) if self.contact_ties else None
        ruled = [n in self.rules_ or n in self.aliases_ for n in theta.index.entity_names]
        self.rule_candidates_ = [  # candidates with a rule entity and another object role
            (
                c,
                [
                    n
                    for r, n in self.candidates_[c].binding.items()
                    if r not in ("gripper", "robot")
                ],
            )
            for c in np.flatnonzero(
                theta.bound()[:, np.array(ruled, dtype=bool)].any(axis=1)
            ).tolist()
        ]
        self.n_demonstrations_ = len(demos.demonstrations)
        self.demo_names_ = [d.name for d in demos.demonstrations]
        self.demo_rank_ = np.argsort(np.argsort(np.array(self.demo_names_, dtype=object)))
        if self.context_weight > 0:
            self._fit_context()

    @property
    def context_features_(self) -> list:
        """The context's features (:meth:`_fit_context`), the columns of ``context_table_``."""
        return self.context_table_.features

    def _context_exclusions(self, candidates: CandidateArrays) -> np.ndarray:
        """``(N, E)`` bool over ``candidates.index.entity_names``: the entities left out
        of each candidate's context -- its own (the context is the arrangement of the
        *other* objects)."""
        return candidates.bound()

    def _fit_context(self) -> None:
        """Context features: every other object's pose relative to each candidate frame."""
        demos = self.demonstrations_
        theta = self._theta_arrays()
        index = theta.index
        objects = [
            n for n, e in demos.entities.items() if e.kind == "object" and n not in self.rules_
        ]
        # the frames, by name; every candidate's frames as their positions (-1 beyond)
        framed = np.unique(theta.frames[theta.frames >= 0])
        frames = sorted(index.entity_names[f] for f in framed.tolist())
        frame_of = np.full(len(index.entity_names) + 1, -1)
        frame_of[[index.entity[f] for f in frames]] = np.arange(len(frames))
        candidate_frames = frame_of[theta.frames]  # (C, K); -1 indexes the last: -1
        # per candidate, the objects that are not its entities
        others = ~self._context_exclusions(theta)[:, [index.entity[o] for o in objects]]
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
        self.context_columns_ = [flat[a:b] for a, b in zip([0, *ends[:-1]], ends, strict=True)]
        self.context_table_ = FeatureTable.of_ids(index, union_ids, self.entity_names_, {})
        self.context_start_ = self.context_table_.values(self.start_poses_)
        self.context_widths_ = self.quantisation_.widths(self.context_table_.kind_array)
        self.context_kinds_ = self.context_table_.kind_array

    # ------------------------------------------------------------ reproduce
    #
    # Deciding is vectorised over a leading axis of scenes: ``reproduce_many`` scores
    # every scene at once (Eq. 6-11), groups the scenes by the candidate each chose
    # and reproduces every group at once (Eq. 12); ``reproduce(scene)`` is the same
    # code on a batch of one, so both give the same decisions.

    def check_scene(self, scene: Scene) -> np.ndarray:
        """Validate ``scene`` against the demonstrations; its poses ``(E, 7)`` in fit order.

        Round objects take the axes of their frames (:mod:`~imitrec.method.round_objects`).
        """
        return self.round_.scene(self._validated_poses(scene), self.entity_names_)

    def _validated_poses(self, scene: Scene) -> np.ndarray:
        """The scene's own poses ``(E, 7)`` in fit order, validated (before re-framing)."""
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
        return poses

    def entropies(self, query_values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Conditional entropies ``H_i`` (Eq. 6-7) of every feature for a new start.

        Parameters
        ----------
        query_values : ndarray, shape (..., F)
            One scene's start features, or several scenes' (leading axes).

        Returns
        -------
        entropy : ndarray, shape (..., F)
        fallback : ndarray of bool, shape (..., F)
        """
        query_bins = self.quantisation_.bins(query_values, self.kinds_)
        members, fallback = conditional_column(self.start_bins_, self.end_bins_, query_bins)
        if self.fair_support:  # the fallback is the end distribution over every demonstration
            members = np.where(fallback[..., None, :], self.support_, members)
        if self.smoothing > 0 or self.fair_support:
            weights = smoothed_weights(members, self.support_, self.smoothing)
            entropy = np.where(self.seen_, weighted_entropy(weights, self.end_labels_), np.nan)
            return entropy, fallback
        return conditional_entropy(members, self.end_labels_), fallback

    def score(self, scene: Scene):
        """Entropies and scores of every candidate of ``Theta`` for a new scene.

        Returns
        -------
        dict with ``poses`` (E, 7), ``matrices`` (E, 4, 4), ``query`` (F,), ``entropy``
        (F,), ``fallback`` (F,), ``log_likelihood`` (C,), ``beta`` (C,) -- NaN for
        candidates the scene cannot instantiate -- and ``ranking`` (C,), best first.
        """
        batch, rows = self.score_many([scene])
        if isinstance(rows[0], InputError):
            raise rows[0]
        return scored_row(batch, 0)

    def score_many(self, scenes: Sequence[Scene], check_grasps: bool = False):
        """:meth:`score` for many scenes at once.

        Parameters
        ----------
        scenes : sequence of Scene
        check_grasps : bool
            Also check that every held object is in its gripper, as :meth:`reproduce`
            does first (:meth:`~imitrec.method.held.DemonstratedGrasp.check`).

        Returns
        -------
        batch : dict
            The arrays of :meth:`score` with a leading axis of the ``M`` scenes that
            could be scored (``ranking`` (M, C) holds every candidate, best first,
            ``valid`` (M, C) those the scene can instantiate), ``resolved`` a list.
        rows : list of int or InputError
            Per scene, its row in ``batch``, or why it could not be scored.
        """
        rows: list = [None] * len(scenes)
        if check_grasps:
            for grasp in self.grasps_:
                self._check_grasp(grasp, scenes, rows)
        own, resolved, properties = [], [], []
        for i, scene in enumerate(scenes):
            if rows[i] is not None:
                continue
            try:
                own.append(self._validated_poses(scene))
                resolved.append(self.resolve_rules(scene))
            except InputError as error:
                rows[i] = error
                continue
            rows[i] = len(own) - 1
            properties.append({n: dict(e.properties) for n, e in scene.entities.items()})
        kept = [i for i, r in enumerate(rows) if not isinstance(r, InputError)]
        if not kept:
            return {}, rows
        names, idx = self.entity_names_, self.entity_index_
        poses = np.stack(own) if own else np.empty((0, len(names), 7))
        if self.round_.axes and len(own):
            starts = {g: poses[:, idx[g]] for g in set(self.round_.gripper.values())}
            poses = self.round_.frame_poses(poses, names, starts)
        for row, i in enumerate(kept):
            for name, obj in resolved[row].items():
                poses[row, idx[name]] = scenes[i].poses[obj] if obj is not None else np.nan
        present = ~pose_is_missing(poses)
        matrices = matrix_from_pose(poses)
        query = self.table_.values_from_matrices(matrices)
        for row, declared in enumerate(properties):
            if declared:  # the scene's own declarations override the demonstrations'
                query[row] = self.table_.values_from_matrices(matrices[row], declared)
        entropy, fallback = self.entropies(query)
        # C order: a scene's sum over its features is then the same in any batch
        per_candidate = np.ascontiguousarray(
            np.where(self.column_mask_, entropy[:, self.column_matrix_], 0.0)
        )
        query_ok = np.where(self.column_mask_, ~np.isnan(query[:, self.column_matrix_]), True)
        valid = (
            (self.entity_mask_ <= present[:, None, :]).all(axis=-1)
            & query_ok.all(axis=-1)
            & ~np.isnan(per_candidate).any(axis=-1)
        )
        for c, roles in self.rule_candidates_:  # two roles may not take one object
            for row in range(len(kept)):
                objects = [resolved[row].get(n, n) for n in roles]
                if len(set(objects)) < len(objects):
                    valid[row, c] = False
        log_likelihood = np.where(valid, -per_candidate.sum(axis=-1), np.nan)
        beta = model_selection_score(
            log_likelihood, self.rewarded_dimensions_, self.n_demonstrations_, self.alpha
        )
        ranked = ranking(beta, self.rewarded_dimensions_, self.order_)
        if self.contact_ is not None:
            ranked = by_contact(ranked, log_likelihood, self.dimensions_, self.contact_)
        batch = {
            "poses": poses,
            "matrices": matrices,
            "present": present,
            "query": query,
            "entropy": entropy,
            "fallback": fallback,
            "log_likelihood": log_likelihood,
            "beta": beta,
            "ranking": ranked,
            "valid": valid,
            "resolved": resolved,
        }
        return batch, rows

    def _check_grasp(self, grasp, scenes: Sequence[Scene], rows: list) -> None:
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

    def reproduce(self, scene: Scene) -> Decision:
        """The decision for a new start state (Eq. 8-12).

        Raises :class:`~imitrec.errors.InputError` for a scene that cannot be right: among
        others, for demonstrations of a single motion (no openings), a held object that
        is not in the gripper (:meth:`~imitrec.method.held.DemonstratedGrasp.check`).
        """
        (result,) = self._reproduce_each([scene])
        if isinstance(result, InputError):
            raise result
        return result

    def _reproduce_each(self, scenes: list[Scene]) -> list:
        """Every scene's decision or :class:`~imitrec.errors.InputError` (``reproduce_many``).

        The scenes are decided in chunks of at most :data:`BATCH_ELEMENTS` ``/ (D F)``
        (the entropies hold ``D x F`` numbers a scene).  A scene's objects may differ
        from the next one's (objects that come and go): every scene is laid out on the
        demonstrations' entities, NaN where it shows none, so scenes of any structure
        share a batch; they are grouped only by the candidate each one chose.  A
        subclass that decides otherwise (its own :meth:`reproduce`) loops over it.
        """
        if type(self).reproduce is not WhatToImitate.reproduce:
            return super()._reproduce_each(scenes)
        size = max(1, BATCH_ELEMENTS // max(1, self.start_values_.size))
        out: list = []
        for start in range(0, len(scenes), size):
            out += self._reproduce_chunk(scenes[start : start + size])
        return out

    def _reproduce_chunk(self, scenes: list[Scene]) -> list:
        batch, rows = self.score_many(scenes, check_grasps=True)
        results: list = list(rows)
        chosen: dict[int, list[int]] = {}
        if batch:
            first = batch["ranking"][:, 0]
            ok = np.take_along_axis(batch["valid"], first[:, None], axis=1)[:, 0]
            for i, row in enumerate(rows):
                if isinstance(row, InputError):
                    continue
                if ok[row]:
                    chosen.setdefault(int(first[row]), []).append(i)
                else:
                    results[i] = self._unexplained(scenes[i])
        for c, members in chosen.items():
            decided = self._reproduce_group(
                c, [scenes[i] for i in members], batch, [rows[i] for i in members]
            )
            for i, decision in zip(members, decided, strict=True):
                results[i] = decision
        return results

    def _unexplained(self, scene: Scene) -> InputError:
        needed = sorted({e for c in self.candidates_ for e in c.entities} - set(scene.poses))
        needed = [n for n in needed if n != self.demonstrations_.frame and n not in self.rules_]
        return InputError(
            scene.source,
            place(scene.where, "poses"),
            "no candidate can explain this scene"
            + (f" (missing: {', '.join(needed)})" if needed else ""),
        )

    def candidate_scores(self, scored) -> list[CandidateScore]:
        # one FeatureScore per feature, shared by every candidate that has the feature
        features = list(
            map(
                FeatureScore,
                self.feature_names_,
                scored["entropy"].tolist(),
                scored["fallback"].tolist(),
            )
        )
        beta, log_likelihood = scored["beta"].tolist(), scored["log_likelihood"].tolist()
        parts = self._score_parts()
        out = []
        for c in scored["ranking"].tolist():
            template, binding, dimensions, columns, experts = parts[c]
            if binding is None:  # bound by a rule: the scene's object
                binding, rules = self.binding_in_scene(self.candidates_[c], scored)
            else:
                binding, rules = dict(binding), {}
            out.append(
                CandidateScore(
                    template=template,
                    binding=binding,
                    rules=rules,
                    score=beta[c],
                    log_likelihood=log_likelihood[c],
                    dimensions=dimensions,
                    features=list(map(features.__getitem__, columns)),
                    experts=experts,
                )
            )
        return out

    def _score_parts(self) -> list[tuple]:
        """Per candidate of ``Theta``, what its :class:`CandidateScore` holds in every scene:
        ``(template name, binding or None, dimensions, feature columns, experts)``; the
        binding is None where a rule binds a role (it depends on the scene)."""
        if self._parts is None:
            dimensions = self.dimensions_.tolist()
            self._parts = [
                (
                    candidate.template.name,
                    None if self._binds_by_rule(candidate) else self.binding_in_scene(candidate)[0],
                    dimensions[c],
                    self.candidate_columns_[c].tolist(),
                    self.candidate_experts_[c],
                )
                for c, candidate in enumerate(self.candidates_)
            ]
        return self._parts

    def _binds_by_rule(self, candidate: Candidate) -> bool:
        """Whether a role of ``candidate`` may take an object by a rule (or an alias)."""
        return any(n in self.rules_ or n in self.aliases_ for n in candidate.binding.values())

    def binding_in_scene(self, candidate: Candidate, scored=None) -> tuple[dict, dict]:
        """The candidate's roles -> the scene's objects, and the roles bound by rule -> rule
        (``scored``: the scene's :meth:`score`, None: roles bound by name only)."""
        resolved = (scored or {}).get("resolved") or {}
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
        distances = self.distances(
            c, scored["query"][None], scored["entropy"][None], scored["matrices"][None]
        )[0]
        if not np.isfinite(distances).any():
            raise self._no_demonstration()
        return nearest_demonstration(distances, self.demo_names_), distances

    def distances(self, c: int, query, entropy, matrices=None) -> np.ndarray:
        """The distances ``(N, D)`` of Eq. (12) for candidate ``c`` from ``N`` scenes'
        start features ``query`` ``(N, F)`` (entropies ``(N, F)``; their poses as matrices
        ``(N, E, 4, 4)`` for the context, which only the chosen candidate's distances
        need: its columns alone are computed) to every demonstration's start; ``inf`` for
        a demonstration lacking the choice's features or frames at its end (it cannot be
        mapped)."""
        a = self.decision_arrays(c)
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

    def _unusable(self, c: int) -> np.ndarray:
        """The demonstrations ``(D,)`` lacking candidate ``c``'s features or frames at their end."""
        cols = self.candidate_columns_[c]
        candidate = self.candidates_[c]
        needed = [self.entity_index_[n] for n in candidate.entities if n in self.entity_index_]
        return np.isnan(self.end_values_[:, cols]).any(axis=1) | pose_is_missing(
            self.end_poses_[:, needed]
        ).any(axis=1)

    def decision_arrays(self, c: int) -> DecisionArrays:
        """What deciding candidate ``c`` reads of the fitted state (:class:`DecisionArrays`),
        gathered the first time ``c`` is chosen and kept."""
        arrays = self._arrays.get(c)
        if arrays is None:
            arrays = self._arrays[c] = DecisionArrays.of(self, c)
        return arrays

    def _no_demonstration(self) -> InputError:
        return InputError(
            self.demonstrations_.source, "", "no demonstration has every feature of the choice"
        )

    def frame_weights(self, c: int, scored) -> np.ndarray:
        """Each frame's confidence: the mean ``exp(-H_i)`` of the features expressed in it."""
        return self._frame_weights(c, scored["entropy"][None])[0]

    def _frame_weights(self, c: int, entropy: np.ndarray) -> np.ndarray:
        """:meth:`frame_weights` ``(N, K)`` for ``N`` scenes' entropies ``(N, F)``."""
        a = self.decision_arrays(c)
        confidence = np.exp(-entropy[:, a.columns])
        weights = np.ones((len(entropy), len(a.frames)))
        for j, mine in enumerate(a.frame_features):
            if mine:
                weights[:, j] = np.ascontiguousarray(confidence[:, mine]).mean(axis=-1)
        return np.where(weights.sum(axis=-1, keepdims=True) > 0, weights, 1.0)

    def reproduce_candidate(self, scene: Scene, scored, c: int) -> Decision:
        """Reproduce candidate ``c`` (an index into ``candidates_``) in ``scene``."""
        batch = {k: (v if k == "resolved" or v is None else v[None]) for k, v in scored.items()}
        batch["resolved"] = [scored.get("resolved") or {}]
        if "ranking" in scored:  # a scored row holds its valid candidates only
            batch["valid"] = None
        (decision,) = self._reproduce_group(c, [scene], batch, [0])
        if isinstance(decision, InputError):
            raise decision
        return decision

    def _reproduce_group(self, c: int, scenes: list[Scene], batch, rows: list[int]) -> list:
        """Reproduce candidate ``c`` in ``scenes`` (rows ``rows`` of ``batch``): Eq. (12).

        Every step is done for the whole group at once (the nearest demonstrations,
        the frames' mappings, the goals and their neighbours); the scenes whose held
        object is seen and those where it is not are done apart.  Returns each scene's
        decision or :class:`~imitrec.errors.InputError`.
        """
        rows = np.asarray(rows, dtype=int)
        out: list = [None] * len(scenes)
        candidate = self.candidates_[c]
        idx = self.entity_index_
        distances = self.distances(
            c, batch["query"][rows], batch["entropy"][rows], batch["matrices"][rows]
        )
        rounded = np.round(distances, 12)
        ranked = np.lexsort((np.broadcast_to(self.demo_rank_, rounded.shape), rounded))
        finite = np.isfinite(np.take_along_axis(distances, ranked, axis=1))
        gripper_name = candidate.binding["gripper"]
        held_name = self.held_.get(gripper_name)
        present = batch["present"][rows]
        groups: dict[bool, list[int]] = {True: [], False: []}
        for s, scene in enumerate(scenes):
            if not finite[s, 0]:
                out[s] = self._no_demonstration()
            elif not present[s, idx[gripper_name]]:
                where = place(scene.where, "poses")
                out[s] = InputError(
                    scene.source, where, f"no pose for the end effector {gripper_name!r}"
                )
            else:
                groups[held_name is not None and bool(present[s, idx[held_name]])].append(s)
        for has_grasp, members in groups.items():
            if members:
                members = np.array(members)
                decisions = self._reproduce_alike(
                    c,
                    [scenes[s] for s in members],
                    batch,
                    rows[members],
                    ranked[members],
                    finite[members],
                    has_grasp,
                )
                for s, decision in zip(members.tolist(), decisions, strict=True):
                    out[s] = decision
        return out

    def _reproduce_alike(self, c, scenes, batch, rows, ranked, finite, has_grasp) -> list:
        """:meth:`_reproduce_group` for scenes that all show the held object, or none does.

        ``ranked`` ``(G, D)``: every scene's demonstrations nearest first (ties by
        name), ``finite`` where their distance is finite.
        """
        candidate = self.candidates_[c]
        idx = self.entity_index_
        gripper_name = candidate.binding["gripper"]
        held_name = self.held_.get(gripper_name)
        matrices = batch["matrices"][rows]
        nearest = ranked[:, 0]
        grasp = None
        if has_grasp:
            gripper_m, held_m = matrices[:, idx[gripper_name]], matrices[:, idx[held_name]]
            grasp = pose_from_matrix(invert_matrix(gripper_m) @ held_m)  # (G, 7)
            prior = self.grasp_priors_.get(gripper_name)
            if prior is not None:
                grasp = prior.fuse(grasp)
            grasp = matrix_from_pose(grasp)
        arrays = self.decision_arrays(c)
        uses_held = arrays.moves_held and grasp is not None
        frames = arrays.frames
        weights = self._frame_weights(c, batch["entropy"][rows])  # (G, K)
        neighbours = self.neighbours is None or self.neighbours > 1
        js = ranked if neighbours else nearest[:, None]  # (G, n) demonstrations mapped
        scene_frames = matrices[:, frames]  # (G, K, 4, 4)
        mappings = np.moveaxis(
            frame_mappings_matrix(self.end_safe_[js][:, :, frames], scene_frames[:, None]), 2, 0
        )  # (K, G, n, 4, 4)
        ends = self.end_safe_
        gripper_goals, held_goals = map_goal_matrix(
            mappings,
            weights.T[:, :, None],
            ends[js, idx[gripper_name]],
            ends[js, idx[held_name]] if uses_held else None,
            None if grasp is None else grasp[:, None],
        )  # (G, n, 4, 4) each
        gripper_goal, held_goal = gripper_goals[:, 0], None
        if held_goals is not None:
            held_goal = held_goals[:, 0]
        sources = [[j] for j in nearest.tolist()]
        penalties: list = [None] * len(scenes)
        if neighbours:
            moved = held_goals if uses_held else gripper_goals
            mean, sources, penalties = self._neighbour_goals(c, batch, rows, js, finite, moved)
            if uses_held:
                gripper_goal, held_goal = mean @ invert_matrix(grasp), mean
            else:
                gripper_goal = mean
                if grasp is not None:
                    held_goal = gripper_goal @ grasp
        if held_goal is None:
            gripper_poses, held_poses = pose_from_matrix(gripper_goal), None
        else:  # both goals in one conversion
            gripper_poses, held_poses = pose_from_matrix(np.stack([gripper_goal, held_goal]))
        trajectories = GroupTrajectories(
            self,
            gripper_name,
            nearest,
            mappings[:, :, 0],
            weights,
            matrices[:, idx[gripper_name]],
            gripper_goal,
            None if held_goal is None else grasp,
        )
        out = []
        scores = batch["beta"][rows, c].tolist()
        for s, (row, k) in enumerate(zip(rows.tolist(), nearest.tolist(), strict=True)):
            resolved = batch["resolved"][row]
            held_object = resolved.get(held_name) or held_name
            goal = {gripper_name: gripper_poses[s]}
            if held_poses is not None:
                goal[held_object] = held_poses[s]
            binding, rules = self.binding_in_scene(candidate, {"resolved": resolved})
            out.append(
                Decision(
                    method=self.name,
                    template=candidate.template.name,
                    binding=binding,
                    rules=rules,
                    score=scores[s],
                    demonstration=self.demo_names_[k],
                    goal=goal,
                    times=self._track_times(gripper_name, k),
                    trajectory=LazyTrajectory(
                        partial(trajectories.get, s, held_object), continuous=True
                    ),
                    candidates=LazyCandidates(partial(self._row_scores, batch, row)),
                    goal_sources=[self.demo_names_[j] for j in sources[s]],
                    goal_penalty=None if penalties[s] is None else float(penalties[s]),
                )
            )
        return out

    def _row_scores(self, batch, row: int) -> list[CandidateScore]:
        """:meth:`candidate_scores` of row ``row`` of a batch (a decision's, on first use)."""
        return self.candidate_scores(scored_row(batch, row))

    def _track_times(self, gripper: str, k: int) -> np.ndarray:
        """Seconds ``(T',)`` from the start of demonstration ``k``'s samples where
        ``gripper`` was seen (the times of the reproduced trajectory); a new array."""
        key = (gripper, k)
        if key not in self._times:
            track = self.tracks_[gripper][k]
            times = self.demonstrations_.demonstrations[k].times[seen_samples(track)]
            self._times[key] = times - times[0]
        return self._times[key].copy()

    def _neighbour_goals(self, c, batch, rows, js, finite, goals):
        """The goal from up to ``neighbours`` nearest demonstrations (``robust``), ``(G, 4, 4)``.

        ``js`` ``(G, D)`` are every scene's demonstrations in order of distance (ties by
        name), ``finite`` those with a finite distance, and ``goals`` ``(G, D, 4, 4)``
        their goals mapped into the scene (the held object's when the template moves
        it, else the gripper's); the first is the nearest one's.  A demonstration
        counts only if its goal lands within two length bins of the nearest one's, so
        that the two sides of a two-sided goal are never averaged.  Their rotations
        are averaged only over those within :data:`ROTATION_AGREEMENT` of the nearest
        one's, so that two grasps a symmetry apart are never averaged either.  With
        ``regression`` their positions are regressed on candidate ``c``'s start
        features (:func:`~imitrec.method.regression.regress_goals`).  Scenes combining as
        many goals are combined at once.

        Returns
        -------
        mean : ndarray, shape (G, 4, 4)
        sources : list of list of int
            Per scene, the demonstrations combined.
        penalties : list of float or None
            Per scene, the regression's penalty (``lambda / N``; ``inf``: their mean;
            None: not regressed).
        """
        anchor = goals[:, 0]
        agree = finite & (
            np.linalg.norm(goals[..., :3, 3] - anchor[:, None, :3, 3], axis=-1)
            <= 2 * self.bin_length_
        )
        if self.neighbours is not None:
            agree &= np.cumsum(agree, axis=1) <= self.neighbours
        mean = np.empty_like(anchor)
        sources: list = [None] * len(goals)
        penalties: list = [None] * len(goals)
        cols, angle = self.decision_arrays(c).regressors
        counts = agree.sum(axis=1)
        for n in np.unique(counts).tolist():  # scenes combining as many goals go together
            alike = np.flatnonzero(counts == n)
            agreeing = goals[alike][agree[alike]].reshape(len(alike), n, 4, 4)
            members = js[alike][agree[alike]].reshape(len(alike), n)
            mean[alike] = weighted_mean_matrix(np.moveaxis(agreeing, 1, 0), np.ones(n))
            same_turn = rotation_angle(anchor[alike, None], agreeing) <= ROTATION_AGREEMENT
            turns = same_turn.sum(axis=1)
            split = turns < n  # the rotation from the goals in the nearest one's turn only
            for m in np.unique(turns[split]).tolist():
                some = np.flatnonzero(split & (turns == m))
                if m == 0:
                    rotation = anchor[alike[some], :3, :3]
                else:
                    turned = agreeing[some][same_turn[some]].reshape(len(some), m, 4, 4)
                    rotation = weighted_mean_matrix(np.moveaxis(turned, 1, 0), np.ones(m))
                    rotation = rotation[:, :3, :3]
                mean[alike[some], :3, :3] = rotation
            for a, s in enumerate(alike.tolist()):
                sources[s] = members[a].tolist()
            if self.regression and n >= 3:
                positions, penalty = regress_goals(
                    self.start_values_[members][..., cols],
                    agreeing[:, :, :3, 3],
                    batch["query"][rows[alike]][:, cols],
                    angle=angle,
                )
                mean[alike, :3, 3] = positions
                for a, s in enumerate(alike.tolist()):
                    penalties[s] = float(penalty[a])
        return mean, sources, penalties


@dataclass(frozen=True)
class DecisionArrays:
    """What deciding candidate ``c`` reads of a fitted :class:`WhatToImitate`, gathered once.

    Attributes
    ----------
    columns : ndarray of int, shape (L,)
        The candidate's feature columns (``candidate_columns_[c]``).
    start, kinds, spread : ndarray, shapes (D, L), (L,), (L,)
        Those columns of ``start_values_``, ``kinds_`` and ``spread_`` (Eq. 12).
    unusable : ndarray of bool, shape (D,)
        The demonstrations lacking the candidate's features or frames at their end.
    context : tuple or None
        The table of the candidate's context features (``Lc`` of ``context_features_``),
        their start values ``(D, Lc)``, which are angles ``(Lc,)`` and their bin widths
        ``(Lc,)``; None without a context.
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
    def of(cls, model: WhatToImitate, c: int) -> DecisionArrays:
        candidate = model.candidates_[c]
        cols = model.candidate_columns_[c]
        context = None
        if model.context_weight > 0 and len(model.context_columns_[c]):
            ctx = model.context_columns_[c]
            context = (
                model.context_table_.take(ctx),
                model.context_start_[:, ctx],
                model.context_kinds_[ctx] == ANGLE,
                model.context_widths_[ctx],
            )
        regressors = cols[model.kinds_[cols] != CATEGORY]
        return cls(
            columns=cols,
            start=model.start_values_[:, cols],
            kinds=model.kinds_[cols],
            spread=model.spread_[cols],
            unusable=model._unusable(c),
            context=context,
            frames=[model.entity_index_[f] for f in candidate.frames],
            frame_features=[
                [k for k, f in enumerate(candidate.features) if f.reference == frame]
                for frame in candidate.frames
            ],
            moves_held=candidate.template.moves_held,
            regressors=(regressors, model.kinds_[regressors] == ANGLE),
        )


class GroupTrajectories:
    """The trajectories of a group of decisions (one candidate, ``G`` scenes), built
    together when the first is read (the evaluation only judges goals).

    Scene ``s`` replays demonstration ``nearest[s]``'s track of ``gripper`` mapped by
    ``mappings[:, s]`` ``(K, 4, 4)`` with the frames' ``weights[s]`` ``(K,)``, warped
    from ``current[s]`` to ``goal[s]`` ``(4, 4)``; the held object follows by
    ``grasps[s]`` ``(4, 4)`` (None: no held object in the goals).  The scenes replaying
    the same demonstration are mapped at once
    (:func:`~imitrec.method.reproduction.map_trajectories_matrix`) and converted to
    sign-continuous poses (:func:`~imitrec.poses.continuous_quaternions`) in one call.
    """

    def __init__(self, model, gripper, nearest, mappings, weights, current, goal, grasps):
        self.model, self.gripper = model, gripper
        self.nearest, self.mappings, self.weights = nearest, mappings, weights
        self.current, self.goal, self.grasps = current, goal, grasps
        self._tracks: list | None = None

    def get(self, s: int, held_object: str) -> dict[str, np.ndarray]:
        """Scene ``s``'s trajectory: entity -> poses ``(T, 7)`` (the held one named
        ``held_object``)."""
        if self._tracks is None:
            self._tracks = self._build()
        gripper, held = self._tracks[s]  # copies: no decision shares its arrays with another
        if held is None:
            return {self.gripper: gripper.copy()}
        return {self.gripper: gripper.copy(), held_object: held.copy()}

    def _build(self) -> list:
        model = self.model
        out: list = [None] * len(self.nearest)
        for k in np.unique(self.nearest).tolist():
            members = np.flatnonzero(self.nearest == k)
            demo = model.demonstrations_.demonstrations[k]
            _, tracks = map_trajectories_matrix(
                self.mappings[:, members],
                self.weights[members],
                demo.times,
                model.tracks_[self.gripper][k],
                self.current[members],
                self.goal[members],
                float(model.trajectory_smoothing or 0.0),
            )
            if self.grasps is None:
                poses = continuous_quaternions(pose_from_matrix(tracks))
                for g, s in enumerate(members.tolist()):
                    out[s] = (poses[g], None)
            else:  # the held object's track too, in the same conversion
                held = tracks @ self.grasps[members][:, None]
                poses = continuous_quaternions(pose_from_matrix(np.stack([tracks, held])))
                for g, s in enumerate(members.tolist()):
                    out[s] = (poses[0, g], poses[1, g])
        return out


#: Numbers a chunk of ``reproduce_many`` may hold per array of its entropies
#: (scenes x demonstrations x features): a chunk of paper-sized scenes is a few
#: thousand, one of 50 objects and 50 demonstrations a few.
BATCH_ELEMENTS = 2_000_000


def scored_row(batch, row: int) -> dict:
    """Row ``row`` of :meth:`WhatToImitate.score_many`'s batch, as :meth:`~WhatToImitate.score`
    returns it (``ranking``: the candidates the scene can instantiate, best first)."""
    out = {k: (None if v is None else v[row]) for k, v in batch.items() if k != "valid"}
    valid = batch.get("valid")
    if valid is not None:
        order = out["ranking"]
        out["ranking"] = order[valid[row][order]]
    return out


def without_unobserved_yaw(candidates: CandidateArrays, demos: DemonstrationSet) -> CandidateArrays:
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
    drop = candidates.dropping(("yaw",), sorted(frozen))
    return candidates.with_features(candidates.features, candidates.present & ~drop)
