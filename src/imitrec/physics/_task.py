"""A whole plan executed in MuJoCo: fingers that close, grasps that can fail, releases.

Protocol of one whole-task trial (:func:`run_task`), closed loop as a robot runs it:

1. The tabletop of :mod:`._mjcf` at the case's *true* state, every object a free
   body resting where it lies, the fingers open.  The gripper is a mocap palm with
   two mocap fingers (1 x 2 x 5 cm) on either side of its y axis, placed at every
   physics step from the gripper's pose and the current finger distance; they
   collide with every object not held (a finger that comes down on the cup's rim
   pushes it; the palm can knock a block over).
2. Step ``k`` is planned from what the robot observes
   (``task.reproduce(observed, step=k)``; step 1 from the case's scene, later ones
   from the physics state with the scenario's marker noise) and the gripper
   follows the step's trajectory (the single-motion execution's interpolation).
3. At a ``"close"`` the grasp tolerance of :mod:`imitrec.sim.task_scenario`
   (:meth:`~imitrec.sim.task_scenario.Graspable.closes_around`) is tested on the
   *physical* poses.  If an object passes, the fingers close on it in
   :data:`CLOSE_TIME` s to its width plus 1 mm (an object off-centre across the
   fingers is pushed to the centre), and only then it is attached -- a weld at the
   pose it has in the gripper frame after the close -- and its contacts with the
   fingers and palm are switched off.  If none passes, the fingers close on
   nothing (and push what is in their way): the object is not carried.
4. At an ``"open"`` the weld is switched off, the contacts back on, and the
   fingers open in :data:`OPEN_TIME` s to the object's width plus 2 cm (enough to
   let go; not the full 10 cm, so that a fork let go beside the plate is not
   swept against it); they open fully at the start of the next step.
5. After every step the scene settles as after a single-motion release (at least
   :data:`~._execute.MIN_SETTLE` s after a release, then until everything is at
   rest, at most :data:`~._execute.SETTLE` s; a shorter :data:`STEP_SETTLE` after
   other steps).  The step is judged by the scenario's own step rule on the
   settled physical state (the held object being the welded one).  The trial stops
   at the first failed step.

A diverging simulation or a trajectory with NaN fails the step it happens in.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import InputError
from ..poses import matrix_from_quat, relative_pose
from ..sim.scenario import GRIPPER
from ..sim.task_scenario import OPEN, TaskState
from ._backend import import_mujoco
from ._execute import (
    CHECK,
    MIN_SETTLE,
    REST_SPEED,
    REST_SPIN,
    SETTLE,
    _collected_warnings,
    _smooth,
    _track,
    _valid,
)
from ._mjcf import FLOOR_BELOW_TABLE, TABLE_X, TABLE_Y, TIMESTEP, body_spec, wxyz, xyzw

CLOSE_TIME = 0.4  # s
OPEN_TIME = 0.3  # s
STEP_SETTLE = 0.2  # s after a step that lets nothing go
RELEASE_GAP = 0.02  # m the fingers open beyond the object's width on release
FINGER_HALF = (0.010, 0.005, 0.025)  # m, half sizes: along x, across (y), height
FINGER_Z = -0.025  # m, the finger's centre below the gripper's origin
PALM_HALF = (0.015, 0.055, 0.008)
GRIP_MARGIN = 0.001  # m the closed fingers stay off the object's faces


@dataclass
class TaskOutcome:
    """One whole-task trial in physics.

    Attributes
    ----------
    verdicts : list of bool or None
        Per step: its rule on the settled state, None for steps not reached.
    states : list of TaskState
        The physical state at the start and after each step executed.
    unstable : bool
        MuJoCo reported a diverging simulation.
    seconds : float
        Simulated time.
    """

    verdicts: list[bool | None]
    states: list[TaskState] = field(default_factory=list)
    unstable: bool = False
    seconds: float = 0.0

    @property
    def success(self) -> bool:
        return all(v is True for v in self.verdicts)


def task_scene_xml(bodies, graspable: list[str]) -> str:
    """The MJCF of the tabletop with mocap fingers and one (inactive) weld per graspable."""
    fx, fy = (TABLE_X[1] - TABLE_X[0]) / 2, (TABLE_Y[1] - TABLE_Y[0]) / 2
    cx, cy = (TABLE_X[1] + TABLE_X[0]) / 2, (TABLE_Y[1] + TABLE_Y[0]) / 2
    objects = "".join(
        f'<body name="{b.name}" pos="{cx:.3f} {cy - fy + 0.1 * k:.3f} {b.shape.height / 2:.4f}">'
        f'<freejoint name="{b.name}"/>'
        + b.geom_xml().replace("<geom ", '<geom contype="1" conaffinity="3" ')
        + "</body>"
        for k, b in enumerate(bodies)
    )
    hand = 'contype="2" conaffinity="0" rgba="0.25 0.25 0.28 1"'
    palm = " ".join(map(str, PALM_HALF))
    finger = " ".join(map(str, FINGER_HALF))
    welds = "".join(
        f'<weld name="grasp_{name}" body1="gripper" body2="{name}" active="false" solref="0.01 1"/>'
        for name in graspable
    )
    return f"""<mujoco model="imitrec_task">
  <compiler angle="radian"/>
  <option timestep="{TIMESTEP}" integrator="implicitfast" iterations="50" ls_iterations="20">
    <flag multiccd="enable"/>
  </option>
  <default><geom friction="0.6 0.005 0.0001" condim="3" solref="0.01 1"/></default>
  <worldbody>
    <body name="floor" mocap="true" pos="0 0 {-FLOOR_BELOW_TABLE}">
      <geom type="plane" size="3 3 0.1" contype="0" conaffinity="0"/>
    </body>
    <body name="table" mocap="true" pos="{cx:.3f} {cy:.3f} 0">
      <geom name="table" type="plane" size="{fx:.3f} {fy:.3f} 0.01" contype="1" conaffinity="1"/>
    </body>
    <body name="gripper" mocap="true" pos="{cx:.3f} 0 0.3">
      <geom name="palm" type="box" size="{palm}" pos="0 0 {PALM_HALF[2]}" {hand}/>
    </body>
    <body name="finger_left" mocap="true" pos="{cx:.3f} 0.05 0.3">
      <geom name="finger_left" type="box" size="{finger}" {hand}/>
    </body>
    <body name="finger_right" mocap="true" pos="{cx:.3f} -0.05 0.3">
      <geom name="finger_right" type="box" size="{finger}" {hand}/>
    </body>
    {objects}
  </worldbody>
  <equality>{welds}</equality>
