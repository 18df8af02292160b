"""A two-finger hand is the same hand turned by a half turn: its grasps a half turn apart are one.

A parallel gripper's two fingers swap places when the hand turns by a half turn
about the axis along its fingers (the approach axis).  A person taking a nut by its
handle, or a cube by two faces, turns the hand the least way onto it, so of the
demonstrations some hold the object one way and some the other: in the hand's
frame the nut lies at ``+y`` in some and at ``-y`` in the others, and the goals of a
reach, in the object's frame, a half turn apart.  Both grasps are the same grasp.

An end effector declares the symmetry with the property :data:`SYMMETRY_PROPERTY`
(``"symmetric_about": "z"``: the axis of its own frame about which a half turn
leaves it the same; robosuite's grippers, imported with no map, declare ``z``).  For
such a hand the task layer (:class:`~imitrec.task.Task`, option ``symmetric_grasps``)

* **aligns the demonstrations** of every step that grasps or carries an object
  (:func:`align_step`): each demonstration's hand track is turned, or not, so that
  its grasp of the step's object (the object's pose in the hand's frame, at the
  grasp or while carried) is nearest the other demonstrations' -- the method then
  learns one grasp, not two averaged or compared;
* **plans a carrying step** from the scene with the hand turned to the grasp nearest
  the demonstrations' (:meth:`StepGrasp.turns`): a mirrored grasp is held;
* **plans any other step** both ways and keeps the plan whose goal turns the hand
  least from where it stands (:func:`least_turn`), as a person does;

and hands every plan back in the hand's own axes as the scene gave them
(:meth:`HandSymmetry.turned` is its own inverse).  Nothing changes for an end
effector that does not declare the property.

A **round** object (declared ``"round": true``, :mod:`imitrec.method.round_objects`: a
can, a cup) is the same turned by any angle about its own z axis, so its heading in
the hand says nothing of the grasp: grasps of it are compared with its heading turned
to the other's (:func:`grasp_distance` after :func:`heading_turns`), and in a step
that carries it each demonstration's object track is turned about its axis to hold it
as the reference demonstration does, and the scene's held object likewise
(:meth:`StepHands.held_aligned`).  The carry then moves the hand as the
demonstrations move theirs, not by the object's arbitrary heading (a can grasped at
another heading than the demonstrations' was carried turned by up to a half turn,
taking the wrist to its limit).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np

from ..errors import InputError
from ..method.decision import Decision, LazyTrajectory
from ..method.round_objects import ROUND_PROPERTY
from ..poses import (
    compose,
    matrix_from_quat,
    pose_is_missing,
    quaternion_product,
    relative_pose,
    rotation_angle,
    rotation_means,
    turned_about_z,
)
from ..scene import DemonstrationSet, Entity, Scene

SYMMETRY_PROPERTY = "symmetric_about"
"""The end-effector property naming the axis of its frame a half turn about which leaves it
the same: ``"properties": {"symmetric_about": "z"}``."""

#: the half turn about each axis as a quaternion ``[x, y, z, w]``.
HALF_TURNS = {"x": (1.0, 0.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0, 0.0), "z": (0.0, 0.0, 1.0, 0.0)}

#: what one unit of grasp distance is (:func:`grasp_distance`): metres and degrees, those of
#: :class:`~imitrec.method.held.HeldDetection`'s tolerances.
GRASP_SCALE = (0.03, 15.0)


@dataclass(frozen=True)
class HandSymmetry:
    """An end effector that is the same turned by a half turn about one of its axes.

    Attributes
    ----------
    end_effector : str
    axis : {"x", "y", "z"}
        The axis of the end effector's own frame.
    """

    end_effector: str
    axis: str

    def turned(self, poses: np.ndarray) -> np.ndarray:
        """The same hand's poses ``(..., 7)`` with its axes turned by the half turn:
        ``T R_half``; the position stays, NaN stays NaN.  Its own inverse."""
        poses = np.asarray(poses, dtype=float)
        out = poses.copy()
        half = np.asarray(HALF_TURNS[self.axis])
        out[..., 3:] = quaternion_product(
            poses[..., 3:], np.broadcast_to(half, poses[..., 3:].shape)
        )
        return out


def hand_symmetries(entities: Mapping[str, Entity], source: str) -> dict[str, HandSymmetry]:
    """End effector -> its :class:`HandSymmetry`, for those that declare
    :data:`SYMMETRY_PROPERTY`; :class:`~imitrec.errors.InputError` for a value that is
    no axis."""
    out = {}
    for name, entity in entities.items():
        axis = entity.properties.get(SYMMETRY_PROPERTY)
        if entity.kind != "end_effector" or axis is None:
            continue
        if axis not in HALF_TURNS:
            raise InputError(
                source,
                f"entities.{name}.properties.{SYMMETRY_PROPERTY}",
                f"must be 'x', 'y' or 'z' (the axis of {name!r} a half turn about which "
                f"leaves it the same), got {axis!r}",
            )
        out[name] = HandSymmetry(name, str(axis))
    return out


def grasp_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """How far apart grasps ``(..., 7)`` (an object's poses in a hand's frame) are: the
    position difference over :data:`GRASP_SCALE`'s length plus the angle between them
    over its angle."""
    position = np.linalg.norm(np.asarray(a)[..., :3] - np.asarray(b)[..., :3], axis=-1)
    angle = np.degrees(rotation_angle(_matrix(a), _matrix(b)))
    return position / GRASP_SCALE[0] + angle / GRASP_SCALE[1]


def _matrix(poses: np.ndarray) -> np.ndarray:
    return matrix_from_quat(np.asarray(poses)[..., 3:])


def heading_turns(grasps: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """The angles ``(...)`` about each grasp's own z axis (the object's) that turn grasps
    ``(..., 7)`` nearest ``reference`` ``(..., 7)`` in rotation: with ``M = R^T R_ref``,
    ``atan2(M_10 - M_01, M_00 + M_11)``."""
    m = np.swapaxes(_matrix(grasps), -1, -2) @ _matrix(reference)
    return np.arctan2(m[..., 1, 0] - m[..., 0, 1], m[..., 0, 0] + m[..., 1, 1])


def _distance(grasps: np.ndarray, reference: np.ndarray, round_: bool) -> np.ndarray:
    """:func:`grasp_distance`; a round object's grasps first turned about its axis to
    the reference's heading."""
    if round_:
        grasps = turned_about_z(grasps, heading_turns(grasps, reference))
    return grasp_distance(grasps, reference)


