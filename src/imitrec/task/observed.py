"""Whether an observed scene agrees with the step a plan starts from (``--step K``).

A robot closing the loop observes the scene again after step ``K - 1`` and plans
from step ``K``.  If step ``K - 1`` failed -- the grasp missed, the object slipped --
the scene is not one step ``K`` can start from, and planning it anyway would send
the empty gripper to place an object it does not hold.  Two checks, each on what
the scene gives (a scene without openings is not checked for them):

* **the fingers**: during step ``K`` every end effector is *closed* (after a grasp)
  or *open* (before the first grasp, after a release).  The scene's opening must be
  nearer the demonstrations' opening during step ``K`` (the mean over the
  demonstrations of the step's median) than the one of the nearest step in the
  other state;
* **the held object**: a carrying step's object must be where the demonstrations
  hold it at that step -- within the largest spread of their mean grasp positions
  in the gripper frame, plus twice the held-object tolerance
  (:class:`~imitrec.method.grasps.DemonstratedGrasp`, the single motions' check).

A scene that fails either is refused with one line naming the step and what
disagrees (exit status 2 on the command line).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..method.grasps import DemonstratedGrasp, demonstrated_grasps
from ..method.held import HeldDetection
from ..poses import pose_is_missing, relative_pose
from ..scene import DemonstrationSet, Scene
from .events import clean_opening


@dataclass(frozen=True)
class Fingers:
    """What the fingers of one end effector do during one step.

    Attributes
    ----------
    end_effector : str
    closed : bool
        True after a grasp (until the release), False otherwise.
    level : float
        The demonstrations' opening during the step.
    other : float or None
        The opening of the nearest step in the other state (None if no step is).
    starts : tuple of float
        For the first step, the openings the demonstrations start at (a gripper
        reset between open and closed, opened by the person): a scene at one of
        them is a start too.  Empty for later steps.
    """

    end_effector: str
    closed: bool
    level: float
    other: float | None
    starts: tuple[float, ...] = ()

    def agrees(self, opening: float) -> bool:
        """Whether an observed ``opening`` is this step's state (or one of the
        demonstrations' starts) rather than the other."""
        if self.other is None:
            return True
        nearest = min(abs(opening - level) for level in (self.level, *self.starts))
        return nearest <= abs(opening - self.other)


@dataclass(frozen=True)
class StepStart:
    """What the scene a step starts from must show.

    Attributes
    ----------
    fingers : list of Fingers
    grasps : list of DemonstratedGrasp
        The held object of a carrying step, where the demonstrations hold it.
    """

    fingers: list[Fingers]
    grasps: list[DemonstratedGrasp]


def step_starts(
    events: list[tuple[str, str]],
    openings: list[dict[str, float]],
    parts: list[DemonstrationSet],
    held: list[dict[str, str | None]],
    starts: dict[str, tuple[float, ...]] | None = None,
    detection: HeldDetection | None = None,
) -> list[StepStart]:
    """What the scene of each step's start must show (see the module docstring).

    Parameters
    ----------
    events : list of (kind, end effector)
        The task's events; step ``k`` ends at event ``k``.
    openings : list of dict
        Per step, end effector -> its opening during the step.
    parts : list of DemonstrationSet
        Every step of every demonstration.
    held : list of dict
        Per step, end effector -> its held object or None.
    starts : dict of str to tuple of float, optional
        End effector -> the openings the demonstrations start at
        (:func:`start_openings`), accepted at the first step's start.
    """
    detection = detection or HeldDetection()
    names = sorted({name for step in openings for name in step})
    closed = {name: [False] * len(parts) for name in names}
    for name in names:
        mine = [kind for kind, end_effector in events if end_effector == name]
        state = bool(mine) and mine[0] == "release"  # before its first event
        k = 0
        for kind, end_effector in events:
            closed[name][k] = state
            if end_effector == name:
                state = kind == "grasp"
            k += 1
        closed[name][k] = state
    out = []
    for k, part in enumerate(parts):
        fingers = []
        for name in names:
            if name not in openings[k]:
                continue
            others = [
                j
                for j in range(len(parts))
                if closed[name][j] != closed[name][k] and name in openings[j]
            ]
            nearest = min(others, key=lambda j: (abs(j - k), j), default=None)
            other = None if nearest is None else openings[nearest][name]
            begins = tuple((starts or {}).get(name, ())) if k == 0 else ()
            fingers.append(Fingers(name, closed[name][k], openings[k][name], other, begins))
        carried = {g: h for g, h in held[k].items() if h is not None and h in part.entities}
        out.append(StepStart(fingers, demonstrated_grasps(part, carried, detection)))
    return out


def start_openings(demos: DemonstrationSet, shown: list) -> dict[str, tuple[float, ...]]:
    """End effector -> the openings the demonstrations start at: each one's first
    sample, and the sample its first step starts at once the objects settled
    (``shown``, :func:`~imitrec.task.steps.shown_steps`; empty: the first sample only),
    gaps and spikes cleaned as for the events (:func:`~imitrec.task.events.clean_opening`).
    """
    out: dict[str, list[float]] = {}
    for d, demo in enumerate(demos.demonstrations):
        first = shown[d].start if d < len(shown) else 0
        for name, opening in demo.openings.items():
            cleaned = clean_opening(opening)
            if cleaned is not None:
                out.setdefault(name, []).extend([float(cleaned[0]), float(cleaned[first])])
    return {name: tuple(sorted(set(values))) for name, values in out.items()}


def check_start(start: StepStart, scene: Scene, number: int, held: dict[str, str | None]) -> None:
    """Raise :class:`~imitrec.errors.InputError` if ``scene`` cannot start step ``number``.

    ``held``: the step's end effector -> held object (for the message).
    """
    for fingers in start.fingers:
        opening = scene.openings.get(fingers.end_effector)
        if opening is None or not np.isfinite(opening) or fingers.agrees(opening):
            continue
        carries = held.get(fingers.end_effector)
        doing = f"carries {carries!r}" if carries else ("holds" if fingers.closed else "reaches")
        state, other = ("closed", "open") if fingers.closed else ("open", "closed")
        raise InputError(
            scene.source,
            ".".join(p for p in (scene.where, "opening", fingers.end_effector) if p),
            f"step {number} {doing} with {fingers.end_effector!r} {state}, but the scene "
            f"shows it {other} ({opening:.3g}; the demonstrations: {fingers.level:.3g} "
            f"{state}, {fingers.other:.3g} {other}): "
            + (f"did step {number - 1} fail?" if number > 1 else "is it the task's start?"),
        )
    for grasp in start.grasps:
        gripper, obj = scene.poses.get(grasp.gripper), scene.poses.get(grasp.held)
        if gripper is None or obj is None or pose_is_missing(gripper) or pose_is_missing(obj):
            continue
        off = float(np.linalg.norm(relative_pose(obj, gripper)[:3] - grasp.mean))
        allowed = grasp.radius + grasp.tolerance
        if off <= allowed:
            continue
        distance = float(np.linalg.norm(obj[:3] - gripper[:3]))
        raise InputError(
            scene.source,
            ".".join(p for p in (scene.where, "poses", grasp.held) if p),
            f"step {number} carries {grasp.held!r}, but it lies {distance:.3g} from "
            f"{grasp.gripper!r}, {off:.3g} from where the demonstrations hold it at that "
            f"step (allowed {allowed:.2g}): did the grasp fail?",
        )
