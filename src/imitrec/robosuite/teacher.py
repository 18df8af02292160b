"""A scripted teacher that demonstrates a robosuite task as a person at the keyboard would.

What a person teleoperating robosuite does, and what the teacher does with the
random draws of its ``rng`` (every length in metres, in the robot's base frame):

* a **pause** at the start (5 to 15 steps) while the first command opens the gripper;
* an **approach from above** at a varied height (6 to 14 cm over the grasp), turning
  the gripper to the object (a cube's nearest face, across a nut's handle, across a
  box's narrow side), then down onto it **where a person grasps** (the cube's or can's
  middle, the nut's handle, the box's upper half) with a few millimetres of variation;
* **varied speed** (0.12 to 0.3 m/s, slower near the object) and **hand jitter** (about
  1.5 mm a step on the command);
* the close, the lift to a varied height, the carry over the goal (the other cube, the
  bin's compartment, the peg; a square nut turned the least way to square its hole with
  the peg), the release and the withdrawal.

The demonstration ends as robosuite's own collect script ends one: once the task
has been judged successful (``env._check_success()``) for 10 consecutive steps.
The teacher sees the simulator's true poses (a person sees the scene); what it
records is only the states robosuite's wrapper keeps.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from .simulation import CONTROL_FREQ, View, servo_action

#: a demonstration that has not succeeded after this many steps is given up.
MAX_STEPS = 600

#: steps of success before the demonstration ends (robosuite's collect script: 10).
HOLD_SUCCESS = 10

OPEN, CLOSE = -1.0, 1.0


@dataclass
class Waypoint:
    """Where the hand goes next, how fast, and what the fingers do.

    Attributes
    ----------
    position : ndarray, shape (3,)
    rotation : scipy Rotation
    grip : float
        -1 open, +1 close, held on the way and at the waypoint.
    speed : float
        m/s along the way.
    hold : int
        Steps to stay once there.
    tolerance : float
        How near counts as there, metres.
    """

    position: np.ndarray
    rotation: Rotation
    grip: float
    speed: float
    hold: int = 0
    tolerance: float = 0.01


def _yaw_of(rotation: Rotation) -> float:
    x = rotation.apply([1.0, 0.0, 0.0])
    return float(np.arctan2(x[1], x[0]))


def _turned(start: Rotation, angle: float) -> Rotation:
    """``start`` turned by ``angle`` about the base frame's vertical."""
    return Rotation.from_euler("z", angle) * start


def _nearest_turn(angle: float, period: float) -> float:
    """``angle`` wrapped to the turn of least size modulo ``period``."""
    return float((angle + period / 2) % period - period / 2)


