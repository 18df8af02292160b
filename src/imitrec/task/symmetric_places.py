"""An object that is the same turned about its own axis: places relative to it so turned are one.

A square peg is the same peg turned by a quarter turn about its axis, a round one
turned by any angle.  A nut placed over a square peg sits squared with it in one of
four ways, over a round one at any angle: in the peg's own axes the demonstrations'
nut ends turned by quarter turns (or anything) from one another, and a method that
maps the nearest demonstration's relation turns the carried nut to that one, up to a
half turn from the least turn (the wrist at its limit).  All those places are one.

An object declares the symmetry with the property :data:`SYMMETRY_PROPERTY`:
``"symmetric_turns": 4`` (the same turned by a quarter turn about its z axis; ``n``:
by ``1/n`` of a turn) or ``"symmetric_turns": "any"`` (by any angle: round).  For
every step that carries an object while such an object is in the scene, the task
layer (:class:`~imitrec.task.Task`)

* **aligns the demonstrations** (:func:`align_places`): each demonstration's
  symmetric object is turned about its axis by the symmetric turn that brings the
  carried object's heading relative to it at the step's end (:func:`heading_in`)
  nearest the other demonstrations' (round: to heading 0), so the method learns one
  place, not four averaged or compared;
* **plans from the scene** with the symmetric object turned so that the carried
  object's heading relative to it now is nearest the aligned demonstrations' end
  (:meth:`StepPlace.scene`): the carried object is turned the least way onto its place,
  among the places the demonstrations show (:meth:`StepPlace.shown_turn`: a person who
  never put the hand behind the peg, where the arm hardly reaches, is not imitated
  there).

The turned object is only the frame the step is decided in: goals and trajectories
are poses in the scene's frame, and nothing is turned back.  Nothing changes where no
object declares the property.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np

from ..errors import InputError
from ..method.regression import circular_mean
from ..poses import matrix_from_pose, pose_is_missing, turned_about_z, wrap_angle
from ..scene import DemonstrationSet, Entity, Scene

SYMMETRY_PROPERTY = "symmetric_turns"
"""The object property declaring it the same turned about its own z axis: an integer ``n``
of at least 2 (by ``1/n`` of a turn) or ``"any"`` (by any angle)."""

ANY_TURN = "any"


@dataclass(frozen=True)
class TurnSymmetry:
    """An object that is the same turned about its own z axis.

    Attributes
    ----------
    entity : str
    order : int or None
        The same turned by ``2 pi / order``; None: by any angle.
    """

    entity: str
    order: int | None

    def turn(self, offset: np.ndarray) -> np.ndarray:
        """The symmetric turn ``(...)`` (radians) nearest each ``offset`` ``(...)``: the
        multiple of ``2 pi / order`` nearest it, or the offset itself for any angle."""
        offset = np.asarray(offset, dtype=float)
        if self.order is None:
            return offset
        step = 2 * np.pi / self.order
        return np.round(offset / step) * step


def turn_symmetries(entities: Mapping[str, Entity], source: str) -> dict[str, TurnSymmetry]:
    """Object -> its :class:`TurnSymmetry`, for the objects that declare
    :data:`SYMMETRY_PROPERTY`; :class:`~imitrec.errors.InputError` for a value that is
    neither an integer of at least 2 nor ``"any"``."""
    out = {}
    for name, entity in entities.items():
        value = entity.properties.get(SYMMETRY_PROPERTY)
        if entity.kind != "object" or value is None:
            continue
        if value == ANY_TURN:
            out[name] = TurnSymmetry(name, None)
            continue
        whole = isinstance(value, int | float) and not isinstance(value, bool)
        if not whole or not float(value).is_integer() or value < 2:
            raise InputError(
                source,
                f"entities.{name}.properties.{SYMMETRY_PROPERTY}",
                f"must be an integer of at least 2 (the same turned by 1/n of a turn about "
                f"its z axis) or {ANY_TURN!r}, got {value!r}",
            )
        out[name] = TurnSymmetry(name, int(value))
    return out


def heading_in(carried: np.ndarray, frame: np.ndarray) -> np.ndarray:
    """The heading ``(...)`` (radians) of poses ``carried`` ``(..., 7)`` in the frames
    ``frame`` ``(..., 7)``: the angle about the frame's z axis of the carried object's x
    axis, projected on the frame's xy plane.  Turning the frame by ``a`` about its z axis
    takes ``a`` from it.  NaN where either is missing."""
    a, b = matrix_from_pose(frame), matrix_from_pose(carried)
    x = np.einsum("...ji,...j->...i", a[..., :3, :3], b[..., :3, 0])
    return np.arctan2(x[..., 1], x[..., 0])


@dataclass(frozen=True)
class StepPlace:
    """How the aligned demonstrations of a carrying step place the carried object relative
    to a symmetric object.

    Attributes
    ----------
    symmetry : TurnSymmetry
    carried : str
    heading : float
        The carried object's heading in the (turned) symmetric object's frame at the
        step's end, the aligned demonstrations' circular mean (radians).
    shown : tuple of float
        The turns the demonstrations were aligned by (radians, in ``[-pi, pi)``): the
        places they show.  Of the symmetric turns a scene may take, only those are taken
        (a place no demonstration shows, the hand behind the peg, may be out of reach).
    """

    symmetry: TurnSymmetry
    carried: str
    heading: float
    shown: tuple[float, ...] = ()

    def shown_turn(self, offset: float) -> float:
        """The symmetric turn nearest ``offset`` (radians) among the places :attr:`shown`:
        for ``order`` turns, the nearest shown multiple; for any angle, ``offset`` itself
        within the least arc holding every shown turn, else the nearer of its ends."""
        turn = float(self.symmetry.turn(offset))
        if not self.shown:
            return turn
        shown = np.asarray(self.shown)
        if self.symmetry.order is not None:
            return float(shown[np.argmin(np.abs(wrap_angle(offset - shown)))])
        ordered = np.sort(shown)
        gaps = np.diff(np.concatenate([ordered, ordered[:1] + 2 * np.pi]))
        widest = int(np.argmax(gaps))
        start = ordered[(widest + 1) % len(ordered)]  # the arc runs from here ...
        width = 2 * np.pi - gaps[widest]  # ... this far anticlockwise
        into = float(wrap_angle(offset - start)) % (2 * np.pi)
        if into <= width:
            return float(offset)
        # outside: the nearer end
        past, before = into - width, 2 * np.pi - into
        return float(start + width) if past < before else float(start)

    def scene(self, scene: Scene) -> Scene:
        """``scene`` with the symmetric object turned by the symmetric turn that brings the
        carried object's heading relative to it nearest :attr:`heading`; ``scene`` itself
        where it lacks either pose."""
        name = self.symmetry.entity
        obj, carried = scene.poses.get(name), scene.poses.get(self.carried)
        if obj is None or carried is None or pose_is_missing(obj) or pose_is_missing(carried):
            return scene
        turn = self.shown_turn(float(wrap_angle(heading_in(carried, obj) - self.heading)))
        if turn == 0:
            return scene
        return replace(scene, poses={**scene.poses, name: turned_about_z(obj, turn)})


def _end_headings(part: DemonstrationSet, carried: str, name: str) -> np.ndarray:
    """Per demonstration, the carried object's heading in the symmetric object's frame at
    the last sample both are seen (NaN where never)."""
    out = np.full(len(part.demonstrations), np.nan)
    for d, demo in enumerate(part.demonstrations):
        a, b = demo.poses.get(carried), demo.poses.get(name)
        if a is None or b is None:
            continue
        seen = np.flatnonzero(~(pose_is_missing(a) | pose_is_missing(b)))
        if len(seen):
            out[d] = heading_in(a[seen[-1]], b[seen[-1]])
    return out


def align_places(
    part: DemonstrationSet, symmetry: TurnSymmetry, carried: str
) -> tuple[DemonstrationSet, StepPlace | None]:
    """The step's demonstrations with each one's symmetric object turned to place the
    carried object as the others do, and the aligned :class:`StepPlace`.

    Each demonstration's end heading (:func:`_end_headings`) less its symmetric turn is
    nearest the reference: for any angle, 0 (every turn is the heading itself); else the
    demonstration whose heading, so aligned, lies nearest all the others' (ties: the
    first).  Every sample of the symmetric object is turned; the other entities stay.
    ``part`` itself where no demonstration is turned; no place where no demonstration
    shows both objects.
    """
    headings = _end_headings(part, carried, symmetry.entity)
    shown = np.flatnonzero(np.isfinite(headings))
    if not len(shown):
        return part, None
    if symmetry.order is None:
        reference = 0.0
    else:
        h = headings[shown]
        offsets = wrap_angle(h[None, :] - h[:, None])  # (S, S): each one's from each
        costs = np.abs(wrap_angle(offsets - symmetry.turn(offsets))).sum(axis=1)
        reference = float(h[int(np.argmin(costs))])
    turns = np.zeros(len(headings))
    turns[shown] = symmetry.turn(wrap_angle(headings[shown] - reference))
    left = headings[shown] - turns[shown]
    heading = float(circular_mean(left[:, None])[0])
    places = tuple(sorted({round(float(t), 9) for t in wrap_angle(turns[shown])}))
    place = StepPlace(symmetry, carried, heading, places)
    if not np.any(turns):
        return part, place
    demos = list(part.demonstrations)
    for d in np.flatnonzero(turns).tolist():
        demo = demos[d]
        poses = demo.poses[symmetry.entity]
        demos[d] = replace(
            demo, poses={**demo.poses, symmetry.entity: turned_about_z(poses, turns[d])}
        )
    return replace(part, demonstrations=demos), place


@dataclass(frozen=True)
class StepPlaces:
    """The symmetric objects one step places its carried objects relative to.

    Attributes
    ----------
    places : tuple of StepPlace
    """

    places: tuple[StepPlace, ...] = ()

    def __bool__(self) -> bool:
        return bool(self.places)

    def scene(self, scene: Scene) -> Scene:
        """``scene`` with every symmetric object turned as :meth:`StepPlace.scene` says."""
        for place in self.places:
            scene = place.scene(scene)
        return scene


def placed_steps(
    parts: list[DemonstrationSet],
    held: list[dict[str, str | None]],
    symmetries: dict[str, TurnSymmetry],
) -> tuple[list[DemonstrationSet], list[StepPlaces]]:
    """Every carrying step's demonstrations aligned (:func:`align_places`) for every
    symmetric object other than the carried one, and each step's :class:`StepPlaces`."""
    aligned, out = [], []
    for k, part in enumerate(parts):
        places = []
        for carried in sorted({o for o in held[k].values() if o is not None}):
            for name, symmetry in symmetries.items():
                if name == carried:
                    continue
                part, place = align_places(part, symmetry, carried)
                if place is not None:
                    places.append(place)
        aligned.append(part)
        out.append(StepPlaces(tuple(places)))
    return aligned, out
