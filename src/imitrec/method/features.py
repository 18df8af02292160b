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

from collections.abc import Iterable
from dataclasses import dataclass
from operator import attrgetter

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


#: The order of :class:`Feature` (its dataclass order), as a key of C-level tuples.
feature_order = attrgetter("function", "entity", "reference")


class FeatureIndex:
    """Every feature a fit may build, numbered: the id of ``function(entity | reference)``.

    With ``E`` entities and functions numbered ``0..``, the id is
    ``(function * (E + 1) + reference) * E + entity``, ``reference = E`` for none (a
    property), so that the ids of whole arrays of bindings are computed at once and a
    candidate is an array of ids (:class:`~imitrec.method.templates.CandidateArrays`);
    a :class:`Feature` is built once per id, when it is first asked for.

    Parameters
    ----------
    entity_names : list of str
        The entities (their indices are those of the id).
    functions : iterable of str
        The feature functions besides :data:`POSE_FUNCTIONS` (properties,
        ``"property:<key>"``).
    """

    def __init__(self, entity_names: list[str], functions: Iterable[str] = ()):
        self.entity_names = list(entity_names)
        self.entity = {name: i for i, name in enumerate(self.entity_names)}
        self.functions = list(dict.fromkeys([*POSE_FUNCTIONS, *functions]))
        self.function = {name: i for i, name in enumerate(self.functions)}
        self._features: dict[int, Feature] = {}

    def ids(self, function, entity, reference) -> np.ndarray:
        """Ids of broadcastable integer arrays: function, entity and reference (-1: none)."""
        n = len(self.entity_names)
        reference = np.where(np.asarray(reference) < 0, n, reference)
        return (np.asarray(function) * (n + 1) + reference) * n + np.asarray(entity)

    def parts(self, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(function, entity, reference)`` integer arrays of ``ids`` (reference -1: none)."""
        n = len(self.entity_names)
        ids = np.asarray(ids)
        rest = ids // n
        reference = rest % (n + 1)
        return rest // (n + 1), ids % n, np.where(reference == n, -1, reference)

    def features(self, ids) -> list[Feature]:
        """The :class:`Feature` of every id (one object per id: the same for the same id)."""
        ids = ids.tolist() if isinstance(ids, np.ndarray) else list(ids)
        known = self._features
        new = [i for i in dict.fromkeys(ids) if i not in known]
        if new:
            names, functions = self.entity_names, self.functions
            parts = (p.tolist() for p in self.parts(np.array(new, dtype=int)))
            for i, function, entity, reference in zip(new, *parts, strict=True):
                known[i] = Feature(
                    functions[function], names[entity], None if reference < 0 else names[reference]
                )
        return [known[i] for i in ids]

    def in_order(self, ids: np.ndarray) -> np.ndarray:
        """``ids`` sorted as their features sort (function, entity, reference names)."""
        function, entity, reference = self.parts(ids)
        rank_function = _ranks(self.functions)
        rank_entity = _ranks(self.entity_names)
        # a reference is compared only between features of the same function and entity,
        # so both have one or neither (a property): none may rank anywhere
        keys = (np.where(reference < 0, -1, rank_entity[reference]), rank_entity[entity])
        return np.asarray(ids)[np.lexsort((*keys, rank_function[function]))]


def _ranks(names: list[str]) -> np.ndarray:
    """Rank of every name among ``names`` sorted (as Python sorts strings)."""
    out = np.empty(len(names), dtype=int)
    out[sorted(range(len(names)), key=names.__getitem__)] = np.arange(len(names))
    return out


def pose_feature_components(relative: np.ndarray, components=range(7)) -> np.ndarray:
    """``[x, y, z, yaw, dist, roll, pitch]`` ``(..., 7)`` of relative poses given as
    matrices ``(..., 4, 4)``.

    With ``R = Rz(yaw) Ry(pitch) Rx(roll)`` (intrinsic ``ZYX``):
    ``pitch = atan2(-R_20, sqrt(R_21^2 + R_22^2))`` in ``[-pi/2, pi/2]`` and
    ``roll = atan2(R_21, R_22)``; radians.  Only the ``components`` asked for (indices
    into :data:`POSE_FUNCTIONS`) are computed; the others are NaN.
    """
    wanted = set(components)
    out = np.full(relative.shape[:-2] + (7,), np.nan)
    for k in wanted & {0, 1, 2}:
        out[..., k] = relative[..., k, 3]
    if 3 in wanted:
        out[..., 3] = yaw_of_matrix(relative)
    if 4 in wanted:
        out[..., 4] = np.linalg.norm(relative[..., :3, 3], axis=-1)
    if 5 in wanted:
        out[..., 5] = np.arctan2(relative[..., 2, 1], relative[..., 2, 2])
    if 6 in wanted:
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
        self._build(
            [f.function for f in self.features],
            [f.entity for f in self.features],
            [f.reference for f in self.features],
            entity_names,
            properties,
        )

    @classmethod
    def of_ids(
        cls, index: FeatureIndex, ids: np.ndarray, entity_names: list[str], properties: dict
    ) -> FeatureTable:
        """The table of the features ``ids`` of ``index`` (their :class:`Feature` objects
        are made only if :attr:`features` is read)."""
        table = cls.__new__(cls)
        function, entity, reference = (p.tolist() for p in index.parts(ids))
        names = [*index.entity_names, None]  # reference -1: none
        table._index, table._ids = index, ids
        table._build(
            [index.functions[f] for f in function],
            [names[e] for e in entity],
            [names[r] for r in reference],
            entity_names,
            properties,
        )
        return table

    def take(self, columns: np.ndarray) -> FeatureTable:
        """The table of this one's pose features at ``columns`` (a decision's context)."""
        if "_ids" in self.__dict__:
            return FeatureTable.of_ids(self._index, self._ids[columns], self.entity_names, {})
        return FeatureTable([self.features[i] for i in columns], self.entity_names, {})

    def copy(self) -> FeatureTable:
        """The same table with its own codes of categories (which grow as new values are
        seen); the rest, never changed after it is built, shared."""
        table = FeatureTable.__new__(FeatureTable)
        table.__dict__.update(self.__dict__)
        table.categories = {column: list(codes) for column, codes in self.categories.items()}
        return table

    def __getattr__(self, name: str):
        if name == "features" and "_ids" in self.__dict__:  # made on first use (of_ids)
            self.features = self._index.features(self._ids)
            return self.features
        raise AttributeError(name)

    def _build(self, functions, entities, references, entity_names, properties) -> None:
        """The columns' indices from every feature's function, entity and reference names."""
        self.entity_names = list(entity_names)
        index = {name: i for i, name in enumerate(entity_names)}
        is_property = {f: f.startswith("property:") for f in set(functions)}
        self._entity_index = np.array([index[e] for e in entities], dtype=int)
        self._property_columns = [i for i, f in enumerate(functions) if is_property[f]]
        pose = [i for i, f in enumerate(functions) if not is_property[f]]
        self._pose_columns = np.array(pose, dtype=int)
        entity = self._entity_index.tolist()
        of_feature = [(entity[i], index[references[i]]) for i in pose]
        # the ordered pairs some feature needs (sorted), and each feature's pair
        pairs = sorted(set(of_feature))
        pair_index = {pair: p for p, pair in enumerate(pairs)}
        self._pair = np.array([pair_index[pair] for pair in of_feature], dtype=int)
        # only the entities some pair needs are turned into matrices
        used = sorted({e for pair in pairs for e in pair})
        local = {e: i for i, e in enumerate(used)}
        self._used = np.array(used, dtype=int)
        self._a = np.array([local[a] for a, _ in pairs], dtype=int)
        self._b = np.array([local[b] for _, b in pairs], dtype=int)
        self._c = np.array([POSE_INDEX[functions[i]] for i in pose], dtype=int)
        self._components = np.unique(self._c).tolist()
        self._width = len(functions)
        self.categories: dict[int, list] = {}
        kind = {f: ANGLE if f in ANGLE_FUNCTIONS else LENGTH for f in is_property}
        self.kinds = [kind[f] for f in functions]
        self._property_values = {}
        self._property_keys = {}
        for i in self._property_columns:
            key = functions[i].removeprefix("property:")
            value = properties.get(entities[i], {}).get(key)
            self.kinds[i] = Feature(functions[i], entities[i]).kind(value)
            self._property_values[i] = value
            self._property_keys[i] = (entities[i], key)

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
        out = np.full(shape + (self._width,), np.nan)
        if len(self._pose_columns):
            # only the ordered pairs some feature needs: T_b^-1 T_a (each entity inverted once)
            relative = invert_matrix(used)[..., self._b, :, :] @ used[..., self._a, :, :]
            components = pose_feature_components(relative, self._components)
            out[..., self._pose_columns] = components[..., self._pair, self._c]
        for column in self._property_columns:
            value = self._property_values[column]
            if properties is not None:
                entity, key = self._property_keys[column]
                value = properties.get(entity, {}).get(key, value)
            code = self._property_code(column, value)
            out[..., column] = np.where(present[..., self._entity_index[column]], code, np.nan)
        return out

    @property
    def kind_array(self) -> np.ndarray:
        return np.array(self.kinds)
