"""The simulated teacher: minimum-jerk hand paths, a human hand's imprecision, the grasp.

Defaults (:class:`Teacher`, :class:`Grasp`):

Goal imprecision
    The teacher knows the true goal rule and aims at it; where the hand ends up is
    Gaussian about the intended gripper pose: sigma = 3 mm per axis in position and
    2° in yaw (about the torso's z axis).
Comfortable yaw
    Where the rule leaves the gripper's yaw free (every built-in action), the
    teacher picks ``U(-10°, 10°)`` in the torso frame.
Path
    Duration ``U(3, 5)`` s, sampled at 10 Hz (the duration is rounded to whole
    samples).  Positions follow a minimum-jerk profile (zero velocity and
    acceleration at both ends).  A *place* passes through a via-point at mid-time,
    ``U(8, 10)`` cm above the midpoint of the straight line; the path through it is
    the exact minimum-jerk solution with an interior via-point (Flash and Hogan,
    1985): a quintic plus ``c (tau - tau_v)_+^5``.  A *reach* goes straight.  Both
    get a smooth lateral wobble, ``a1 sin(pi s) + a2 sin(2 pi s)`` perpendicular
    to the path in the table plane with ``a1 ~ N(0, 1 cm)``, ``a2 ~ N(0, 0.5 cm)``
    and ``s`` the minimum-jerk phase, so it vanishes at both ends.  The orientation
    is slerped from start to goal along the same phase.
Grasp
    A held object's pose in the gripper frame is ``(0, 0, -0.07)`` m with jitter
    sigma = (3, 3, 2) mm and 3° of yaw, drawn once per demonstration (and once per
    test case: the robot's own grasp).  The object moves rigidly with the gripper,
    ``T_object = T_gripper * T_grasp``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from ..poses import compose, pose_from_xyz_yaw


def minimum_jerk_phase(tau: np.ndarray) -> np.ndarray:
    """The minimum-jerk phase ``s = 10 tau^3 - 15 tau^4 + 6 tau^5`` of ``tau in [0, 1]``."""
    tau = np.asarray(tau, dtype=float)
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)


def minimum_jerk(
    start: np.ndarray,
    goal: np.ndarray,
    tau: np.ndarray,
    via: np.ndarray | None = None,
    via_time: float = 0.5,
) -> np.ndarray:
    """Minimum-jerk positions from ``start`` to ``goal`` (optionally through ``via``).

    Parameters
    ----------
    start, goal : ndarray, shape (D,)
        Rest (zero velocity and acceleration) at both ends.
    tau : ndarray, shape (T,)
        Normalised times in ``[0, 1]``.
    via : ndarray, shape (D,), optional
        A point the path passes through at normalised time ``via_time``.

    Returns
    -------
    ndarray, shape (T, D)
        Without ``via``, ``start + s (goal - start)``; with it, the quintic plus
        ``c (tau - via_time)_+^5`` that meets all seven conditions, which is the
        minimiser of the integrated squared jerk (Flash and Hogan, 1985).
    """
    start, goal, tau = (np.asarray(a, dtype=float) for a in (start, goal, tau))
    if via is None:
        return start + minimum_jerk_phase(tau)[:, None] * (goal - start)
    tv, rest = via_time, 1.0 - via_time
    conditions = np.array(
        [
            [1, 0, 0, 0, 0, 0, 0],  # x(0)
            [0, 1, 0, 0, 0, 0, 0],  # x'(0)
            [0, 0, 2, 0, 0, 0, 0],  # x''(0)
            [1, 1, 1, 1, 1, 1, rest**5],  # x(1)
            [0, 1, 2, 3, 4, 5, 5 * rest**4],  # x'(1)
            [0, 0, 2, 6, 12, 20, 20 * rest**3],  # x''(1)
            [1, tv, tv**2, tv**3, tv**4, tv**5, 0],  # x(via_time)
        ],
        dtype=float,
    )
    zero = np.zeros_like(start)
    values = np.stack([start, zero, zero, goal, zero, zero, np.asarray(via, float)])
    coefficients = np.linalg.solve(conditions, values)  # (7, D)
    basis = np.stack([tau**k for k in range(6)] + [np.clip(tau - tv, 0.0, None) ** 5], axis=1)
    return basis @ coefficients


@dataclass(frozen=True)
class Grasp:
    """How a held object sits in the gripper: nominal offset and per-grasp jitter."""

    offset: tuple[float, float, float] = (0.0, 0.0, -0.07)
    position_sigma: tuple[float, float, float] = (0.003, 0.003, 0.002)
    yaw_sigma: float = 3.0  # degrees

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        """A grasp: the held object's pose ``(7,)`` in the gripper frame."""
        position = np.asarray(self.offset) + rng.normal(0.0, self.position_sigma)
        return pose_from_xyz_yaw(position, np.deg2rad(rng.normal(0.0, self.yaw_sigma)))


