"""What the robot observes: true poses plus marker and forward-kinematics noise.

Defaults (:class:`MarkerNoise`), independent for every entity and every sample:

- objects (fiducial markers seen by the head camera): position Gaussian with
  sigma = 3 mm per axis (about 5.2 mm RMS in 3-D); rotation perturbed by a random
  rotation vector with sigma = 1.5° per axis (about 2.6° RMS angle);
- end effectors (forward kinematics): sigma = 1 mm per axis and 0.5° per axis;
- the robot frame (``torso``) is exact.

The position noise is added in the torso frame; the rotation noise is applied in
the body frame, ``R_observed = R_true * exp(omega)`` (an isotropic ``omega``, so the
distribution of the error angle does not depend on that choice).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation


@dataclass(frozen=True)
class MarkerNoise:
    """Standard deviations of the observation noise, per axis.

    Attributes
    ----------
    object_position : float
        Metres, objects.
    object_rotation : float
        Degrees (rotation-vector components), objects.
    effector_position : float
        Metres, end effectors.
    effector_rotation : float
        Degrees, end effectors.
    """

    object_position: float = 0.003
    object_rotation: float = 1.5
    effector_position: float = 0.001
    effector_rotation: float = 0.5

    def scaled(self, factor: float) -> MarkerNoise:
        """Every sigma multiplied by ``factor``."""
        return MarkerNoise(
            self.object_position * factor,
            self.object_rotation * factor,
            self.effector_position * factor,
            self.effector_rotation * factor,
        )

    def sigmas(self, kind: str) -> tuple[float, float]:
        """``(position metres, rotation degrees)`` for an entity of ``kind``."""
        if kind == "end_effector":
            return self.effector_position, self.effector_rotation
        if kind == "frame":
            return 0.0, 0.0
        return self.object_position, self.object_rotation


def perturb(
    poses: np.ndarray, position_sigma: float, rotation_sigma_deg: float, rng: np.random.Generator
) -> np.ndarray:
    """Noisy copies of the poses ``(N, 7)``: Gaussian position, random rotation vector.

    Returns
    -------
    ndarray, shape (N, 7)
    """
    poses = np.asarray(poses, dtype=float).reshape(-1, 7)
    n = poses.shape[0]
    position = poses[:, :3] + rng.normal(0.0, position_sigma, size=(n, 3))
    omega = rng.normal(0.0, np.deg2rad(rotation_sigma_deg), size=(n, 3))
    rotation = Rotation.from_quat(poses[:, 3:]) * Rotation.from_rotvec(omega)
    return np.concatenate([position, rotation.as_quat()], axis=1)


def observe(
    tracks: Mapping[str, np.ndarray],
    kinds: Mapping[str, str],
    noise: MarkerNoise,
    rng: np.random.Generator,
) -> dict[str, np.ndarray]:
    """Observed tracks: every entity's true poses ``(T, 7)`` perturbed independently.

    ``kinds`` maps entity names to their kind (``end_effector``, ``object``,
    ``frame``).  Entities are processed in the order of ``tracks`` so that the draws
    are reproducible.
    """
    names = list(tracks)
    poses = [np.asarray(tracks[name], dtype=float).reshape(-1, 7) for name in names]
    positions, omegas = [], []
    for name, track in zip(names, poses, strict=True):  # each entity's draws, in order
        position_sigma, rotation_sigma = noise.sigmas(kinds[name])
        positions.append(track[:, :3] + rng.normal(0.0, position_sigma, size=(len(track), 3)))
        omegas.append(rng.normal(0.0, np.deg2rad(rotation_sigma), size=(len(track), 3)))
    if not names:
        return {}
    # every entity's rotations perturbed in one batch (the same values as one by one)
    stacked = np.concatenate(poses)
    rotation = Rotation.from_quat(stacked[:, 3:]) * Rotation.from_rotvec(np.concatenate(omegas))
    observed = np.concatenate([np.concatenate(positions), rotation.as_quat()], axis=1)
    ends = np.cumsum([len(track) for track in poses])[:-1]
    return {
        name: part.reshape(np.shape(tracks[name]))
        for name, part in zip(names, np.split(observed, ends), strict=True)
    }
