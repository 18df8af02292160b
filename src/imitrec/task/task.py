"""A whole task: a sequence of fitted methods, one per step, and the plan they make.

:class:`Task` wraps any registered method (:mod:`imitrec.methods`) and never
copies it: each step of the demonstrations (:func:`~imitrec.task.steps.segment`)
is learnt by a fresh estimator of that method, and planning asks each step's
estimator for its decision in turn.  The scene a later step starts from is
predicted from the one before (:func:`predict_scene`).
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from ..errors import InputError
from ..estimator import ErrorHandling, batch_results, unknown_names
from ..method.contact import grasped_by_contact
from ..method.decision import Decision
from ..method.parameters import check
from ..poses import compose, pose_is_missing, relative_pose
from ..scene import DemonstrationSet, Scene
from .approach import Approach
from .carried import carrying_detection
from .events import EventDetection
from .observed import check_start, start_openings, step_starts
from .plan import Plan, Step
from .resting import RestingHeights
from .roles import align_roles
from .steps import segment, shown_steps, task_events
from .symmetric_grasps import (
    StepHands,
    aligned_steps,
    hand_symmetries,
    least_turn,
    turned_decision,
    turned_scene,
)
from .symmetric_places import StepPlaces, placed_steps, turn_symmetries

#: The task options each method has on unless told otherwise (``Task(...,
#: resting_heights=False)``): the improvements of ``robust`` that act on whole tasks only.
TASK_PRESETS: dict[str, dict[str, bool]] = {
    "robust": {
        "resting_heights": True,
        "grasp_approach": True,
        "grasp_by_contact": True,
        "steps_from_one": True,
    },
}

#: The task options, as ``Task`` takes them (each None: as :data:`TASK_PRESETS` say).
TASK_OPTIONS = ("resting_heights", "grasp_approach", "grasp_by_contact", "steps_from_one")


class Task:
    """Learn a whole task step by step, and plan it for a new scene.

    Parameters
    ----------
    method : str or estimator
        A registered method's name (``"robust"``, ``"paper"``, a baseline), or an
        unfitted estimator; each step gets its own copy.
    detection : EventDetection, optional
        The rule that finds grasps and releases (:mod:`imitrec.task.events`).
    resting_heights : bool, optional
        The objects resting on one surface keep their heights relative to one another
        in every demonstration of a step: in a new scene their heights are fused
        before the step is decided (:mod:`imitrec.task.resting`).  None: as the
        method's :data:`TASK_PRESETS` say (on for ``robust``).
    grasp_approach : bool, optional
        A step that ends with a grasp ends its trajectory with the straight approach
        the demonstrations end with, reached from above (:mod:`imitrec.task.approach`);
        goals do not change.  None: as the method's :data:`TASK_PRESETS` say.
    grasp_by_contact : bool, optional
        A step that ends with a grasp the next step's held test does not confirm (a
        recording that ends soon after the grasp: the object is lifted too little)
        takes as its grasped object the one that stays with the gripper throughout
        the next step (:func:`~imitrec.method.contact.grasped_by_contact`).  None: as
        the method's :data:`TASK_PRESETS` say (on for ``robust``).
    steps_from_one : bool, optional
        A step that only one demonstration shows (the others stop before its end) is
        learnt from that one alone, where the method decides ties by contact
        (``contact_ties``): one demonstration cannot tell relations apart, every
        candidate ties, and the frame is that of the object the moved entity ends at
        or on (``--explain`` says so).  Otherwise such a set is refused, naming the
        demonstration.  None: as the method's :data:`TASK_PRESETS` say (on for
        ``robust``).
    symmetric_grasps : bool, optional
        An end effector that declares itself the same turned by a half turn
        (``"symmetric_about"``, a two-finger hand) holds an object one way or the other
        as one grasp (:mod:`imitrec.task.symmetric_grasps`): its demonstrations aligned,
        a carrying step planned with the grasp the scene shows, any other step planned
        both ways and the least turning kept.  On unless False, for every method (it is
        what the declaration means); no end effector declaring it: no change.
    place_approach : bool, optional
        A step that carries an object and ends putting it down (with a release, or as
        the task's last step) ends its trajectory with the straight approach the
        demonstrations end it with, as ``grasp_approach`` ends a reach
        (:mod:`imitrec.task.approach`): a nut comes down onto its peg along the peg, not
        sideways over its top.  Goals do not change.  Off unless True (measured in
        robosuite's nut environments only, where ``imitrec robosuite run`` turns it on).
    symmetric_places : bool, optional
        An object that declares itself the same turned about its own axis
        (``"symmetric_turns"``: a square peg by a quarter turn, a round one by any angle)
        is a place for a carried object in each of those turns
        (:mod:`imitrec.task.symmetric_places`): the demonstrations of a carrying step
        aligned to one place, the step planned with the object turned to the place
        nearest the carried object's heading now.  On unless False, for every method;
        no object declaring it: no change.
    **params
        Hyper-parameters of the method, as for :func:`~imitrec.methods.make_method`
        (only with a method's name); a name the method does not have is refused
        (TypeError), a value outside its declared range too (InputError, as the
        command line words it), before any step is fitted.

    Notes
    -----
    A task of a single step decides as the same file without openings does: neither
    ``resting_heights`` nor ``grasp_approach`` acts there.

    Attributes
    ----------
    steps_ : list of estimator
        The fitted method of every step.
    step_demonstrations_ : list of DemonstrationSet
        Every step of every demonstration.
    events_ : list of tuple (str, str)
        The sequence of events every demonstration shows: ``(kind, end_effector)``
        with ``kind`` ``"grasp"`` or ``"release"``; step ``k`` ends at event ``k``.
    demonstration_events_ : list of list of Event
        Each demonstration's events (samples and times); one that stops early has
        the first events of the task only.
    alignments_ : list of Alignment
        The demonstrations that take the objects in another order than the others,
        and the part each of their objects plays (:mod:`~imitrec.task.roles`); empty
        where every demonstration takes them in one order.
    fewest_ : int
        The demonstrations a step needs: 1 with ``steps_from_one`` where the method
        decides ties by contact, else 2.
    shown_ : list of Shown
        Per demonstration, the steps it shows whole and where its first step starts
        (after the objects settled); empty for a task of one step
        (:func:`~imitrec.task.steps.shown_steps`).
    held_ : list of dict of str to str or None
        Per step, end effector -> the object it holds (the step's held detection).
    grips_ : list of {"close", "open"} or None
        Per step, what the gripper does at its end.
    openings_ : list of dict of str to float
        Per step, end effector -> its opening during the step (the mean over the
        demonstrations of the median over the step's samples).
    resting_ : list of RestingHeights or None
        Per step, the objects resting on one surface whose heights are fused in the
        scene the step is decided from (:mod:`imitrec.task.resting`), with
        ``resting_heights``; None otherwise.
    approaches_ : list of Approach or None
        Per step that ends with a grasp, the approach the demonstrations end it with,
        given to the step's trajectory (:mod:`imitrec.task.approach`), with
        ``grasp_approach``; per step that puts its object down, with ``place_approach``;
        None otherwise.
    hands_ : list of StepHands
        Per step, the end effectors declared symmetric (:mod:`imitrec.task.symmetric_grasps`):
        those carrying, with their aligned grasp, and the free ones; empty for none.
    places_ : list of StepPlaces
        Per step, the objects declared symmetric that its carried object is placed
        relative to (:mod:`imitrec.task.symmetric_places`); empty for none.
    """

    def __init__(
        self,
        method: Any = "robust",
        detection: EventDetection | None = None,
        *,
        resting_heights: bool | None = None,
        grasp_approach: bool | None = None,
        grasp_by_contact: bool | None = None,
        steps_from_one: bool | None = None,
        symmetric_grasps: bool | None = None,
        symmetric_places: bool | None = None,
        place_approach: bool = False,
        **params,
    ):
        self.method = method
        self.detection = detection
        self.resting_heights = resting_heights
        self.grasp_approach = grasp_approach
        self.grasp_by_contact = grasp_by_contact
        self.steps_from_one = steps_from_one
        self.symmetric_grasps = symmetric_grasps
        self.symmetric_places = symmetric_places
        self.place_approach = place_approach
        self.params = params
        if isinstance(method, str):
            from ..methods import method_names, method_params

            if method not in method_names():
                known = ", ".join(method_names())
                raise ValueError(f"unknown method {method!r} (known: {known})")
            known = [*method_params(method), "detection", *TASK_OPTIONS]
            problem = unknown_names(params, known, f"Task({method!r})")
            if problem:
                raise TypeError(problem)
            check({k: v for k, v in params.items() if v is not None})  # as make_method
        elif params:
            raise ValueError("hyper-parameters go to the estimator itself, not to Task")

    def _new_estimator(self):
        if isinstance(self.method, str):
            from ..methods import make_method

            return make_method(self.method, **self.params)
        return copy.deepcopy(self.method)

    def _option(self, name: str) -> bool:
        """The task option ``name`` (one of :data:`TASK_OPTIONS`): as given, or as
        :data:`TASK_PRESETS` say for the method."""
        value = getattr(self, name)
        if value is None:
            value = TASK_PRESETS.get(self.method_name, {}).get(name, False)
        return bool(value)

    @property
    def method_name(self) -> str:
        """The name the plans carry (the estimator's ``name``)."""
        if isinstance(self.method, str):
            return self.method
        return str(getattr(self.method, "name", type(self.method).__name__))

    def fit(self, demonstrations: DemonstrationSet) -> Task:
        """Cut ``demonstrations`` into steps and fit one estimator per step; returns self.

        Raises
        ------
        InputError
            If the demonstrations do not all show the same grasps and releases, or
            a step cannot be learnt (the message names the step).
        """
        demos = demonstrations
        if len(demos.demonstrations) < 2:
            raise InputError(demos.source, "demonstrations", "too few demonstrations (need 2)")
        resting_heights, grasp_approach, by_contact, from_one = map(self._option, TASK_OPTIONS)
        self.fewest_ = 1 if from_one and _ties_by_contact(self._new_estimator()) else 2
        events = task_events(demos, self.detection, self.fewest_)
        # objects taken in different orders: renamed by the part each plays (roles)
        lined_up, self.alignments_ = align_roles(demos, events) if any(events) else (demos, [])
        parts = segment(lined_up, self.detection, events)
        self.demonstration_events_ = events
        longest = max(events, key=len)
        self.events_ = [(e.kind, e.end_effector) for e in longest]
        self.grips_ = [e.grip for e in longest] + [None]
        self.shown_ = shown_steps(demos, events) if len(parts) > 1 else []
        parts, fitted = self._fit_parts(parts, resting_heights, grasp_approach, by_contact)
        self.hands_ = [StepHands() for _ in parts]
        self.places_ = [StepPlaces() for _ in parts]
        aligned = parts
        if len(parts) > 1 and self.symmetric_grasps is not False:
            hands = hand_symmetries(demos.entities, demos.source)
            if hands:
                aligned, self.hands_ = aligned_steps(aligned, fitted[1], hands)
        if len(parts) > 1 and self.symmetric_places is not False:
            symmetries = turn_symmetries(demos.entities, demos.source)
            if symmetries:
                aligned, self.places_ = placed_steps(aligned, fitted[1], symmetries)
        if any(a is not p for a, p in zip(aligned, parts, strict=True)):
            parts, fitted = self._fit_parts(aligned, resting_heights, grasp_approach, by_contact)
        steps, held, resting, approaches = fitted
        self.step_demonstrations_ = parts
        self.steps_ = steps
        self.held_ = held
        self.resting_ = resting
        self.approaches_ = approaches
        # what a predicted scene says of the fingers: the opening during each step
        self.openings_ = [step_openings(part) for part in parts]
        # what an observed scene must show to start each step (reproduce checks it)
        self.starts_ = step_starts(
            self.events_, self.openings_, parts, held, start_openings(demos, self.shown_)
        )
        self.demonstrations_ = demos
        return self

    def _fit_parts(
        self,
        parts: list[DemonstrationSet],
        resting_heights: bool,
        grasp_approach: bool,
        by_contact: bool,
    ):
        """Fit every step's estimator on ``parts`` with the task options given: the parts
        (with the object each step ends closing on, or starts letting go of), and per
        step the estimators, held objects, resting heights and approaches."""
        parts = list(parts)
        # the carrying steps first, then the others, each last first: a step that ends
        # with a grasp learns which object it closes on from the object the next step
        # holds (DemonstrationSet.grasped), one that starts with a release the object it
        # lets go of from the one the step before held (DemonstrationSet.released)
        steps: list = [None] * len(parts)
        held: list[dict] = [{} for _ in parts]
        resting: list[RestingHeights | None] = [None] * len(parts)
        approaches: list[Approach | None] = [None] * len(parts)
        for k in fitting_order(self.events_):
            part = parts[k]
            grasped = grasped_objects(self.events_, k, held[k + 1] if k + 1 < len(parts) else {})
            if not grasped and k + 1 < len(parts) and by_contact:
                grasped = grasped_by_contact(self.events_, k, parts[k + 1])
            released = released_objects(self.events_, k, held[k - 1] if k > 0 else {})
            if grasped or released:
                part = parts[k] = replace(part, grasped=grasped, released=released)
            try:
                estimator = self._fit_step(part, k)
            except InputError as error:
                raise _at_step(error, k + 1, len(parts)) from None
            steps[k] = estimator
            held[k] = dict(getattr(estimator, "held_", {}))
            resting[k] = None
            # a task of one step decides as the same file without openings does
            if len(parts) > 1 and resting_heights:
                carried = {name for name in held[k].values() if name is not None}
                resting[k] = RestingHeights.learn(part, exclude=carried)
            if grasped and len(parts) > 1 and grasp_approach:
                approaches[k] = Approach.learn(part, next(iter(grasped)))
            elif self.place_approach and len(parts) > 1 and self._places(k, len(parts)):
                carrier = next((g for g, o in held[k].items() if o is not None), None)
                if carrier is not None:
                    approaches[k] = Approach.learn(part, carrier)
        return parts, (steps, held, resting, approaches)

    def _places(self, k: int, count: int) -> bool:
        """Whether step ``k`` (0-based) of ``count`` ends putting its object down: it ends
        with a release, or it is the last."""
        return k == count - 1 or self.events_[k][0] == "release"

    def _fit_step(self, part: DemonstrationSet, k: int):
        """Step ``k``'s (0-based) fitted estimator.  A carrying step (after a grasp) whose
        object the method's held test does not find is fitted again with the test of
        :mod:`~imitrec.task.carried` (an object carried a short way), where the method
        takes a ``held_detection``."""
        alone = {"fewest": 1} if len(part.demonstrations) == 1 else {}
        estimator = self._new_estimator().fit(part, **alone)
        if k == 0 or self.events_[k - 1][0] != "grasp":
            return estimator
        gripper = self.events_[k - 1][1]
        if getattr(estimator, "held_", {}).get(gripper) is not None:
            return estimator
        again = self._new_estimator()
        if "held_detection" not in again.get_params():
            return estimator
        detection = carrying_detection(part, gripper, again.get_params()["held_detection"])
        if detection is None:
            return estimator
        return again.set_params(held_detection=detection).fit(part, **alone)

    def reproduce(self, scene: Scene, step: int = 1) -> Plan:
        """The plan from step ``step`` (1-based) to the last, for ``scene``.

        ``scene`` is the state the robot observes before step ``step`` (after step
        ``step - 1`` when closing the loop); each later step starts from the scene
        :func:`predict_scene` makes from the one before.

        Raises
        ------
        ValueError
            If ``step`` is not a step of the task.
        InputError
            If ``scene`` cannot start step ``step`` (the fingers open where the step
            holds an object, closed where it reaches; the object it carries away
            from the gripper: :mod:`imitrec.task.observed`), or a step cannot be
            decided (the message names the step).
        """
        count = self._check_step(step)
        self._check_observed(scene, step)
        plan = Plan(self.method_name)
        current = scene
        for k in range(step - 1, count):
            if self._hands(k):
                decision = self._decide_symmetric(k, [current])[0]
                if isinstance(decision, InputError):
                    raise _at_step(decision, k + 1, count)
                current = self._take_step(plan, k, current, decision)
                continue
            try:
                decision = self.steps_[k].reproduce(self._perceived(k, current))
            except InputError as error:
                raise _at_step(error, k + 1, count) from None
            current = self._take_step(plan, k, current, self._shaped(k, [decision])[0])
        return plan

    def reproduce_many(
        self, scenes: Sequence[Scene], step: int = 1, *, errors: ErrorHandling = "raise"
    ) -> list[Plan]:
        """The plans for many scenes, in order: ``[reproduce(s, step) for s in scenes]``.

        Each step is decided for every scene still being planned at once, by its
        estimator's ``reproduce_many`` (vectorised for ``paper`` and ``robust``),
        then every scene's next one is predicted; the plans are those of
        :meth:`reproduce`.

        Parameters
        ----------
        scenes : sequence of Scene
        step : int
            The step (1-based) every scene is observed before, as for :meth:`reproduce`.
        errors : {"raise", "return"}
            As for :meth:`~imitrec.estimator.Estimator.reproduce_many`: raise the first
            scene's error, or return each scene's ``InputError`` in its place.

        Raises
        ------
        ValueError
            If ``step`` is not a step of the task.
        InputError
            With ``errors="raise"``, for the first scene (the smallest index) that
            :meth:`reproduce` would refuse, with the same message (naming the step)
            and ``error.index`` its 0-based position in ``scenes``.
        """
        count = self._check_step(step)
        results: list = [Plan(self.method_name) for _ in scenes]
        current = list(scenes)
        alive = []
        for i, scene in enumerate(current):
            try:
                self._check_observed(scene, step)
            except InputError as error:
                results[i] = error
                continue
            alive.append(i)
        for k in range(step - 1, count):
            if not alive:
                break
            if self._hands(k):
                decisions = self._decide_symmetric(k, [current[i] for i in alive])
            else:
                decisions = _decide_each(
                    self.steps_[k], [self._perceived(k, current[i]) for i in alive]
                )
            still, decided = [], []
            for i, decision in zip(alive, decisions, strict=True):
                if isinstance(decision, InputError):
                    results[i] = _at_step(decision, k + 1, count)
                    continue
                still.append(i)
                decided.append(decision)
            shaped = decided if self._hands(k) else self._shaped(k, decided)
            for i, decision in zip(still, shaped, strict=True):
                current[i] = self._take_step(results[i], k, current[i], decision)
            alive = still
        return batch_results(results, errors)

    def _perceived(self, k: int, scene: Scene) -> Scene:
        """The scene step ``k`` (0-based) is decided from: ``scene`` with the heights of
        the objects resting on one surface fused (:mod:`imitrec.task.resting`), where
        the step learnt them; ``scene`` itself otherwise."""
        places = getattr(self, "places_", None)  # none for a task fitted before they were
        if places and places[k]:
            scene = places[k].scene(scene)
        resting = self.resting_[k]
        return scene if resting is None else resting.fuse(scene)

    def _hands(self, k: int) -> StepHands:
        """Step ``k``'s (0-based) symmetric hands (none for a task fitted before they were)."""
        hands = getattr(self, "hands_", None)
        return hands[k] if hands else StepHands()

    def _decide_symmetric(self, k: int, scenes: list[Scene]) -> list:
        """Step ``k``'s (0-based) decision (or ``InputError``) for each of ``scenes``, its
        hands declared symmetric (:mod:`imitrec.task.symmetric_grasps`): decided from
        every variant of the scene (:meth:`StepHands.variants`) at once, shaped, handed
        back in the hands' own axes; per scene the one that turns its free hands least
        (the scene as it is on a tie), the first variant's error if all are refused."""
        hands = self._hands(k)
        owners, turns, variants = [], [], []
        for i, scene in enumerate(scenes):
            for chosen in hands.variants(scene):
                owners.append(i)
                turns.append(chosen)
                variants.append(self._perceived(k, hands.held_aligned(turned_scene(scene, chosen))))
        decided = _decide_each(self.steps_[k], variants)
        ok = [j for j, d in enumerate(decided) if not isinstance(d, InputError)]
        for j, d in zip(ok, self._shaped(k, [decided[j] for j in ok]), strict=True):
            decided[j] = turned_decision(d, turns[j])
        out: list = [None] * len(scenes)
        best = [np.inf] * len(scenes)
        for i, d in zip(owners, decided, strict=True):
            if isinstance(d, InputError):
                out[i] = d if out[i] is None else out[i]
                continue
            turn = least_turn(scenes[i], d, list(hands.free))
            if turn < best[i]:
                out[i], best[i] = d, turn
        return out

    def _check_observed(self, scene: Scene, step: int) -> None:
        """InputError if the observed ``scene`` disagrees with step ``step``'s start (a
        symmetric hand's grasp compared as the demonstrations hold the object)."""
        count = len(self.steps_)
        hands = self._hands(step - 1)
        scene = hands.held_aligned(turned_scene(scene, hands.held_as_shown(scene)))
        try:
            check_start(self.starts_[step - 1], scene, step, self.held_[step - 1])
        except InputError as error:
            raise _at_step(error, step, count) from None

    def _check_step(self, step: int) -> int:
        """The number of steps; ``ValueError`` if ``step`` is not one of them."""
        count = len(self.steps_)
        if not 1 <= step <= count:
            raise ValueError(f"step must be between 1 and {count}, got {step}")
        return count

    def _shaped(self, k: int, decisions: list[Decision]) -> list[Decision]:
        """Step ``k``'s (0-based) decisions with the approach the step learnt
        (:mod:`imitrec.task.approach`; their trajectories built together), or as they are."""
        approach = self.approaches_[k]
        return decisions if approach is None else approach.shape_many(decisions)

    def _take_step(self, plan: Plan, k: int, current: Scene, decision: Decision) -> Scene:
        """Append step ``k`` (0-based), decided from ``current``, to ``plan``; the scene
        the next step starts from (``current`` after the last step)."""
        gripper = decision.binding.get("gripper") or next(iter(decision.goal))
        held = self.held_[k].get(gripper)
        plan.steps.append(Step(k + 1, decision, held, self.grips_[k], current))
        if k + 1 < len(self.steps_):
            return predict_scene(current, decision, gripper, held, self.openings_[k + 1])
        return current


def predict_scene(
    scene: Scene,
    decision: Decision,
    gripper: str,
    held: str | None,
    openings: dict[str, float] | None = None,
) -> Scene:
    """The scene after ``decision`` is carried out from ``scene``.

    The gripper stands at its goal; the object it held moves with it -- to its goal
    in the decision, or, where the decision gives none, by the grasp seen in
    ``scene`` (its pose in the gripper frame); every other object stays where it
    was (a released object where it was put, an object about to be grasped where
    it lies).  ``openings`` (end effector -> finger distance) replace the scene's.
    An entity the scene gives without orientation stays so: moving it does not
    make its heading known.  Poses ``(7,)`` ``[x, y, z, qx, qy, qz, qw]``.
    """
    poses = {name: np.array(pose, dtype=float) for name, pose in scene.poses.items()}
    goal = decision.goal
    if held is not None and held not in goal and held in poses and gripper in poses:
        start_gripper, start_held = poses[gripper], poses[held]
        if not (pose_is_missing(start_gripper) or pose_is_missing(start_held)):
            grasp = relative_pose(start_held, start_gripper)
            poses[held] = compose(np.asarray(goal[gripper]), grasp)
    for name, pose in goal.items():
        poses[name] = np.array(pose, dtype=float)
    return Scene(
        scene.frame,
        poses,
        dict(scene.entities),
        scene.source,
        scene.where,
        {**scene.openings, **(openings or {})},
        scene.unoriented,
    )


def grasped_objects(
    events: list[tuple[str, str]], k: int, next_held: dict[str, str | None]
) -> dict[str, str]:
    """End effector -> the object step ``k`` (0-based) ends closing on: where the
    step ends with a grasp (``events[k]``), the object the next step holds
    (``next_held``, its held detection); empty otherwise."""
    if k >= len(events):
        return {}
    kind, end_effector = events[k]
    obj = next_held.get(end_effector)
    return {end_effector: obj} if kind == "grasp" and obj is not None else {}


def released_objects(
    events: list[tuple[str, str]], k: int, previous_held: dict[str, str | None]
) -> dict[str, str]:
    """End effector -> the object step ``k`` (0-based) starts letting go of: where the
    step starts with a release (``events[k - 1]``), the object the step before held
    (``previous_held``, its held detection); empty otherwise."""
    if k == 0 or k > len(events):
        return {}
    kind, end_effector = events[k - 1]
    obj = previous_held.get(end_effector)
    return {end_effector: obj} if kind == "release" and obj is not None else {}


def _ties_by_contact(estimator) -> bool:
    """Whether ``estimator`` decides ties by contact, and so can learn a step from one
    demonstration (:meth:`~imitrec.method.what_to_imitate.WhatToImitate.fit`'s
    ``fewest``)."""
    get = getattr(estimator, "get_params", None)
    return bool(get and get().get("contact_ties"))


def fitting_order(events: list[tuple[str, str]]) -> list[int]:
    """The order the steps (0-based) of a task with ``events`` are fitted in: those that
    start with a grasp (carrying), then the others, each group last first -- so that a
    step's neighbours' held objects are known when it is fitted
    (:func:`grasped_objects`, :func:`released_objects`)."""
    steps = reversed(range(len(events) + 1))
    carrying = [k > 0 and events[k - 1][0] == "grasp" for k in range(len(events) + 1)]
    ordered = list(steps)
    return [k for k in ordered if carrying[k]] + [k for k in ordered if not carrying[k]]


def step_openings(part: DemonstrationSet) -> dict[str, float]:
    """End effector -> its opening during one step: the mean over the demonstrations of
    the median of the step's samples (the open or closed level the step is in)."""
    out = {}
    for name in sorted({n for d in part.demonstrations for n in d.openings}):
        medians = [
            np.nanmedian(d.openings[name])
            for d in part.demonstrations
            if name in d.openings and np.isfinite(d.openings[name]).any()
        ]
        if medians:
            out[name] = float(np.mean(medians))
    return out


def _decide_each(estimator, scenes: list[Scene]) -> list:
    """Every scene's decision or ``InputError``, in batch where the estimator can."""
    if hasattr(estimator, "reproduce_many"):
        return estimator.reproduce_many(scenes, errors="return")
    out: list = []
    for scene in scenes:
        try:
            out.append(estimator.reproduce(scene))
        except InputError as error:
            out.append(error)
    return out


def _at_step(error: InputError, number: int, count: int) -> InputError:
    """``error`` saying which step it is about (unchanged for a one-step task)."""
    if count == 1:
        return error
    where = f"{error.where} (step {number})" if error.where else f"step {number}"
    return InputError(error.source, where, error.what)
