"""The paper's method end to end: :class:`WhatToImitate` (``--method paper``).

``fit(D)`` builds the stages of :mod:`imitrec.method.stages` from the hyper-parameters
and runs them on the demonstrations: preprocessing, the candidate space (Eq. 9), the
feature model (Eq. 5-6), the entropy model, the nearest demonstration's context, the
goal estimator and the trajectories; their results are :attr:`WhatToImitate.fitted_`.
``reproduce(scene)`` runs what depends on the new start, vectorised over a batch of
scenes: selection (Eq. 6-11), the nearest demonstration, the goal and the trajectory
(Eq. 12).
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial
from typing import Any

import numpy as np

from ..errors import InputError, place
from ..estimator import Estimator, unknown_names
from ..poses import invert_matrix, matrix_from_pose, pose_from_matrix
from ..scene import DemonstrationSet, Scene
from .decision import CandidateRows, CandidateScore, Decision, LazyCandidates, LazyTrajectory
from .fitted import FittedModel
from .held import HeldDetection
from .parameters import BY_NAME, PRESETS, check, preset_signature
from .reproduction import nearest_demonstration
from .stages import Stages
from .stages.candidates import CandidateSet, CandidateSpace
from .stages.entropy import EntropyModel
from .stages.feature_model import FeatureModel
from .stages.goal import GoalEstimator
from .stages.nearest import NearestDemonstration
from .stages.preprocessing import Prepared, Preprocessing
from .stages.selection import ScoredBatch, Selection
from .stages.shared import candidate_space, features_and_nearest
from .stages.trajectory import GroupTrajectories, TrajectoryModel

#: Numbers a chunk of ``reproduce_many`` may hold per array of its entropies
#: (scenes x demonstrations x features): a chunk of paper-sized scenes is a few
#: thousand, one of 50 objects and 50 demonstrations a few.
BATCH_ELEMENTS = 2_000_000


class WhatToImitate(Estimator):
    """Infer what to imitate and reproduce it: the method of Abdo et al. (ICRA 2014).

    Every hyper-parameter is a keyword, declared once in
    :data:`~imitrec.method.parameters.PARAMETERS` (its paper and ``robust`` values, its
    range, the stage that reads it); the defaults are those of :attr:`preset`.

    Parameters
    ----------
    **params
        The hyper-parameters below, by keyword; any other name is refused.

    Other Parameters
    ----------------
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
        each weighted by its precision (:class:`~imitrec.method.grasps.GraspPrior`).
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
        sees (:func:`~imitrec.method.stages.candidates.with_tilt`), so that pouring, a tilted
        placing and an upright carry are told apart.
    regression : bool
        Improvement, off in the paper: the goal position is regressed on the
        candidate's start features over the agreeing demonstrations, the ridge
        penalty chosen by their leave-one-out error (:mod:`imitrec.method.regression`; the
        mean when no dependence predicts clearly better).  It needs three agreeing
        demonstrations, so ``neighbours`` None or at least 3; with fewer it does
        nothing.
    trajectory_smoothing : float
        Improvement, 0 in the paper: the trajectory's jitter filtered with a Gaussian
        of this many seconds, its ends kept (goals do not depend on it).
    fair_support : bool
        Improvement, off in the paper: every feature's entropy rests on all ``D``
        demonstrations -- one where the feature was not seen counts as an end of its
        own (:func:`~imitrec.method.histograms.unseen_as_outcomes`) -- so that a
        relation to an object missing from some demonstrations cannot look certain by
        its small support alone (an entropy from 2 demonstrations is at most ln 2).
    property_roles : bool
        Improvement, off in the paper: roles may also be bound by a rule over the
        declared properties ("the object whose color is red") that picks exactly one
        object in each demonstration (:mod:`imitrec.method.property_roles`), competing
        with the bindings by name; in a new scene it takes the one object it picks.
    grasped_frame, released_frame : bool
        Improvements, off in the paper, for the steps of a whole task: an action that
        ends closing on an object (``DemonstrationSet.grasped``), or starts letting go
        of one (``released``), keeps only the gripper's candidates in that object's
        frame; after a release, unless the ends agree far better in another frame
        (:mod:`imitrec.method.stages.candidates`).  Nothing changes for single motions.
    tilt_reward : bool
        True (the paper's and, for now, ``robust``'s); False: the ``roll`` and ``pitch``
        that ``tilt`` adds (:func:`~imitrec.method.stages.candidates.added_tilts`) count in
        the likelihood but not in ``L`` of Eq. (10) (constant for everything upright).
    uninformative_reward : bool
        True (the paper's and, for now, ``robust``'s); False: the features within a bin
        width at every start and end in every frame they are measured in
        (:func:`~imitrec.method.selection.uninformative_features`) count in the
        likelihood but neither in ``L`` of Eq. (10) nor as regressors of the goal.
    nudges : bool
        Improvement, off in the paper (which does not denoise): with ``denoise``, an
        object pushed without being held -- its rest position shifts beyond its noise
        (:func:`~imitrec.method.denoising.shifted`), a cube nudged before the grasp --
        is left as recorded instead of averaged.
    contact_ties : bool
        Improvement, off in the paper (whose ties go by the library's and the
        declarations' order): candidates that explain the demonstrations equally (the
        same entropy per feature as the best one's, to 1e-9) are ranked by how near
        their frames are to where the mover ends in the demonstrations
        (:mod:`imitrec.method.contact`).

    Attributes
    ----------
    held_ : dict of str to str or None
        End effector -> the object it holds throughout the demonstrations.
    demonstrations_ : DemonstrationSet
        The demonstrations as the stages saw them (preprocessed).
    fitted_ : FittedModel
        Every stage's result (:mod:`imitrec.method.fitted`): what the report,
        ``--explain`` and the drawings read.
    """

    name = "paper"

    #: The preset whose values are this class's defaults
    #: (:data:`~imitrec.method.parameters.PRESETS`).
    preset = "paper"

    def __init__(self, **params: Any):
        problem = unknown_names(params, BY_NAME, type(self).__name__)
        if problem:
            raise TypeError(problem)
        for name, value in (PRESETS[self.preset] | params).items():
            setattr(self, name, value)

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        # a preset's class is read by its preset's signature; one with an __init__ of its
        # own (the oracle's) by that __init__
        cls.__signature__ = None if "__init__" in cls.__dict__ else preset_signature(cls.preset)

    def check_params(self) -> None:
        """Refuse a hyper-parameter outside its declared range (``fit`` calls it first).

        Raises
        ------
        InputError
            Naming the parameter and the problem, as the command line words it
            (``alpha: must be at least 0 and at most 1000, got -1``).
        """
        check(self.get_params())

    # ------------------------------------------------------------------ fit

    def stages(self) -> Stages:
        """The stages this estimator's hyper-parameters make: the one place each is read."""
        filters = (self.drop_unobserved_yaw, self.tilt, self.grasped_frame, self.released_frame)
        return Stages(
            preprocessing=Preprocessing(
                held_detection=self.held_detection or HeldDetection(),
                property_roles=self.property_roles,
                grasp_prior=self.grasp_prior,
                denoise=self.denoise,
                round_objects=self.round_objects,
                nudges=self.nudges,
            ),
            candidates=CandidateSpace.of(self.library, *filters),
            features=FeatureModel(
                self.bin_length, self.bin_angle, self.bin_scale, self.uninformative_reward
            ),
            entropy=EntropyModel(self.smoothing, self.fair_support),
            selection=Selection(self.alpha, self.tilt_reward, self.contact_ties),
            nearest=NearestDemonstration(self.context_weight),
            goal=GoalEstimator(self.neighbours, self.regression),
            trajectory=TrajectoryModel(self.trajectory_smoothing),
        )

    def fit(self, demonstrations: DemonstrationSet, *, fewest: int = 2) -> WhatToImitate:
        """Run the stages on ``demonstrations`` (at least 2); returns self.  ``fewest=1``
        admits one with ``contact_ties`` (a task's step one recording shows: with |D| = 1
        every candidate ties in Eq. 10 and contact decides; without it, their order)."""
        self.check_params()
        if len(demonstrations.demonstrations) < (1 if fewest <= 1 and self.contact_ties else 2):
            raise InputError(
                demonstrations.source, "demonstrations", "too few demonstrations (need 2)"
            )
        stages = self.stages()
        prepared = stages.preprocessing.fit(demonstrations)
        candidates = candidate_space(stages, demonstrations, prepared)
        return self._fit_rest(stages, prepared, candidates)

    def _fit_rest(self, stages: Stages, prepared: Prepared, candidates: CandidateSet):
        """The stages after the candidate space (:mod:`~imitrec.method.stages.shared`)."""
        features, nearest = features_and_nearest(stages, prepared, candidates)
        self.fitted_ = FittedModel(
            stages=stages,
            prepared=prepared,
            candidates=candidates,
            features=features,
            entropies=stages.entropy.fit(features),
            ranks=stages.selection.fit(prepared, features, candidates),
            nearest=nearest,
            goals=stages.goal.fit(features),
            trajectories=stages.trajectory.fit(prepared.demonstrations),
        )
        self.held_ = prepared.held
        self.demonstrations_ = prepared.demonstrations
        return self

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
        prepared = self.fitted_.prepared
        return prepared.round.scene(prepared.validated_poses(scene), prepared.entity_names)

    def score(self, scene: Scene) -> ScoredBatch:
        """Entropies and scores of every candidate of ``Theta`` for a new scene: one row of
        :meth:`score_many`'s batch (:meth:`ScoredBatch.row
        <imitrec.method.stages.selection.ScoredBatch.row>`; ``ranking``: the candidates the
        scene can instantiate, best first)."""
        batch, rows = self.score_many([scene])
        if isinstance(rows[0], InputError):
            raise rows[0]
        return batch.row(0)

    def score_many(self, scenes: Sequence[Scene], check_grasps: bool = False):
        """:meth:`score` for many scenes at once.

        Parameters
        ----------
        scenes : sequence of Scene
        check_grasps : bool
            Also check that every held object is in its gripper, as :meth:`reproduce`
            does first (:meth:`~imitrec.method.grasps.DemonstratedGrasp.check`).

        Returns
        -------
        batch : ScoredBatch or None
            The scores of the scenes that could be scored (None: none could).
        rows : list of int or InputError
            Per scene, its row in ``batch``, or why it could not be scored.
        """
        return self.fitted_.score(scenes, check_grasps)

    def reproduce(self, scene: Scene) -> Decision:
        """The decision for a new start state (Eq. 8-12).

        Raises :class:`~imitrec.errors.InputError` for a scene that cannot be right: among
        others, for demonstrations of a single motion (no openings), a held object that
        is not in the gripper (:meth:`~imitrec.method.grasps.DemonstratedGrasp.check`).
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
        size = max(1, BATCH_ELEMENTS // max(1, self.fitted_.features.start_values.size))
        out: list = []
        for start in range(0, len(scenes), size):
            out += self._reproduce_chunk(scenes[start : start + size])
        return out

    def _reproduce_chunk(self, scenes: list[Scene]) -> list:
        """Selection, then every chosen candidate's group of scenes reproduced at once."""
        fitted = self.fitted_
        selection = fitted.stages.selection
        batch, rows = fitted.score(scenes, check_grasps=selection.checks_grasps)
        results: list = list(rows)
        chosen: dict[int, list[int]] = {}
        if batch is not None:
            first, ok = selection.choose(batch)
            for i, row in enumerate(rows):
                if isinstance(row, InputError):
                    continue
                if ok[row]:
                    chosen.setdefault(int(first[row]), []).append(i)
                else:
                    results[i] = selection.unexplained(scenes[i], fitted.prepared, fitted.theta)
        for c, members in chosen.items():
            decided = self._reproduce_group(
                c, [scenes[i] for i in members], batch, [rows[i] for i in members]
            )
            for i, decision in zip(members, decided, strict=True):
                results[i] = decision
        return results

    def _reproduce_group(self, c: int, scenes: list[Scene], batch: ScoredBatch, rows) -> list:
        """Reproduce candidate ``c`` in ``scenes`` (rows ``rows`` of ``batch``): Eq. (12).

        The nearest demonstrations of the whole group are found at once; the scenes
        whose held object is seen and those where it is not are mapped apart.  Returns
        each scene's decision or :class:`~imitrec.errors.InputError`.
        """
        fitted = self.fitted_
        rows = np.asarray(rows, dtype=int)
        out: list = [None] * len(scenes)
        idx = fitted.prepared.entity_index
        ranked, finite = fitted.nearest.ranked(fitted.distances(c, batch, rows))
        gripper = fitted.theta[c].binding["gripper"]
        held = fitted.prepared.held.get(gripper)
        present = batch.present[rows]
        groups: dict[bool, list[int]] = {True: [], False: []}
        for s, scene in enumerate(scenes):
            if not finite[s, 0]:
                out[s] = self._no_demonstration()
            elif not present[s, idx[gripper]]:
                where = place(scene.where, "poses")
                out[s] = InputError(
                    scene.source, where, f"no pose for the end effector {gripper!r}"
                )
            else:
                groups[held is not None and bool(present[s, idx[held]])].append(s)
        for has_grasp, members in groups.items():
            if members:
                members = np.array(members)
                decisions = self._reproduce_alike(
                    c, batch, rows[members], ranked[members], finite[members], has_grasp
                )
                for s, decision in zip(members.tolist(), decisions, strict=True):
                    out[s] = decision
        return out

    def _reproduce_alike(self, c, batch: ScoredBatch, rows, ranked, finite, has_grasp) -> list:
        """:meth:`_reproduce_group` for scenes that all show the held object, or none does.

        ``ranked`` ``(G, D)``: every scene's demonstrations nearest first (ties by
        name), ``finite`` where their distance is finite.
        """
        fitted = self.fitted_
        idx = fitted.prepared.entity_index
        gripper = fitted.theta[c].binding["gripper"]
        held = fitted.prepared.held.get(gripper)
        matrices = batch.matrices[rows]
        grasp = None
        if has_grasp:  # the held object in the gripper's frame, maybe fused with the prior
            grasp = pose_from_matrix(
                invert_matrix(matrices[:, idx[gripper]]) @ matrices[:, idx[held]]
            )
            prior = fitted.prepared.grasp_priors.get(gripper)
            if prior is not None:
                grasp = prior.fuse(grasp)
            grasp = matrix_from_pose(grasp)
        weights = fitted.frame_weights(c, batch.entropy[rows])  # (G, K)
        goals = fitted.goals.map(
            fitted.decision_arrays(c),
            weights,
            ranked,
            finite,
            matrices,
            (idx[gripper], idx.get(held)),
            grasp,
            batch.query[rows],
        )
        trajectories = GroupTrajectories(
            fitted.trajectories,
            gripper,
            ranked[:, 0],
            goals.mappings,
            weights,
            matrices[:, idx[gripper]],
            goals.gripper,
            None if goals.held is None else grasp,
        )
        return self._decisions(c, batch, rows, ranked[:, 0], goals, trajectories)

    def _decisions(self, c, batch, rows, nearest, goals, trajectories) -> list[Decision]:
        """The decisions of a group of scenes whose goals and trajectories are known."""
        fitted = self.fitted_
        candidate = fitted.theta[c]
        gripper = candidate.binding["gripper"]
        held = fitted.prepared.held.get(gripper)
        names = fitted.nearest.names
        if goals.held is None:
            gripper_poses, held_poses = pose_from_matrix(goals.gripper), None
        else:  # both goals in one conversion
            gripper_poses, held_poses = pose_from_matrix(np.stack([goals.gripper, goals.held]))
        out = []
        scores = batch.beta[rows, c].tolist()
        for s, (row, k) in enumerate(zip(rows.tolist(), nearest.tolist(), strict=True)):
            resolved = batch.resolved[row]
            held_object = resolved.get(held) or held
            goal = {gripper: gripper_poses[s]}
            if held_poses is not None:
                goal[held_object] = held_poses[s]
            binding, rules = fitted.prepared.roles.binding_in_scene(candidate, resolved or {})
            penalty = goals.penalties[s]
            out.append(
                Decision(
                    method=self.name,
                    template=candidate.template.name,
                    binding=binding,
                    rules=rules,
                    score=scores[s],
                    demonstration=names[k],
                    goal=goal,
                    times=fitted.trajectories.times(gripper, k),
                    trajectory=LazyTrajectory(
                        partial(trajectories.get, s, held_object), continuous=True
                    ),
                    candidates=LazyCandidates(partial(self._row_scores, batch, row)),
                    goal_sources=[names[j] for j in goals.sources[s]],
                    goal_penalty=None if penalty is None else float(penalty),
                )
            )
        return out

    def _no_demonstration(self) -> InputError:
        return InputError(
            self.demonstrations_.source, "", "no demonstration has every feature of the choice"
        )

    def nearest(self, c: int, scored: ScoredBatch) -> tuple[int, np.ndarray]:
        """Eq. (12) for one scene's :meth:`score`: the nearest demonstration's index for
        candidate ``c``, and every distance ``(D,)``."""
        distances = self.fitted_.distances(c, scored.as_batch(), [0])[0]
        if not np.isfinite(distances).any():
            raise self._no_demonstration()
        return nearest_demonstration(distances, self.fitted_.nearest.names), distances

    # ------------------------------------------------------------ candidates

    def _row_scores(self, batch: ScoredBatch, row: int) -> CandidateRows:
        """:meth:`candidate_scores` of row ``row`` of a batch (a decision's, on first use)."""
        return self.fitted_.scoring.rows(batch.row(row))

    def candidate_scores(self, scored: ScoredBatch) -> list[CandidateScore]:
        """Every candidate one scene (:meth:`score`) can instantiate, scored, best first."""
        return self.fitted_.scoring.scores(scored)


WhatToImitate.__signature__ = preset_signature("paper")