def is_round(entities: Mapping[str, Entity], name: str) -> bool:
    """Whether ``name`` is declared round (the same turned about its own z axis)."""
    entity = entities.get(name)
    return entity is not None and entity.properties.get(ROUND_PROPERTY) is True


@dataclass(frozen=True)
class StepGrasp:
    """How the aligned demonstrations of a carrying step hold its object.

    Attributes
    ----------
    symmetry : HandSymmetry
    held : str
    mean : ndarray, shape (7,)
        The object's mean pose in the hand's frame over the aligned demonstrations.
    round : bool
        The object is round: its heading in the hand is the demonstrations'
        (:meth:`aligned`).
    """

    symmetry: HandSymmetry
    held: str
    mean: np.ndarray
    round: bool = False

    def aligned(self, scene: Scene) -> Scene:
        """``scene`` with a round held object turned about its axis to be held at the
        heading of :attr:`mean` (``scene`` itself otherwise, or lacking either pose)."""
        hand, obj = scene.poses.get(self.symmetry.end_effector), scene.poses.get(self.held)
        if not self.round or hand is None or obj is None:
            return scene
        if pose_is_missing(hand) or pose_is_missing(obj):
            return scene
        obj = np.asarray(obj, dtype=float)
        angle = heading_turns(relative_pose(obj, np.asarray(hand, dtype=float)), self.mean)
        return replace(scene, poses={**scene.poses, self.held: turned_about_z(obj, angle)})

    def turns(self, scene: Scene) -> bool:
        """Whether the scene's hand, turned by the half turn, holds the object nearer
        :attr:`mean` than as it is (False where the scene lacks either pose)."""
        hand, obj = scene.poses.get(self.symmetry.end_effector), scene.poses.get(self.held)
        if hand is None or obj is None or pose_is_missing(hand) or pose_is_missing(obj):
            return False
        both = np.stack([hand, self.symmetry.turned(hand)])
        grasps = relative_pose(np.asarray(obj, dtype=float), both)
        far = _distance(grasps, self.mean, self.round)
        return bool(far[1] < far[0])


