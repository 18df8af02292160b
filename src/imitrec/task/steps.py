"""Steps: demonstrations of a whole task cut at their grasps and releases.

Every demonstration must show the same sequence of events (grasp or release, and
by which end effector); step ``k`` of a demonstration runs from its event ``k - 1``
(the first sample for the first step) to its event ``k`` (the last sample for the
last step), both included, so that one step's end is the next one's start.  Each
step is one point-to-point action of the paper: *reaching* when it starts open,
*carrying* when it starts with a grasp (the object it holds is detected by
:mod:`imitrec.method.held`, from its motion with the gripper).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import replace

from ..errors import InputError
from ..scene import Demonstration, DemonstrationSet
from .events import Event, EventDetection, sequence_text


def demonstration_events(
    demo: Demonstration, detection: EventDetection | None = None
) -> list[Event]:
    """The grasps and releases of every end effector of ``demo``, in time order."""
    detection = detection or EventDetection()
    events = []
    for end_effector, opening in demo.openings.items():
        events += detection.detect(opening, demo.times, end_effector)
    return sorted(events, key=lambda e: (e.index, e.end_effector))


def task_events(
    demos: DemonstrationSet, detection: EventDetection | None = None
) -> list[list[Event]]:
    """The events of every demonstration; all show the same sequence.

    Returns
    -------
    list (one per demonstration) of list of Event

    Raises
    ------
    InputError
        If a demonstration shows another sequence of grasps and releases than
        most do (naming it and the sequence it shows), or if two events of one
        demonstration fall on the same sample.
    """
    per_demo = [demonstration_events(d, detection) for d in demos.demonstrations]
    several = len({name for d in demos.demonstrations for name in d.openings}) > 1
    signatures = [tuple((e.kind, e.end_effector) for e in events) for events in per_demo]
    common, _ = Counter(signatures).most_common(1)[0]
    reference = signatures.index(common)
    for d, (demo, events) in enumerate(zip(demos.demonstrations, per_demo, strict=True)):
        if signatures[d] != common:
            other = demos.demonstrations[reference]
            raise InputError(
                demos.source,
                f"demonstrations[{d}]",
                f"{demo.name!r} shows {sequence_text(events, several)}; "
                f"{other.name!r} shows {sequence_text(per_demo[reference], several)} "
                "(every demonstration must show the same grasps and releases)",
            )
        bounds = [0, *(e.index for e in events), len(demo.times) - 1]
        for k, (a, b) in enumerate(zip(bounds, bounds[1:], strict=False)):
            if b <= a:
                raise InputError(
                    demos.source,
                    f"demonstrations[{d}]",
                    f"{demo.name!r}: step {k + 1} ends where it starts (sample {a}, "
                    f"{demo.times[a]:.2f} s): its events are too close together",
                )
    return per_demo


def cut(demo: Demonstration, first: int, last: int) -> Demonstration:
    """Samples ``first..last`` (both included) of ``demo``, times kept."""
    window = slice(first, last + 1)
    return Demonstration(
        demo.name,
        demo.times[window].copy(),
        {name: track[window].copy() for name, track in demo.poses.items()},
        {name: opening[window].copy() for name, opening in demo.openings.items()},
    )


def segment(
    demos: DemonstrationSet,
    detection: EventDetection | None = None,
    events: list[list[Event]] | None = None,
) -> list[DemonstrationSet]:
    """The steps of a whole task: one demonstration set per step, in order.

    Each holds that step of every demonstration (same names, entities and frame);
    its ``action`` is ``"<action> step <k>"``.  A set without openings, or whose
    openings show no event, is one step.  ``events`` (from :func:`task_events`)
    spares detecting them again.

    Raises
    ------
    InputError
        As :func:`task_events`.
    """
    events = task_events(demos, detection) if events is None else events
    count = len(events[0]) + 1
    steps = []
    for k in range(count):
        parts = []
        for demo, mine in zip(demos.demonstrations, events, strict=True):
            bounds = [0, *(e.index for e in mine), len(demo.times) - 1]
            parts.append(cut(demo, bounds[k], bounds[k + 1]))
        action = f"{demos.action} step {k + 1}" if count > 1 else demos.action
        steps.append(replace(demos, action=action, demonstrations=parts))
    return steps