@dataclass(frozen=True)
class Teacher:
    """The human teacher's hand: imprecision, preferred yaw and path shape."""

    position_sigma: float = 0.003  # metres per axis
    yaw_sigma: float = 2.0  # degrees
    comfortable_yaw: float = 10.0  # degrees, half-width of the uniform choice
    duration: tuple[float, float] = (3.0, 5.0)  # seconds
    rate: float = 10.0  # Hz
    lift: tuple[float, float] = (0.08, 0.10)  # metres above the straight line
    wobble: float = 0.01  # metres, sigma of the first lateral mode

    def choose_yaw(self, rng: np.random.Generator) -> float:
        """A yaw (radians) the teacher finds comfortable, in the torso frame."""
        return float(np.deg2rad(rng.uniform(-self.comfortable_yaw, self.comfortable_yaw)))

    def imprecise(self, goal: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Where the hand really ends when aiming at ``goal`` ``(7,)``."""
        position = goal[:3] + rng.normal(0.0, self.position_sigma, size=3)
        turn = Rotation.from_euler("z", np.deg2rad(rng.normal(0.0, self.yaw_sigma)))
        rotation = turn * Rotation.from_quat(goal[3:])
        return np.concatenate([position, rotation.as_quat()])

    def path(
        self, start: np.ndarray, goal: np.ndarray, rng: np.random.Generator, lifted: bool
    ) -> tuple[np.ndarray, np.ndarray]:
        """A hand path from ``start`` to ``goal`` (poses ``(7,)``).

        Returns
        -------
        times : ndarray, shape (T,)
            Seconds from 0, at :attr:`rate`.
        poses : ndarray, shape (T, 7)
            The first row is ``start``, the last ``goal`` (exactly).
        """
        samples = int(round(rng.uniform(*self.duration) * self.rate)) + 1
        times = np.arange(samples) / self.rate
        tau = times / times[-1]
        s = minimum_jerk_phase(tau)
        p0, p1 = start[:3], goal[:3]
        via = None
        if lifted:
            via = (p0 + p1) / 2 + np.array([0.0, 0.0, rng.uniform(*self.lift)])
        position = minimum_jerk(p0, p1, tau, via)
        planar = p1[:2] - p0[:2]
        norm = np.linalg.norm(planar)
        side = np.array([-planar[1], planar[0], 0.0]) / norm if norm > 1e-6 else np.eye(3)[1]
        a1, a2 = rng.normal(0.0, [self.wobble, self.wobble / 2])
        position = position + (a1 * np.sin(np.pi * s) + a2 * np.sin(2 * np.pi * s))[:, None] * side
        ends = Rotation.from_quat(np.stack([start[3:], goal[3:]]))
        rotation = Slerp([0.0, 1.0], ends)(s)
        poses = np.concatenate([position, rotation.as_quat()], axis=1)
        poses[0], poses[-1] = start, goal
        return times, poses


def carried(gripper: np.ndarray, grasp: np.ndarray) -> np.ndarray:
    """Poses ``(..., 7)`` of an object held with ``grasp`` ``(7,)`` by a gripper at ``gripper``."""
    return compose(gripper, grasp)