class Teacher:
    """Demonstrates one episode of a task in a (wrapped) robosuite environment.

    Parameters
    ----------
    env : robosuite environment (``DataCollectionWrapper``), reset
    rng : numpy Generator
    """

    def __init__(self, env, rng: np.random.Generator):
        self.env = env
        self.unwrapped = getattr(env, "env", env)
        self.view = View(self.unwrapped)
        self.rng = rng
        self.start = Rotation.from_quat(self.view.gripper()[3:])

    # ------------------------------------------------------------------ the scene

    def _finger_yaw(self) -> float:
        """Heading of the line between the fingers, base frame."""
        model, data = self.unwrapped.sim.model, self.unwrapped.sim.data
        a, b = (data.body_xpos[model.body_name2id(n)] for n in self.view.layout.fingers)
        base = Rotation.from_quat(np.roll(data.body_xquat[self.view.base], -1))
        d = base.inv().apply(a - b)
        return float(np.arctan2(d[1], d[0]))

    def _in_base(self, world_point: np.ndarray) -> np.ndarray:
        data = self.unwrapped.sim.data
        base = Rotation.from_quat(np.roll(data.body_xquat[self.view.base], -1))
        return base.inv().apply(np.asarray(world_point) - data.body_xpos[self.view.base])

    def _grip_rotation(self, closing_yaw: float, period: float) -> Rotation:
        """The start orientation turned so that the fingers close along ``closing_yaw``."""
        turn = _nearest_turn(closing_yaw - self._finger_yaw(), period)
        return _turned(self.start, turn)

    def _grasp(self) -> tuple[np.ndarray, Rotation, float]:
        """Where and how to grasp the task's object, and the object's centre's height below."""
        env, name = self.unwrapped, self.view.layout.environment
        jitter = self.rng.normal(0.0, 0.003, 3)
        if name in ("Lift", "Stack"):
            cube = self.view.object("cube" if name == "Lift" else "cubeA")
            yaw = _yaw_of(Rotation.from_quat(cube[3:]))
            return cube[:3] + jitter, self._grip_rotation(yaw, np.pi / 2), 0.0
        if name.startswith("PickPlace"):
            entity = "can" if name == "PickPlaceCan" else "bread"
            obj = self.view.object(entity)
            up = 0.0
            rotation = Rotation.from_quat(obj[3:])
            # close across the loaf's narrow side (its local x); the can is round
            yaw = _yaw_of(rotation) if entity == "bread" else self._finger_yaw()
            point = obj[:3] + jitter + [0.0, 0.0, up]
            return point, self._grip_rotation(yaw, np.pi), up
        nut = env.nuts[0 if name == "NutAssemblySquare" else 1]
        site = env.sim.model.site_name2id(nut.important_sites["handle"])
        handle = self._in_base(env.sim.data.site_xpos[site])
        centre = self.view.object("nut")
        along = np.arctan2(*(handle[:2] - centre[:2])[::-1])
        return handle + jitter * [1, 1, 0.5], self._grip_rotation(along + np.pi / 2, np.pi), 0.0

    def _place(self, grasp: np.ndarray) -> np.ndarray:
        """Where the gripper releases, given where it grasped (the object held rigidly)."""
        env, name = self.unwrapped, self.view.layout.environment
        held = {"Lift": "cube", "Stack": "cubeA", "PickPlaceCan": "can"}.get(name)
        held = held or ("bread" if name == "PickPlaceBread" else "nut")
        offset = grasp - self.view.object(held)[:3]
        if name == "Stack":
            target = self.view.object("cubeB")[:3] + [0.0, 0.0, 0.045 + 0.004]
        elif name.startswith("PickPlace"):
            target = self._in_base(env.target_bin_placements[env.object_id])
            target = target + [0.0, 0.0, 0.09]
        else:
            peg = self.view.object("peg")[:3]
            target = np.array([peg[0], peg[1], self.view.object("nut")[2] + 0.005])
        return target + offset + self.rng.normal(0.0, 0.002, 3) * [1, 1, 0]

    def _peg_turn(self) -> float:
        """The least turn about the vertical that squares the held nut with its peg."""
        nut, peg = (Rotation.from_quat(self.view.object(e)[3:]) for e in ("nut", "peg"))
        return _nearest_turn(_yaw_of(peg) - _yaw_of(nut), np.pi / 2)

    def _place_turned(self, grasp: np.ndarray, place: np.ndarray, turn: float) -> np.ndarray:
        """Where the gripper releases once the hand has turned by ``turn`` about the nut's
        middle (the nut's middle goes where it went unturned)."""
        offset = grasp - self.view.object("nut")[:3]
        turned = Rotation.from_euler("z", turn).apply(offset)
        return place - offset + turned

    # ------------------------------------------------------------------ the plan

    def _speed(self, low: float = 0.12, high: float = 0.3) -> float:
        return float(self.rng.uniform(low, high))

    def waypoints(self):
        """The waypoints of the whole demonstration, each computed when it is reached."""
        here = self.view.gripper()
        yield Waypoint(here[:3], self.start, OPEN, 0.1, int(self.rng.integers(5, 16)))
        grasp, rotation, _ = self._grasp()
        above = grasp + [0.0, 0.0, self.rng.uniform(0.06, 0.14)]
        yield Waypoint(above, rotation, OPEN, self._speed(), 0, 0.015)
        yield Waypoint(grasp, rotation, OPEN, self._speed(0.05, 0.1), 2, 0.005)
        yield Waypoint(grasp, rotation, CLOSE, 0.05, int(self.rng.integers(10, 16)), 0.01)
        lift = grasp + [0.0, 0.0, self.rng.uniform(0.12, 0.2)]
        name = self.view.layout.environment
        if name == "Lift":
            yield Waypoint(lift, rotation, CLOSE, self._speed(0.08, 0.2), 200)
            return
        nut = name.startswith("NutAssembly")
        place = self._place(grasp)
        lift[2] = max(lift[2], place[2] + self.rng.uniform(0.08, 0.14))
        yield Waypoint(lift, rotation, CLOSE, self._speed(0.1, 0.2), 0, 0.02)
        if name == "NutAssemblySquare":  # the square hole turned onto the square peg
            turn = self._peg_turn()
            rotation = _turned(rotation, turn)
            place = self._place_turned(grasp, place, turn)
        over = np.array([place[0], place[1], lift[2]])
        yield Waypoint(over, rotation, CLOSE, self._speed(), 0, 0.012)
        # the nut is judged on its peg while still held (the grip is 5-6 cm from its middle):
        # the demonstration ends there, before the release, as Lift's ends holding the cube
        yield Waypoint(place, rotation, CLOSE, self._speed(0.05, 0.1), 200 if nut else 2, 0.006)
        yield Waypoint(place, rotation, OPEN, 0.05, int(self.rng.integers(8, 14)), 0.01)
        away = place + [0.0, 0.0, self.rng.uniform(0.1, 0.15)]
        yield Waypoint(away, rotation, OPEN, self._speed(0.1, 0.2), 200)

    # ------------------------------------------------------------------ the hand

    def demonstrate(self, max_steps: int = MAX_STEPS) -> bool:
        """Act until the task has held success for :data:`HOLD_SUCCESS` steps; True if so."""
        steps = 0
        hold_count = -1
        for waypoint in self.waypoints():
            start = self.view.gripper()
            carrot = start[:3].copy()
            begin = Rotation.from_quat(start[3:])
            distance = float(np.linalg.norm(waypoint.position - carrot))
            moves = max(1, int(np.ceil(distance / (waypoint.speed / CONTROL_FREQ))))
            slerp_from, slerp_to = begin.as_quat(), waypoint.rotation.as_quat()
            held = 0
            for k in range(1, 10_000):
                fraction = min(1.0, k / moves)
                carrot = start[:3] + fraction * (waypoint.position - start[:3])
                rotation = _slerp(slerp_from, slerp_to, fraction)
                target = np.concatenate([carrot, rotation])
                action = servo_action(self.view.gripper(), target, waypoint.grip)
                action[:3] += self.rng.normal(0.0, 0.03, 3)  # hand jitter, ~1.5 mm
                self.env.step(np.clip(action, -1.0, 1.0))
                steps += 1
                if self.unwrapped._check_success():
                    hold_count = HOLD_SUCCESS if hold_count < 0 else hold_count - 1
                    if hold_count == 0:
                        return True
                else:
                    hold_count = -1
                if steps >= max_steps:
                    return False
                if fraction >= 1.0:
                    near = np.linalg.norm(self.view.gripper()[:3] - waypoint.position)
                    if near <= waypoint.tolerance or k > moves + 40:
                        held += 1
                        if held > waypoint.hold:
                            break
        return False


def _slerp(a: np.ndarray, b: np.ndarray, fraction: float) -> np.ndarray:
    """Unit quaternion ``(4,)`` (xyzw) a fraction of the way from ``a`` to ``b``."""
    if np.dot(a, b) < 0:
        b = -b
    turn = Rotation.from_quat(b) * Rotation.from_quat(a).inv()
    return (Rotation.from_rotvec(turn.as_rotvec() * fraction) * Rotation.from_quat(a)).as_quat()
