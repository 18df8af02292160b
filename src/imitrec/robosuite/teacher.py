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

#: how often the teacher puts a nut down onto its peg before it gives up (a nut caught
#: on the peg's top is lifted back over it and aimed again).
NUT_TRIES = 3

#: how near the held nut's middle is to the peg's axis (metres), and a square nut's turn to
#: the peg's (degrees), when a person puts it down onto the peg.
LINED_UP = (0.003, 3.0)

#: how far the hand may be beyond the peg's axis, seen from the robot's base (metres).
BEHIND = 0.01

#: MuJoCo's geom type of a box (mjGEOM_BOX).
BOX = 6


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
        held = {"Lift": "cube", "Stack": "cubeA", "PickPlaceCan": "can"}.get(name, "bread")
        offset = grasp - self.view.object(held)[:3]
        if name == "Stack":
            target = self.view.object("cubeB")[:3] + [0.0, 0.0, 0.045 + 0.004]
        else:
            target = self._in_base(env.target_bin_placements[env.object_id])
            target = target + [0.0, 0.0, 0.09]
        return target + offset + self.rng.normal(0.0, 0.002, 3) * [1, 1, 0]

    def _peg_turn(self) -> float:
        """The least turn about the vertical that squares the held nut with its peg."""
        nut, peg = (Rotation.from_quat(self.view.object(e)[3:]) for e in ("nut", "peg"))
        return _nearest_turn(_yaw_of(peg) - _yaw_of(nut), np.pi / 2)

    def _carry_turn(self, square: bool) -> float:
        """The turn about the vertical the held nut is carried with: the least that squares a
        square nut's hole with its peg (none for a round one), or, where that would put the
        hand behind the peg (farther from the robot than the peg's axis by more than
        :data:`BEHIND`, where the arm hardly reaches and a person does not go), the least
        that keeps the hand in front of it: another square turn, or for a round nut a turn
        of the handle to the side."""
        hand, nut = self.view.gripper()[:3], self.view.object("nut")[:3]
        peg = self.view.object("peg")[:3]
        first = self._peg_turn() if square else 0.0
        period = np.pi / 2 if square else np.radians(5.0)
        turns = first + period * np.arange(-int(np.pi / period), int(np.pi / period) + 1)
        for turn in sorted(turns, key=abs):
            swing = Rotation.from_euler("z", turn).apply(hand - nut)
            if np.linalg.norm(peg[:2] + swing[:2]) <= np.linalg.norm(peg[:2]) + BEHIND:
                return float(turn)
        return first

    def _over_peg(self, height: float, turn: float = 0.0) -> np.ndarray:
        """Where the hand goes for the held nut's middle, as it hangs in the fingers now,
        to be over the peg's axis once the hand has turned by ``turn`` about its own
        vertical, with the nut's middle ``height`` above its resting height (a person
        looks at the nut, not at the hand); the aim off by about 1.5 mm."""
        hand, nut = self.view.gripper()[:3], self.view.object("nut")[:3]
        swing = Rotation.from_euler("z", turn).apply(nut - hand)
        peg = self.view.object("peg")[:3]
        target = np.array([peg[0], peg[1], self._rest + height]) - swing
        return target + self.rng.normal(0.0, 0.0015, 3) * [1, 1, 0]

    def _lined_up(self, square: bool) -> bool:
        """Whether the held nut's middle is within :data:`LINED_UP` of the peg's axis (and
        a square nut squared with the peg within its angle), as a person sees it."""
        nut, peg = self.view.object("nut"), self.view.object("peg")
        if np.linalg.norm(nut[:2] - peg[:2]) > LINED_UP[0]:
            return False
        turn = self._peg_turn() if square else 0.0
        return abs(turn) <= np.radians(LINED_UP[1])

    def _peg_top(self) -> float:
        """How high the peg's top stands over the nut's resting middle, metres."""
        model = self.unwrapped.sim.model
        geom = model.body_geomadr[self.view.objects["peg"]]
        size = model.geom_size[geom]  # a box's half sizes, a cylinder's radius, half height
        half = size[2] if model.geom_type[geom] == BOX else size[1]
        return float(self.view.object("peg")[2] + half - self._rest)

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
        if name.startswith("NutAssembly"):
            yield from self._nut_on_peg(lift, rotation, name == "NutAssemblySquare")
            return
        place = self._place(grasp)
        lift[2] = max(lift[2], place[2] + self.rng.uniform(0.08, 0.14))
        yield Waypoint(lift, rotation, CLOSE, self._speed(0.1, 0.2), 0, 0.02)
        over = np.array([place[0], place[1], lift[2]])
        yield Waypoint(over, rotation, CLOSE, self._speed(), 0, 0.012)
        yield Waypoint(place, rotation, CLOSE, self._speed(0.05, 0.1), 2, 0.006)
        yield Waypoint(place, rotation, OPEN, 0.05, int(self.rng.integers(8, 14)), 0.01)
        away = place + [0.0, 0.0, self.rng.uniform(0.1, 0.15)]
        yield Waypoint(away, rotation, OPEN, self._speed(0.1, 0.2), 200)

    def _nut_on_peg(self, lift: np.ndarray, rotation: Rotation, square: bool):
        """The held nut lifted, carried over its peg and put down onto it, as a person
        watching the nut does: turned (:meth:`_carry_turn`) and aimed from where the nut
        hangs in the fingers (it swings and turns a little in them), held just over the
        peg's top until it is lined up with the peg (:meth:`_lined_up`), then down until the
        peg is in the nut's hole (a nut that catches on the peg's top is lifted back and
        aimed again: at most :data:`NUT_TRIES` tries), and down the peg."""
        self._rest = float(self.view.object("nut")[2])
        top = self._peg_top()
        lift[2] = max(lift[2], self._rest + top + self.rng.uniform(0.08, 0.14))
        yield Waypoint(lift, rotation, CLOSE, self._speed(0.1, 0.2), 0, 0.02)
        turn = self._carry_turn(square)
        rotation = _turned(rotation, turn)
        over = self._over_peg(lift[2] - self._rest, turn)
        yield Waypoint(over, rotation, CLOSE, self._speed(), 0, 0.012)
        clear = top + self.rng.uniform(0.02, 0.035)
        depth = top - self.rng.uniform(0.01, 0.02)  # the nut's middle below the peg's top
        for _ in range(NUT_TRIES):
            for _ in range(NUT_TRIES):  # over the peg's top, aimed until the nut is over it
                yield Waypoint(
                    self._over_peg(clear), rotation, CLOSE, self._speed(0.05, 0.1), 5, 0.004
                )
                if self._lined_up(square):
                    break
            into = self._over_peg(depth)
            yield Waypoint(into, rotation, CLOSE, self._speed(0.04, 0.08), 2, 0.005)
            if self.view.object("nut")[2] < self._rest + top - 0.005:  # the peg in its hole
                break
        # down the peg, held: robosuite judges the nut placed while the hand still holds it
        # (the grip is 5-6 cm from its middle), and the demonstration ends there, as Lift's
        # ends holding the cube; a nut that sticks on the way is let go to drop into place
        down = self._over_peg(0.005)
        yield Waypoint(down, rotation, CLOSE, self._speed(0.04, 0.08), 20, 0.006)
        yield Waypoint(down, rotation, OPEN, 0.05, int(self.rng.integers(8, 14)), 0.01)
        away = down + [0.0, 0.0, self.rng.uniform(0.1, 0.15)]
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
