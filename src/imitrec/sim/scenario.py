"""What every simulated scenario is: start states, a teacher, observation and a judge.

A :class:`Scenario` produces only the data model of :mod:`imitrec.scene`
(:class:`~imitrec.scene.DemonstrationSet` and :class:`~imitrec.scene.Scene`) and
judges goal poses against the true state; nothing of it is visible to the method.

Protocol (the paper's, section V): a demonstration starts from a state drawn from
the scenario's *demonstration* ranges (central sub-ranges, table at -0.25 m), the
teacher moves the gripper to the goal its rule prescribes (with a hand's
imprecision, :mod:`imitrec.sim.teacher`), and the robot records every sample with
observation noise (:mod:`imitrec.sim.noise`).  A test case starts from the wider
*test* ranges (table height ±5 cm); the robot perceives it with the same noise and
proposes a goal, which :meth:`Scenario.success` judges on the *true* state: the held
object's true final pose is ``goal["gripper"]`` composed with the true grasp.

Randomness comes only from the ``numpy.random.Generator`` passed in.  The pool of
demonstrations draws demonstration ``i`` from the ``i``-th child of
``rng.spawn(pool_size)``, so demonstration ``i`` is the same whatever the pool size,
and a pool and test cases drawn from one generator are independent streams.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ..errors import InputError
from ..poses import compose, pose_from_xyz_yaw
from ..scene import Demonstration, DemonstrationSet, Entity, Scene
from .noise import MarkerNoise, observe
from .tabletop import (
    GRIPPER_DEMO_START,
    GRIPPER_WORKSPACE,
    TABLE_HEIGHT,
    TABLE_HEIGHT_JITTER,
    Workspace,
    sample_table_height,
)
from .teacher import Grasp, Teacher, carried

GRIPPER = "gripper"
"""Name of the end effector in every built-in scenario."""


@dataclass(frozen=True, eq=False)
class WorldState:
    """The true state of the world at the start of an action.

    Attributes
    ----------
    poses : dict of str to ndarray, shape (7,)
        True poses in the torso frame of every entity present (an absent entity,
        such as the removed fork, has no entry).
    table_z : float
        Height of the table top (m).
    held : str or None
        The object the gripper holds, if any.
    grasp : ndarray, shape (7,), or None
        The held object's true pose in the gripper frame.
    """

    poses: dict[str, np.ndarray]
    table_z: float
    held: str | None = None
    grasp: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class TestCase:
    """A start state for the robot: what it perceives (``scene``) and the truth."""

    __test__: ClassVar[bool] = False  # not a pytest test class

    scene: Scene
    truth: WorldState


@dataclass(frozen=True, eq=False)
class DemonstrationTruth:
    """The noise-free record of one demonstration of a pool.

    Attributes
    ----------
    name : str
        The demonstration's name in the pool.
    times : ndarray, shape (T,)
    poses : dict of str to ndarray, shape (T, 7)
        True tracks of every entity.
    case : TestCase
        The demonstration's start as a test case: the observed first sample and
        the true start state, so that ``scenario.success(truth.case, truth.goal)``
        judges what the teacher did.
    """

    name: str
    times: np.ndarray
    poses: dict[str, np.ndarray]
    case: TestCase

    @property
    def goal(self) -> dict[str, np.ndarray]:
        """True end poses ``(7,)`` of the gripper (and of the held object, if any)."""
        names = [GRIPPER] + ([self.case.truth.held] if self.case.truth.held else [])
        return {name: self.poses[name][-1].copy() for name in names}


@dataclass(frozen=True, kw_only=True, eq=False)
class Scenario(ABC):
    """A family of tabletop actions with its teacher, its noise and its success rule.

    Attributes
    ----------
    name, description : str
    frame : str
        The robot reference frame every pose is given in.
    pool_size : int
        Demonstrations in :meth:`demonstration_pool`.
    demo_counts : tuple of int
        Numbers of demonstrations the evaluation learns from.
    oracle : (str, dict)
        The template and binding that truly explain the action.
    paper_success : dict of int to float
        The success rate the paper reports, by number of demonstrations (only where
        it states one).
    noise : MarkerNoise
        Observation noise.
    teacher : Teacher
        The teacher's hand.
    grasp : Grasp
        How held objects sit in the gripper (ignored without a held object).
    table_height, table_height_jitter : float
        Table top in the demonstrations, and the half-width of its uniform
        variation at test time (m).
    gripper_demo, gripper_test : Workspace
        Gripper start states in demonstrations and at test time.
    """

    name: str
    description: str
    frame: str = "torso"
    pool_size: int = 10
    demo_counts: tuple[int, ...] = (5, 6, 7, 8, 9, 10)
    oracle: tuple[str, dict[str, str]] = ("", {})
    paper_success: dict[int, float] = field(default_factory=dict)
    noise: MarkerNoise = MarkerNoise()
    teacher: Teacher = Teacher()
    grasp: Grasp = Grasp()
    table_height: float = TABLE_HEIGHT
    table_height_jitter: float = TABLE_HEIGHT_JITTER
    gripper_demo: Workspace = GRIPPER_DEMO_START
    gripper_test: Workspace = GRIPPER_WORKSPACE

    held: ClassVar[str | None] = None
    """The object held by the gripper throughout, if any."""
    lifted: ClassVar[bool] = False
    """True for place actions (the path is lifted over a via-point), False for reaches."""
    batch_judge: ClassVar[bool] = False
    """True if :meth:`judge` also takes many states at once (:func:`stacked_states`, final
    poses ``(N, 7)``) and returns ``(N,)`` bools: then :meth:`success_many` judges a
    batch in one call."""

    # ------------------------------------------------------------------ to define

    @property
    @abstractmethod
    def entities(self) -> dict[str, Entity]:
        """Every entity of the demonstrations (not the robot frame), in order."""

    @abstractmethod
    def objects_for_demonstration(
        self, rng: np.random.Generator, index: int, table_z: float
    ) -> dict[str, np.ndarray]:
        """True poses of the objects (not the gripper, not the held object) in demo ``index``."""

    @abstractmethod
    def objects_for_test(self, rng: np.random.Generator, table_z: float) -> dict[str, np.ndarray]:
        """True poses of the objects present in a test case."""

    @abstractmethod
    def intended_goal(self, state: WorldState, rng: np.random.Generator) -> np.ndarray:
        """The gripper pose ``(7,)`` the teacher aims at from ``state`` (before imprecision)."""

    @abstractmethod
    def judge(self, truth: WorldState, final: dict[str, np.ndarray]) -> bool:
        """Success given the true start state and the true final poses (gripper, held)."""

    # ------------------------------------------------------------------ provided

    def _state(
        self,
        rng: np.random.Generator,
        table_z: float,
        workspace: Workspace,
        objects: dict[str, np.ndarray],
    ) -> WorldState:
        gripper = workspace.sample(rng, table_z)
        if self.held is None:
            return WorldState({GRIPPER: gripper, **objects}, table_z)
        grasp = self.grasp.sample(rng)
        poses = {GRIPPER: gripper, self.held: carried(gripper, grasp), **objects}
        return WorldState(poses, table_z, self.held, grasp)

    def demonstration_state(self, rng: np.random.Generator, index: int) -> WorldState:
        """The true start state of demonstration ``index`` (demonstration ranges)."""
        table_z = self.table_height
        objects = self.objects_for_demonstration(rng, index, table_z)
        return self._state(rng, table_z, self.gripper_demo, objects)

    def test_state(self, rng: np.random.Generator) -> WorldState:
        """A true test-time start state (the test ranges, table height varied)."""
        table_z = sample_table_height(rng, self.table_height, self.table_height_jitter)
        objects = self.objects_for_test(rng, table_z)
        return self._state(rng, table_z, self.gripper_test, objects)

    def _kinds(self) -> dict[str, str]:
        return {name: entity.kind for name, entity in self.entities.items()}

    @property
    def scene_entities(self) -> dict[str, Entity]:
        """Objects a new scene may hold that no demonstration declares.

        A scene that holds one declares it in its own ``entities`` (a new instance,
        such as a red cup never seen before).  None by default.
        """
        return {}

    def perceive(self, state: WorldState, rng: np.random.Generator) -> Scene:
        """The scene the robot observes in ``state`` (every pose with noise)."""
        extra = {n: e for n, e in self.scene_entities.items() if n in state.poses}
        names = [name for name in self.entities if name in state.poses] + list(extra)
        tracks = {name: state.poses[name][None, :] for name in names}
        kinds = self._kinds() | {n: e.kind for n, e in extra.items()}
        observed = observe(tracks, kinds, self.noise, rng)
        poses = {name: track[0] for name, track in observed.items()}
        return Scene(self.frame, poses, entities=extra)

    def demonstrate(
        self, rng: np.random.Generator, index: int
    ) -> tuple[Demonstration, DemonstrationTruth]:
        """Demonstration ``index``: the observed record and its true counterpart."""
        state = self.demonstration_state(rng, index)
        goal = self.teacher.imprecise(self.intended_goal(state, rng), rng)
        times, gripper = self.teacher.path(state.poses[GRIPPER], goal, rng, self.lifted)
        tracks = {}
        for name in self.entities:
            if name == GRIPPER:
                tracks[name] = gripper
            elif name == state.held:
                tracks[name] = carried(gripper, state.grasp)
            elif name in state.poses:
                tracks[name] = np.repeat(state.poses[name][None, :], len(times), axis=0)
        observed = observe(tracks, self._kinds(), self.noise, rng)
        for name in self.entities:
            observed.setdefault(name, np.full((len(times), 7), np.nan))
        demo_name = f"demo-{index + 1:02d}"
        start = Scene(self.frame, {name: track[0] for name, track in observed.items()})
        truth = DemonstrationTruth(demo_name, times, tracks, TestCase(start, state))
        return Demonstration(demo_name, times, observed), truth

    def demonstration_pool(
        self, rng: np.random.Generator, *, return_truth: bool = False
    ) -> DemonstrationSet | tuple[DemonstrationSet, list[DemonstrationTruth]]:
        """The :attr:`pool_size` demonstrations a teacher gives, as the robot observed them.

        Parameters
        ----------
        rng : numpy.random.Generator
            Demonstration ``i`` uses the ``i``-th child of ``rng.spawn(pool_size)``.
        return_truth : bool
            Also return the noise-free record of every demonstration.

        Returns
        -------
        DemonstrationSet, or (DemonstrationSet, list of DemonstrationTruth)
        """
        demos, truths = [], []
        for index, child in enumerate(rng.spawn(self.pool_size)):
            demo, truth = self.demonstrate(child, index)
            demos.append(demo)
            truths.append(truth)
        pool = DemonstrationSet(self.name, self.frame, dict(self.entities), demos)
        return (pool, truths) if return_truth else pool

    def test_case(self, rng: np.random.Generator) -> TestCase:
        """A new start state: the observed :class:`~imitrec.scene.Scene` and the truth."""
        state = self.test_state(rng)
        return TestCase(self.perceive(state, rng), state)

    def test_cases(self, rng: np.random.Generator, count: int) -> list[TestCase]:
        """``count`` test cases drawn one after the other from ``rng``."""
        return [self.test_case(rng) for _ in range(count)]

    def success(self, case: TestCase, goal: dict[str, np.ndarray]) -> bool:
        """Whether the goal ``{entity: (7,) pose}`` achieves the action in ``case``.

        Only ``goal["gripper"]`` is used; the held object's final pose is it composed
        with the *true* grasp.  A goal with NaN or a zero quaternion fails.

        Raises
        ------
        InputError
            If the goal has no pose for the gripper.
        """
        return bool(self.success_many([case], [goal])[0])

    def success_many(
        self, cases: Sequence[TestCase], goals: Sequence[dict[str, np.ndarray]]
    ) -> np.ndarray:
        """:meth:`success` of every case and its goal: ``(N,)`` bools.

        With :attr:`batch_judge` the cases whose true states hold the same entities
        are judged in one call of :meth:`judge` (poses ``(N, 7)``, ``table_z``
        ``(N,)``); else case by case.  The held objects' final poses are composed in
        one batch either way.
        """
        for goal in goals:
            if GRIPPER not in goal:
                raise InputError("<goal>", GRIPPER, "the goal has no pose for the end effector")
        out = np.zeros(len(cases), dtype=bool)
        if not len(cases):
            return out
        gripper = np.array([np.asarray(g[GRIPPER], dtype=float).reshape(7) for g in goals])
        norm = np.linalg.norm(gripper[:, 3:], axis=1)
        ok = np.isfinite(gripper).all(axis=1) & (norm >= 1e-9)
        groups: dict = {}
        for i in np.flatnonzero(ok).tolist():
            truth = cases[i].truth
            key = (tuple(sorted(truth.poses)), truth.held) if self.batch_judge else i
            groups.setdefault(key, []).append(i)
        for members in groups.values():
            unit = gripper[members]
            unit = np.concatenate([unit[:, :3], unit[:, 3:] / norm[members, None]], axis=1)
            truths = [cases[i].truth for i in members]
            held = truths[0].held
            if self.batch_judge:
                truth = stacked_states(truths)
                final = {GRIPPER: unit}
                if held is not None:
                    final[held] = carried(unit, truth.grasp)
                out[members] = self.judge(truth, final)
            else:
                final = {GRIPPER: unit[0]}
                if held is not None:
                    final[held] = carried(unit[0], truths[0].grasp)
                out[members] = bool(self.judge(truths[0], final))
        return out


def stacked_states(states: Sequence[WorldState]) -> WorldState:
    """Many true states holding the same entities as one: every pose ``(N, 7)``,
    ``table_z`` and ``grasp`` stacked (for a :attr:`Scenario.batch_judge` judge)."""
    first = states[0]
    return WorldState(
        {name: np.stack([s.poses[name] for s in states]) for name in first.poses},
        np.array([s.table_z for s in states]),
        first.held,
        None if first.grasp is None else np.stack([s.grasp for s in states]),
    )


def gripper_holding_at(target: np.ndarray, yaw: float, grasp: np.ndarray) -> np.ndarray:
    """The gripper pose ``(7,)`` with ``yaw`` whose object held with ``grasp`` is centred at
    ``target`` ``(3,)``."""
    at_origin = pose_from_xyz_yaw([0.0, 0.0, 0.0], yaw)
    offset = compose(at_origin, grasp)[:3]
    return pose_from_xyz_yaw(np.asarray(target, float) - offset, yaw)


def entities_from(specs: list[tuple[str, str, dict]]) -> dict[str, Entity]:
    """Entities from ``(name, kind, properties)`` triples, in order."""
    return {name: Entity(name, kind, dict(properties)) for name, kind, properties in specs}
