"""Poses sampled at irregular times, interpolated and bridged over short gaps.

A :class:`PoseTrack` is what a recording says about one moving thing: poses at the
times they were measured.  It answers "where was it at time t" by interpolating
between the two samples around ``t`` -- linearly for the translation, by
spherical linear interpolation (:class:`scipy.spatial.transform.Slerp`) for the
rotation -- as long as those two samples are at most ``max_gap`` seconds apart.
Longer gaps are not bridged: the answer there is NaN.  Nothing is extrapolated
before the first or after the last sample.  A :class:`ValueTrack` does the same
for one number (an end effector's opening), linearly.

Time sets are lists of closed intervals ``[(a, b), ...]``, sorted and disjoint;
:func:`intersect` and :func:`clip` combine them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from ..poses import IDENTITY_POSE, compose

Intervals = list[tuple[float, float]]

#: Two times closer than this (seconds) are the same instant.
TIME_TOLERANCE = 1e-9

EVERYWHERE: Intervals = [(-np.inf, np.inf)]


def intersect(a: Intervals, b: Intervals) -> Intervals:
    """The intersection of two interval lists (closed intervals, sorted, disjoint)."""
    out: Intervals = []
    i = j = 0
    while i < len(a) and j < len(b):
        lo = max(a[i][0], b[j][0])
        hi = min(a[i][1], b[j][1])
        if lo <= hi:
            out.append((lo, hi))
        if a[i][1] < b[j][1]:
            i += 1
        else:
            j += 1
    return out


def clip(a: Intervals, lo: float, hi: float) -> Intervals:
    """``a`` restricted to ``[lo, hi]``."""
    return intersect(a, [(lo, hi)])


def contains(a: Intervals, times: np.ndarray) -> np.ndarray:
    """Boolean mask ``(N,)``: which of ``times`` lie in one of the intervals ``a``."""
    times = np.asarray(times, dtype=float)
    mask = np.zeros(times.shape, dtype=bool)
    for lo, hi in a:
        mask |= (times >= lo - TIME_TOLERANCE) & (times <= hi + TIME_TOLERANCE)
    return mask


def bracketed(samples: np.ndarray, query: np.ndarray, max_gap: float):
    """Which ``query`` times ``(N,)`` a track sampled at ``samples`` ``(K,)`` answers.

    Returns ``(ok (N,), q (M,))``: a time is answered if it lies on a sample or
    between two consecutive samples at most ``max_gap`` apart (never before the
    first or after the last); ``q`` are the answered times clipped into the
    samples' span, ready for interpolation.  ``samples`` are sorted and distinct.
    """
    t = samples
    if len(t) == 0 or len(query) == 0:
        return np.zeros(len(query), dtype=bool), query[:0]
    if len(t) == 1:
        ok = np.abs(query - t[0]) <= TIME_TOLERANCE
        return ok, np.full(int(ok.sum()), t[0])
    inside = (query >= t[0] - TIME_TOLERANCE) & (query <= t[-1] + TIME_TOLERANCE)
    left = np.clip(np.searchsorted(t, query, side="right") - 1, 0, len(t) - 2)
    gap = t[left + 1] - t[left]
    on_sample = (np.abs(query - t[left]) <= TIME_TOLERANCE) | (
        np.abs(query - t[left + 1]) <= TIME_TOLERANCE
    )
    ok = inside & ((gap <= max_gap + TIME_TOLERANCE) | on_sample)
    return ok, np.clip(query[ok], t[0], t[-1])


def sample_intervals(t: np.ndarray, max_gap: float) -> Intervals:
    """The times a track sampled at sorted ``t`` ``(K,)`` answers: its span minus long gaps."""
    if len(t) == 0:
        return []
    breaks = np.flatnonzero(np.diff(t) > max_gap + TIME_TOLERANCE)
    starts = np.concatenate([[0], breaks + 1])
    ends = np.concatenate([breaks, [len(t) - 1]])
    return [(float(t[a]), float(t[b])) for a, b in zip(starts, ends, strict=True)]


@dataclass(frozen=True)
class Gap:
    """A stretch of time between two consecutive samples of a track."""

    start: float
    end: float

    @property
    def length(self) -> float:
        return self.end - self.start


class PoseTrack:
    """Poses of one thing at increasing times.

    Parameters
    ----------
    times : array_like, shape (K,)
        Seconds, in any order; samples at the same instant keep the last one.
    poses : array_like, shape (K, 7)
        ``[x, y, z, qx, qy, qz, qw]`` of every sample, finite.
    """

    def __init__(self, times, poses):
        times = np.asarray(times, dtype=float).reshape(-1)
        poses = np.asarray(poses, dtype=float).reshape(-1, 7)
        order = np.argsort(times, kind="stable")
        times, poses = times[order], poses[order]
        # keep the last of samples at the same instant
        keep = np.ones(len(times), dtype=bool)
        keep[:-1] = np.diff(times) > TIME_TOLERANCE
        self.times = times[keep]
        self.poses = poses[keep]
        self._slerp_of_samples: Slerp | None = None

    def _slerp(self, times: np.ndarray) -> np.ndarray:
        """Quaternions ``(N, 4)`` interpolated at ``times`` (within the samples' span)."""
        if self._slerp_of_samples is None:
            self._slerp_of_samples = Slerp(self.times, Rotation.from_quat(self.poses[:, 3:]))
        return self._slerp_of_samples(times).as_quat()

    def __len__(self) -> int:
        return len(self.times)

    @property
    def first(self) -> float:
        return float(self.times[0])

    @property
    def last(self) -> float:
        return float(self.times[-1])

    def at(self, times, max_gap: float) -> np.ndarray:
        """Poses ``(N, 7)`` at ``times`` ``(N,)``; NaN outside the samples or in a long gap.

        A time within ``max_gap`` seconds of interpolation distance -- between two
        consecutive samples at most ``max_gap`` apart -- is interpolated; a time
        on a sample is that sample.
        """
        query = np.asarray(times, dtype=float).reshape(-1)
        out = np.full((len(query), 7), np.nan)
        ok, q = bracketed(self.times, query, max_gap)
        if not ok.any():
            return out
        # a time on a sample is that sample; the others are interpolated
        nearest = np.clip(np.searchsorted(self.times, q - TIME_TOLERANCE), 0, len(self.times) - 1)
        on_sample = np.abs(self.times[nearest] - q) <= TIME_TOLERANCE
        answered = out[ok]
        answered[on_sample] = self.poses[nearest[on_sample]]
        between = ~on_sample
        if between.any():
            for axis in range(3):
                answered[between, axis] = np.interp(q[between], self.times, self.poses[:, axis])
            answered[between, 3:] = self._slerp(q[between])
        out[ok] = answered
        return out

    def intervals(self, max_gap: float) -> Intervals:
        """The times at which :meth:`at` answers: the samples' span minus gaps over ``max_gap``."""
        return sample_intervals(self.times, max_gap)

    def typical_interval(self) -> float:
        """The median time between consecutive samples (0 for fewer than two)."""
        return float(np.median(np.diff(self.times))) if len(self.times) > 1 else 0.0

    def gaps(self, longer_than: float) -> list[Gap]:
        """Stretches between consecutive samples longer than ``longer_than`` seconds."""
        t = self.times
        where = np.flatnonzero(np.diff(t) > longer_than)
        return [Gap(float(t[k]), float(t[k + 1])) for k in where]


class ValueTrack:
    """A number measured at increasing times (an end effector's opening), linearly interpolated.

    :meth:`at` answers where :meth:`PoseTrack.at` would for the same times.

    Parameters
    ----------
    times : array_like, shape (K,)
        Seconds, in any order; samples at the same instant keep the last one.
    values : array_like, shape (K,)
        Finite values.
    """

    def __init__(self, times, values):
        times = np.asarray(times, dtype=float).reshape(-1)
        values = np.asarray(values, dtype=float).reshape(-1)
        order = np.argsort(times, kind="stable")
        times, values = times[order], values[order]
        keep = np.ones(len(times), dtype=bool)
        keep[:-1] = np.diff(times) > TIME_TOLERANCE
        self.times = times[keep]
        self.values = values[keep]

    def __len__(self) -> int:
        return len(self.times)

    def at(self, times, max_gap: float) -> np.ndarray:
        """Values ``(N,)`` at ``times`` ``(N,)``; NaN outside the samples or in a long gap."""
        query = np.asarray(times, dtype=float).reshape(-1)
        out = np.full(len(query), np.nan)
        ok, q = bracketed(self.times, query, max_gap)
        if ok.any():
            out[ok] = np.interp(q, self.times, self.values)
        return out

    def intervals(self, max_gap: float) -> Intervals:
        """The times at which :meth:`at` answers."""
        return sample_intervals(self.times, max_gap)


class StaticPose:
    """A pose that holds at every time (a ``/tf_static`` transform, an offset)."""

    def __init__(self, pose):
        self.pose = np.asarray(pose, dtype=float).reshape(7)

    def at(self, times, max_gap: float) -> np.ndarray:
        return np.tile(self.pose, (len(np.asarray(times).reshape(-1)), 1))

    def intervals(self, max_gap: float) -> Intervals:
        return list(EVERYWHERE)

    def gaps(self, longer_than: float) -> list[Gap]:
        return []


def identity_at(times) -> np.ndarray:
    """Identity poses ``(N, 7)`` for ``times`` ``(N,)``."""
    return np.tile(IDENTITY_POSE, (len(np.asarray(times).reshape(-1)), 1))


def with_offset(poses: np.ndarray, offset: np.ndarray | None) -> np.ndarray:
    """``poses`` ``(N, 7)`` composed with a fixed ``offset`` ``(7,)`` (NaN stays NaN)."""
    if offset is None:
        return poses
    return compose(poses, np.broadcast_to(offset, poses.shape))
