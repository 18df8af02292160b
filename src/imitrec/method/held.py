"""Detection of the held object: the object rigidly attached to the gripper.

The ``held`` role of a template is bound to the object that stays rigidly attached
to an end effector throughout the demonstrations -- detected from the poses, never
declared.  Marker noise of several millimetres and degrees moves an attached
object's pose in the gripper frame a little at every sample, so rigidity is
judged on the root mean square deviation of that relative pose from its mean,
per demonstration, against tolerances well above the noise.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from scipy.spatial.transform import Rotation

from ..poses import (
    pose_is_missing,
    relative_pose,
    rotation_means,
)
from ..scene import DemonstrationSet


@dataclass(frozen=True)
class Segments:
    """Every object's seen samples over every demonstration, as rows of one array.

    A *segment* is one object in one demonstration: its samples where it is seen
    (and, given a frame, where the frame's end effector is seen too), in time order,
    as consecutive rows of :attr:`rows` -- in the end effector's frame if one is
    given.  The fit's statistics of grasps and of objects at rest
    (:meth:`HeldDetection.rigidity`, :func:`grasp_prior`, :func:`demonstrated_grasps`,
    :func:`~imitrec.method.denoising.denoise`) are computed for every segment at once
    (:meth:`groups`), instead of one ``relative_pose`` and one :meth:`Rotation.mean`
    per object and demonstration.

    Attributes
    ----------
    objects : list of str
        The objects, in the order of :attr:`obj`.
    rows : ndarray, shape (M, 7)
        The poses, segment after segment.
    demo, obj : ndarray of int, shape (S,)
        Each segment's demonstration (index into the set's) and object (into :attr:`objects`).
    start, count : ndarray of int, shape (S,)
        Each segment's first row and number of rows.
    ends : ndarray, shape (S, 2, 3)
        Where the object is first and last seen (robot frame, with or without the end
        effector); NaN if it is never seen.
    """

    objects: list[str]
    rows: np.ndarray
    demo: np.ndarray
    obj: np.ndarray
    start: np.ndarray
    count: np.ndarray
    ends: np.ndarray

    @cached_property
    def travel(self) -> np.ndarray:
        """How far each object moves ``(S,)``: from :attr:`ends`' first to last; NaN if
        it is never seen.  One norm per segment: numpy's norm of a vector is a dot
        product, whose last bits differ from those of a batched norm along an axis."""
        return np.array([float(np.linalg.norm(e[1] - e[0])) for e in self.ends])

    def travels_less(self, limit: float) -> np.ndarray:
        """``travel < limit`` ``(S,)``, without a norm per segment: the distances are
        computed at once, and those within 1e-9 relative of ``limit`` again as
        :attr:`travel` does (the two differ in the last bits only)."""
        distance = np.sqrt(((self.ends[:, 1] - self.ends[:, 0]) ** 2).sum(axis=-1))
        out = distance < limit
        near = np.flatnonzero(np.abs(distance - limit) <= 1e-9 * abs(limit))
        for s in near.tolist():
            out[s] = float(np.linalg.norm(self.ends[s, 1] - self.ends[s, 0])) < limit
        return out

    @classmethod
    def collect(
        cls, demos: DemonstrationSet, objects: list[str], frame: str | None = None
    ) -> Segments:
        """The samples of ``objects``, in the frame of the end effector ``frame`` (None:
        as given).  Segments go in demonstration then object order; a demonstration
        without ``frame``, or without an object, has no segment for it."""
        tracks, hands, demo_of, obj_of, counts, ends = [], [], [], [], [], []
        for d, demo in enumerate(demos.demonstrations):
            hand = None if frame is None else demo.poses.get(frame)
            present = [o for o, name in enumerate(objects) if name in demo.poses]
            if (frame is not None and hand is None) or not present:
                continue
            stacked = np.stack([demo.poses[objects[o]] for o in present])  # (k, T, 7)
            own = ~pose_is_missing(stacked)
            both = own if hand is None else own & ~pose_is_missing(hand)
            tracks.append(stacked[both])
            if hand is not None:
                hands.append(np.broadcast_to(hand, stacked.shape)[both])
            demo_of += [d] * len(present)
            obj_of += present
            counts.append(both.sum(axis=1))
            ends.append(first_and_last_seen(stacked[..., :3], own))
        if not tracks:
            empty = np.zeros(0, dtype=int)
            return cls(objects, np.zeros((0, 7)), empty, empty, empty, empty, np.zeros((0, 2, 3)))
        count = np.concatenate(counts)
        start = np.concatenate([[0], np.cumsum(count)[:-1]]).astype(int)
        rows = np.concatenate(tracks)
        if frame is not None and len(rows):
            rows = relative_pose(rows, np.concatenate(hands))
        return cls(
            objects,
            rows,
            np.array(demo_of, dtype=int),
            np.array(obj_of, dtype=int),
            start,
            count,
            np.concatenate(ends),
        )

    @classmethod
    def of_rows(cls, rows: np.ndarray) -> Segments:
        """One segment of ``rows`` ``(N, 7)`` (demonstration 0, object 0)."""
        one = np.zeros(1, dtype=int)
        return cls([""], rows, one, one, one, np.array([len(rows)]), np.full((1, 2, 3), np.nan))

    def only(self, name: str) -> Segments:
        """The segments of the object ``name`` alone, as ``collect`` of ``[name]`` gives
        them (every row is computed on its own, so the same numbers)."""
        o = self.objects.index(name)
        mine = self.obj == o
        rows = self.rows[np.repeat(mine, self.count)]
        count = self.count[mine]
        start = np.concatenate([[0], np.cumsum(count)[:-1]]).astype(int)
        empty = np.zeros(int(mine.sum()), dtype=int)
        return Segments([name], rows, self.demo[mine], empty, start, count, self.ends[mine])

    def index(self, segments: np.ndarray, n: int) -> np.ndarray:
        """Rows ``(G, n)`` of ``segments`` (each of ``n`` rows)."""
        return self.start[segments, None] + np.arange(n)

    def groups(self, min_count: int = 1):
        """Segments with at least ``min_count`` rows, those of equal length together.

        Yields
        ------
        segments : ndarray of int, shape (G,)
            Indices of the segments.
        rows : ndarray, shape (G, N, 7)
            Their rows.
        """
        for n in np.unique(self.count[self.count >= min_count]).tolist():
            segments = np.flatnonzero(self.count == n)
            yield segments, self.rows[self.index(segments, n)]


#: Quaternions a batch of :func:`grasp_statistics` may pad its segments to (segments
#: times the longest one's samples); beyond it the segments go in several batches.
PADDED_QUATERNIONS = 2_000_000


def first_and_last_seen(positions: np.ndarray, seen: np.ndarray) -> np.ndarray:
    """Where each track is first and last seen: positions ``(k, T, 3)`` and where they
    are seen ``(k, T)`` -> ``(k, 2, 3)``; NaN for a track never seen."""
    first = np.argmax(seen, axis=1)
    last = seen.shape[1] - 1 - np.argmax(seen[:, ::-1], axis=1)
    ends = np.take_along_axis(positions, np.stack([first, last], 1)[..., None], 1)
    return np.where(seen.any(axis=1)[:, None, None], ends, np.nan)


def grasp_statistics(samples: Segments) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean grasp and the scatter about it for every segment of ``samples`` at once.

    One scipy call of each kind for every segment: the rows' rotations, their angles
    from the means, and the chordal means (:func:`~imitrec.poses.rotation_means` over
    the segments' quaternions padded with zeros to the longest, which adds nothing
    to :math:`Q^T Q`); the positions are averaged per length of segment.

    Returns
    -------
    mean : ndarray, shape (S, 7)
        Each segment's mean position and chordal mean rotation (meaningless for a
        segment of no rows).
    residual : ndarray, shape (M, 3)
        Every row's position minus its segment's mean.
    angles : ndarray, shape (M,)
        Angle (radians) of every row's rotation from its segment's mean rotation.
    """
    count = samples.count
    position = np.zeros((len(count), 3))
    for segments, rows in samples.groups(min_count=1):
        position[segments] = rows[..., :3].mean(axis=1)
    rows = samples.rows
    rotations = Rotation.from_quat(rows[:, 3:]) if len(rows) else None
    mean = np.zeros((len(count), 4))
    if rotations is not None:
        unit = rotations.as_quat()
        order = np.argsort(count, kind="stable")
        chunks, first = [], 0
        for last in range(1, len(order) + 1):  # segments by length, in batches of bounded size
            if last == len(order) or (last - first + 1) * count[order[last]] > PADDED_QUATERNIONS:
                chunks.append(order[first:last])
                first = last
        for chunk in chunks:
            n = int(count[chunk].max())
            padded = np.zeros((len(chunk), n, 4))
            within = np.arange(n) < count[chunk, None]
            padded[within] = unit[(samples.start[chunk, None] + np.arange(n))[within]]
            mean[chunk] = rotation_means(padded)
    residual = rows[:, :3] - np.repeat(position, count, axis=0)
    angles = np.zeros(len(rows))
    if rotations is not None:
        turns = Rotation(np.repeat(mean, count, axis=0), normalize=False).inv()
        angles = (turns * rotations).magnitude()
    return np.concatenate([position, mean], axis=-1), residual, angles