</mujoco>
"""


class _TaskSim:
    """One trial's model and data: mocap hand, fingers, objects, welds."""

    def __init__(self, scenario, truth: TaskState):
        mj = import_mujoco()
        self.mj, self.scenario = mj, scenario
        self.names = [n for n in scenario.objects() if n in truth.poses]
        bodies = tuple(body_spec(n, scenario.entities[n].properties) for n in self.names)
        graspable = [n for n in self.names if _graspable(scenario, n)]
        self.model = mj.MjModel.from_xml_string(task_scene_xml(bodies, graspable))
        self.data = mj.MjData(self.model)
        m = self.model
        self.mocap = {
            n: int(m.body_mocapid[m.body(n).id])
            for n in ("gripper", "finger_left", "finger_right", "table", "floor")
        }
        self.qpos = {n: int(m.jnt_qposadr[m.joint(n).id]) for n in self.names}
        self.qvel = {n: int(m.jnt_dofadr[m.joint(n).id]) for n in self.names}
        self.geom = {n: m.geom(n).id for n in self.names}
        self.weld = {n: m.eq(f"grasp_{n}").id for n in graspable}
        self.table_z = truth.table_z
        self.held: str | None = None
        self.opening = truth.opening
        self.gripper = np.asarray(truth.poses[GRIPPER], dtype=float)
        centre = m.body_pos[m.body("table").id][:2]
        self._mocap("table", np.array([*centre, truth.table_z, 0, 0, 0, 1.0]))
        self._mocap("floor", np.array([0, 0, truth.table_z - FLOOR_BELOW_TABLE, 0, 0, 0, 1.0]))
        for n in self.names:
            a = self.qpos[n]
            self.data.qpos[a : a + 3] = truth.poses[n][:3]
            self.data.qpos[a + 3 : a + 7] = wxyz(truth.poses[n][3:])
        self.place_hand(self.gripper, self.opening)
        mj.mj_forward(self.model, self.data)

    def _mocap(self, name, pose):
        self.data.mocap_pos[self.mocap[name]] = pose[:3]
        self.data.mocap_quat[self.mocap[name]] = wxyz(pose[3:])

    def place_hand(self, gripper: np.ndarray, opening: float, axes=None) -> None:
        """The palm at ``gripper`` ``(7,)`` and the fingers ``opening`` apart (inner faces).

        ``axes`` ``(3, 3)`` is the gripper's rotation matrix, if known (it is the
        expensive part of a physics step).
        """
        self.gripper, self.opening = gripper, opening
        axes = matrix_from_quat(gripper[3:]) if axes is None else axes
        d, quat = self.data, wxyz(gripper[3:])
        d.mocap_pos[self.mocap["gripper"]] = gripper[:3]
        d.mocap_quat[self.mocap["gripper"]] = quat
        half = opening / 2 + FINGER_HALF[1]
        below = gripper[:3] + FINGER_Z * axes[:, 2]
        for name, side in (("finger_left", 1.0), ("finger_right", -1.0)):
            d.mocap_pos[self.mocap[name]] = below + side * half * axes[:, 1]
            d.mocap_quat[self.mocap[name]] = quat

    def poses(self) -> dict[str, np.ndarray]:
        out = {GRIPPER: self.gripper.copy()}
        for n in self.names:
            a = self.qpos[n]
            q = self.data.qpos
            out[n] = np.concatenate([q[a : a + 3], xyzw(q[a + 3 : a + 7])])
        return out

    def state(self) -> TaskState:
        poses = self.poses()
        grasp = None if self.held is None else relative_pose(poses[self.held], poses[GRIPPER])
        return TaskState(poses, self.table_z, self.held, grasp, self.opening)

    def step(self, count: int = 1) -> None:
        self.mj.mj_step(self.model, self.data, count)

    def at_rest(self) -> bool:
        for n in self.names:
            if n == self.held:
                continue
            v = self.data.qvel[self.qvel[n] : self.qvel[n] + 6]
            if np.linalg.norm(v[:3]) >= REST_SPEED or np.linalg.norm(v[3:]) >= REST_SPIN:
                return False
        return True

    def move_fingers(self, target: float, duration: float) -> None:
        """Fingers from the current opening to ``target`` in ``duration`` s, the hand still."""
        steps = max(1, round(duration / TIMESTEP))
        start, axes = self.opening, matrix_from_quat(self.gripper[3:])
        for k in range(1, steps + 1):
            self.place_hand(self.gripper, start + _smooth(k / steps) * (target - start), axes)
            self.step()

    def follow(self, times: np.ndarray, trajectory: np.ndarray, open_to: float | None) -> None:
        """The hand along ``trajectory`` ``(T, 7)``; fingers opening to ``open_to`` on the way."""
        track = _track(times, trajectory, TIMESTEP)
        axes = matrix_from_quat(track[:, 3:])
        start = self.opening
        ramp = max(1, round(OPEN_TIME / TIMESTEP))
        for k, pose in enumerate(track):
            opening = start
            if open_to is not None:
                opening = start + _smooth(min(1.0, (k + 1) / ramp)) * (open_to - start)
            self.place_hand(pose, opening, axes[k])
            self.step()

    def attach(self, name: str) -> None:
        m, d = self.model, self.data
        grasp = relative_pose(self.poses()[name], self.gripper)
        w = self.weld[name]
        m.eq_data[w, 3:6] = grasp[:3]
        m.eq_data[w, 6:10] = wxyz(grasp[3:])
        d.eq_active[w] = 1
        m.geom_conaffinity[self.geom[name]] = 1  # no contact with the hand while held
        self.held = name

    def detach(self) -> None:
        if self.held is None:
            return
        self.data.eq_active[self.weld[self.held]] = 0
        self.model.geom_conaffinity[self.geom[self.held]] = 3
        self.held = None

    def settle(self, minimum: float) -> None:
        start = self.data.time
        self.step(max(1, round(minimum / TIMESTEP)))
        check = max(1, round(CHECK / TIMESTEP))
        while self.data.time - start < SETTLE - 1e-9 and not self.at_rest():
            self.step(check)


