"""Grasps and releases: where an end effector's opening closes and opens.

A demonstration of a whole task records the distance between the fingers
(:attr:`~imitrec.scene.Demonstration.openings`).  The rule that finds the events
is applied to each demonstration on its own levels, so that it needs no unit and
no gripper model:

1. **Clean.** Samples without an opening are filled by linear interpolation (held
   at the ends); a running median over ``median_window`` samples removes isolated
   spikes of marker or joint noise.
2. **Change needed.** A grasp or a release must change the opening by at least

   .. math:: \\Delta = \\max(r \\,(o_{98} - o_{2}),\\; k\\,\\sigma,\\; f\\, o_{\\max})

   where :math:`o_{2}, o_{98}` are the demonstration's 2nd and 98th percentiles
   (its own closed and open levels), :math:`\\sigma` the noise of the opening (a
   robust scale of its sample-to-sample differences), and :math:`o_{\\max}` its
   widest opening; ``r = reversal``, ``k = noise_multiple``, ``f = min_change``.
3. **Hysteresis.** The gripper counts as *closed* once the opening has fallen by
   :math:`\\Delta` below its highest value since it last opened, and as *open*
   again once it has risen by :math:`\\Delta` above its lowest value since it
   closed.  Because the comparison is with the running extreme, not with fixed
   levels, a slow close still counts, and a grasp on a wide object (the fingers
   stop early) counts as well as one on a thin object in the same demonstration.
4. **Dwell.** A state that lasts less than ``min_dwell`` seconds (a brief
   re-grip, a twitch of the fingers at the start or the end) is merged into its
   neighbours; the shortest goes first, until every state lasts long enough.
5. **Instant.** Each remaining change is placed where the opening crosses the
   middle between the two states' levels (their medians): a grasp at the first
   sample at or below it, a release at the last sample at or below it, so that
   the samples between a grasp and its release are those in which the object is
   held (a carrying step).

The defaults suit a parallel gripper sampled at 5 Hz or more; they are documented
in ``docs/whole-tasks.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
from scipy.ndimage import median_filter

EventKind = Literal["grasp", "release"]


@dataclass(frozen=True)
class Event:
    """A grasp (the opening closes) or a release (it opens) of one end effector.

    Attributes
    ----------
    kind : {"grasp", "release"}
    end_effector : str
    index : int
        The sample of the event (the first closed sample of a grasp, the last
        closed sample of a release).
    time : float
        Its time, seconds.
    at_end : bool
        True for a change the recording ended in
        (:meth:`EventDetection.detect_ending`): the step after it is not shown.
    """

    kind: EventKind
    end_effector: str
    index: int
    time: float
    at_end: bool = False

    @property
    def grip(self) -> str:
        """What the gripper does: ``"close"`` at a grasp, ``"open"`` at a release."""
        return "close" if self.kind == "grasp" else "open"


@dataclass(frozen=True)
class EventDetection:
    """The parameters of the rule that finds grasps and releases (see the module).

    Parameters
    ----------
    reversal : float
        Least change of the opening, as a fraction of the demonstration's range
        (98th minus 2nd percentile of its openings).
    noise_multiple : float
        Least change, in multiples of the opening's noise (a robust standard
        deviation of one sample).
    min_change : float
        Least change, as a fraction of the demonstration's widest opening (a
        gripper that barely moves has no events).
    min_dwell : float
        Seconds a state (open or closed) must last to count.
    median_window : int
        Samples of the running median that removes spikes (1: none).
    """

    reversal: float = 0.2
    noise_multiple: float = 5.0
    min_change: float = 0.1
    min_dwell: float = 0.5
    median_window: int = 3

    def threshold(self, opening: np.ndarray) -> float:
        """The least change :math:`\\Delta` of a cleaned opening ``(T,)`` (step 2)."""
        low, high = np.percentile(opening, [2.0, 98.0])
        steps = np.diff(opening)
        if len(steps):
            sigma = 1.4826 * np.median(np.abs(steps - np.median(steps))) / np.sqrt(2.0)
        else:
            sigma = 0.0
        return float(
            max(
                self.reversal * (high - low),
                self.noise_multiple * sigma,
                self.min_change * float(opening.max()),
                np.finfo(float).tiny,
            )
        )

    def states(self, opening: np.ndarray, times: np.ndarray) -> list[tuple[int, int, bool]]:
        """The open and closed states of a cleaned opening ``(T,)`` at ``times`` ``(T,)``.

        Returns
        -------
        list of (first, stop, closed)
            Consecutive states: samples ``first:stop``, and whether the gripper is
            closed in them (steps 3-4 of the rule).
        """
        return self._states(opening, times)[0]

    def _states(
        self, opening: np.ndarray, times: np.ndarray
    ) -> tuple[list[tuple[int, int, bool]], int | None]:
        """:meth:`states`, and the first sample of a change the recording ended in: the
        last stretch of the hysteresis (step 3), in the other state than the last state
        kept, dropped by the dwell (step 4) because the recording ended before it
        lasted ``min_dwell`` (None if there is none)."""
        delta = self.threshold(opening)
        switches, closed = _hysteresis(opening, delta)
        bounds = [0, *switches, len(opening)]
        states = [
            [bounds[i], bounds[i + 1], closed[i]] for i in range(len(bounds) - 1)
        ]  # each later state is the opposite of the one before

        def duration(state) -> float:
            first, stop, _ = state
            end = times[stop] if stop < len(times) else times[-1]
            return float(end - times[first])

        while len(states) > 1:
            lengths = [duration(s) for s in states]
            shortest = int(np.argmin(lengths))
            if lengths[shortest] >= self.min_dwell:
                break
            first, stop, _ = states[shortest]
            if shortest == 0:
                states[1][0] = first
                del states[0]
            elif shortest == len(states) - 1:
                states[-2][1] = stop
                del states[-1]
            else:  # its neighbours are in the same state: one state now
                states[shortest - 1][1] = states[shortest + 1][1]
                del states[shortest : shortest + 2]
        last_raw = len(switches)
        ending = None
        if closed[last_raw] != states[-1][2] and switches and switches[-1] > states[-1][0]:
            ending = int(switches[-1])
        return [(int(a), int(b), bool(c)) for a, b, c in states], ending

    def detect(self, opening: np.ndarray, times: np.ndarray, end_effector: str) -> list[Event]:
        """The grasps and releases in one demonstration's opening ``(T,)``, in order.

        ``opening`` may hold NaN where it was not given; with fewer than two given
        samples there is no event.
        """
        return self.detect_ending(opening, times, end_effector)[0]

    def detect_ending(
        self, opening: np.ndarray, times: np.ndarray, end_effector: str
    ) -> tuple[list[Event], Event | None]:
        """:meth:`detect`, and the change the recording ended in, if any.

        A recording that stops during a release (or a grasp) ends in a state that
        lasts less than ``min_dwell``: the dwell (step 4) merges it as a twitch.
        That change is returned apart (``None`` if there is none), placed as the
        others are, for the task layer to take when the demonstrations that go on
        show it (:func:`~imitrec.task.steps.task_events`).
        """
        cleaned = clean_opening(opening, self.median_window)
        if cleaned is None:
            return [], None
        states, ending = self._states(cleaned, times)
        events = self._events(cleaned, times, states, end_effector)
        last_event = None
        if ending is not None and ending - states[-1][0] >= 1:
            first = states[-1][0]
            tail = [(first, ending, states[-1][2]), (ending, len(cleaned), not states[-1][2])]
            found = self._events(cleaned, times, tail, end_effector)
            if found and found[0].index > (events[-1].index if events else -1):
                last_event = replace(found[0], at_end=True)
        return events, last_event

    def _events(
        self,
        cleaned: np.ndarray,
        times: np.ndarray,
        states: list[tuple[int, int, bool]],
        end_effector: str,
    ) -> list[Event]:
        """The event between every two consecutive ``states`` (step 5)."""
        events = []
        last = len(cleaned) - 1
        for before, after in zip(states, states[1:], strict=False):
            middle = 0.5 * (
                float(np.median(cleaned[before[0] : before[1]]))
                + float(np.median(cleaned[after[0] : after[1]]))
            )
            if not before[2]:  # a grasp: the first sample at or below the middle
                index = _settled_below(cleaned, before[0], after[0], after[1], middle)
                kind: EventKind = "grasp"
            else:  # a release: the last sample at or below the middle (a grasp backwards)
                flipped = _settled_below(
                    cleaned[::-1],
                    last + 1 - after[1],
                    last + 1 - after[0],
                    last + 1 - before[0],
                    middle,
                )
                index = last - flipped
                kind = "release"
            events.append(Event(kind, end_effector, index, float(times[index])))
        return events


def _settled_below(x: np.ndarray, first: int, switch: int, stop: int, middle: float) -> int:
    """The sample at which ``x`` falls to ``middle`` for good around the change at ``switch``.

    The first sample after the last one above ``middle`` in ``first..switch``; if
    ``x`` is still above it at ``switch``, the first sample at or below it after,
    before ``stop``.
    """
    above = np.flatnonzero(x[first : switch + 1] > middle)
    index = first + int(above[-1]) + 1 if len(above) else first
    while index < stop - 1 and x[index] > middle:
        index += 1
    return min(index, stop - 1)


def clean_opening(opening: np.ndarray, window: int = 3) -> np.ndarray | None:
    """``opening`` ``(T,)`` with gaps interpolated and spikes removed (step 1).

    None if fewer than two samples give an opening.
    """
    opening = np.asarray(opening, dtype=float)
    given = np.isfinite(opening)
    if given.sum() < 2:
        return None
    samples = np.arange(len(opening))
    filled = np.interp(samples, samples[given], opening[given])
    if window > 1 and len(filled) >= window:
        filled = median_filter(filled, size=window, mode="nearest")
    return filled


def _hysteresis(opening: np.ndarray, delta: float) -> tuple[list[int], list[bool]]:
    """Where the state changes (step 3), and the state of each stretch between changes.

    Returns the sample indices at which a new state begins ``(n,)`` and the closed
    flags of the ``n + 1`` stretches.  The first state is whatever the first
    change leaves (closed before a rise, open before a fall); without a change,
    the gripper is taken as open.
    """
    switches: list[int] = []
    state: bool | None = None  # True: closed
    high = low = opening[0]
    first_state = False
    for i, x in enumerate(opening.tolist()):
        if state is None:
            high, low = max(high, x), min(low, x)
            if high - x >= delta:
                state, first_state, low = True, False, x
                switches.append(i)
            elif x - low >= delta:
                state, first_state, high = False, True, x
                switches.append(i)
        elif state:
            low = min(low, x)
            if x - low >= delta:
                state, high = False, x
                switches.append(i)
        else:
            high = max(high, x)
            if high - x >= delta:
                state, low = True, x
                switches.append(i)
    closed = [first_state]
    for _ in switches:
        closed.append(not closed[-1])
    return switches, closed


def sequence_text(events: list[Event], several: bool = False) -> str:
    """``"grasp at 1.20 s, release at 3.40 s"`` (``"no grasp or release"`` if empty).

    With ``several`` end effectors, each event names its own.
    """
    if not events:
        return "no grasp or release"
    return ", ".join(
        f"{e.kind}{f' ({e.end_effector})' if several else ''} at {e.time:.2f} s" for e in events
    )
