"""Steps: demonstrations of a whole task cut at their grasps and releases.

The task's sequence of events (grasp or release, and by which end effector) is the
one the demonstrations show; step ``k`` of a demonstration runs from its event
``k - 1`` (its start for the first step) to its event ``k`` (the last sample for
the last step), both included, so that one step's end is the next one's start.
Each step is one point-to-point action of the paper: *reaching* when it starts
open, *carrying* when it starts with a grasp (the object it holds is detected by
:mod:`imitrec.method.held`, from its motion with the gripper).

Recordings as they come (:func:`task_events`):

* **ending early** -- a recording stopped when the task had succeeded shows the
  first events of the task only (it ends holding the object, or during the
  release).  Every demonstration's sequence must be the start of the task's (the
  longest); a demonstration *shows* the steps up to its last event, and the later
  steps are learnt from the demonstrations that show them (at least two each, or
  one where the method decides ties by contact: ``Task``'s ``steps_from_one``).  A
  change the recording ended in, too short to count on its own
  (:meth:`~.events.EventDetection.detect_ending`), is taken as the event where the
  task goes on with it;
* **a half-open start** -- a gripper reset between open and closed and then opened
  by the person shows a release first, with nothing held before it: that is the
  start's opening, not an event (a release with an object carried before it stays);
* **settling** -- objects that move at the start, before the gripper does, and then
  rest (:mod:`~.settling`): every step 1 starts once they rest.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, replace

import numpy as np

from ..errors import InputError
from ..scene import Demonstration, DemonstrationSet
from .events import Event, EventDetection, sequence_text
from .settling import settled_index


def demonstration_events(
    demo: Demonstration, detection: EventDetection | None = None
) -> list[Event]:
    """The grasps and releases of every end effector of ``demo``, in time order."""
    return _demonstration_events(demo, detection)[0]


def _demonstration_events(
    demo: Demonstration, detection: EventDetection | None = None
) -> tuple[list[Event], list[Event]]:
    """:func:`demonstration_events`, and the changes each end effector's recording
    ended in (:meth:`~.events.EventDetection.detect_ending`)."""
    detection = detection or EventDetection()
    events, endings = [], []
    for end_effector, opening in demo.openings.items():
        found, ending = detection.detect_ending(opening, demo.times, end_effector)
        events += found
        if ending is not None:
            endings.append(ending)
    return sorted(events, key=lambda e: (e.index, e.end_effector)), endings


Signature = tuple[tuple[str, str], ...]


def _signature(events: list[Event]) -> Signature:
    return tuple((e.kind, e.end_effector) for e in events)


def _held_before(demos: DemonstrationSet, d: int, event: Event) -> bool:
    """Whether ``event.end_effector`` carries an object in demonstration ``d`` before
    ``event`` (the held-object test on samples ``0..event.index``)."""
    from ..method.held import HeldDetection

    demo = demos.demonstrations[d]
    if event.end_effector not in demo.poses or event.index < 1:
        return False
    start = replace(demos, demonstrations=[cut(demo, 0, event.index)])
    return HeldDetection().held_in_each(start, event.end_effector)[0] is not None


def _without_opening_starts(demos: DemonstrationSet, events: list[Event], d: int) -> list[Event]:
    """``events`` less every end effector's first release before which it carried
    nothing: the start's opening (a reset between open and closed), not an event."""
    out, first = [], set()
    for event in events:
        leading = event.end_effector not in first
        first.add(event.end_effector)
        if leading and event.kind == "release" and not _held_before(demos, d, event):
            continue
        out.append(event)
    return out


