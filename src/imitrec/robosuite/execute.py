"""A plan executed in robosuite through OSC_POSE, step by step, judged by robosuite.

For each step of the task, the robot looks at the scene as it is now
(:meth:`.simulation.View.scene`: poses in the base frame and the opening) and asks
the fitted :class:`~imitrec.task.Task` for the plan from that step
(``task.reproduce(scene, step=k)``, the loop closed as the whole-task docs
describe); then, at robosuite's 20 control steps a second:

1. **follow** the step's gripper trajectory, commanding at each control step the
   trajectory's pose at that time (OSC_POSE delta actions, :func:`.simulation.servo_action`),
   the fingers open while reaching and closed while carrying;
2. **converge** on the step's goal, planned again from the scene as it is then (objects
   robosuite's reset leaves above the table have settled), within :data:`REACHED` metres
   and radians, at most :data:`CONVERGE_STEPS` steps;
3. the **grip** command at the step's end, close or open, held until the fingers stop
   (:meth:`Executor.grip`: on the object, or fully open; the Panda's fingers take about
   15 steps to open from a grasp, and a step that starts with them half open is refused).

A step that ends with a grasp is checked by robosuite's own grasp test
(``env._check_grasp``) on the object the next step carries; a step the plan refuses
(the scene cannot start it) fails there.  After the last step the fingers open if the
demonstrations end opening them (:func:`ends_open`), the command is held for
:data:`HOLD_STEPS` steps and the episode is judged by ``env._check_success()``.

An episode ends early, a success, once ``env._check_success()`` has held for
:data:`HOLD_STEPS` consecutive control steps, wherever the plan is then: as robosuite's
own collect script ends a demonstration (and as the teacher's recordings end).  A
``Lift`` is judged done once the cube is 4 cm up, a pick-and-place once the object
lies in its bin and the hand is 4.2 cm from it; what the plan would do after that
costs simulation and changes no verdict of robosuite's.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from ..errors import InputError
from ..recordings.robosuite_files import GRIPPER
from .simulation import CONTROL_FREQ, View, grasping, servo_action, success

REACHED = (0.004, 0.05)
CONVERGE_STEPS = 30
#: the least steps of a grip command (close, open), and the most: the fingers move until
#: they stop (on the object, or fully open), a step moving them less than GRIP_SETTLED.
#: robosuite ramps a two-finger gripper's command over 8 control steps (0.01 a simulation
#: step), during which fingers on an object do not move yet.
CLOSE_STEPS = 10
OPEN_STEPS = 10
GRIP_MAX_STEPS = 40
GRIP_SETTLED = 0.0005
HOLD_STEPS = 10

OPEN, CLOSE = -1.0, 1.0


class _Judged(Exception):
    """robosuite's success has held for :data:`HOLD_STEPS` steps: the episode is done."""


@dataclass
class Episode:
    """One episode's outcome.

    Attributes
    ----------
    success : bool
        robosuite's ``_check_success()`` at the end.
    failed_step : int or None
        The first step (1-based) that failed: its grasp missed, or the plan refused
        it; the last step if only the final check failed; None on success.
    reason : str
        Why it failed (empty on success).
    control_steps : int
        robosuite steps taken.
    seconds : float
        CPU seconds of the whole episode (planning and simulation).
    plan_seconds : list of float
        CPU seconds of each ``reproduce`` call.
    """

    success: bool
    failed_step: int | None
    reason: str
    control_steps: int
    seconds: float
    plan_seconds: list[float] = field(default_factory=list)


Frame = Callable[[str, object], None]


def ends_open(task) -> bool:
    """Whether the demonstrations end opening the fingers after the last event.

    robosuite's collect script ends a recording 10 steps (0.5 s) after the task first
    succeeds; for a task judged after the release (Stack, PickPlace) the fingers have
    opened in those steps, shorter than the event rule's least dwell, so the release is
    no event and the last step carries to the end.  True if most demonstrations' last
    opening is nearer the step's start level of the open gripper (the first step's)
    than the closed level the last step holds.
    """
    if len(task.openings_) < 2 or GRIPPER not in task.openings_[0]:
        return False
    closed, opened = task.openings_[-1].get(GRIPPER), task.openings_[0][GRIPPER]
    if closed is None or closed >= opened:
        return False
    last = [
        d.openings[GRIPPER][-1]
        for d in task.step_demonstrations_[-1].demonstrations
        if GRIPPER in d.openings and len(d.openings[GRIPPER])
    ]
    middle = (closed + opened) / 2
    return bool(last) and float(np.median(last)) > middle


