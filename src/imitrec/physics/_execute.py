"""Execute a decision in MuJoCo: follow the trajectory, release, let the scene settle.

Protocol of one trial (:func:`execute`):

1. The scene of :mod:`._mjcf` at the case's *true* state: every object at its true
   pose, the table top at the true height.  The gripper starts where the
   decision's trajectory starts (the robot's own pose), and the held object hangs
   from it with the *true* grasp (``T_held = T_gripper T_grasp``).
2. The gripper (a mocap body) follows ``decision.trajectory["gripper"]`` at the
   physics time step over ``decision.times``: positions by a shape-preserving
   cubic (PCHIP, no overshoot between samples), orientations by normalised linear
   interpolation of the quaternions between consecutive samples.
   A carried cup that meets the table or another object on the way is pushed by
   it and pushes back: the weld is a soft constraint, so the collision is
   simulated, not hidden.
3. At the goal the gripper holds still for :data:`HOLD` s; then, if the protocol
   releases, the weld is switched off (the fingers open) and the gripper withdraws
   :data:`RETREAT` m straight up in :data:`RETREAT_TIME` s.
4. The scene settles: at least :data:`MIN_SETTLE` s after the release (a cup put
   on an edge needs a few tenths of a second to tip over), then until every
   object is at rest (:data:`REST_SPEED`, :data:`REST_SPIN`), at most
   :data:`SETTLE` s.  The poses and velocities it leaves are the
   :class:`Outcome`.  Without a release (a reach, a hand-over) the same settling
   follows the hold.

The physics: time step 2 ms, the ``implicitfast`` integrator, Newton solver,
pyramidal friction cones, several contacts per convex pair (``multiccd``);
contacts and the grasp weld are soft constraints with a 10 ms time constant.
MuJoCo's warnings are collected, not printed; a diverging simulation is marked
:attr:`Outcome.unstable`.
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import PchipInterpolator

from ..poses import compose
from ..sim.scenario import GRIPPER
from ._backend import import_mujoco
from ._mjcf import FLOOR_BELOW_TABLE, BodySpec, body_spec, compiled_model, wxyz, xyzw

HOLD = 0.1  # s at the goal before the release
RETREAT = 0.08  # m straight up after the release
RETREAT_TIME = 0.4  # s
MIN_SETTLE = 0.5  # s after the release, at least
SETTLE = 1.5  # s after the release, at most
CHECK = 0.05  # s between two tests of rest once MIN_SETTLE has passed
REST_SPEED = 0.005  # m/s: every object slower than this ...
REST_SPIN = 0.1  # rad/s: ... and turning slower than this is at rest


def _smooth(s: np.ndarray) -> np.ndarray:
    """Minimum-jerk blend ``10 s^3 - 15 s^4 + 6 s^5`` of ``s in [0, 1]``."""
    return s**3 * (10 - 15 * s + 6 * s**2)


@contextmanager
def _collected_warnings():
    """Collect MuJoCo's warnings in a list instead of printing them."""
    mujoco = import_mujoco()
    collected: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(collected.append)
    try:
        yield collected
    finally:
        mujoco.set_mju_user_warning(previous)


@dataclass
class Outcome:
    """What physics left after one trial.

    Attributes
    ----------
    start, settled : dict of str to ndarray, shape (7,)
        Poses of the gripper and every object at the start and after settling
        (imitrec's ``[x, y, z, qx, qy, qz, qw]``, torso frame).
    speed : dict of str to float
        Each object's final linear speed (m/s).
    spin : dict of str to float
        Each object's final angular speed (rad/s).
    at_goal : dict of str to ndarray, shape (7,)
        Poses when the gripper reached the goal, before the release.
    table_z : float
        Height of the table top (m).
    released : bool
        Whether the held object was let go.
    unstable : bool
        MuJoCo reported a diverging simulation (it then resets the state, so the
        settled poses mean nothing; every judge fails such a trial).
    valid : bool
        False when the decision could not be executed at all (NaN or zero
        quaternions in its trajectory); nothing was simulated then.
    seconds : float
        Simulated time.
    """

    start: dict[str, np.ndarray]
    settled: dict[str, np.ndarray]
    speed: dict[str, float]
    spin: dict[str, float]
    at_goal: dict[str, np.ndarray]
    table_z: float
    released: bool
    unstable: bool = False
    valid: bool = True
    seconds: float = 0.0

    def at_rest(self, name: str, speed: float = 0.02, spin: float = 0.5) -> bool:
        """True if ``name`` moves slower than ``speed`` m/s and turns slower than ``spin`` rad/s."""
        return self.speed[name] < speed and self.spin[name] < spin


