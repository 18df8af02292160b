"""Resampling and cutting recordings (shared by import-bag and import-hdf5), openings included."""

from __future__ import annotations

import numpy as np
import pytest

from imitrec.errors import InputError
from imitrec.recordings.cutting import (
    CutOptions,
    EntityTrack,
    Recording,
    demonstrations_from_recording,
)
from imitrec.recordings.mapping import TimeRange
from imitrec.recordings.tracks import PoseTrack, ValueTrack


class _Kinds:
    def __init__(self, **kinds):
        self.entities = {n: type("E", (), {"kind": k})() for n, k in kinds.items()}


KINDS = _Kinds(hand="end_effector", cup="object")


def _line(times, start, end):
    """Poses moving linearly from ``start`` to ``end`` (positions), identity rotation."""
    s = (times - times[0]) / (times[-1] - times[0])
    poses = np.zeros((len(times), 7))
    poses[:, :3] = np.outer(1 - s, start) + np.outer(s, end)
    poses[:, 6] = 1.0
    return poses


def _recording(openings=True):
    times = np.arange(0, 4.01, 0.05)
    # the hand rests 1 s, moves 2 s, rests 1 s
    hand = np.zeros((len(times), 7))
    hand[:, 6] = 1.0
    moving = (times > 1.0) & (times < 3.0)
    hand[moving, 0] = (times[moving] - 1.0) * 0.1
    hand[times >= 3.0, 0] = 0.2
    tracks = {
        "hand": EntityTrack("hand", "test", PoseTrack(times, hand)),
        "cup": EntityTrack("cup", "test", PoseTrack(times, _line(times, [0, 0, 0], [1, 0, 0]))),
    }
    gap = {"hand": ValueTrack(times, 0.08 - 0.01 * times)} if openings else {}
    return Recording("rec.h5", "rec", 4.0, tracks, gap)


def test_value_track_interpolates_and_leaves_long_gaps_unknown():
    track = ValueTrack([0.0, 1.0, 3.0, 3.5], [0.0, 1.0, 3.0, 2.0])
    got = track.at([0.5, 1.0, 2.0, 3.25, 4.0, -1.0], max_gap=1.0)
    assert got[0] == pytest.approx(0.5) and got[1] == 1.0 and got[3] == pytest.approx(2.5)
    assert np.isnan(got[2]) and np.isnan(got[4]) and np.isnan(got[5])
    assert track.intervals(1.0) == [(0.0, 1.0), (3.0, 3.5)]
    assert np.isnan(ValueTrack([], []).at([0.0], 1.0)).all()


def test_openings_are_resampled_with_the_poses():
    (demo,) = demonstrations_from_recording(_recording(), KINDS, CutOptions(rate=4.0))
    assert np.allclose(demo.times, np.arange(17) * 0.25)
    assert np.allclose(demo.openings["hand"], 0.08 - 0.01 * demo.times, atol=1e-12)
    assert np.allclose(demo.poses["cup"][:, 0], demo.times / 4.0, atol=1e-12)


def test_no_openings_give_an_empty_dict():
    (demo,) = demonstrations_from_recording(_recording(False), KINDS, CutOptions(rate=4.0))
    assert demo.openings == {}


def test_standstill_and_ranges_cut_the_openings_too():
    options = CutOptions(rate=20.0, split="standstill", standstill_duration=0.5)
    (demo,) = demonstrations_from_recording(_recording(), KINDS, options)
    assert demo.name == "rec-01"
    assert len(demo.openings["hand"]) == len(demo.times)
    # the motion runs from the last still sample (0.95 s) to the first still one (3.05 s)
    assert demo.openings["hand"][0] == pytest.approx(0.0705)
    assert np.allclose(demo.openings["hand"], 0.0705 - 0.01 * demo.times)
    assert demo.times[-1] == pytest.approx(2.1)
    ranges = [TimeRange(name="mid", start=1.0, end=2.0)]
    options = CutOptions(rate=10.0, split="ranges", ranges=ranges)
    (demo,) = demonstrations_from_recording(_recording(), KINDS, options, prefix_range_names=True)
    assert demo.name == "rec-mid"
    assert np.allclose(demo.openings["hand"], 0.07 - 0.01 * demo.times)
    ranges = [TimeRange(name="other", start=1.0, end=2.0, bag="elsewhere")]
    with pytest.raises(InputError, match="no range of <ranges> is for this recording"):
        demonstrations_from_recording(
            _recording(), KINDS, CutOptions(split="ranges", ranges=ranges)
        )