def _grasps(part: DemonstrationSet, hand: str, obj: str, carrying: bool) -> list:
    """Per demonstration, its grasp ``(7,)`` of ``obj`` (the mean over the step while
    carried, the last sample where both are seen at the end of a reach), or None."""
    out: list = []
    for demo in part.demonstrations:
        g, o = demo.poses.get(hand), demo.poses.get(obj)
        if g is None or o is None:
            out.append(None)
            continue
        seen = np.flatnonzero(~(pose_is_missing(g) | pose_is_missing(o)))
        if not len(seen):
            out.append(None)
            continue
        rows = (
            relative_pose(o[seen], g[seen]) if carrying else relative_pose(o[seen[-1]], g[seen[-1]])
        )
        rows = np.atleast_2d(rows)
        out.append(np.concatenate([rows[:, :3].mean(axis=0), rotation_means(rows[None, :, 3:])[0]]))
    return out


def align_step(
    part: DemonstrationSet, symmetry: HandSymmetry, obj: str, carrying: bool
) -> tuple[DemonstrationSet, StepGrasp | None]:
    """The step's demonstrations with each hand track turned, or not, to hold ``obj`` as
    the others do, and (for a carrying step) the aligned grasp.

    Each demonstration's grasp (:func:`_grasps`) is taken as it is or turned by the
    half turn (the object's pose in the turned hand's frame), whichever is nearer
    (:func:`grasp_distance`) the reference: the demonstration whose grasp, so aligned,
    lies nearest all the others (ties: the first).  Every sample of a turned
    demonstration's hand is turned; the other entities stay.  A round object's grasps
    are compared with its heading turned to the reference's, and in a carrying step
    each demonstration's object track is turned so (its heading in the hand the
    reference's).  ``part`` itself where no demonstration is turned.
    """
    hand = symmetry.end_effector
    grasps = _grasps(part, hand, obj, carrying)
    shown = [i for i, g in enumerate(grasps) if g is not None]
    if not shown:
        return part, None
    round_ = is_round(part.entities, obj)
    half = symmetry.turned(np.array([0, 0, 0, 0, 0, 0, 1.0]))
    # the grasp in the turned hand's frame: H^-1 G = H G (a half turn is its own inverse)
    both = np.stack([[grasps[i], compose(half, grasps[i])] for i in shown])  # (S, 2, 7)
    costs = []
    for r in range(len(shown)):
        far = _distance(both, both[r, 0], round_)  # (S, 2)
        costs.append(float(far.min(axis=1).sum()))
    reference = both[int(np.argmin(costs)), 0]
    turn = _distance(both, reference, round_).argmin(axis=1) == 1  # (S,)
    chosen = both[np.arange(len(shown)), turn.astype(int)]
    headings = np.zeros(len(shown))
    if round_ and carrying:
        headings = heading_turns(chosen, reference)
        chosen = turned_about_z(chosen, headings)
    mean = np.concatenate([chosen[:, :3].mean(axis=0), rotation_means(chosen[None, :, 3:])[0]])
    grasp = StepGrasp(symmetry, obj, mean, round_) if carrying else None
    if not turn.any() and not headings.any():
        return part, grasp
    demos = list(part.demonstrations)
    for i, turned, heading in zip(shown, turn.tolist(), headings.tolist(), strict=True):
        poses = dict(demos[i].poses)
        if turned:
            poses[hand] = symmetry.turned(poses[hand])
        if heading:
            poses[obj] = turned_about_z(poses[obj], np.full(len(poses[obj]), heading))
        demos[i] = replace(demos[i], poses=poses)
    return replace(part, demonstrations=demos), grasp


def turned_scene(scene: Scene, hands: list[HandSymmetry]) -> Scene:
    """``scene`` with each of ``hands`` turned by its half turn."""
    poses = dict(scene.poses)
    for symmetry in hands:
        poses[symmetry.end_effector] = symmetry.turned(poses[symmetry.end_effector])
    return replace(scene, poses=poses)


