"""Whole-task scenarios: recordings with grasps and releases, judged step by step.

A :class:`TaskScenario` is a sequence of :class:`StepSpec` -- *reach* an object and
close the fingers on it, *carry* the held object to a spot and open (or keep
holding it), *withdraw* above what was just put down -- over a tabletop of the
sizes of :mod:`imitrec.sim.tabletop`.  Its demonstrations are whole recordings:
every sample carries the gripper's opening (``Demonstration.openings``), which
closes at each grasp and opens at each release; the method never sees the steps,
the task layer finds them in the openings.

The gripper (:data:`OPEN`, :class:`Graspable`)
    Two parallel fingers closing along the gripper's own y axis, open
    :data:`OPEN` = 12 cm apart (a stroke for mugs: 2 cm to spare either side of
    the 8 cm cup), 5 cm long below the gripper's origin.  Closed on
    an object they stand at the object's width across them; closed on nothing, at
    :data:`CLOSED_EMPTY`.

Grasp tolerance (:meth:`Graspable.closes_around`)
    When the fingers close, the object's centre, in the gripper frame, is compared
    with the nominal grasp point ``(0, 0, -depth)``.  The fingers close around the
    object iff

    * across the fingers (gripper y): ``|dy| <= (OPEN - width) / 2`` -- the object
      lies between the open fingers (2 cm for the cup, 4 cm for a block,
      4.5 cm for the fork);
    * along the finger pads (gripper x): ``|dx| <= along`` (cup 2 cm, block
      1.2 cm, fork 6 cm);
    * vertically: ``|dz| <= vertical`` (cup 2 cm, block 1 cm, fork 6 mm);
    * for an object with faces (block: 90° symmetry, fork: 180°), the yaw of the
      object in the gripper frame is within 15° of a face-on grasp.

    A grasp outside the tolerance fails: nothing is held and the object is not
    carried.  The teacher's grasps always succeed (a person who misses grasps
    again: the imprecision is redrawn until it closes around the object).

The teacher (:class:`~imitrec.sim.teacher.Teacher`, plus)
    *Reach*: the hand rises straight up 6-8 cm (clear of what it may just have
    let go), goes to a pre-grasp point 6-8 cm above the grasp, then straight down,
    each vertical move in ``U(1, 1.5)`` s.  Where it closes on the object varies: the
    grasp point moves ``U(-v, v)`` along the pads and vertically (:attr:`Graspable.variation`),
    then the hand's imprecision (3 mm, 2°) is added.  The fingers close slowly,
    over ``U(0.5, 1.0)`` s with a minimum-jerk profile, while the hand trembles
    (1 mm per axis per sample).  *Carry*: the lifted path of the single-motion
    scenarios; the hand stops, then the fingers open over ``U(0.3, 0.6)`` s.
    *Withdraw*: straight up ``U(8, 12)`` cm above the released object's grasp.
    A released object comes to rest on what is under it (the highest surface
    under its centre within 2 cm of its bottom: upright, at rest on it);
    otherwise it stays where it was let go (and its step fails).
Observation
    Every pose with the marker noise of :mod:`imitrec.sim.noise`; the opening with
    Gaussian noise of :data:`OPENING_NOISE` (a gripper joint), clipped at 0.

Success on the true state (:meth:`TaskScenario.step_success`)
    reach: the fingers closed around the object named by the step;
    carry: the carried object's centre within the spot's tolerances (horizontal,
    vertical), upright (tilt at most 20°), and released if the step opens (still
    held if it does not); withdraw: nothing held, the fingertips at least 2 cm above
    the released object's top, within 10 cm of it horizontally.  The whole task
    succeeds when every step does.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, replace
from typing import ClassVar, Literal

import numpy as np

from ..poses import compose, pose_from_xyz_yaw, relative_pose, wrap_angle, yaw_of
from ..scene import Demonstration, DemonstrationSet, Entity, Scene
from .noise import MarkerNoise, observe
from .scenario import GRIPPER
from .tabletop import (
    BLOCK,
    CUP,
    FORK,
    GRIPPER_DEMO_START,
    GRIPPER_WORKSPACE,
    TABLE_HEIGHT,
    TABLE_HEIGHT_JITTER,
    Shape,
    Workspace,
    horizontal_distance,
    point_in,
    sample_table_height,
    tilt_deg,
)
from .teacher import Teacher, minimum_jerk, minimum_jerk_phase

OPEN = 0.12
"""Finger distance of the open gripper (m)."""
CLOSED_EMPTY = 0.0
"""Finger distance of a gripper closed on nothing (m)."""
FINGER_LENGTH = 0.05
"""Fingers reach this far below the gripper's origin (m)."""
OPENING_NOISE = 0.0005
"""Sigma of the observed opening (m)."""
MAX_TILT = 20.0
"""A placed object counts as upright when tilted at most this (degrees)."""
SETTLE_GAP = 0.02
"""A released object rests on a surface within this of its bottom (m)."""
CLEARANCE = 0.02
"""A withdrawn gripper's fingertips are at least this above the released object (m)."""
WITHDRAW_REACH = 0.10
"""... and at most this far from it horizontally (m)."""

