"""Detection of the held object: the object rigidly attached to the gripper.

The ``held`` role of a template is bound to the object that stays rigidly attached
to an end effector throughout the demonstrations -- detected from the poses, never
declared.  Marker noise of several millimetres and degrees moves an attached
object's pose in the gripper frame a little at every sample, so rigidity is
judged on the root mean square deviation of that relative pose from its mean,
per demonstration, against tolerances well above the noise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from ..poses import (
    invert_matrix,
    matrix_from_pose,
    pose_is_missing,
    relative_pose,
    weighted_mean_pose,
)
from ..scene import DemonstrationSet


@dataclass(frozen=True)
class HeldDetection:
    """Tolerances of the held-object test.

    Parameters
    ----------
    tolerance_length : float
        Largest RMS deviation (metres) of the object's position in the gripper frame.
    tolerance_angle : float
        Largest RMS deviation (degrees) of its orientation in the gripper frame.
    min_travel : float
        The object must move at least this far (metres, start to end, robot frame)
        in at least one demonstration: an object that never moves is not held.
    """

    tolerance_length: float = 0.03
    tolerance_angle: float = 15.0
    min_travel: float = 0.05

    def deviation(self, track: np.ndarray, gripper: np.ndarray) -> tuple[float, float]:
        """RMS position (m) and angle (deg) deviation of ``track`` in the gripper frame.

        ``track`` and ``gripper`` are ``(T, 7)``; samples where either is missing are
        ignored.  Returns ``(inf, inf)`` with fewer than two common samples.
        """
        seen = ~pose_is_missing(track) & ~pose_is_missing(gripper)
        if seen.sum() < 2:
            return np.inf, np.inf
        rel = relative_pose(track[seen], gripper[seen])
        position = rel[:, :3] - rel[:, :3].mean(axis=0)
        rotations = Rotation.from_quat(rel[:, 3:])
        angles = (rotations.mean().inv() * rotations).magnitude()
        return (
            float(np.sqrt((position**2).sum(axis=1).mean())),
            float(np.degrees(np.sqrt((angles**2).mean()))),
        )

    def detect(self, demos: DemonstrationSet) -> dict[str, str | None]:
        """The held object of every end effector (``None`` if it holds nothing).

        An object is held by an end effector iff in every demonstration where both
        are seen its pose in the gripper frame deviates less than the tolerances,
        and it travels at least :attr:`min_travel` in one of them.  If several
        objects qualify, the one with the smallest mean position deviation wins.
        """
        out: dict[str, str | None] = {}
        objects = [n for n, e in demos.entities.items() if e.kind == "object"]
        for gripper, entity in demos.entities.items():
            if entity.kind != "end_effector":
                continue
            best, best_deviation = None, np.inf
            for obj in objects:
                deviations, travel, rigid = [], 0.0, True
                for demo in demos.demonstrations:
                    track = demo.poses.get(obj)
                    hand = demo.poses.get(gripper)
                    if track is None or hand is None:
                        continue
                    length, angle = self.deviation(track, hand)
                    if not np.isfinite(length):
                        continue
                    if length > self.tolerance_length or angle > self.tolerance_angle:
                        rigid = False
                        break
                    deviations.append(length)
                    seen = track[~pose_is_missing(track)]
                    travel = max(travel, float(np.linalg.norm(seen[-1, :3] - seen[0, :3])))
                if rigid and deviations and travel >= self.min_travel:
                    mean = float(np.mean(deviations))
                    if mean < best_deviation:
                        best, best_deviation = obj, mean
            out[gripper] = best
        return out

    def held_in_each(self, demos: DemonstrationSet, gripper: str) -> list[str | None]:
        """Per demonstration, the object ``gripper`` holds in it (``None``: nothing).

        The test of :meth:`detect` applied to each demonstration alone: the object
        stays within the tolerances in the gripper frame and travels at least
        :attr:`min_travel` in that demonstration; among several, the smallest mean
        position deviation.  Tells a different object held from one demonstration to
        the next (:mod:`imitrec.method.property_roles`).
        """
        objects = [n for n, e in demos.entities.items() if e.kind == "object"]
        out: list[str | None] = []
        for demo in demos.demonstrations:
            hand = demo.poses.get(gripper)
            best, best_deviation = None, np.inf
            for obj in objects:
                track = demo.poses.get(obj)
                if track is None or hand is None:
                    continue
                length, angle = self.deviation(track, hand)
                if not (length <= self.tolerance_length and angle <= self.tolerance_angle):
                    continue
                seen = track[~pose_is_missing(track)]
                travel = float(np.linalg.norm(seen[-1, :3] - seen[0, :3]))
                if travel >= self.min_travel and length < best_deviation:
                    best, best_deviation = obj, length
            out.append(best)
        return out


@dataclass(frozen=True)
class GraspPrior:
    """What the demonstrations say about how the held object sits in the gripper.

    Attributes
    ----------
    mean : ndarray, shape (7,)
        Mean grasp (the object's pose in the gripper frame) over the demonstrations.
    between : ndarray, shape (4,)
        Variance of the per-demonstration grasps: x, y, z (m^2) and angle (rad^2).
    noise : ndarray, shape (4,)
        Variance of one observation around its demonstration's grasp (marker noise),
        from the sample-to-sample scatter within the demonstrations.
    """

    mean: np.ndarray
    between: np.ndarray
    noise: np.ndarray

    def fuse(self, observed: np.ndarray) -> np.ndarray:
        """The grasp ``(..., 7)`` given one observation ``(..., 7)`` (or one per scene):
        precision-weighted with the prior.

        Per position axis ``g = (g_obs / noise + g_prior / between) / (1/noise + 1/between)``;
        the rotation is the weighted mean of the two with the angle precisions.
        """
        observed = np.asarray(observed, dtype=float)
        floor = 1e-12
        w_obs = 1.0 / np.maximum(self.noise, floor)
        w_prior = 1.0 / np.maximum(self.between, floor)
        position = (observed[..., :3] * w_obs[:3] + self.mean[:3] * w_prior[:3]) / (
            w_obs[:3] + w_prior[:3]
        )
        both = np.stack([observed, np.broadcast_to(self.mean, observed.shape)])
        rotation = weighted_mean_pose(both, np.array([w_obs[3], w_prior[3]]))[..., 3:]
        return np.concatenate([position, rotation], axis=-1)


def grasp_prior(demos: DemonstrationSet, gripper: str, held: str) -> GraspPrior | None:
    """Statistics of the grasp of ``held`` by ``gripper`` over the raw demonstrations.

    ``None`` with fewer than two demonstrations that show both for two samples.
    """
    means, positions, angles = [], [], []
    for demo in demos.demonstrations:
        track, hand = demo.poses.get(held), demo.poses.get(gripper)
        if track is None or hand is None:
            continue
        seen = ~pose_is_missing(track) & ~pose_is_missing(hand)
        if seen.sum() < 2:
            continue
        rel = relative_pose(track[seen], hand[seen])
        rotations = Rotation.from_quat(rel[:, 3:])
        mean_rotation = rotations.mean()
        means.append(np.concatenate([rel[:, :3].mean(axis=0), mean_rotation.as_quat()]))
        positions.append(rel[:, :3] - rel[:, :3].mean(axis=0))
        angles.append((mean_rotation.inv() * rotations).magnitude())
    if len(means) < 2:
        return None
    means = np.array(means)
    rotations = Rotation.from_quat(means[:, 3:])
    mean_rotation = rotations.mean()
    between = np.concatenate(
        [means[:, :3].var(axis=0), [((mean_rotation.inv() * rotations).magnitude() ** 2).mean()]]
    )
    residual = np.concatenate(positions)
    scatter = np.concatenate(angles)
    noise = np.concatenate([(residual**2).mean(axis=0), [(scatter**2).mean() / 3.0]])
    # a rotation's angle error spreads over three axes; compare like with like
    between[3] = between[3] / 3.0
    mean = np.concatenate([means[:, :3].mean(axis=0), mean_rotation.as_quat()])
    return GraspPrior(mean, between, noise)


@dataclass(frozen=True)
class DemonstratedGrasp:
    """Where the demonstrations hold an end effector's held object, for checking a scene.

    Attributes
    ----------
    gripper, held : str
        The end effector and the object it holds throughout the demonstrations.
    mean : ndarray, shape (3,)
        Mean position of the object in the gripper frame over every sample of every
        demonstration that shows both (the file's length unit).
    radius : float
        Largest distance of a demonstration's mean grasp position from ``mean``.
    tolerance : float
        How far a scene's grasp may stray beyond ``radius`` and still be the same
        grasp: twice :attr:`HeldDetection.tolerance_length` (6 cm by default), above
        marker noise (the simulator's grasps stray up to 4.2 cm with three times its noise).
    """

    gripper: str
    held: str
    mean: np.ndarray
    radius: float
    tolerance: float

    def offsets(self, gripper: np.ndarray, held: np.ndarray) -> np.ndarray:
        """How far ``(...)`` the held object's position in the gripper frame lies from
        :attr:`mean`, for poses given as matrices ``(..., 4, 4)`` (several scenes at once)."""
        position = (invert_matrix(gripper) @ held)[..., :3, 3]
        return np.linalg.norm(position - self.mean, axis=-1)

    def check(self, scene) -> None:
        """Raise :class:`~imitrec.errors.InputError` if ``scene`` shows the object out of the grasp.

        The demonstrations of a single motion (no openings) start with the object in
        the gripper, and reproducing them maps where *they* put it: with the object
        elsewhere (on the table, 40 cm away) the gripper would be sent to a goal that
        carries nothing.  A scene that does not show both entities is not checked.
        """
        gripper, held = scene.poses.get(self.gripper), scene.poses.get(self.held)
        if gripper is None or held is None:
            return
        off = float(self.offsets(*matrix_from_pose(np.stack([gripper, held]))))
        error = self.error(scene, off)
        if error is not None:
            raise error

    def error(self, scene, off: float):
        """The :class:`~imitrec.errors.InputError` of :meth:`check` for a scene whose held
        object lies ``off`` from the grasp (:meth:`offsets`), or None if it is held."""
        gripper, held = scene.poses[self.gripper], scene.poses[self.held]
        allowed = self.radius + self.tolerance
        if off <= allowed:
            return None
        from ..errors import InputError, place

        distance = float(np.linalg.norm(held[:3] - gripper[:3]))
        where = place(scene.where, "poses", self.held)
        return InputError(
            scene.source,
            where,
            f"{self.held!r} is not held: it lies {distance:.3g} from {self.gripper!r}, "
            f"{off:.3g} from where every demonstration holds it (allowed {allowed:.2g}); "
            "the demonstrations start with it grasped, so grasp it first, or record the "
            "whole task with openings (then the plan grasps it)",
        )


def demonstrated_grasps(
    demos: DemonstrationSet, held: dict[str, str | None], detection: HeldDetection
) -> list[DemonstratedGrasp]:
    """One :class:`DemonstratedGrasp` per end effector that holds an object in ``demos``."""
    out = []
    for gripper, obj in held.items():
        if obj is None:
            continue
        means = []
        for demo in demos.demonstrations:
            track, hand = demo.poses.get(obj), demo.poses.get(gripper)
            if track is None or hand is None:
                continue
            seen = ~pose_is_missing(track) & ~pose_is_missing(hand)
            if seen.any():
                means.append(relative_pose(track[seen], hand[seen])[:, :3].mean(axis=0))
        if not means:
            continue
        means = np.array(means)
        mean = means.mean(axis=0)
        radius = float(np.linalg.norm(means - mean, axis=1).max())
        tolerance = 2 * detection.tolerance_length
        out.append(DemonstratedGrasp(gripper, obj, mean, radius, tolerance))
    return out