def turned_decision(decision: Decision, hands: list[HandSymmetry]) -> Decision:
    """``decision`` with the goal and trajectory of each of ``hands`` turned by its half
    turn (the plan of a turned scene, handed back in the hand's own axes); the held
    object's poses stay.  The trajectory is turned when it is read."""
    if not hands:
        return decision
    goal = dict(decision.goal)
    for symmetry in hands:
        if symmetry.end_effector in goal:
            goal[symmetry.end_effector] = symmetry.turned(goal[symmetry.end_effector])
    trajectory = decision.trajectory

    def build() -> dict[str, np.ndarray]:
        out = dict(trajectory)
        for symmetry in hands:
            if symmetry.end_effector in out:
                out[symmetry.end_effector] = symmetry.turned(out[symmetry.end_effector])
        return out

    return replace(decision, goal=goal, trajectory=LazyTrajectory(build))


def least_turn(scene: Scene, decision: Decision, hands: list[HandSymmetry]) -> float:
    """How far, in radians summed over ``hands``, the decision's goal turns each hand from
    its pose in ``scene`` (both in the hand's own axes)."""
    total = 0.0
    for symmetry in hands:
        name = symmetry.end_effector
        if name in decision.goal and name in scene.poses:
            a, b = np.asarray(scene.poses[name]), np.asarray(decision.goal[name])
            total += float(rotation_angle(_matrix(a), _matrix(b)))
    return total


@dataclass(frozen=True)
class StepHands:
    """The symmetric hands of one step: those that carry an object (with the grasp the
    aligned demonstrations show) and the free ones.

    Attributes
    ----------
    carrying : tuple of StepGrasp
    free : tuple of HandSymmetry
    """

    carrying: tuple[StepGrasp, ...] = ()
    free: tuple[HandSymmetry, ...] = ()

    def __bool__(self) -> bool:
        return bool(self.carrying or self.free)

    def held_aligned(self, scene: Scene) -> Scene:
        """``scene`` with every round held object held at the demonstrations' heading
        (:meth:`StepGrasp.aligned`); ``scene`` itself where there is none."""
        for grasp in self.carrying:
            scene = grasp.aligned(scene)
        return scene

    def held_as_shown(self, scene: Scene) -> list[HandSymmetry]:
        """The carrying hands that ``scene`` shows holding their object the other way."""
        return [grasp.symmetry for grasp in self.carrying if grasp.turns(scene)]

    def variants(self, scene: Scene) -> list[list[HandSymmetry]]:
        """The hands to turn in each scene the step is planned from: the carrying hands
        :meth:`held_as_shown` in all, and every choice of the free hands present (the
        scene as it is first)."""
        fixed = self.held_as_shown(scene)
        free = [
            s
            for s in self.free
            if s.end_effector in scene.poses and not pose_is_missing(scene.poses[s.end_effector])
        ]
        out = [fixed]
        for symmetry in free:
            out = out + [[*chosen, symmetry] for chosen in out]
        return out


def aligned_steps(
    parts: list[DemonstrationSet],
    held: list[dict[str, str | None]],
    hands: dict[str, HandSymmetry],
) -> tuple[list[DemonstrationSet], list[StepHands]]:
    """Every step's demonstrations aligned (:func:`align_step`) for every symmetric hand
    that carries an object in it (``held``) or ends it closing on one
    (``DemonstrationSet.grasped``), and each step's :class:`StepHands`."""
    aligned, out = [], []
    for k, part in enumerate(parts):
        carrying, free = [], []
        for name, symmetry in hands.items():
            obj = held[k].get(name)
            if obj is not None:
                part, grasp = align_step(part, symmetry, obj, carrying=True)
                if grasp is not None:
                    carrying.append(grasp)
                    continue
            elif name in part.grasped:
                part, _ = align_step(part, symmetry, part.grasped[name], carrying=False)
            free.append(symmetry)
        aligned.append(part)
        out.append(StepHands(tuple(carrying), tuple(free)))
    return aligned, out