StepKind = Literal["reach", "carry", "withdraw"]


@dataclass(frozen=True)
class Graspable:
    """How the gripper closes on an object of one category (see the module docstring).

    Attributes
    ----------
    depth : float
        Height of the gripper's origin above the object's centre at the nominal grasp (m).
    width : float
        The object's extent across the fingers, face-on (m): the closed opening.
    along, vertical : float
        Tolerances (m) of the object's centre along the pads and vertically.
    symmetry : float or None
        Yaw symmetry of the faces (degrees); None for a round object.
    yaw_tolerance : float
        Degrees off a face-on grasp that still close around it.
    variation : (float, float)
        Half-widths (m) of the teacher's uniform choice of the grasp point along the
        pads and vertically.
    """

    depth: float
    width: float
    along: float
    vertical: float
    symmetry: float | None = None
    yaw_tolerance: float = 15.0
    variation: tuple[float, float] = (0.0, 0.0)

    @property
    def across(self) -> float:
        """Tolerance (m) across the fingers: the object fits between the open fingers."""
        return (OPEN - self.width) / 2

    def face_yaw(self, yaw: float) -> float:
        """The face-on gripper yaw (radians) closest to 0 for an object at ``yaw``."""
        if self.symmetry is None:
            return 0.0
        period = np.deg2rad(self.symmetry)
        return float(yaw - period * np.round(yaw / period))

    def closes_around(self, relative: np.ndarray) -> bool:
        """Whether fingers closing with the object at ``relative`` ``(7,)`` (its pose in
        the gripper frame) close around it."""
        dx, dy, dz = relative[:3] - np.array([0.0, 0.0, -self.depth])
        if abs(dx) > self.along or abs(dy) > self.across or abs(dz) > self.vertical:
            return False
        if tilt_deg(relative) > self.yaw_tolerance:
            return False
        if self.symmetry is not None:
            off = abs(self.face_yaw(float(yaw_of(relative[3:]))))
            return bool(np.rad2deg(off) <= self.yaw_tolerance)
        return True


GRASPABLE: dict[str, Graspable] = {
    "cup": Graspable(depth=0.07, width=2 * CUP.radius, along=0.02, vertical=0.02,
                     variation=(0.0, 0.01)),
    "block": Graspable(depth=0.035, width=BLOCK.width, along=0.012, vertical=0.01,
                       symmetry=90.0, variation=(0.004, 0.004)),
    "fork": Graspable(depth=0.05, width=FORK.width, along=0.06, vertical=0.006,
                      symmetry=180.0, variation=(0.03, 0.0)),
}  # fmt: skip
"""How each graspable category is grasped (by the entity's ``category`` property)."""


@dataclass(frozen=True)
class StepSpec:
    """One step of a task: what the teacher does and what the gripper does at its end.

    Attributes
    ----------
    kind : {"reach", "carry", "withdraw"}
    obj : str
        reach: the object to grasp; carry: the object carried; withdraw: the object
        just released, to withdraw from.
    grip : {"close", "open"} or None
        What the gripper does at the step's end (reach closes, carry opens or keeps
        holding, withdraw does nothing).
    label : str
        Words for reports, e.g. ``"grasp the cup"``.
    """

    kind: StepKind
    obj: str
    grip: str | None
    label: str


