"""Leave-one-out on a whole task: the plan from the others against the held-out recording.

For every demonstration ``k`` of a whole task (demonstrations with openings and
events, :mod:`imitrec.task`), :class:`~imitrec.task.Task` is fitted on the others
and plans from ``k``'s own start (its first sample, once the objects settled:
:mod:`imitrec.task.settling`).  Each step the held-out demonstration shows is then
compared with what the person did in it:

* **goal error** -- the distance from the step's planned gripper goal to the
  gripper at the step's end in ``k`` (at the grasp for a step that ends with one:
  where the person grasped); for a carrying step also the carried object's, from
  its planned goal to where the person put it;
* **the step's object** -- for a step that ends with a grasp, the object the
  planned goal closes on (the object of the step's scene nearest the planned
  gripper goal, if within the gripper's widest opening in the held-out
  demonstration; else nothing) against the object the person then carried (the held-object test
  of :mod:`imitrec.method.held` on ``k``'s next step alone); for a carrying step,
  the object the plan carries against the one the person carried.

Where the held-out person takes the objects in another order than the plan (the
plan follows the others' most common order, :mod:`imitrec.task.roles`), each of the
plan's carrying steps, with the reach that grasps for it, is compared with the
person's step that carries the same object (``person_step``): the grasp of the
square nut with the person's grasp of the square nut, whenever they took it.

The whole task's line gives the last step's goal error and whether every step's
object was right.  Steps that ``k`` does not show (it stopped early) are not
compared.  Nothing is simulated: the check a user can run on real recordings.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..errors import InputError
from ..method.held import HeldDetection
from ..scene import DemonstrationSet, Scene, start_scene
from ..task import Task
from ..task.carried import carrying_detection
from ..task.steps import cut, settled_start, shown_steps, task_events
from .trials import subset


@dataclass
class StepCheck:
    """One step of the held-out demonstration against the plan.

    Attributes
    ----------
    step : int
        1-based.
    error : float
        Planned gripper goal to the person's gripper at the step's end (the file's
        length unit); inf if the step could not be planned.
    held_error : float or None
        For a carrying step, the carried object's planned goal to where the person
        put it (None for another step, or a plan whose goal omits the object).
    obj, expected : str or None
        The step's object in the plan and in the recording (None for a step without
        one: a reach that does not end with a grasp, a withdrawal).
    template : str
    person_step : int or None
        The held-out demonstration's step it is compared with, where the person took
        the objects in another order (None: the same step).
    """

    step: int
    error: float
    held_error: float | None
    obj: str | None
    expected: str | None
    template: str
    person_step: int | None = None

    @property
    def object_right(self) -> bool:
        return self.obj == self.expected

    def to_dict(self) -> dict[str, Any]:
        return {
            "step": self.step,
            "error": self.error,
            "held_error": self.held_error,
            "object": self.obj,
            "expected_object": self.expected,
            "object_right": self.object_right,
            "template": self.template,
            "person_step": self.person_step or self.step,
        }


@dataclass
class TaskTrial:
    """One held-out demonstration: its steps against the plan (or why none was made)."""

    demonstration: str
    steps: list[StepCheck] = field(default_factory=list)
    problem: str | None = None

    @property
    def error(self) -> float:
        """The whole task's: the last shown step's goal error (inf without a plan)."""
        return self.steps[-1].error if self.steps else float("inf")

    @property
    def objects_right(self) -> bool:
        return bool(self.steps) and all(s.object_right for s in self.steps)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "demonstration": self.demonstration,
            "steps": [s.to_dict() for s in self.steps],
            "error": self.error,
            "objects_right": self.objects_right,
        }
        if self.problem is not None:
            out["problem"] = self.problem
        return out


@dataclass
class TaskLeaveOneOut:
    """Every held-out demonstration of one method, step by step."""

    method: str
    trials: list[TaskTrial]
    steps: list[dict[str, Any]]

    @property
    def demonstrations(self) -> list[str]:
        return [t.demonstration for t in self.trials]

    @property
    def errors(self) -> list[float]:
        return [t.error for t in self.trials]

    def step_errors(self, step: int) -> list[float]:
        return [s.error for t in self.trials for s in t.steps if s.step == step]

    def within(self, tolerance: float) -> int:
        """Steps within ``tolerance`` with the right object, over every trial."""
        return sum(s.error <= tolerance and s.object_right for t in self.trials for s in t.steps)

    @property
    def checked(self) -> int:
        return sum(len(t.steps) for t in self.trials)

    def to_dict(self) -> dict[str, Any]:
        medians = []
        for info in self.steps:
            errors = self.step_errors(info["step"])
            medians.append(float(np.median(errors)) if errors else None)
        return {
            "method": self.method,
            "trials": [t.to_dict() for t in self.trials],
            "median_error": float(np.median(self.errors)),
            "step_median_errors": medians,
            "objects_right": sum(s.object_right for t in self.trials for s in t.steps),
            "steps_checked": self.checked,
        }


def is_whole_task(demos: DemonstrationSet) -> bool:
    """Whether ``demos`` are a whole task: openings with at least one grasp or release."""
    if not demos.has_openings:
        return False
    try:
        events = task_events(demos)
    except InputError:
        return True  # a whole task whose events the fit will name
    return any(events)


def task_leave_one_out(
    demos: DemonstrationSet, method: str, params: dict | None = None
) -> TaskLeaveOneOut:
    """Fit a :class:`~imitrec.task.Task` on all but one, plan from its start, compare.

    Raises
    ------
    InputError
        With fewer than 3 demonstrations, or events the task refuses.
    """
    if len(demos.demonstrations) < 3:
        raise InputError(demos.source, "demonstrations", "leave-one-out needs 3 demonstrations")
    events = task_events(demos, fewest=1)  # each method's task refuses what it cannot learn
    shown = shown_steps(demos, events)
    longest = max(events, key=len)
    steps = [
        {"step": k + 1, "kind": _kind(longest, k), "grip": e.grip if k < len(longest) else None}
        for k, e in enumerate([*longest, None])
    ]
    trials = []
    for k, demo in enumerate(demos.demonstrations):
        rest = subset(demos, [i for i in range(len(demos.demonstrations)) if i != k])
        try:
            task = Task(method, **(params or {})).fit(rest)
            plan = task.reproduce(_start(demos, k))
        except InputError as error:
            trials.append(TaskTrial(demo.name, problem=error.what))
            continue
        truth = _truth(demos, k, events[k], shown[k].steps)
        reach = max(
            (float(np.nanmax(o)) for o in demo.openings.values() if np.isfinite(o).any()),
            default=0.0,
        )
        checks = []
        matched = by_object(plan.steps, truth)
        for step in plan.steps[: shown[k].steps]:
            person = matched[step.number - 1]
            if person is None:  # a withdrawal from another object than the person's
                continue
            check = _check(step, truth[person], reach)
            if person != step.number - 1:
                check = replace(check, person_step=person + 1)
            checks.append(check)
        trials.append(TaskTrial(demo.name, checks))
    return TaskLeaveOneOut(method, trials, steps)


def by_object(steps: list, truth: list[_Truth]) -> list[int | None]:
    """Per planned step (0-based), the held-out demonstration's step (0-based) it is
    compared with: itself, unless the person carried the plan's objects in another
    order -- then each planned carrying step goes with the person's step that carries
    the same object, a planned reach that ends with the grasp for it with the
    person's step before that one, and a step after a carry (a withdrawal) with the
    person's step after theirs if that one grasps nothing either; else it is not
    compared (None).  Only where every object the plan carries is carried once in the
    steps the person shows."""
    same: list[int | None] = list(range(len(steps)))
    planned = [(i, s.held) for i, s in enumerate(steps) if s.held is not None]
    shown = {t.held: j for j, t in enumerate(truth) if t.held is not None}
    if any(i >= len(truth) for i, _ in planned) or len(shown) != len(planned):
        return same
    if all(truth[i].held == obj for i, obj in planned) or {o for _, o in planned} != set(shown):
        return same
    out: list[int | None] = [None] * len(steps)
    for i, obj in planned:
        out[i] = shown[obj]
        if i > 0 and steps[i - 1].grip == "close" and shown[obj] > 0:
            out[i - 1] = shown[obj] - 1
    for i in range(1, len(steps)):
        after = out[i - 1]
        if out[i] is None and steps[i - 1].held is not None and after is not None:
            follows = after + 1 < len(truth) and truth[after + 1].grasped is None
            out[i] = after + 1 if follows else None
    return out


def _kind(events, k: int) -> str:
    """``"carry"`` for a step that starts with a grasp, else ``"reach"``."""
    return "carry" if k > 0 and events[k - 1].kind == "grasp" else "reach"


def _start(demos: DemonstrationSet, k: int) -> Scene:
    sample, _ = settled_start(demos, k)
    name = demos.demonstrations[k].name
    scene = start_scene(demos, name, sample)
    return Scene(scene.frame, scene.poses, {}, demos.source, f"demonstrations[{k}]", scene.openings)


@dataclass
class _Truth:
    gripper: np.ndarray  # (7,) at the step's end
    held: str | None  # carried during the step
    held_pose: np.ndarray | None  # (7,) where it was put
    grasped: str | None  # closed on at the step's end


def _truth(demos: DemonstrationSet, k: int, events, count: int) -> list[_Truth]:
    """What demonstration ``k`` shows in each of its first ``count`` steps."""
    demo = demos.demonstrations[k]
    start, _ = settled_start(demos, k)
    bounds = [start, *(e.index for e in events), len(demo.times) - 1]
    grippers = [e.end_effector for e in events] or list(demo.openings)
    gripper = grippers[0]
    detection = HeldDetection()
    held = []
    for j in range(len(bounds) - 1):
        part = DemonstrationSet(
            demos.action, demos.frame, demos.entities, [cut(demo, bounds[j], bounds[j + 1])]
        )
        carried = j > 0 and events[j - 1].kind == "grasp"
        if carried:
            found = detection.held_in_each(part, gripper)[0]
            short = carrying_detection(part, gripper, detection) if found is None else None
            held.append(found if short is None else short.held_in_each(part, gripper)[0])
        else:
            held.append(None)
    out = []
    for j in range(count):
        end = bounds[j + 1]
        grasps = j < len(events) and events[j].kind == "grasp"
        obj = held[j]
        out.append(
            _Truth(
                demo.poses[gripper][end],
                obj,
                demo.poses[obj][end] if obj is not None else None,
                held[j + 1] if grasps and j + 1 < len(held) else None,
            )
        )
    return out


def _check(step, truth: _Truth, reach: float) -> StepCheck:
    decision = step.decision
    gripper = decision.binding.get("gripper") or next(iter(decision.goal))
    goal = np.asarray(decision.goal[gripper])
    error = float(np.linalg.norm(goal[:3] - truth.gripper[:3]))
    held_error = None
    if step.held is not None and truth.held_pose is not None and step.held in decision.goal:
        placed = np.asarray(decision.goal[step.held])
        held_error = float(np.linalg.norm(placed[:3] - truth.held_pose[:3]))
    if step.grip == "close":
        obj, expected = _closed_on(step.scene, goal, gripper, reach), truth.grasped
    elif step.held is not None or truth.held is not None:
        obj, expected = step.held, truth.held
    else:
        obj = expected = None
    return StepCheck(step.number, error, held_error, obj, expected, decision.template)


def _closed_on(scene: Scene, goal: np.ndarray, gripper: str, reach: float) -> str | None:
    """The object of ``scene`` nearest the planned gripper ``goal`` (not the gripper),
    if within ``reach``; None otherwise."""
    best, distance = None, reach
    for name, pose in scene.poses.items():
        if name == gripper or name == scene.frame or not np.isfinite(pose[:3]).all():
            continue
        d = float(np.linalg.norm(np.asarray(pose[:3]) - goal[:3]))
        if d <= distance:
            best, distance = name, d
    return best
