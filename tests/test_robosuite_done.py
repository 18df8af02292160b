"""robosuite's recordings end with the task done (imitrec.robosuite.done)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from taskfactory import pick_and_place, stopped_at

from imitrec.robosuite.done import as_done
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