@dataclass(frozen=True)
class Spot:
    """Where a carried object belongs: its centre ``(3,)``, tolerances, its yaw if it matters.

    ``yaw`` (radians, torso frame) is the yaw the teacher gives the object, with
    ``yaw_symmetry`` degrees of symmetry; ``yaw_tolerance`` (degrees) is judged only
    when it is not None.
    """

    centre: np.ndarray
    horizontal: float
    vertical: float
    yaw: float | None = None
    yaw_symmetry: float = 360.0
    yaw_tolerance: float | None = None


@dataclass(frozen=True, eq=False)
class TaskState:
    """The true state of the world between two steps.

    Attributes
    ----------
    poses : dict of str to ndarray, shape (7,)
        Every entity's true pose (torso frame).
    table_z : float
        Height of the table top (m).
    held : str or None
        The object between the closed fingers.
    grasp : ndarray, shape (7,), or None
        The held object's true pose in the gripper frame.
    opening : float
        The finger distance (m).
    """

    poses: dict[str, np.ndarray]
    table_z: float
    held: str | None = None
    grasp: np.ndarray | None = None
    opening: float = OPEN


@dataclass(frozen=True, eq=False)
class TaskCase:
    """A start state for the robot: what it perceives (``scene``) and the truth."""

    __test__: ClassVar[bool] = False

    scene: Scene
    truth: TaskState


@dataclass(frozen=True, eq=False)
class StepOutcome:
    """What one executed step did: the state after it and whether its rule holds."""

    state: TaskState
    success: bool


