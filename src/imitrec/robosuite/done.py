"""robosuite's recordings end with the task done: the task is what every one of them shows.

robosuite keeps a demonstration only if it succeeds, and its collect script ends it once
``env._check_success()`` has held for 10 steps (0.5 s).  So every recording shows the
whole task, and ends soon after its success: a nut judged on its peg while still held
(robosuite asks the grip site to be 4.2 cm from the nut's middle, and the handle is 5.5 cm
from it) ends holding it; the same placing whose nut caught on the peg's top goes on, the
nut let go, until it drops into place.  Learnt as it comes, the task would be the longest
sequence of grasps and releases, and the usual recording would have stopped early: the
step it ends in learnt from the few that went on.

:func:`as_done` makes the task the grasps and releases every recording shows
(:func:`~imitrec.task.steps.demonstration_events`; a release the recording ends in, shorter
than the events' least dwell, is none of them): a recording that goes on past them is cut
at the first event the others do not show (the last sample before a release, still
holding), so that it ends as they do.  The step every recording ends in is then learnt
from all of them.
"""

from __future__ import annotations

from dataclasses import replace

from ..scene import DemonstrationSet
from ..task.events import EventDetection
from ..task.steps import cut, demonstration_events


def as_done(demos: DemonstrationSet, detection: EventDetection | None = None) -> DemonstrationSet:
    """``demos`` with every demonstration cut after the grasps and releases all of them show.

    Returns
    -------
    DemonstrationSet
        ``demos`` itself if no demonstration goes on past them; else the same set with
        those that do cut at (and including) the sample of their first further event.
    """
    events = [demonstration_events(d, detection) for d in demos.demonstrations]
    kinds = [[(e.kind, e.end_effector) for e in mine] for mine in events]
    shared = 0
    while all(len(k) > shared for k in kinds) and len({k[shared] for k in kinds}) == 1:
        shared += 1
    longer = [d for d, mine in enumerate(events) if len(mine) > shared]
    if not longer:
        return demos
    out = list(demos.demonstrations)
    for d in longer:
        out[d] = cut(out[d], 0, events[d][shared].index)
    return replace(demos, demonstrations=out)
