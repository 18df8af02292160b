"""robosuite's recordings end with the task done: the task is what every one of them shows.

robosuite keeps a demonstration only if it succeeds, and its collect script ends it once
``env._check_success()`` has held for 10 steps (0.5 s).  So every recording shows the
whole task, and ends soon after its success: a nut judged on its peg while still held
(robosuite asks the grip site to be 4.2 cm from the nut's middle, and the handle is 5.5 cm
from it) ends holding it; the same placing whose nut caught on the peg's top goes on, the
nut let go, until it drops into place.  Learnt as it comes, the task would be the longest
sequence of grasps and releases, and the usual recording would have stopped early: the
step it ends in learnt from the few that went on.

A recording may also end letting go (a nut dropped down its peg, robosuite judging it
placed once the fingers are off): most recordings then end a moment after their
fingers open, shorter than the events' least dwell, so that the release is no event of
theirs; the few whose object took longer to get into place show it whole.  Cut at their
release, still holding, those would end otherwise than the others.  So where the
recordings that go on do so by a release and most of the others end open, every
recording that ends letting go is cut a moment (half the least dwell) after its fingers
pass the middle between their held and their widest opening (:func:`final_release`):
each ends as its fingers open, where it let go.

:func:`as_done` makes the task the grasps and releases every recording shows
(:func:`~imitrec.task.steps.demonstration_events`; a release the recording ends in, shorter
than the events' least dwell, is none of them): a recording that goes on past them is cut
at the first event the others do not show (the last sample before a release, still
holding), so that it ends as they do.  The step every recording ends in is then learnt
from all of them.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..scene import Demonstration, DemonstrationSet
from ..task.events import Event, EventDetection
from ..task.steps import cut, demonstration_events


def as_done(demos: DemonstrationSet, detection: EventDetection | None = None) -> DemonstrationSet:
    """``demos`` with every demonstration cut after the grasps and releases all of them show.

    Returns
    -------
    DemonstrationSet
        ``demos`` itself if no demonstration goes on past them; else the same set with
        those that do cut at (and including) the sample of their first further event,
        or, where they go on by letting go as most others end, every one that ends
        letting go cut half the least dwell after it lets go (see the module).
    """
    events = [demonstration_events(d, detection) for d in demos.demonstrations]
    kinds = [[(e.kind, e.end_effector) for e in mine] for mine in events]
    shared = 0
    while all(len(k) > shared for k in kinds) and len({k[shared] for k in kinds}) == 1:
        shared += 1
    longer = [d for d, mine in enumerate(events) if len(mine) > shared]
    if not longer:
        return demos
    others = [
        ends_open(demo, mine)
        for d, (demo, mine) in enumerate(zip(demos.demonstrations, events, strict=True))
        if d not in longer
    ]
    letting_go = sum(o is True for o in others) > len(others) / 2 and all(
        events[d][shared].kind == "release" for d in longer
    )
    dwell = (detection or EventDetection()).min_dwell
    out = list(demos.demonstrations)
    for d, demo in enumerate(out):
        release = None
        if letting_go:
            release = events[d][shared].index if d in longer else final_release(demo, events[d])
        if release is not None:
            later = np.searchsorted(demo.times, demo.times[release] + dwell / 2, side="right")
            out[d] = cut(demo, 0, min(max(int(later) - 1, release + 1), len(demo.times) - 1))
        elif d in longer:
            out[d] = cut(demo, 0, events[d][shared].index)
    return replace(demos, demonstrations=out)


def _levels(demo: Demonstration, events: list[Event]) -> tuple[np.ndarray, float, float] | None:
    """The opening of the end effector of ``demo``'s last grasp, the level it held after
    that grasp (the median from it on) and its widest (the 98th percentile); None without
    a grasp or an opening."""
    grasps = [e for e in events if e.kind == "grasp"]
    if not grasps:
        return None
    opening = demo.openings.get(grasps[-1].end_effector)
    if opening is None or not len(opening) or np.isnan(opening).all():
        return None
    held = float(np.nanmedian(opening[grasps[-1].index :]))
    return opening, held, float(np.nanpercentile(opening, 98))


def ends_open(demo: Demonstration, events: list[Event]) -> bool | None:
    """Whether ``demo`` ends with the fingers of its last grasp opening: its last opening
    nearer its widest than the level they held after that grasp (:func:`_levels`).  None
    without a grasp or an opening."""
    levels = _levels(demo, events)
    if levels is None:
        return None
    opening, held, wide = levels
    return bool(opening[-1] > (held + wide) / 2)


def final_release(demo: Demonstration, events: list[Event]) -> int | None:
    """The sample where ``demo``'s fingers let go at its very end (a release too short to
    be an event): the last at or below the middle between the held and the widest opening
    after its last grasp (:func:`_levels`), if the recording ends above it; None otherwise."""
    levels = _levels(demo, events)
    if levels is None:
        return None
    opening, held, wide = levels
    middle = (held + wide) / 2
    below = np.flatnonzero(opening <= middle)
    if not len(below) or not opening[-1] > middle:
        return None
    return int(below[-1])