@dataclass(frozen=True, kw_only=True, eq=False)
class TaskScenario(ABC):
    """A whole task: its steps, start states, a teacher, observation and success rules.

    Attributes are those of :class:`~imitrec.sim.scenario.Scenario` where they share a
    name (``name``, ``description``, ``frame``, ``pool_size``, ``demo_counts``,
    ``noise``, ``teacher``, table and gripper ranges); :attr:`steps` is the
    task's sequence.
    """

    name: str
    description: str
    frame: str = "torso"
    pool_size: int = 10
    demo_counts: tuple[int, ...] = (5, 10)
    noise: MarkerNoise = MarkerNoise()
    teacher: Teacher = Teacher()
    table_height: float = TABLE_HEIGHT
    table_height_jitter: float = TABLE_HEIGHT_JITTER
    gripper_demo: Workspace = GRIPPER_DEMO_START
    gripper_test: Workspace = GRIPPER_WORKSPACE
    tremor: float = 0.001  # m, the hand's jitter per sample while the fingers move
    close_time: tuple[float, float] = (0.5, 1.0)  # s
    open_time: tuple[float, float] = (0.3, 0.6)  # s
    pregrasp: tuple[float, float] = (0.06, 0.08)  # m above the grasp
    descent: tuple[float, float] = (1.0, 1.5)  # s
    withdraw: tuple[float, float] = (0.08, 0.12)  # m up
    stop_early: float = 0.0
    """Share of the recordings that stop early, as recordings stopped when the task
    succeeded do: recording ``i`` (from 0) stops iff ``floor((i + 1) F) > floor(i F)``
    (the share ``F`` spread evenly over the pool: 4 of 10 for 0.4, the 3rd, 5th, 8th
    and 10th), at a sample drawn uniformly from the end of its first grasp to the
    start of its last release, after every other draw of the recording: it ends
    holding an object, or between two of the task's steps, before the task is
    done.  A task without a release (``task_hand_over``) has no release to stop
    before: its recordings stay whole.  0: every recording whole; the whole
    recordings are the same either way."""

    whole_task: ClassVar[bool] = True
    """Marks a whole-task scenario (the single-motion ones have no such attribute)."""

    # ------------------------------------------------------------------ to define

    @property
    @abstractmethod
    def entities(self) -> dict[str, Entity]:
        """Every entity (not the robot frame), in order."""

    @property
    @abstractmethod
    def steps(self) -> tuple[StepSpec, ...]:
        """The task's steps, in order."""

    @abstractmethod
    def objects_for_demonstration(
        self, rng: np.random.Generator, index: int, table_z: float
    ) -> dict[str, np.ndarray]:
        """True start poses of every object in demonstration ``index``."""

    @abstractmethod
    def objects_for_test(self, rng: np.random.Generator, table_z: float) -> dict[str, np.ndarray]:
        """True start poses of every object in a test case."""

    @abstractmethod
    def spot(self, step: StepSpec, state: TaskState, rng: np.random.Generator | None) -> Spot:
        """Where the object carried in ``step`` belongs in ``state`` (``rng``: the
        teacher's own choice within it; None for the rule's nominal spot)."""

    # ------------------------------------------------------------------ geometry

    def shape(self, name: str) -> Shape:
        """The :class:`~imitrec.sim.tabletop.Shape` of object ``name`` (by its category)."""
        from .tabletop import BOX, COASTER, PLATE

        shapes = {"cup": CUP, "block": BLOCK, "fork": FORK, "coaster": COASTER,
                  "plate": PLATE, "box": BOX}  # fmt: skip
        return shapes[str(self.entities[name].properties["category"])]

    def graspable(self, name: str) -> Graspable:
        """How object ``name`` is grasped."""
        return GRASPABLE[str(self.entities[name].properties["category"])]

    def objects(self) -> list[str]:
        return [n for n, e in self.entities.items() if e.kind == "object"]

    def grasped_object(
        self, state: TaskState, gripper: np.ndarray
    ) -> tuple[str, np.ndarray] | None:
        """The object the fingers close around with the gripper at ``gripper`` ``(7,)``,
        and its pose in the gripper frame; None if they close on nothing."""
        best = None
        for name in self.objects():
            category = str(self.entities[name].properties.get("category"))
            if category not in GRASPABLE or name not in state.poses or name == state.held:
                continue
            relative = relative_pose(state.poses[name], gripper)
            if self.graspable(name).closes_around(relative):
                distance = float(np.linalg.norm(relative[:2]))
                if best is None or distance < best[2]:
                    best = (name, relative, distance)
        return None if best is None else (best[0], best[1])

    def support_top(self, state: TaskState, name: str, pose: np.ndarray) -> float | None:
        """The highest surface under ``pose``'s centre within :data:`SETTLE_GAP` of the
        bottom of object ``name`` at ``pose``, or None."""
        bottom = self.shape(name).bottom_z(pose)
        tops = [state.table_z]
        for other in self.objects():
            if other == name or other not in state.poses:
                continue
            shape, at = self.shape(other), state.poses[other]
            local = relative_pose(pose, at)
            inside = (
                np.hypot(*local[:2]) <= shape.radius
                if shape.radius is not None
                else abs(local[0]) <= shape.length / 2 and abs(local[1]) <= shape.width / 2
            )
            if inside:
                tops.append(shape.top_z(at))
        near = [t for t in tops if abs(bottom - t) <= SETTLE_GAP]
        return max(near) if near else None

    def settle(self, state: TaskState, name: str) -> dict[str, np.ndarray]:
        """Poses after object ``name`` was let go: at rest, upright, on what is under it."""
        poses = dict(state.poses)
        pose = poses[name]
        top = self.support_top(state, name, pose)
        if top is not None and tilt_deg(pose) <= MAX_TILT:
            z = top + self.shape(name).height / 2
            poses[name] = pose_from_xyz_yaw([pose[0], pose[1], z], float(yaw_of(pose[3:])))
        return poses

    # ------------------------------------------------------------------ execution

    def apply(self, state: TaskState, gripper: np.ndarray, grip: str | None) -> TaskState:
        """The true state after the gripper moves to ``gripper`` ``(7,)`` and does ``grip``.

        A held object moves with the gripper by its true grasp.  ``"close"`` holds
        the object the fingers close around (:meth:`grasped_object`), or nothing;
        ``"open"`` lets the held object go, and it settles (:meth:`settle`).
        """
        poses = dict(state.poses)
        poses[GRIPPER] = np.asarray(gripper, dtype=float)
        if state.held is not None:
            poses[state.held] = compose(poses[GRIPPER], state.grasp)
        moved = replace(state, poses=poses)
        if grip == "close" and state.held is None:
            found = self.grasped_object(moved, poses[GRIPPER])
            if found is None:
                return replace(moved, opening=CLOSED_EMPTY)
            name, grasp = found
            return replace(moved, held=name, grasp=grasp, opening=self.graspable(name).width)
        if grip == "open":
            released = replace(moved, held=None, grasp=None, opening=OPEN)
            if state.held is not None:
                released = replace(released, poses=self.settle(released, state.held))
            return released
        return moved

    def step_success(self, index: int, before: TaskState, after: TaskState) -> bool:
        """Whether step ``index`` (0-based) achieved its part, on the true states."""
        step = self.steps[index]
        if step.kind == "reach":
            return after.held == step.obj
        if step.kind == "carry":
            if before.held != step.obj:
                return False
            if (step.grip == "open") != (after.held is None):
                return False
            return self.in_spot(after.poses[step.obj], self.spot(step, before, None))
        tips = after.poses[GRIPPER][2] - FINGER_LENGTH
        pose = after.poses[step.obj]
        return bool(
            after.held is None
            and tips >= self.shape(step.obj).top_z(pose) + CLEARANCE
            and horizontal_distance(after.poses[GRIPPER], pose) <= WITHDRAW_REACH
        )

    @staticmethod
    def in_spot(pose: np.ndarray, spot: Spot) -> bool:
        """The object at ``pose`` ``(7,)`` is where ``spot`` says, upright."""
        if horizontal_distance(pose, spot.centre) > spot.horizontal:
            return False
        if abs(pose[2] - spot.centre[2]) > spot.vertical or tilt_deg(pose) > MAX_TILT:
            return False
        if spot.yaw_tolerance is not None:
            period = np.deg2rad(spot.yaw_symmetry)
            off = wrap_angle(float(yaw_of(pose[3:])) - spot.yaw)
            off = abs(off - period * np.round(off / period))
            return bool(np.rad2deg(off) <= spot.yaw_tolerance)
        return True

    def run(self, case: TaskCase, goals: list[tuple[np.ndarray, str | None]]) -> list[StepOutcome]:
        """Execute the gripper goals ``(pose (7,), grip)`` of consecutive steps on the truth.

        Returns one :class:`StepOutcome` per goal given (at most one per step).
        """
        state, out = case.truth, []
        for k, (gripper, grip) in enumerate(goals[: len(self.steps)]):
            after = self.apply(state, gripper, grip)
            out.append(StepOutcome(after, self.step_success(k, state, after)))
            state = after
        return out

    # ------------------------------------------------------------------ the teacher

    def intended_goal(self, step: StepSpec, state: TaskState, rng: np.random.Generator):
        """The gripper pose ``(7,)`` the teacher aims at for ``step`` in ``state``."""
        if step.kind == "reach":
            pose, spec = state.poses[step.obj], self.graspable(step.obj)
            yaw = float(yaw_of(pose[3:]))
            if spec.symmetry is None:  # round: a comfortable yaw
                gripper_yaw = self.teacher.choose_yaw(rng)
            else:  # face-on, the turn closest to the torso's
                gripper_yaw = spec.face_yaw(yaw)
            along, up = (rng.uniform(-v, v) if v else 0.0 for v in spec.variation)
            grasp_point = point_in(pose_from_xyz_yaw(pose[:3], gripper_yaw), [along, 0.0, 0.0])
            origin = grasp_point + np.array([0.0, 0.0, spec.depth + up])
            return pose_from_xyz_yaw(origin, gripper_yaw)
        if step.kind == "carry":
            spot = self.spot(step, state, rng)
            grasp_yaw = float(yaw_of(state.grasp[3:]))
            if spot.yaw is None:
                gripper_yaw = self.teacher.choose_yaw(rng)
            else:
                gripper_yaw = spot.yaw - grasp_yaw
            at_origin = pose_from_xyz_yaw([0.0, 0.0, 0.0], gripper_yaw)
            offset = compose(at_origin, state.grasp)[:3]
            return pose_from_xyz_yaw(spot.centre - offset, gripper_yaw)
        gripper = state.poses[GRIPPER]
        up = rng.uniform(*self.withdraw)
        return np.concatenate([gripper[:3] + [0.0, 0.0, up], gripper[3:]])

    def _teacher_goal(self, step: StepSpec, state: TaskState, rng: np.random.Generator):
        """The teacher's goal with the hand's imprecision; grasps are redone until they hold."""
        for _ in range(100):
            goal = self.teacher.imprecise(self.intended_goal(step, state, rng), rng)
            if step.kind != "reach":
                return goal
            found = self.grasped_object(state, goal)
            if found is not None and found[0] == step.obj:
                return goal
        raise RuntimeError(f"{self.name}: the teacher cannot grasp {step.obj}")

    def _segment(self, step: StepSpec, start: np.ndarray, goal: np.ndarray, rng):
        """The hand's path ``(N, 7)`` (first row ``start``) of one step, at the teacher's rate."""
        teacher = self.teacher
        if step.kind == "reach":
            # the hand rises straight up first (clear of what it may just have let go)
            rise = start.copy()
            rise[2] += rng.uniform(*self.pregrasp)
            samples = int(round(rng.uniform(*self.descent) * teacher.rate)) + 1
            up = np.repeat(start[None, :], samples, axis=0)
            up[:, :3] = minimum_jerk(start[:3], rise[:3], np.linspace(0.0, 1.0, samples))
            above = goal.copy()
            above[2] += rng.uniform(*self.pregrasp)
            _, over = teacher.path(rise, above, rng, lifted=False)
            first = np.concatenate([up, over[1:]])
            samples = int(round(rng.uniform(*self.descent) * teacher.rate)) + 1
            s = minimum_jerk_phase(np.linspace(0.0, 1.0, samples))
            down = np.repeat(goal[None, :], samples, axis=0)
            down[:, :3] = above[:3] + s[:, None] * (goal[:3] - above[:3])
            return np.concatenate([first, down[1:]])
        if step.kind == "carry":
            return teacher.path(start, goal, rng, lifted=True)[1]
        samples = int(round(rng.uniform(*self.descent) * teacher.rate)) + 1
        tau = np.linspace(0.0, 1.0, samples)
        path = np.repeat(goal[None, :], samples, axis=0)
        path[:, :3] = minimum_jerk(start[:3], goal[:3], tau)
        path[0] = start
        return path

    def _gripper_action(self, duration, rng, gripper, width_from, width_to):
        """Samples ``(N, 7)`` of a trembling still hand and its opening ``(N,)``."""
        samples = max(2, int(round(rng.uniform(*duration) * self.teacher.rate)))
        s = minimum_jerk_phase(np.linspace(0.0, 1.0, samples + 1)[1:])
        poses = np.repeat(gripper[None, :], samples, axis=0)
        poses[:, :3] += rng.normal(0.0, self.tremor, size=(samples, 3))
        poses[-1] = gripper  # the fingers have closed (or opened) where the hand ended
        return poses, width_from + s * (width_to - width_from)

    def demonstrate(self, rng: np.random.Generator, index: int) -> tuple[Demonstration, list]:
        """Demonstration ``index``: the observed recording and the true states after each step.

        Returns
        -------
        Demonstration
            With ``openings[GRIPPER]`` ``(T,)``.
        list of TaskState
            The true start state, then the state after each step.
        """
        table_z = self.table_height
        poses = self.objects_for_demonstration(rng, index, table_z)
        poses = {GRIPPER: self.gripper_demo.sample(rng, table_z), **poses}
        state = TaskState(poses, table_z)
        states = [state]
        names = self.objects()
        hand, opening = [poses[GRIPPER][None, :]], [np.array([OPEN])]
        objects = {name: [poses[name][None, :]] for name in names}
        grasped_at = released_at = None  # the first grasp's end, the last release's start
        for step in self.steps:
            goal = self._teacher_goal(step, state, rng)
            path = self._segment(step, state.poses[GRIPPER], goal, rng)[1:]
            hand.append(path)
            opening.append(np.full(len(path), state.opening))
            for name in names:
                if name == state.held:
                    objects[name].append(compose(path, state.grasp))
                else:
                    objects[name].append(np.repeat(state.poses[name][None, :], len(path), 0))
            after = self.apply(state, goal, step.grip)
            if step.grip is not None:
                duration = self.close_time if step.grip == "close" else self.open_time
                still, widths = self._gripper_action(
                    duration, rng, goal, state.opening, after.opening
                )
                if step.grip == "open":
                    released_at = sum(len(h) for h in hand)
                elif grasped_at is None:
                    grasped_at = sum(len(h) for h in hand) + len(still) - 1
                hand.append(still)
                opening.append(widths)
                # closing: the object rests until the fingers have closed; opening:
                # the object is let go at once and rests where it settled
                rest = state if step.grip == "close" else after
                for name in names:
                    track = np.repeat(rest.poses[name][None, :], len(still), 0)
                    track[-1] = after.poses[name]
                    objects[name].append(track)
            states.append(after)
            state = after
        gripper = np.concatenate(hand)
        openings = np.concatenate(opening)
        times = np.arange(len(gripper)) / self.teacher.rate
        tracks = {GRIPPER: gripper, **{n: np.concatenate(objects[n]) for n in names}}
        kinds = {name: entity.kind for name, entity in self.entities.items()}
        observed = observe({n: tracks[n] for n in self.entities}, kinds, self.noise, rng)
        noisy = np.clip(openings + rng.normal(0.0, OPENING_NOISE, size=len(openings)), 0.0, None)
        demo = Demonstration(f"demo-{index + 1:02d}", times, observed, {GRIPPER: noisy})
        stops = np.floor((index + 1) * self.stop_early) > np.floor(index * self.stop_early)
        if self.stop_early > 0 and stops and grasped_at is not None and released_at is not None:
            demo = _stopped(demo, int(rng.integers(grasped_at, max(grasped_at, released_at) + 1)))
        return demo, states

    def demonstration_pool(
        self, rng: np.random.Generator, *, return_truth: bool = False
    ) -> DemonstrationSet | tuple[DemonstrationSet, list[list[TaskState]]]:
        """The :attr:`pool_size` recordings (demonstration ``i`` from child ``i`` of ``rng``)."""
        demos, truths = [], []
        for index, child in enumerate(rng.spawn(self.pool_size)):
            demo, states = self.demonstrate(child, index)
            demos.append(demo)
            truths.append(states)
        pool = DemonstrationSet(self.name, self.frame, dict(self.entities), demos)
        return (pool, truths) if return_truth else pool

    # ------------------------------------------------------------------ test cases

    def test_state(self, rng: np.random.Generator) -> TaskState:
        """A true test start state: the test ranges, the table height varied, fingers open."""
        table_z = sample_table_height(rng, self.table_height, self.table_height_jitter)
        objects = self.objects_for_test(rng, table_z)
        return TaskState({GRIPPER: self.gripper_test.sample(rng, table_z), **objects}, table_z)

    def perceive(self, state: TaskState, rng: np.random.Generator) -> Scene:
        """The scene the robot observes in ``state``: poses and its opening, with noise."""
        names = [name for name in self.entities if name in state.poses]
        kinds = {name: entity.kind for name, entity in self.entities.items()}
        observed = observe({n: state.poses[n][None, :] for n in names}, kinds, self.noise, rng)
        opening = max(0.0, state.opening + float(rng.normal(0.0, OPENING_NOISE)))
        return Scene(
            self.frame,
            {name: track[0] for name, track in observed.items()},
            openings={GRIPPER: opening},
        )

    def test_case(self, rng: np.random.Generator) -> TaskCase:
        state = self.test_state(rng)
        return TaskCase(self.perceive(state, rng), state)

    def test_cases(self, rng: np.random.Generator, count: int) -> list[TaskCase]:
        return [self.test_case(rng) for _ in range(count)]

    def teacher_goals(self, case: TaskCase, rng: np.random.Generator | None = None):
        """The rule's own goals ``(pose, grip)`` for every step of ``case`` (no imprecision)."""
        rng = rng or np.random.default_rng(0)
        state, goals = case.truth, []
        for step in self.steps:
            goal = self.intended_goal(step, state, rng)
            goals.append((goal, step.grip))
            state = self.apply(state, goal, step.grip)
        return goals


def _stopped(demo: Demonstration, last: int) -> Demonstration:
    """``demo`` as a recording stopped at sample ``last`` (included)."""
    keep = slice(0, last + 1)
    return Demonstration(
        demo.name,
        demo.times[keep].copy(),
        {name: track[keep].copy() for name, track in demo.poses.items()},
        {name: values[keep].copy() for name, values in demo.openings.items()},
    )
