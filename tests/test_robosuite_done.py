"""robosuite's recordings end with the task done (imitrec.robosuite.done)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from taskfactory import pick_and_place, stopped_at

from imitrec.robosuite.done import as_done, ends_open
from imitrec.task.steps import demonstration_events


def test_recordings_that_go_on_are_cut_where_the_others_end():
    demos = pick_and_place(np.random.default_rng(4), 5)
    # three recordings end holding the cup (their task judged done), two go on to release it
    held = []
    for d, demo in enumerate(demos.demonstrations):
        if d < 3:
            grasp = demonstration_events(demo)[0].index
            demo = stopped_at(demo, grasp + 20)
        held.append(demo)
    demos = replace(demos, demonstrations=held)
    done = as_done(demos)
    for before, after in zip(demos.demonstrations, done.demonstrations, strict=True):
        events = demonstration_events(before)
        if len(events) == 1:
            assert after is before
        else:
            release = events[1]
            assert len(after.times) == release.index + 1
            assert np.array_equal(after.poses["cup"], before.poses["cup"][: release.index + 1])
        assert [e.kind for e in demonstration_events(after)] == ["grasp"]


def test_recordings_that_all_show_the_same_events_are_kept_whole():
    demos = pick_and_place(np.random.default_rng(5), 4)
    assert as_done(demos) is demos


def test_recordings_that_end_letting_go_are_cut_as_their_fingers_open():
    demos = pick_and_place(np.random.default_rng(6), 5)
    # every recording ends letting the cup go; in three the release is too short to be an
    # event (0.3 s, the least dwell is 0.5 s), two go on long enough to show it
    ended, releases = [], []
    for d, demo in enumerate(demos.demonstrations):
        release = demonstration_events(demo)[1].index
        releases.append(release)
        ended.append(stopped_at(demo, release + (3 if d < 3 else 8)))
    demos = replace(demos, demonstrations=ended)
    done = as_done(demos)
    for demo, release in zip(done.demonstrations, releases, strict=True):
        assert [e.kind for e in demonstration_events(demo)] == ["grasp"]
        # half the least dwell (0.25 s at 10 Hz) after the fingers pass their middle
        assert abs(len(demo.times) - 1 - release) <= 3
        assert ends_open(demo, demonstration_events(demo))