def task_events(
    demos: DemonstrationSet, detection: EventDetection | None = None, fewest: int = 2
) -> list[list[Event]]:
    """The events of every demonstration; each shows the start of the task's sequence.

    The task's sequence is the longest; another demonstration may stop early
    (ending holding the object, or during the release), showing its first events
    only.  A change a demonstration ended in is counted where it continues the
    demonstration's sequence as the task's does; a first release of an end
    effector that carried nothing is the start's opening (see the module).

    ``fewest`` (1 or 2): the demonstrations each step needs to be shown by (1:
    :class:`~imitrec.task.Task`'s ``steps_from_one``, a step that only one of them
    shows is learnt from it alone; the command line warns of it,
    :func:`alone_warning`, since a recording with a grasp or release too many at its
    end looks the same).

    Returns
    -------
    list (one per demonstration) of list of Event

    Raises
    ------
    InputError
        If a demonstration's sequence is not the start of the task's (naming it
        and the sequence it shows), if a step would be shown by fewer than
        ``fewest`` demonstrations, or if two events of one demonstration fall on the
        same sample.
    """
    found = [_demonstration_events(d, detection) for d in demos.demonstrations]
    per_demo = [_without_opening_starts(demos, events, d) for d, (events, _) in enumerate(found)]
    signatures = [_signature(events) for events in per_demo]
    task = max(signatures, key=len)
    for d, (_, endings) in enumerate(found):
        mine = signatures[d]
        for ending in endings:
            longer = (*mine, (ending.kind, ending.end_effector))
            if len(longer) <= len(task) and task[: len(longer)] == longer:
                after = per_demo[d][-1].index if per_demo[d] else -1
                if ending.index > after:
                    per_demo[d] = [*per_demo[d], ending]
                    signatures[d] = mine = longer
    task = max(signatures, key=len)
    several = len({name for d in demos.demonstrations for name in d.openings}) > 1
    _check_sequences(demos, per_demo, signatures, task, several, fewest)
    for d, (demo, events) in enumerate(zip(demos.demonstrations, per_demo, strict=True)):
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


def _check_sequences(demos, per_demo, signatures, task, several, fewest: int = 2) -> None:
    """InputError unless every sequence starts the task's and each step is shown by
    ``fewest`` demonstrations or more (at least one)."""
    common, _ = Counter(signatures).most_common(1)[0]
    reference = signatures.index(common)
    count = len(task) + 1

    def shows(d: int) -> int:  # the steps demonstration d shows whole
        whole = signatures[d] == task and not (per_demo[d] and per_demo[d][-1].at_end)
        return count if whole else len(signatures[d])

    def fail(d: int, why: str):
        other = reference
        if signatures[other] == signatures[d]:
            other = next((i for i, s in enumerate(signatures) if s != signatures[d]), None)
        also = (
            ""
            if other is None
            else f"; {demos.demonstrations[other].name!r} shows "
            f"{sequence_text(per_demo[other], several)}"
        )
        raise InputError(
            demos.source,
            f"demonstrations[{d}]",
            f"{demos.demonstrations[d].name!r} shows {sequence_text(per_demo[d], several)}"
            f"{also} ({why})",
        )

    recorded = [
        any(np.isfinite(o).any() for o in demo.openings.values()) for demo in demos.demonstrations
    ]
    for d, mine in enumerate(signatures):
        if not recorded[d] and any(recorded):
            fail(d, "it records no opening: every demonstration of a whole task must")
        if task[: len(mine)] != mine:
            fail(
                d,
                "every demonstration must show the same grasps and releases, or stop early "
                "showing the first of them",
            )
    if len(signatures) < 2:
        return
    for k in range(1, count + 1):
        showing = [d for d in range(len(signatures)) if shows(d) >= k]
        if not showing:
            fail(
                signatures.index(task),
                f"no demonstration shows step {k} whole: each ends during the event before it",
            )
        if len(showing) == 1 and fewest > 1:
            fail(
                showing[0],
                f"its step {k} would be learnt from it alone: a step needs two "
                "demonstrations that show it",
            )


@dataclass(frozen=True)
class Shown:
    """Which steps of the task one demonstration shows.

    Attributes
    ----------
    steps : int
        The steps it shows whole: those up to its last event, and the task's last
        step too if it shows every event.
    start : int
        The sample step 1 starts at (after the objects settled, :mod:`~.settling`).
    settled : tuple of str
        The objects that settled before it.
    """

    steps: int
    start: int
    settled: tuple[str, ...] = ()