@dataclass(frozen=True)
class Rigidity:
    """How rigidly every object stays in an end effector's frame, per demonstration.

    Attributes
    ----------
    objects : list of str
        The columns.
    length : ndarray, shape (D, O)
        RMS deviation (metres) of the object's position in the gripper frame; ``inf``
        where fewer than two samples show both (or the demonstration lacks one).
    angle : ndarray, shape (D, O)
        RMS deviation (degrees) of its orientation in the gripper frame; ``inf`` as above.
    travel : ndarray, shape (D, O)
        How far the object moves (start to end, robot frame); NaN where never seen.
    """

    objects: list[str]
    length: np.ndarray
    angle: np.ndarray
    travel: np.ndarray
    samples: Segments | None = field(default=None, compare=False, repr=False)
    """The objects' samples in the end effector's frame (:meth:`Segments.collect`)."""

    def grasps(self, held: str) -> Segments | None:
        """The samples of ``held`` in the end effector's frame, if measured here (what
        :func:`demonstrated_grasps`, :func:`grasp_prior` and the denoising collect)."""
        if self.samples is None or held not in self.objects:
            return None
        return self.samples.only(held)


@dataclass(frozen=True)
class HeldDetection:
    """Tolerances of the held-object test.

    Parameters
    ----------
    tolerance_length : float
        Largest RMS deviation (metres) of the object's position in the gripper frame.
    tolerance_angle : float
        Largest RMS deviation (degrees) of its orientation in the gripper frame.
    min_travel : float
        The object must move at least this far (metres, start to end, robot frame)
        in at least one demonstration: an object that never moves is not held.
    """

    tolerance_length: float = 0.03
    tolerance_angle: float = 15.0
    min_travel: float = 0.05

    def deviation(self, track: np.ndarray, gripper: np.ndarray) -> tuple[float, float]:
        """RMS position (m) and angle (deg) deviation of ``track`` in the gripper frame.

        ``track`` and ``gripper`` are ``(T, 7)``; samples where either is missing are
        ignored.  Returns ``(inf, inf)`` with fewer than two common samples.
        """
        seen = ~pose_is_missing(track) & ~pose_is_missing(gripper)
        if seen.sum() < 2:
            return np.inf, np.inf
        length, angle = _deviations(Segments.of_rows(relative_pose(track[seen], gripper[seen])))
        return float(length[0]), float(angle[0])

    def rigidity(
        self, demos: DemonstrationSet, gripper: str, objects: list[str] | None = None
    ) -> Rigidity:
        """:meth:`deviation` of every object (or of ``objects``, in the set's order) in
        every demonstration, in batches."""
        if objects is None:
            objects = [n for n, e in demos.entities.items() if e.kind == "object"]
        shape = (len(demos.demonstrations), len(objects))
        length, angle = np.full(shape, np.inf), np.full(shape, np.inf)
        travel = np.full(shape, np.nan)
        samples = Segments.collect(demos, objects, gripper)
        travel[samples.demo, samples.obj] = samples.travel
        some = samples.count >= 2
        lengths, angles = _deviations(samples)
        length[samples.demo[some], samples.obj[some]] = lengths[some]
        angle[samples.demo[some], samples.obj[some]] = angles[some]
        return Rigidity(objects, length, angle, travel, samples)

    def movable(self, demos: DemonstrationSet) -> list[str]:
        """The objects that may be held: those travelling about :attr:`min_travel` or
        more (robot frame, first to last sample where seen) in some demonstration.

        :meth:`detect` and :meth:`held_in_each` never find another object held, so
        their :meth:`rigidity` need not be measured (with 50 objects lying still, 49 of
        50).  A cheap filter: the travels are compared with a margin of 1e-9 relative,
        and the rigidity measures them again exactly.
        """
        objects = [n for n, e in demos.entities.items() if e.kind == "object"]
        travel = np.zeros(len(objects))
        for demo in demos.demonstrations:
            present = [o for o, name in enumerate(objects) if name in demo.poses]
            if not present:
                continue
            stacked = np.stack([demo.poses[objects[o]][:, :3] for o in present])  # (k, T, 3)
            own = ~np.isnan(stacked).any(axis=-1)
            ends = first_and_last_seen(stacked, own)
            moved = np.sqrt(((ends[:, 1] - ends[:, 0]) ** 2).sum(axis=-1))
            np.fmax.at(travel, present, moved)
        return [
            o
            for o, t in zip(objects, travel.tolist(), strict=True)
            if t >= self.min_travel * (1 - 1e-9)
        ]

    def _rigidities(self, demos: DemonstrationSet, rigidity) -> dict[str, Rigidity]:
        grippers = [n for n, e in demos.entities.items() if e.kind == "end_effector"]
        given = rigidity or {}
        return {g: given[g] if g in given else self.rigidity(demos, g) for g in grippers}

    def detect(
        self, demos: DemonstrationSet, rigidity: dict[str, Rigidity] | None = None
    ) -> dict[str, str | None]:
        """The held object of every end effector (``None`` if it holds nothing).

        An object is held by an end effector iff in every demonstration where both
        are seen its pose in the gripper frame deviates less than the tolerances,
        and it travels at least :attr:`min_travel` in one of them.  If several
        objects qualify, the one with the smallest mean position deviation wins.
        ``rigidity`` (end effector -> :meth:`rigidity`) saves computing it again.
        """
        out: dict[str, str | None] = {}
        for gripper, found in self._rigidities(demos, rigidity).items():
            seen = np.isfinite(found.length)
            within = (found.length <= self.tolerance_length) & (found.angle <= self.tolerance_angle)
            travel = np.where(seen, found.travel, -np.inf).max(axis=0, initial=-np.inf)
            held = seen.any(axis=0) & (within | ~seen).all(axis=0) & (travel >= self.min_travel)
            best, best_deviation = None, np.inf
            for o in np.flatnonzero(held).tolist():
                mean = float(np.mean(found.length[seen[:, o], o].tolist()))
                if mean < best_deviation:
                    best, best_deviation = found.objects[o], mean
            out[gripper] = best
        return out

    def held_in_each(
        self, demos: DemonstrationSet, gripper: str, rigidity: Rigidity | None = None
    ) -> list[str | None]:
        """Per demonstration, the object ``gripper`` holds in it (``None``: nothing).

        The test of :meth:`detect` applied to each demonstration alone: the object
        stays within the tolerances in the gripper frame and travels at least
        :attr:`min_travel` in that demonstration; among several, the smallest mean
        position deviation.  Tells a different object held from one demonstration to
        the next (:mod:`imitrec.method.property_roles`).
        """
        found = rigidity if rigidity is not None else self.rigidity(demos, gripper)
        if not found.objects:
            return [None] * len(demos.demonstrations)
        within = (found.length <= self.tolerance_length) & (found.angle <= self.tolerance_angle)
        with np.errstate(invalid="ignore"):
            held = within & (found.travel >= self.min_travel)
        length = np.where(held, found.length, np.inf)
        best = np.argmin(length, axis=1)
        return [found.objects[o] if held[d, o] else None for d, o in enumerate(best.tolist())]


def _deviations(samples: Segments) -> tuple[np.ndarray, np.ndarray]:
    """RMS position (m) and angle (deg) deviations ``(S,)`` of every segment (NaN if empty)."""
    _, residual, angles = grasp_statistics(samples)
    length, angle = np.full(len(samples.count), np.nan), np.full(len(samples.count), np.nan)
    for n in np.unique(samples.count[samples.count > 0]).tolist():
        segments = np.flatnonzero(samples.count == n)
        rows = samples.index(segments, n)
        length[segments] = np.sqrt((residual[rows] ** 2).sum(axis=-1).mean(axis=-1))
        angle[segments] = np.degrees(np.sqrt((angles[rows] ** 2).mean(axis=-1)))
    return length, angle
