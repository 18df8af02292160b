"""From a recording to demonstrations: resampling on a regular grid, and ``--split``.

Every importer of recordings (``import-bag``, ``import-hdf5``) reads its input into
a :class:`Recording` -- the track of every entity in the reference frame, and the
opening of the end effectors that have one -- and hands it to
:func:`demonstrations_from_recording`, which

* resamples every track on a regular grid of ``rate`` Hz from the first to the last
  instant at which every entity is known (no extrapolation, ever);
* bridges an entity's gaps of at most ``max_gap`` seconds by interpolation (with a
  warning if a gap is noticeably longer than the entity's usual rhythm) and leaves
  its samples out (NaN) in longer ones, with a warning;
* cuts the recording as ``split`` says: one demonstration, one per motion of the end
  effector(s) between standstills, or one per range of a ranges file
  (:class:`~.mapping.TimeRange`).

Times in the output are seconds from the start of each demonstration; times in
messages and ranges files are seconds from the start of the recording.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, Protocol

import numpy as np

from ..errors import InputError
from ..limits import how_to_raise, limit
from ..scene import Demonstration
from .mapping import TimeRange
from .tracks import Gap, Intervals, PoseTrack, ValueTrack, clip, intersect, with_offset

Warn = Callable[[str], None]
Progress = Callable[[str, int, int], None]


@dataclass
class CutOptions:
    """How a recording is resampled and cut (the importers' shared options).

    Attributes
    ----------
    rate : float
        Resampling rate, Hz.
    max_gap : float
        Longest stretch (s) without a sighting that is bridged by interpolation.
    split : {"none", "standstill", "ranges"}
        One demonstration per recording, one per motion between gripper standstills,
        or one per entry of :attr:`ranges`.
    standstill_speed : float
        Below this end-effector speed (m/s) the gripper stands still.
    standstill_duration : float
        A standstill lasts at least this long (s).
    min_motion_duration : float
        Shorter motions between two standstills are dropped (s).
    ranges : list of TimeRange
        For ``split="ranges"``; times relative to the recording's start.
    ranges_source : str
        The ranges file, for messages.
    times : ndarray, shape (T,), or None
        The recording's own sample times, kept instead of a regular grid of ``rate``
        (a recording whose time column has jitter, imported without ``--rate``).
    """

    rate: float = 10.0
    max_gap: float = 1.0
    split: Literal["none", "standstill", "ranges"] = "none"
    standstill_speed: float = 0.01
    standstill_duration: float = 1.0
    min_motion_duration: float = 0.5
    ranges: list[TimeRange] = field(default_factory=list)
    ranges_source: str = "<ranges>"
    times: np.ndarray | None = None

    def grid(self, start: float, end: float, source: str = "") -> np.ndarray:
        """The sample times from ``start`` to ``end``: :attr:`times` inside them, or
        :func:`sample_grid` at :attr:`rate` (``source`` names the recording in its
        refusal of a grid too large)."""
        if self.times is None:
            return sample_grid(start, end, self.rate, source)
        inside = (self.times >= start - 1e-9) & (self.times <= end + 1e-9)
        return np.asarray(self.times[inside], dtype=float)


class _Source(Protocol):
    def at(self, times: np.ndarray, max_gap: float) -> np.ndarray: ...

    def intervals(self, max_gap: float) -> Intervals: ...

    def gaps(self, longer_than: float) -> list[Gap]: ...


class _Kind(Protocol):
    kind: str


class EntityKinds(Protocol):
    """What cutting needs of a map: the kind of every entity (``entities[name].kind``)."""

    @property
    def entities(self) -> Mapping[str, _Kind]: ...


@dataclass
class EntityTrack:
    """Where one entity was over a recording, in the reference frame.

    ``source`` is a :class:`~.tracks.PoseTrack` of sightings already expressed in
    the reference frame, or anything that answers like one (the
    :class:`~.tf_tree.TfChain` to a tf frame); ``offset`` (``(7,)`` or None) is
    composed on the right.
    """

    name: str
    label: str
    source: _Source
    offset: np.ndarray | None = None

    def at(self, times: np.ndarray, max_gap: float) -> np.ndarray:
        """Poses ``(N, 7)`` at ``times`` ``(N,)``, NaN where unknown."""
        return with_offset(self.source.at(times, max_gap), self.offset)

    def intervals(self, max_gap: float) -> Intervals:
        return self.source.intervals(max_gap)

    def gaps(self, longer_than: float) -> list[Gap]:
        if isinstance(self.source, PoseTrack):
            return self.source.gaps(max(longer_than, 2 * self.source.typical_interval()))
        return self.source.gaps(longer_than)


@dataclass
class Recording:
    """What one recording (a bag, a demonstration of an HDF5 file) says about a map's entities.

    Attributes
    ----------
    source : str
        The file as the user named it (for messages).
    name : str
        The recording's name: a bag's file stem or directory name, an HDF5
        demonstration's name.
    duration : float
        Seconds from the first to the last message.
    tracks : dict of str to EntityTrack
        In map order.
    openings : dict of str to ValueTrack
        The opening of every end effector whose opening was recorded (none: empty).
    times : ndarray, shape (T,), or None
        The times every entity was sampled at, where they all were at once (the
        steps of an HDF5 demonstration); None for a bag.
    """

    source: str
    name: str
    duration: float
    tracks: dict[str, EntityTrack]
    openings: dict[str, ValueTrack] = field(default_factory=dict)
    times: np.ndarray | None = None


class UniqueNames:
    """The demonstrations of an import, checked to have distinct names across its files.

    ``add(demo, source)`` keeps ``demo`` (from file ``source``) unless a kept one has
    its name: then :class:`~imitrec.errors.InputError` naming both files, asking to
    rename one of the ``kind`` (files, bags).
    """

    def __init__(self, kind: str):
        self.kind = kind
        self.demonstrations: list[Demonstration] = []
        self._origin: dict[str, str] = {}

    def add(self, demo: Demonstration, source: str) -> None:
        if demo.name in self._origin:
            raise InputError(
                source,
                "",
                f"a second demonstration named {demo.name!r} (the first is from "
                f"{self._origin[demo.name]}); rename one of the {self.kind}",
            )
        self._origin[demo.name] = source
        self.demonstrations.append(demo)


def sample_grid(start: float, end: float, rate: float, source: str = "") -> np.ndarray:
    """Times ``(T,)`` from ``start`` every ``1/rate`` s, ending exactly at ``end``.

    The last step is shorter than ``1/rate`` when ``end - start`` is not a whole
    number of periods.  A grid of more than ``GRID_SAMPLES`` samples
    (:mod:`imitrec.limits`) is refused before it is made (:class:`InputError`
    naming ``source``).
    """
    count = (end - start) * rate
    if not math.isfinite(count) or count + 1 > limit("GRID_SAMPLES"):
        raise InputError(
            source or "<recording>",
            "",
            f"{end - start:.6g} s at {rate:g} Hz is {count + 1:.3g} samples in one demonstration, "
            f"beyond {how_to_raise('GRID_SAMPLES')} (a lower --rate, --split, or a time stamp "
            "far off?)",
        )
    steps = int(math.floor(count + 1e-9))
    grid = start + np.arange(steps + 1) / rate
    if end - grid[-1] > 1e-6:
        grid = np.append(grid, end)
    return grid


def _known(recording: Recording, options: CutOptions) -> Intervals:
    """When every entity of ``recording`` is known."""
    known: Intervals = [(-np.inf, np.inf)]
    for track in recording.tracks.values():
        known = intersect(known, track.intervals(options.max_gap))
    if not known:
        spans = []
        for name, track in recording.tracks.items():
            iv = track.intervals(options.max_gap)
            spans.append(f"{name} {_span_text(iv)}")
        raise InputError(
            recording.source,
            "",
            "the entities are never all seen at the same time (" + "; ".join(spans) + ")",
        )
    return known


def _span_text(intervals: Intervals) -> str:
    if not intervals:
        return "never"
    lo, hi = intervals[0][0], intervals[-1][1]
    if math.isinf(lo) and math.isinf(hi):
        return "always"
    return f"{lo:.2f} s to {hi:.2f} s"


@dataclass
class _Window:
    name: str
    start: float
    end: float


def demonstrations_from_recording(
    recording: Recording,
    mapping: EntityKinds,
    options: CutOptions,
    warn: Warn | None = None,
    prefix_range_names: bool = False,
) -> list[Demonstration]:
    """Cut a recording into demonstrations as ``options.split`` says.

    Parameters
    ----------
    prefix_range_names : bool
        With ``split="ranges"``, name a demonstration ``<bag>-<name>`` unless its
        range names its bag (set when several bags are imported).
    """
    known = _known(recording, options)
    first, last = known[0][0], known[-1][1]
    windows: list[_Window]
    if options.split == "standstill":
        return _standstill(recording, mapping, options, known, warn)
    if options.split == "ranges":
        windows = []
        for index, span in enumerate(options.ranges):
            if span.bag is not None and span.bag not in (
                recording.name,
                Path(recording.source).name,
            ):
                continue
            inside = clip(known, span.start, span.end)
            if not inside or inside[-1][1] - inside[0][0] <= 1e-6:
                raise InputError(
                    options.ranges_source,
                    f"[{index}]",
                    f"range {span.name!r} ({span.start:g} s to {span.end:g} s): no stretch in "
                    f"which every entity is seen in {recording.source} (all seen "
                    f"{_span_text(known)})",
                )
            name = span.name
            if prefix_range_names and span.bag is None:
                name = f"{recording.name}-{span.name}"
            lo, hi = inside[0][0], inside[-1][1]
            if warn and (lo > span.start + 1 / options.rate or hi < span.end - 1 / options.rate):
                warn(
                    f"{recording.source}: range {span.name!r} ({span.start:g} s to {span.end:g} s) "
                    f"shortened to {lo:.2f} s to {hi:.2f} s, where every entity is seen"
                )
            windows.append(_Window(name, lo, hi))
        if not windows:
            raise InputError(
                recording.source, "", f"no range of {options.ranges_source} is for this recording"
            )
    else:
        if last - first <= 1e-6:
            raise InputError(
                recording.source, "", f"every entity is seen together only at {first:.2f} s"
            )
        windows = [_Window(recording.name, first, last)]
    out = []
    for window in windows:
        grid = options.grid(window.start, window.end, recording.source)
        poses = {n: t.at(grid, options.max_gap) for n, t in recording.tracks.items()}
        _report_gaps(recording, window, options, warn)
        out.append(
            Demonstration(window.name, grid - grid[0], poses, _openings(recording, grid, options))
        )
    return out


def _openings(recording: Recording, grid: np.ndarray, options: CutOptions) -> dict[str, np.ndarray]:
    """The opening ``(T,)`` of every end effector that has one, at ``grid``."""
    return {n: t.at(grid, options.max_gap) for n, t in recording.openings.items()}


def _report_gaps(recording: Recording, window: _Window, options: CutOptions, warn) -> None:
    """Warn about bridged and unbridged gaps of every entity inside ``window`` (none when
    every sample is kept at its own time: nothing is interpolated)."""
    if warn is None or options.times is not None:
        return
    notice = 2.0 / options.rate
    for name, track in recording.tracks.items():
        gaps = [
            g
            for g in track.gaps(notice)
            if g.end > window.start + 1e-9 and g.start < window.end - 1e-9
        ]
        bridged = [g for g in gaps if g.length <= options.max_gap + 1e-9]
        missing = [g for g in gaps if g.length > options.max_gap + 1e-9]
        where = f"{recording.source}: demonstration {window.name}: {name} ({track.label})"
        if bridged:
            longest = max(bridged, key=lambda g: g.length)
            count = f"{len(bridged)} gap" + ("s" if len(bridged) > 1 else "")
            warn(
                f"{where}: bridged {count} by interpolation, the longest {longest.length:.2f} s "
                f"(from {longest.start:.2f} s to {longest.end:.2f} s)"
            )
        for gap in missing:
            warn(
                f"{where}: not seen for {gap.length:.2f} s (from {gap.start:.2f} s to "
                f"{gap.end:.2f} s), more than --max-gap {options.max_gap:g} s: its poses "
                "are left out there"
            )


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """``(first, last)`` index of every run of True in ``mask`` ``(T,)``."""
    padded = np.concatenate([[False], mask, [False]])
    edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
    return [(int(a), int(b) - 1) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def _standstill(recording, mapping, options, known, warn) -> list[Demonstration]:
    """One demonstration per motion of the end effector(s) between two standstills.

    The recording's start and end count as standstills.  A demonstration runs
    from the last still sample before a motion to the first still sample after
    it, trimmed to the samples at which every entity is known.
    """
    first, last = known[0][0], known[-1][1]
    grid = options.grid(first, last, recording.source)
    poses = {n: t.at(grid, options.max_gap) for n, t in recording.tracks.items()}
    openings = _openings(recording, grid, options)
    effectors = [n for n, e in mapping.entities.items() if e.kind == "end_effector"]
    speed = np.zeros(len(grid))
    for name in effectors:
        if len(grid) < 2:
            break
        velocity = np.gradient(poses[name][:, :3], grid, axis=0)
        speed = np.fmax(speed, np.linalg.norm(velocity, axis=1))
        speed[np.isnan(poses[name]).any(axis=1)] = np.inf
    still = speed < options.standstill_speed
    pauses = [
        (a, b) for a, b in _runs(still) if grid[b] - grid[a] >= options.standstill_duration - 1e-9
    ]
    end = len(grid) - 1
    marks = [(0, 0)] if not pauses or pauses[0][0] > 0 else []
    marks += pauses
    if not pauses or pauses[-1][1] < end:
        marks.append((end, end))
    cuts = [
        (end_of_pause, start_of_next)
        for (_, end_of_pause), (start_of_next, _) in zip(marks, marks[1:], strict=False)
        if start_of_next > end_of_pause
    ]
    all_known = np.all([~np.isnan(p).any(axis=1) for p in poses.values()], axis=0)
    out = []
    for a, b in cuts:
        inside = np.flatnonzero(all_known[a : b + 1]) + a
        if len(inside) < 2:
            continue
        a, b = int(inside[0]), int(inside[-1])
        if grid[b] - grid[a] < options.min_motion_duration - 1e-9:
            if warn:
                warn(
                    f"{recording.source}: a motion of {grid[b] - grid[a]:.2f} s at "
                    f"{grid[a]:.2f} s is shorter than {options.min_motion_duration:g} s: dropped"
                )
            continue
        name = f"{recording.name}-{len(out) + 1:02d}"
        _report_gaps(recording, _Window(name, grid[a], grid[b]), options, warn)
        out.append(
            Demonstration(
                name,
                grid[a : b + 1] - grid[a],
                {n: p[a : b + 1] for n, p in poses.items()},
                {n: o[a : b + 1] for n, o in openings.items()},
            )
        )
    if not out:
        top = float(np.max(speed[np.isfinite(speed)], initial=0.0))
        raise InputError(
            recording.source,
            "",
            f"no motion between standstills (the end effector's top speed is {top:.3f} m/s, "
            f"--standstill-speed {options.standstill_speed:g} m/s)",
        )
    return out
