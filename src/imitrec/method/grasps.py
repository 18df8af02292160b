"""The grasp of the held object: as the demonstrations show it, and as a scene must.

* :class:`DemonstratedGrasp` (:func:`demonstrated_grasps`) -- where the held object sits
  in the gripper over the demonstrations, against which a new scene's grasp is
  checked (a held object that is not in the gripper is refused);
* :class:`GraspPrior` (:func:`grasp_prior`, the ``grasp_prior`` option of ``robust``) --
  the demonstrations' grasp with its spread, fused with a new scene's single noisy
  observation by precision.

Both read the held object's samples in the gripper's frame that
:mod:`~imitrec.method.held` collects.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from ..poses import invert_matrix, matrix_from_pose, weighted_mean_pose
from ..scene import DemonstrationSet
from .held import HeldDetection, Segments, grasp_statistics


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


def grasp_prior(
    demos: DemonstrationSet, gripper: str, held: str, samples: Segments | None = None
) -> GraspPrior | None:
    """Statistics of the grasp of ``held`` by ``gripper`` over the raw demonstrations.

    ``None`` with fewer than two demonstrations that show both for two samples.
    ``samples``: ``Segments.collect(demos, [held], gripper)`` if already collected.
    """
    if samples is None:
        samples = Segments.collect(demos, [held], gripper)
    mean, residual, scatter = grasp_statistics(samples)
    kept = np.flatnonzero(samples.count >= 2)  # in demonstration order
    if len(kept) < 2:
        return None
    rows = np.concatenate([samples.index(s, int(samples.count[s])) for s in kept])
    means = mean[kept]
    rotations = Rotation.from_quat(means[:, 3:])
    mean_rotation = rotations.mean()
    between = np.concatenate(
        [means[:, :3].var(axis=0), [((mean_rotation.inv() * rotations).magnitude() ** 2).mean()]]
    )
    residual, scatter = residual[rows], scatter[rows]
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
    demos: DemonstrationSet,
    held: dict[str, str | None],
    detection: HeldDetection,
    collected: dict[str, Segments] | None = None,
) -> list[DemonstratedGrasp]:
    """One :class:`DemonstratedGrasp` per end effector that holds an object in ``demos``.

    ``collected``: end effector -> ``Segments.collect(demos, [held object], it)``, for
    those already collected.
    """
    out = []
    for gripper, obj in held.items():
        if obj is None:
            continue
        samples = (collected or {}).get(gripper) or Segments.collect(demos, [obj], gripper)
        means: list = [None] * len(samples.count)
        for segments, rows in samples.groups(min_count=1):
            for i, s in enumerate(segments.tolist()):
                means[s] = rows[i, :, :3].mean(axis=0)
        means = [m for m in means if m is not None]
        if not means:
            continue
        means = np.array(means)
        mean = means.mean(axis=0)
        radius = float(np.linalg.norm(means - mean, axis=1).max())
        tolerance = 2 * detection.tolerance_length
        out.append(DemonstratedGrasp(gripper, obj, mean, radius, tolerance))
    return out