class Executor:
    """Carries out a fitted task's plans in one robosuite environment.

    Parameters
    ----------
    env : robosuite environment, reset
    task : imitrec.task.Task
        Fitted on demonstrations imported from this environment's recordings.
    on_frame : callable, optional
        ``on_frame(label, env)`` at each step's start and end (pictures), and
        ``on_frame("", env)`` after every control step (video).
    """

    def __init__(self, env, task, on_frame: Frame | None = None):
        self.env = env
        self.view = View(env)
        self.task = task
        self.on_frame = on_frame
        self.steps = 0
        self.succeeded = 0

    def _act(self, target: np.ndarray, grip: float) -> None:
        """One control step; :class:`_Judged` once success has held :data:`HOLD_STEPS`."""
        self.env.step(servo_action(self.view.gripper(), target, grip))
        self.steps += 1
        if self.on_frame:
            self.on_frame("", self.env)
        self.succeeded = self.succeeded + 1 if success(self.env) else 0
        if self.succeeded >= HOLD_STEPS:
            raise _Judged

    def follow(self, times: np.ndarray, poses: np.ndarray, grip: float) -> None:
        """Command the trajectory's pose at every control step's time, then hold the end."""
        if len(times) < 2:
            return
        rotations = Slerp(times, Rotation.from_quat(poses[:, 3:]))
        clock = np.arange(1, int(np.ceil((times[-1] - times[0]) * CONTROL_FREQ)) + 1)
        at = np.minimum(times[0] + clock / CONTROL_FREQ, times[-1])
        positions = np.stack([np.interp(at, times, poses[:, i]) for i in range(3)], axis=1)
        quats = rotations(at).as_quat()
        for position, quat in zip(positions, quats, strict=True):
            self._act(np.concatenate([position, quat]), grip)

    def converge(self, goal: np.ndarray, grip: float) -> None:
        """Servo on ``goal`` until within :data:`REACHED` (at most :data:`CONVERGE_STEPS`)."""
        for _ in range(CONVERGE_STEPS):
            here = self.view.gripper()
            turn = Rotation.from_quat(goal[3:]) * Rotation.from_quat(here[3:]).inv()
            if np.linalg.norm(goal[:3] - here[:3]) <= REACHED[0] and turn.magnitude() <= REACHED[1]:
                return
            self._act(goal, grip)

    def hold(self, goal: np.ndarray, grip: float, count: int) -> None:
        for _ in range(count):
            self._act(goal, grip)

    def grip(self, goal: np.ndarray, grip: float, least: int) -> None:
        """Hold ``goal`` commanding ``grip`` for at least ``least`` steps, then until the
        fingers stop (a step moves them less than :data:`GRIP_SETTLED`), at most
        :data:`GRIP_MAX_STEPS` in all."""
        before = self.view.opening()
        for count in range(1, GRIP_MAX_STEPS + 1):
            self._act(goal, grip)
            now = self.view.opening()
            if count >= least and abs(now - before) < GRIP_SETTLED:
                return
            before = now

    def _replanned_goal(self, k: int, goal: np.ndarray, planning: list[float]) -> np.ndarray:
        """Step ``k``'s goal position planned again from the scene as it is when its
        trajectory ends (robosuite's resets leave objects a little above the table, and they
        settle while the gripper moves: a nut falls 6 cm), with the first plan's
        orientation; the first plan's goal if the scene is refused."""
        began = time.process_time()
        try:
            plan = self.task.reproduce(self.view.scene(), step=k)
        except InputError:
            return goal
        planning.append(time.process_time() - began)
        # the position where the object now lies; the orientation the hand is carrying out
        # (a two-finger hand is the same turned by 180 degrees, and the plan may pick the
        # other turn from a scene with the hand already there: turning at the object misses)
        return np.concatenate([plan.steps[0].decision.goal[GRIPPER][:3], goal[3:]])

    def run(self) -> Episode:
        """Plan and carry out every step of the task from the scene as it is now, until
        done or robosuite judges it done (:class:`_Judged`)."""
        start = time.process_time()
        planning: list[float] = []
        try:
            return self._run(start, planning)
        except _Judged:
            if self.on_frame:
                self.on_frame("done (robosuite's success held)", self.env)
            return Episode(True, None, "", self.steps, time.process_time() - start, planning)

    def _run(self, start: float, planning: list[float]) -> Episode:
        count = len(self.task.steps_)

        def failed(k: int, reason: str) -> Episode:
            seconds = time.process_time() - start
            return Episode(False, k, reason, self.steps, seconds, planning)

        goal = self.view.gripper()
        grip = OPEN
        for k in range(1, count + 1):
            scene = self.view.scene()
            began = time.process_time()
            try:
                plan = self.task.reproduce(scene, step=k)
            except InputError as error:
                return failed(k, f"the plan refused the scene: {error.what}")
            planning.append(time.process_time() - began)
            step = plan.steps[0]
            decision = step.decision
            if self.on_frame:
                self.on_frame(f"step {k} start", self.env)
            grip = CLOSE if step.held is not None else OPEN
            self.follow(np.asarray(decision.times), np.asarray(decision.trajectory[GRIPPER]), grip)
            goal = self._replanned_goal(k, np.asarray(decision.goal[GRIPPER]), planning)
            self.converge(goal, grip)
            if step.grip == "close":
                grip = CLOSE
                self.grip(goal, grip, CLOSE_STEPS)
            elif step.grip == "open":
                grip = OPEN
                self.grip(goal, grip, OPEN_STEPS)
            if self.on_frame:
                self.on_frame(f"step {k} end", self.env)
            if step.grip == "close" and k < count:
                held = self.task.held_[k].get(GRIPPER)
                body = self.view.layout.objects.get(held) if held else None
                if body is not None and not grasping(self.env, body):
                    return failed(k, f"the grasp of {held!r} missed (robosuite's grasp check)")
        if grip == CLOSE and ends_open(self.task):
            grip = OPEN
            self.grip(goal, grip, OPEN_STEPS)
        self.hold(goal, grip, HOLD_STEPS)
        if success(self.env):
            return Episode(True, None, "", self.steps, time.process_time() - start, planning)
        return failed(count, "robosuite's _check_success() is false at the end")
