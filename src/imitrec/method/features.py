"""Feature functions, Eq. (1)-(5).

A *feature* is one scalar of the feature vector ``f`` (Eq. 3): a feature function
applied to entities.

* Pairwise pose functions ``g(o1, o2)`` (Eq. 2): the pose of ``o1`` in the frame of
  ``o2`` -- ``x``, ``y``, ``z`` (metres), ``yaw`` (radians, on the circle) -- and the
  distance ``dist`` between them.  Pairs are ordered.  Named ``rel_x(cup|coaster)``.
  The tilt, ``roll`` and ``pitch`` (the other two angles of the ``ZYX`` Euler
  decomposition whose first is ``yaw``, so that the three give the whole
  orientation), is a feature only where a template or the ``tilt`` option asks
  for it (the paper's features are x, y, z and yaw).
* Unary pose functions ``f(o)`` (Eq. 1): the same with ``o2`` the robot reference
  frame, named ``pos_x(gripper)``.  Internally they *are* ``g(o, robot)``: the robot
  frame is an entity with the identity pose (see :mod:`imitrec.scene`).
* Unary property functions: an object's declared property (``color(cup)``), a
  category when it is a string or a boolean, a number otherwise.

A demonstration contributes its start and end feature vectors (Eq. 5); the
functions here compute them for every demonstration and entity pair at once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..poses import invert_matrix, matrix_from_pose, pose_is_missing, yaw_of_matrix

#: Components of the pairwise pose function, in the order of the last axis of
#: :func:`pairwise_pose_features`.
POSE_FUNCTIONS = ("x", "y", "z", "yaw", "dist", "roll", "pitch")
POSE_INDEX = {name: i for i, name in enumerate(POSE_FUNCTIONS)}

LENGTH, ANGLE, CATEGORY, NUMBER = "length", "angle", "category", "number"
ANGLE_FUNCTIONS = ("yaw", "roll", "pitch")
TILT_FUNCTIONS = ("roll", "pitch")


@dataclass(frozen=True, order=True)
class Feature:
    """One feature dimension: ``function(entity | reference)``.

    ``function`` is one of :data:`POSE_FUNCTIONS` or ``"property:<key>"``;
    ``reference`` is the entity whose frame the pose is expressed in (the robot
    frame for unary features) and ``None`` for properties.
    """

    function: str
    entity: str
    reference: str | None = None

    @property
    def is_property(self) -> bool:
        return self.function.startswith("property:")

    def kind(self, property_value=None) -> str:
        """``"length"``, ``"angle"``, ``"category"`` or ``"number"``."""
        if self.is_property:
            return (
                NUMBER
                if isinstance(property_value, int | float) and not isinstance(property_value, bool)
                else CATEGORY
            )
        return ANGLE if self.function in ANGLE_FUNCTIONS else LENGTH

    def name(self, robot_frame: str) -> str:
        """The readable name: ``rel_x(cup|coaster)``, ``pos_yaw(gripper)``, ``color(cup)``."""
        if self.is_property:
            return f"{self.function.removeprefix('property:')}({self.entity})"
        if self.reference == robot_frame:
            prefix = "dist" if self.function == "dist" else f"pos_{self.function}"
            return f"{prefix}({self.entity})"
        prefix = "dist" if self.function == "dist" else f"rel_{self.function}"
        return f"{prefix}({self.entity}|{self.reference})"


def pose_feature_components(relative: np.ndarray) -> np.ndarray:
    """``[x, y, z, yaw, dist, roll, pitch]`` ``(..., 7)`` of relative poses given as
    matrices ``(..., 4, 4)``.

    With ``R = Rz(yaw) Ry(pitch) Rx(roll)`` (intrinsic ``ZYX``):
    ``pitch = atan2(-R_20, sqrt(R_21^2 + R_22^2))`` in ``[-pi/2, pi/2]`` and
    ``roll = atan2(R_21, R_22)``; radians.
    """
    out = np.empty(relative.shape[:-2] + (7,))
    out[..., :3] = relative[..., :3, 3]
    out[..., 3] = yaw_of_matrix(relative)
    out[..., 4] = np.linalg.norm(relative[..., :3, 3], axis=-1)
    out[..., 5] = np.arctan2(relative[..., 2, 1], relative[..., 2, 2])
    out[..., 6] = np.arctan2(
        -relative[..., 2, 0], np.hypot(relative[..., 2, 1], relative[..., 2, 2])
    )
    return out


def pairwise_pose_features(poses: np.ndarray) -> np.ndarray:
    """Every ordered pairwise pose feature, Eq. (2).

    Parameters
    ----------
    poses : ndarray, shape (..., E, 7)
        Poses of ``E`` entities in the robot frame (NaN where missing).

    Returns
    -------
    ndarray, shape (..., E, E, 7)
        ``out[..., a, b, :]`` is ``[x, y, z, yaw, dist, roll, pitch]`` of entity ``a``
        in the frame of entity ``b``; NaN where either is missing.
    """
    matrices = matrix_from_pose(poses)
    relative = invert_matrix(matrices)[..., None, :, :, :] @ matrices[..., :, None, :, :]
    return pose_feature_components(relative)


class FeatureTable:
    """Evaluates a fixed list of features on pose arrays, vectorised.

    Parameters
    ----------
    features : list of Feature
    entity_names : list of str
        The entity order of the pose arrays passed to :meth:`values`.
    properties : dict of str to dict
        Per entity, its declared properties (for property features).

    Attributes
    ----------
    kinds : list of str, length F
        The kind of every feature (see :meth:`Feature.kind`).
    """

    def __init__(self, features: list[Feature], entity_names: list[str], properties: dict):
        self.features = list(features)
        self.entity_names = list(entity_names)
        index = {name: i for i, name in enumerate(entity_names)}
        pose_features = [(i, f) for i, f in enumerate(self.features) if not f.is_property]
        self._pose_columns = np.array([i for i, _ in pose_features], dtype=int)
        pairs = sorted({(index[f.entity], index[f.reference]) for _, f in pose_features})
        pair_index = {pair: p for p, pair in enumerate(pairs)}
        # only the entities some pair needs are turned into matrices
        self._used = np.array(sorted({e for pair in pairs for e in pair}), dtype=int)
        local = {e: i for i, e in enumerate(self._used)}
        self._a = np.array([local[a] for a, _ in pairs], dtype=int)
        self._b = np.array([local[b] for _, b in pairs], dtype=int)
        self._pair = np.array(
            [pair_index[(index[f.entity], index[f.reference])] for _, f in pose_features], dtype=int
        )
        self._c = np.array([POSE_INDEX[f.function] for _, f in pose_features], dtype=int)
        self._entity_index = np.array([index[f.entity] for f in self.features], dtype=int)
        self._property_columns = [i for i, f in enumerate(self.features) if f.is_property]
        self.categories: dict[int, list] = {}
        self.kinds = []
        self._property_values = {}
        for i, f in enumerate(self.features):
            value = None
            if f.is_property:
                value = properties.get(f.entity, {}).get(f.function.removeprefix("property:"))
            kind = f.kind(value)
            self.kinds.append(kind)
            if f.is_property:
                self._property_values[i] = value

    def _property_code(self, column: int, value) -> float:
        if value is None:
            return np.nan
        if self.kinds[column] == NUMBER:
            return float(value)
        codes = self.categories.setdefault(column, [])
        if value not in codes:
            codes.append(value)
        return float(codes.index(value))

    def values(self, poses: np.ndarray, properties: dict | None = None) -> np.ndarray:
        """Feature values ``(..., F)`` from poses ``(..., E, 7)`` (Eq. 3).

        ``properties`` overrides the declared properties (a scene's own
        declarations); properties do not change over time.
        """
        poses = np.asarray(poses, dtype=float)
        used = matrix_from_pose(poses[..., self._used, :]) if len(self._pose_columns) else None
        present = ~pose_is_missing(poses) if self._property_columns else None
        return self._values(poses.shape[:-2], used, present, properties)

    def values_from_matrices(
        self, matrices: np.ndarray, properties: dict | None = None
    ) -> np.ndarray:
        """:meth:`values` from homogeneous matrices ``(..., E, 4, 4)`` (NaN where missing)."""
        present = ~np.isnan(matrices[..., :3, 3]).any(axis=-1)
        used = matrices[..., self._used, :, :]
        return self._values(matrices.shape[:-3], used, present, properties)

    def _values(self, shape, used, present, properties) -> np.ndarray:
        out = np.full(shape + (len(self.features),), np.nan)
        if len(self._pose_columns):
            # only the ordered pairs some feature needs: T_b^-1 T_a
            relative = invert_matrix(used[..., self._b, :, :]) @ used[..., self._a, :, :]
            components = pose_feature_components(relative)
            out[..., self._pose_columns] = components[..., self._pair, self._c]
        for column in self._property_columns:
            value = self._property_values[column]
            if properties is not None:
                f = self.features[column]
                key = f.function.removeprefix("property:")
                value = properties.get(f.entity, {}).get(key, value)
            code = self._property_code(column, value)
            out[..., column] = np.where(present[..., self._entity_index[column]], code, np.nan)
        return out

    @property
    def kind_array(self) -> np.ndarray:
        return np.array(self.kinds)