def _graspable(scenario, name: str) -> bool:
    from ..sim.task_scenario import GRASPABLE

    return str(scenario.entities[name].properties.get("category")) in GRASPABLE


def run_task(scenario, case, task, observe, on_step=None) -> TaskOutcome:
    """Run ``task`` closed loop on ``case`` in MuJoCo (see the module docstring).

    Parameters
    ----------
    scenario : imitrec.sim.task_scenario.TaskScenario
    case : imitrec.sim.task_scenario.TaskCase
        Simulated from its true state.
    task : imitrec.task.Task
        Fitted; ``task.reproduce(scene, step=k)`` plans step ``k``.
    observe : callable
        ``observe(k)`` -> the ``numpy.random.Generator`` of the observation made
        before step ``k`` (from 2).
    on_step : callable, optional
        As for :func:`execute_task`.

    Returns
    -------
    TaskOutcome
    """
    return execute_task(
        scenario, case, lambda k, scene: task.reproduce(scene, step=k).steps[0], observe, on_step
    )


def execute_task(scenario, case, plan_step, observe, on_step=None) -> TaskOutcome:
    """Execute step after step in MuJoCo; ``plan_step(k, scene)`` gives step ``k``'s
    :class:`~imitrec.task.Step` (a ``decision`` and a ``grip``) for the observed scene.

    ``on_step(k, step, model, data, verdict)``, if given, is called at the start
    (``k = 0``, ``step`` and ``verdict`` None) and after each step executed has
    settled (``k`` from 1, its ``Step`` and its verdict), e.g. to render it.
    """
    count = len(scenario.steps)
    verdicts: list[bool | None] = [None] * count
    sim = _TaskSim(scenario, case.truth)
    states = [sim.state()]
    if on_step is not None:
        on_step(0, None, sim.model, sim.data, None)
    scene = case.scene
    unstable = False
    with _collected_warnings() as warnings:
        for k in range(1, count + 1):
            before = sim.state()
            try:
                step = plan_step(k, scene)
            except InputError:
                verdicts[k - 1] = False
                break
            trajectory = np.asarray(step.decision.trajectory.get(GRIPPER, []), dtype=float)
            times = np.asarray(step.decision.times, dtype=float)
            if not _valid(trajectory) or len(times) != len(trajectory):
                verdicts[k - 1] = False
                break
            trajectory = trajectory.copy()
            trajectory[:, 3:] /= np.linalg.norm(trajectory[:, 3:], axis=1)[:, None]
            open_to = OPEN if sim.held is None and sim.opening < OPEN else None
            sim.follow(times, trajectory, open_to)
            released = False
            if step.grip == "close" and sim.held is None:
                found = scenario.grasped_object(sim.state(), sim.gripper)
                if found is None:
                    sim.move_fingers(0.0, CLOSE_TIME)
                else:
                    width = scenario.graspable(found[0]).width
                    sim.move_fingers(width + GRIP_MARGIN, CLOSE_TIME)
                    sim.attach(found[0])
            elif step.grip == "open" and sim.held is not None:
                width = scenario.graspable(sim.held).width
                sim.detach()
                sim.move_fingers(min(OPEN, width + RELEASE_GAP), OPEN_TIME)
                released = True
            sim.settle(MIN_SETTLE if released else STEP_SETTLE)
            if warnings or sim.data.warning[sim.mj.mjtWarning.mjWARN_BADQACC].number:
                unstable = True
                verdicts[k - 1] = False
                break
            after = sim.state()
            if step.grip == "open":
                after = replace(after, opening=OPEN)  # what the scenario's state says of it
            states.append(after)
            verdicts[k - 1] = bool(scenario.step_success(k - 1, before, after))
            if on_step is not None:
                on_step(k, step, sim.model, sim.data, verdicts[k - 1])
            if not verdicts[k - 1]:
                break
            scene = scenario.perceive(after, observe(k + 1))
    return TaskOutcome(verdicts, states, unstable, float(sim.data.time))
