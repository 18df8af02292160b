"""Settling: objects that move at a recording's start, before the gripper does, then rest.

A simulator's reset or a person putting objects down leaves them moving for a
moment: nuts fall onto the table during the first second, a cube placed a little
into the table is pushed up in the first samples.  That motion is neither the
person's (no event, no carried object) nor the start state the task was
demonstrated from.  An object *settles* in one demonstration when

1. **it moves, then rests**: the first sample ``s`` from which its position stays
   within ``tol`` of its position at ``s`` for ``min_dwell`` seconds lies after
   the start, and it lies more than ``tol`` from where it was at the first
   sample.  ``tol = max(k sigma, f o_max)``: ``k`` (``noise_multiple``) times the
   noise of one reading (a robust standard deviation of the object's
   sample-to-sample differences, per axis) and a fraction ``f`` (``min_move``) of
   the widest opening of the demonstration's end effectors (a length in the file's
   unit: no unit is assumed);
2. **before the gripper moves**: by ``s`` every end effector has travelled less than
   ``gripper_share`` of its path up to the first event, and ``s`` comes before that
   event.

The demonstration's start is then the latest ``s`` of its settling objects
(:func:`settled_index`): the first step of a whole task starts there, and
``imitrec make-scene`` takes its scene there.  Demonstrations without openings are
not examined (a single motion of the paper starts at its first sample).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..scene import Demonstration, Entity


@dataclass(frozen=True)
class Settling:
    """The parameters of the settling rule (see the module).

    Parameters
    ----------
    min_dwell : float
        Seconds an object must rest to have settled.
    noise_multiple : float
        The rest tolerance in multiples of one reading's noise.
    min_move : float
        The rest tolerance as a fraction of the widest opening.
    gripper_share : float
        Share of its path to the first event an end effector may have travelled
        while the objects settle.
    """

    min_dwell: float = 0.5
    noise_multiple: float = 8.0
    min_move: float = 0.01
    gripper_share: float = 0.25

    def object_settles(
        self, positions: np.ndarray, times: np.ndarray, floor: float, limit: int
    ) -> int:
        """The sample ``s`` at which one object's positions ``(T, 3)`` settle (0 if
        they do not, or not by sample ``limit``)."""
        seen = np.isfinite(positions).all(axis=1)
        if not seen[: limit + 1].all() or limit < 1:
            return 0
        steps = np.diff(positions[seen], axis=0)
        sigma = 0.0
        if len(steps) >= 2:
            mad = np.median(np.abs(steps - np.median(steps, axis=0)), axis=0)
            sigma = float(np.max(1.4826 * mad / np.sqrt(2.0)))
        tol = max(self.noise_multiple * sigma, floor)
        if np.linalg.norm(positions[: limit + 1] - positions[0], axis=1).max() <= tol:
            return 0
        end = np.searchsorted(times, times + self.min_dwell - 1e-9)  # first sample a dwell on
        for s in range(1, limit + 1):
            stop = int(end[s])
            if stop >= len(times):
                return 0
            window = positions[s : stop + 1]
            if np.linalg.norm(window - positions[s], axis=1).max() <= tol:
                moved = np.linalg.norm(positions[s] - positions[0]) > tol
                return s if moved else 0
        return 0


def _path_limit(demo: Demonstration, first_event: int, share: float) -> int:
    """The last sample by which every end effector has travelled less than ``share``
    of its path up to ``first_event``."""
    limit = first_event
    for name in demo.openings:
        track = demo.poses.get(name)
        if track is None:
            continue
        xyz = track[: first_event + 1, :3]
        if not np.isfinite(xyz).all():
            return 0
        travelled = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xyz, axis=0), axis=1))])
        if travelled[-1] <= 0:
            continue
        beyond = np.flatnonzero(travelled >= share * travelled[-1])
        limit = min(limit, int(beyond[0]) if len(beyond) else first_event)
    return limit


def settled_index(
    demo: Demonstration,
    entities: Mapping[str, Entity],
    first_event: int,
    rule: Settling | None = None,
) -> tuple[int, tuple[str, ...]]:
    """Where ``demo`` starts once its objects settled, and which objects settled.

    Parameters
    ----------
    demo : Demonstration
    entities : mapping of str to Entity
        The set's entities (their kinds).
    first_event : int
        The sample of the demonstration's first event (its last sample if none).
    rule : Settling, optional

    Returns
    -------
    (int, tuple of str)
        The start sample (0 where nothing settles) and the settling objects, in the
        entities' order.
    """
    rule = rule or Settling()
    widest = [float(np.nanmax(o)) for o in demo.openings.values() if np.isfinite(o).any()]
    if not widest or max(widest) <= 0:
        return 0, ()
    floor = rule.min_move * max(widest)
    limit = min(_path_limit(demo, first_event, rule.gripper_share), first_event - 1)
    settled, start = [], 0
    for name, entity in entities.items():
        if entity.kind != "object" or name not in demo.poses:
            continue
        s = rule.object_settles(demo.poses[name][:, :3], demo.times, floor, limit)
        if s > 0:
            settled.append(name)
            start = max(start, s)
    return start, tuple(settled)