def scene_bodies(scenario, truth) -> tuple[tuple[BodySpec, ...], str | None]:
    """The free bodies of ``truth`` (objects present, in the scenario's order) and the held one."""
    bodies = tuple(
        body_spec(name, entity.properties)
        for name, entity in (scenario.entities | scenario.scene_entities).items()
        if entity.kind == "object" and name in truth.poses
    )
    return bodies, truth.held


def _track(times: np.ndarray, poses: np.ndarray, dt: float):
    """The pose track ``(N, 7)`` at every physics step of ``[0, times[-1]]``."""
    times = np.asarray(times, dtype=float) - float(times[0])
    steps = max(1, int(np.ceil(times[-1] / dt)))
    t = np.minimum(np.arange(1, steps + 1) * dt, times[-1])
    if len(times) < 2:
        return np.repeat(poses[-1:], steps, axis=0)
    position = PchipInterpolator(times, poses[:, :3], axis=0)(t)
    # Quaternions: normalised linear interpolation between consecutive samples, signs
    # aligned first; for the small turns between samples it equals slerp (an error
    # of about theta^3 / 32 for a turn of theta radians) at a fraction of the cost.
    q = poses[:, 3:].copy()
    flip = np.cumprod(np.where(np.einsum("ij,ij->i", q[1:], q[:-1]) < 0, -1.0, 1.0))
    q[1:] *= flip[:, None]
    k = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2)
    w = ((t - times[k]) / (times[k + 1] - times[k]))[:, None]
    rotation = (1 - w) * q[k] + w * q[k + 1]
    rotation /= np.linalg.norm(rotation, axis=1, keepdims=True)
    return np.concatenate([position, rotation], axis=1)


def _valid(track: np.ndarray) -> bool:
    return bool(
        track.ndim == 2
        and track.shape[1] == 7
        and len(track) >= 1
        and np.isfinite(track).all()
        and (np.linalg.norm(track[:, 3:], axis=1) > 1e-9).all()
    )


class _Sim:
    """One trial's model and data, with name lookups."""

    def __init__(self, scenario, truth):
        mujoco = import_mujoco()
        self.mj = mujoco
        bodies, held = scene_bodies(scenario, truth)
        self.names = [b.name for b in bodies]
        self.held = held
        self.model = compiled_model(bodies, held)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.body = {n: m.body(n).id for n in [*self.names, "gripper", "table", "floor"]}
        self.mocap = {n: int(m.body_mocapid[self.body[n]]) for n in ("gripper", "table", "floor")}
        self.qpos = {n: int(m.jnt_qposadr[m.joint(n).id]) for n in self.names}
        self.qvel = {n: int(m.jnt_dofadr[m.joint(n).id]) for n in self.names}

    def set_mocap(self, name: str, pose: np.ndarray) -> None:
        self.data.mocap_pos[self.mocap[name]] = pose[:3]
        self.data.mocap_quat[self.mocap[name]] = wxyz(pose[3:])

    def set_object(self, name: str, pose: np.ndarray) -> None:
        a = self.qpos[name]
        self.data.qpos[a : a + 3] = pose[:3]
        self.data.qpos[a + 3 : a + 7] = wxyz(pose[3:])

    def poses(self) -> dict[str, np.ndarray]:
        d = self.data
        out = {
            GRIPPER: np.concatenate(
                [d.mocap_pos[self.mocap["gripper"]], xyzw(d.mocap_quat[self.mocap["gripper"]])]
            )
        }
        for n in self.names:
            a = self.qpos[n]
            out[n] = np.concatenate([d.qpos[a : a + 3], xyzw(d.qpos[a + 3 : a + 7])])
        return out

    def step(self, count: int = 1) -> None:
        self.mj.mj_step(self.model, self.data, count)

    def at_rest(self) -> bool:
        """Every object slower than :data:`REST_SPEED` and :data:`REST_SPIN`."""
        for name in self.names:
            v = self.data.qvel[self.qvel[name] : self.qvel[name] + 6]
            if np.linalg.norm(v[:3]) >= REST_SPEED or np.linalg.norm(v[3:]) >= REST_SPIN:
                return False
        return True