def shown_steps(demos: DemonstrationSet, events: list[list[Event]]) -> list[Shown]:
    """Per demonstration, the steps it shows and where its step 1 starts."""
    count = max(len(e) for e in events) + 1
    out = []
    for demo, mine in zip(demos.demonstrations, events, strict=True):
        whole = len(mine) + 1 == count and not (mine and mine[-1].at_end)
        steps = count if whole else len(mine)
        first = mine[0].index if mine else len(demo.times) - 1
        start, settled = settled_index(demo, demos.entities, first)
        out.append(Shown(steps, start, settled))
    return out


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

    Each holds that step of every demonstration that shows it (:func:`shown_steps`:
    a demonstration that stops early is left out of the steps it does not show
    whole), with the same names, entities and frame; its ``action`` is
    ``"<action> step <k>"``.  Step 1 starts once the objects that settle at the
    start rest (:mod:`~.settling`).  A set without openings, or whose openings show
    no event, is one step, whole.  ``events`` (from :func:`task_events`) spares
    detecting them again.

    Raises
    ------
    InputError
        As :func:`task_events`.
    """
    events = task_events(demos, detection) if events is None else events
    count = max(len(e) for e in events) + 1
    if count == 1:
        return [demos]
    shown = shown_steps(demos, events)
    steps = []
    for k in range(count):
        parts = []
        for demo, mine, seen in zip(demos.demonstrations, events, shown, strict=True):
            if k >= seen.steps:
                continue
            bounds = [seen.start, *(e.index for e in mine), len(demo.times) - 1]
            parts.append(cut(demo, bounds[k], bounds[k + 1]))
        steps.append(replace(demos, action=f"{demos.action} step {k + 1}", demonstrations=parts))
    return steps


def recording_sentences(demos: DemonstrationSet, shown: list[Shown], count: int) -> list[str]:
    """What ``--explain`` says of recordings as they come: the steps a demonstration
    that stops early does not show (and who they are learnt from), and the objects
    that settled at a demonstration's start.

    ``shown`` from :func:`shown_steps`; ``count`` the task's steps.
    """
    names = [d.name for d in demos.demonstrations]
    out = []
    for k in range(1, count + 1):
        missing = [names[d] for d, seen in enumerate(shown) if seen.steps < k]
        if not missing:
            continue
        learnt = len(names) - len(missing)
        stop = f"{_listed(missing)} stop{'s' if len(missing) == 1 else ''} before its end"
        if learnt == 1:  # this step and every later one: one sentence
            (alone,) = (n for n in names if n not in missing)
            steps = f"Step {k} is" if k == count else f"Steps {k}-{count} are"
            stop = stop.replace("before its end", f"before step {k}'s end")
            out.append(
                f"{steps} learnt from {alone!r} alone, the one of {len(names)} "
                f"demonstrations that shows {'it' if k == count else 'them'} ({stop}): one "
                "demonstration cannot tell the relations apart, so the frame is that of "
                "the object the moved entity ends at or on (ties decided by contact)."
            )
            break
        out.append(
            f"Step {k} is learnt from the {learnt} of {len(names)} demonstrations that show "
            f"it: {stop}."
        )
    for d, seen in enumerate(shown):
        if seen.settled:
            time = demos.demonstrations[d].times[seen.start] - demos.demonstrations[d].times[0]
            one = len(seen.settled) == 1
            out.append(
                f"In {names[d]!r}, {_listed(seen.settled)} settle{'s' if one else ''} "
                "before the gripper moves: its first step starts once "
                f"{'it rests' if one else 'they rest'}, at {time:.2f} s."
            )
    return out


def alone_warning(parts: list[DemonstrationSet]) -> str:
    """The warning for a task whose later steps only one demonstration shows (``parts``:
    the task's steps, :func:`segment`), or ``""``: they are learnt from it alone, and a
    recording with a grasp or release too many at its end would look the same."""
    alone = [k + 1 for k, part in enumerate(parts) if len(part.demonstrations) == 1]
    if not alone or len(parts[0].demonstrations) == 1:
        return ""
    (name,) = {parts[k - 1].demonstrations[0].name for k in alone}
    steps = f"step {alone[0]}" if len(alone) == 1 else f"steps {alone[0]}-{alone[-1]}"
    one = len(alone) == 1
    return (
        f"{parts[0].source}: {steps} of the task {'is' if one else 'are'} learnt from "
        f"{name!r} alone (the other demonstrations stop before {'it' if one else 'them'}): "
        "one recording cannot tell the relations apart, so the frame is decided by contact"
    )


def _listed(names) -> str:
    quoted = [repr(n) for n in names]
    if len(quoted) <= 2:
        return " and ".join(quoted)
    return ", ".join(quoted[:-1]) + " and " + quoted[-1]


def settled_start(demos: DemonstrationSet, d: int) -> tuple[int, tuple[str, ...]]:
    """Where demonstration ``d`` starts once its objects settled (:mod:`~.settling`),
    and which objects settled: ``(0, ())`` for a demonstration without openings."""
    demo = demos.demonstrations[d]
    if not demo.openings:
        return 0, ()
    events = _without_opening_starts(demos, demonstration_events(demo), d)
    first = events[0].index if events else len(demo.times) - 1
    return settled_index(demo, demos.entities, first)
