"""Entities, demonstrations and scenes: the in-memory data model.

The robot reference frame (the frame every pose of a file is given in, e.g. the
PR2 torso) is itself an entity of kind ``"frame"`` with the identity pose, so that
"the gripper relative to the robot" is the pairwise relation ``g(gripper, torso)``
and needs no special case downstream.

Poses are ``(..., 7)`` arrays ``[x, y, z, qx, qy, qz, qw]`` (see :mod:`imitrec.poses`);
a pose that was not observed is a row of NaN.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from .poses import IDENTITY_POSE

EntityKind = Literal["end_effector", "object", "frame"]
PropertyValue = str | float | int | bool | tuple[float, float, float]


@dataclass(frozen=True)
class Entity:
    """Something whose pose is tracked: an end effector, an object, or the robot frame.

    ``properties`` are strings, numbers or booleans, plus ``size``: a positive number
    or ``(x, y, z)``, the object's extent in its own frame (the file's length unit).

    ``oriented`` is False for an entity whose file gives only positions (a point, or
    an object whose orientation means nothing): its poses then hold the identity
    rotation (the robot's axes) and no feature sees its orientation.
    """

    name: str
    kind: EntityKind
    properties: Mapping[str, PropertyValue] = field(default_factory=dict)
    oriented: bool = True

    @property
    def size(self) -> np.ndarray | None:
        """The ``size`` property as ``(3,)`` extents along the entity's x, y, z; None if not given.

        A single number is the same extent along every axis (a cube's edge, a cup's
        diameter and height).
        """
        value = self.properties.get("size")
        if value is None:
            return None
        return np.broadcast_to(np.asarray(value, dtype=float), (3,)).copy()


@dataclass
class Demonstration:
    """One kinesthetic demonstration.

    Attributes
    ----------
    name : str
    times : ndarray, shape (T,)
        Seconds, strictly increasing; ``T >= 2``.  The first sample is the start
        state, the last the end state (Eq. 5); the others are the trajectory.
    poses : dict of str to ndarray, shape (T, 7)
        Per entity, its pose at every sample, NaN where it was not seen.
    openings : dict of str to ndarray, shape (T,)
        Per end effector whose opening was recorded, the distance between its
        fingers at every sample (the file's length unit), NaN where not given.
        Empty for a demonstration without openings (a single motion, as in the paper).
    """

    name: str
    times: np.ndarray
    poses: dict[str, np.ndarray]
    openings: dict[str, np.ndarray] = field(default_factory=dict)

    def pose_at(self, entity: str, index: int) -> np.ndarray:
        """The ``(7,)`` pose of ``entity`` at sample ``index`` (NaN if unseen)."""
        track = self.poses.get(entity)
        return np.full(7, np.nan) if track is None else track[index]


@dataclass
class DemonstrationSet:
    """The demonstrations ``D`` of one action, all in the reference frame ``frame``.

    ``grasped`` maps an end effector to the object it closes on at the end of every
    demonstration -- known to the task layer (:mod:`imitrec.task`) for a step that
    ends with a grasp, from the object the next step holds; empty otherwise (a file
    never gives it).  ``released`` maps an end effector to the object it let go of at
    the start of every demonstration -- for a step that starts with a release, from
    the object the step before held; empty otherwise.
    """

    action: str
    frame: str
    entities: dict[str, Entity]
    demonstrations: list[Demonstration]
    source: str = "<demonstrations>"
    grasped: dict[str, str] = field(default_factory=dict)
    released: dict[str, str] = field(default_factory=dict)

    @property
    def has_openings(self) -> bool:
        """True if any demonstration records an end effector's opening (a whole task)."""
        return any(demo.openings for demo in self.demonstrations)

    @property
    def entity_names(self) -> list[str]:
        """Every entity, the robot frame first, then in declaration order."""
        return [self.frame, *self.entities]

    def entity(self, name: str) -> Entity:
        if name == self.frame:
            return Entity(self.frame, "frame")
        return self.entities[name]

    def stacked(self, index: int, names: list[str] | None = None) -> np.ndarray:
        """Poses of every demonstration at sample ``index`` (0 start, -1 end).

        Returns
        -------
        ndarray, shape (D, E, 7)
            In the order of ``names`` (default :attr:`entity_names`); the robot
            frame is the identity, unseen entities are NaN.
        """
        names = self.entity_names if names is None else names
        out = np.full((len(self.demonstrations), len(names), 7), np.nan)
        for d, demo in enumerate(self.demonstrations):
            for e, name in enumerate(names):
                out[d, e] = IDENTITY_POSE if name == self.frame else demo.pose_at(name, index)
        return out


@dataclass
class Scene:
    """A new start state: the poses the robot perceives before it acts.

    ``entities`` holds declarations made by the scene file itself (for objects the
    demonstrations never saw); ``poses`` maps entity names to ``(7,)`` arrays;
    ``openings`` maps end effectors to their current finger distance, where known;
    ``unoriented`` names the entities whose pose the scene gives without orientation
    (held as the identity rotation).
    """

    frame: str
    poses: dict[str, np.ndarray]
    entities: dict[str, Entity] = field(default_factory=dict)
    source: str = "<scene>"
    where: str = ""
    openings: dict[str, float] = field(default_factory=dict)
    unoriented: frozenset[str] = frozenset()

    def stacked(self, names: list[str]) -> np.ndarray:
        """Poses ``(E, 7)`` in the order of ``names``; the frame is the identity, absent NaN."""
        out = np.full((len(names), 7), np.nan)
        for e, name in enumerate(names):
            if name == self.frame:
                out[e] = IDENTITY_POSE
            elif name in self.poses:
                out[e] = self.poses[name]
        return out


def scene_poses(demos: DemonstrationSet, scene: Scene) -> np.ndarray:
    """Validate ``scene`` against ``demos``; its poses ``(E, 7)`` in the order of
    :attr:`DemonstrationSet.entity_names` (NaN for entities it does not show).

    Raises :class:`~imitrec.errors.InputError` for another frame or an entity
    neither the demonstrations nor the scene declare.
    """
    from .errors import InputError, place

    if scene.frame != demos.frame:
        raise InputError(
            scene.source,
            place(scene.where, "frame"),
            f"frame {scene.frame!r} differs from the demonstrations' {demos.frame!r}",
        )
    for name in scene.poses:
        if name not in demos.entities and name not in scene.entities:
            where = place(scene.where, "poses", name)
            raise InputError(scene.source, where, f"unknown entity {name!r}")
    for name in scene.openings:
        entity = demos.entities.get(name) or scene.entities.get(name)
        if entity is None or entity.kind != "end_effector":
            where = place(scene.where, "opening", name)
            if entity is None:
                raise InputError(scene.source, where, f"unknown entity {name!r}")
            raise InputError(scene.source, where, f"{name!r} is not an end_effector")
    return scene.stacked(demos.entity_names)


def demonstration_index(demos: DemonstrationSet, name: str) -> int:
    """The position of demonstration ``name`` in ``demos``; InputError (``--demo``) if none."""
    names = [d.name for d in demos.demonstrations]
    if name not in names:
        from .errors import InputError

        raise InputError(
            "--demo",
            "",
            f"no demonstration {name!r} in {demos.source} (it has: {', '.join(names)})",
        )
    return names.index(name)


def start_scene(demos: DemonstrationSet, name: str, sample: int = 0) -> Scene:
    """The start state of demonstration ``name`` as a :class:`Scene` (its first sample,
    or ``sample``: where it starts once its objects settled).

    Every entity seen there keeps its pose; the end effectors' openings at the start
    come along where recorded.  :class:`~imitrec.errors.InputError` for an unknown name.
    """
    demo = demos.demonstrations[demonstration_index(demos, name)]
    poses = {
        entity: track[sample].copy()
        for entity, track in demo.poses.items()
        if np.isfinite(track[sample]).all()
    }
    openings = {e: float(x[sample]) for e, x in demo.openings.items() if np.isfinite(x[sample])}
    return Scene(demos.frame, poses, openings=openings, source=f"{demos.source}: {name}")


def without_demonstration(demos: DemonstrationSet, name: str) -> DemonstrationSet:
    """``demos`` less demonstration ``name`` (for leave-one-out); at least two must remain."""
    k = demonstration_index(demos, name)
    rest = demos.demonstrations[:k] + demos.demonstrations[k + 1 :]
    if len(rest) < 2:
        from .errors import InputError

        raise InputError("--rest", "", f"only {len(rest)} demonstration would remain (need 2)")
    return DemonstrationSet(demos.action, demos.frame, demos.entities, rest, demos.source)