def _set_up(sim, truth, start: np.ndarray) -> dict:
    """Put the table, the floor, the gripper (at ``start``) and the objects of ``truth``
    in ``sim`` (the held one in the gripper by its grasp, welded); the start's poses."""
    model, data = sim.model, sim.data
    centre = model.body_pos[sim.body["table"]][:2]
    sim.set_mocap("table", np.array([*centre, truth.table_z, 0, 0, 0, 1.0]))
    sim.set_mocap("floor", np.array([0, 0, truth.table_z - FLOOR_BELOW_TABLE, 0, 0, 0, 1.0]))
    sim.set_mocap(GRIPPER, start)
    for name in sim.names:
        if name == sim.held:
            sim.set_object(name, compose(start, truth.grasp))
        else:
            sim.set_object(name, truth.poses[name])
    if sim.held is not None:
        grasp = model.eq("grasp").id
        model.eq_data[grasp, 3:6] = truth.grasp[:3]
        model.eq_data[grasp, 6:10] = wxyz(truth.grasp[3:])
        data.eq_active[grasp] = 1
    sim.mj.mj_forward(model, data)
    return sim.poses()


def execute(scenario, case, decision, release: bool = True, on_frame=None) -> Outcome:
    """Execute ``decision`` in the true state of ``case`` and let the scene settle.

    Parameters
    ----------
    scenario : imitrec.sim.Scenario
        Its entities give the objects (shape by ``category``).
    case : imitrec.sim.TestCase
        ``case.truth`` is the state simulated.
    decision : imitrec.method.decision.Decision
        ``decision.times`` ``(T,)`` and ``decision.trajectory["gripper"]`` ``(T, 7)``.
    release : bool
        Let go of the held object at the goal (False: a hand-over, it stays held).
    on_frame : callable, optional
        ``on_frame(label, model, data)`` at ``"start"`` and ``"settled"`` (rendering).

    Returns
    -------
    Outcome
    """
    truth = case.truth
    trajectory = np.asarray(decision.trajectory.get(GRIPPER, np.empty((0, 7))), dtype=float)
    times = np.asarray(decision.times, dtype=float)
    if (
        not _valid(trajectory)
        or len(times) != len(trajectory)
        or not np.isfinite(times).all()
        or (np.diff(times) <= 0).any()
    ):
        empty: dict = {}
        return Outcome(
            dict(truth.poses),
            dict(truth.poses),
            empty,
            empty,
            empty,
            truth.table_z,
            False,
            valid=False,
        )
    trajectory = np.concatenate(
        [trajectory[:, :3], trajectory[:, 3:] / np.linalg.norm(trajectory[:, 3:], axis=1)[:, None]],
        axis=1,
    )
    sim = _Sim(scenario, truth)
    mj, model, data = sim.mj, sim.model, sim.data
    dt = float(model.opt.timestep)
    start_poses = _set_up(sim, truth, trajectory[0])
    if on_frame is not None:
        on_frame("start", model, data)

    gripper = sim.mocap[GRIPPER]
    track = _track(times, trajectory, dt)
    positions, quaternions = track[:, :3], wxyz(track[:, 3:])
    with _collected_warnings() as warnings:
        for k in range(len(track)):
            data.mocap_pos[gripper] = positions[k]
            data.mocap_quat[gripper] = quaternions[k]
            mj.mj_step(model, data)
        sim.step(max(1, round(HOLD / dt)))
        at_goal = sim.poses()
        released_at = data.time
        released = release and sim.held is not None
        if released:
            data.eq_active[model.eq("grasp").id] = 0
            steps = max(1, round(RETREAT_TIME / dt))
            lift = RETREAT * _smooth(np.arange(1, steps + 1) / steps)
            for k in range(steps):
                data.mocap_pos[gripper] = positions[-1] + np.array([0.0, 0.0, lift[k]])
                mj.mj_step(model, data)
        sim.step(max(1, round((MIN_SETTLE - (data.time - released_at)) / dt)))
        check = max(1, round(CHECK / dt))
        while data.time - released_at < SETTLE - 1e-9 and not sim.at_rest():
            sim.step(check)
    unstable = bool(warnings) or bool(data.warning[mj.mjtWarning.mjWARN_BADQACC].number)
    if on_frame is not None:
        on_frame("settled", model, data)

    speed, spin = {}, {}
    for name in sim.names:
        v = sim.qvel[name]
        speed[name] = float(np.linalg.norm(data.qvel[v : v + 3]))
        spin[name] = float(np.linalg.norm(data.qvel[v + 3 : v + 6]))
    return Outcome(
        start=start_poses,
        settled=sim.poses(),
        speed=speed,
        spin=spin,
        at_goal=at_goal,
        table_z=truth.table_z,
        released=released,
        unstable=unstable,
        seconds=float(data.time),
    )
