"""Tabletop geometry shared by every scenario: the table, the workspace, object sizes.

All numbers are in the robot frame ``torso`` (PR2-like: x forward, y left, z up),
metres and degrees.

Table
    Top at ``z_table = -0.25`` m in every demonstration; at test time
    ``z_table ~ U(-0.30, -0.20)`` (±5 cm).  The usable area is
    ``x in [0.45, 0.85]``, ``y in [-0.40, 0.40]``; an object's whole footprint must
    lie inside it.
Gripper workspace (:data:`GRIPPER_WORKSPACE`, the test-time start states)
    ``x in [0.30, 0.80]``, ``y in [-0.50, 0.50]``, ``z in z_table + [0.10, 0.40]``,
    yaw in ``[-45°, 45°]``.  With a held cup the lower bound is ``z_table + 0.16``
    (:data:`HELD_WORKSPACE`) so that the cup, hanging 7 cm below the gripper,
    starts at least 4 cm above the table.
Demonstration start states (:data:`GRIPPER_DEMO_START`)
    A central sub-box: ``x in [0.40, 0.60]``, ``y in [-0.20, 0.20]``,
    ``z in z_table + [0.22, 0.34]``, yaw in ``[-15°, 15°]``.
Objects (:class:`Shape`; a resting object's pose is at ``z_table`` + half its height)
    ===========  =======================  ==========
    object       size                     height
    ===========  =======================  ==========
    coaster      radius 5 cm              5 mm
    cup          radius 4 cm              10 cm
    plate        radius 12 cm             2 cm
    fork         18 cm x 3 cm (along x)   1 cm
    box          16 cm x 8 cm (along x)   6 cm
    block        4 cm x 4 cm              4 cm
    ===========  =======================  ==========

Every true pose is a yaw-only rotation about z.  Footprints are convex polygons in
the table plane (a disc is its circumscribed 24-gon, so tests are slightly
conservative); overlap is decided by the separating-axis test.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import TypeVar

import numpy as np
from scipy.spatial.transform import Rotation

from ..poses import pose_from_xyz_yaw

TABLE_HEIGHT = -0.25
"""Table top z in the torso frame during the demonstrations (m)."""
TABLE_HEIGHT_JITTER = 0.05
"""Half-width of the uniform test-time variation of the table height (m)."""
TABLE_X = (0.45, 0.85)
TABLE_Y = (-0.40, 0.40)

_DISC_SIDES = 24

T = TypeVar("T")


def point_in(pose: np.ndarray, local) -> np.ndarray:
    """The point ``(3,)`` with coordinates ``local`` ``(3,)`` in the frame of ``pose`` ``(7,)``
    (points ``(N, 3)`` for poses ``(N, 7)``)."""
    return pose[..., :3] + Rotation.from_quat(pose[..., 3:]).apply(np.asarray(local, dtype=float))


def _number(value):
    """A float for one pose's value, the array ``(N,)`` for a batch's."""
    return float(value) if np.ndim(value) == 0 else value


@dataclass(frozen=True)
class Shape:
    """The size of a rigid object: a cylinder (``radius``) or a box (``length`` x ``width``).

    ``length`` runs along the object's own x axis, ``width`` along its y axis; the
    pose of an object is at the centre of its volume.
    """

    height: float
    radius: float | None = None
    length: float | None = None
    width: float | None = None

    def outline(self, pose: np.ndarray) -> np.ndarray:
        """Footprint polygon ``(N, 2)`` of the object at ``pose`` ``(7,)``, in the table plane."""
        rotation = Rotation.from_quat(pose[3:])
        return (rotation.apply(_local_outline(self)) + pose[:3])[:, :2]

    def bottom_z(self, pose: np.ndarray) -> float:
        """Height of the centre of the object's bottom face at ``pose`` ``(7,)`` (or
        ``(N,)`` at poses ``(N, 7)``)."""
        return _number(point_in(pose, [0.0, 0.0, -self.height / 2])[..., 2])

    def top_z(self, pose: np.ndarray) -> float:
        """Height of the centre of the object's top face at ``pose`` ``(7,)`` (or ``(N,)``)."""
        return _number(point_in(pose, [0.0, 0.0, self.height / 2])[..., 2])


@functools.cache
def _local_outline(shape: Shape) -> np.ndarray:
    """The footprint's corners ``(N, 3)`` in the object's own frame (the table plane):
    a disc's circumscribed polygon, a box's four corners; computed once per shape."""
    if shape.radius is not None:
        angles = np.linspace(0.0, 2 * np.pi, _DISC_SIDES, endpoint=False)
        r = shape.radius / np.cos(np.pi / _DISC_SIDES)
        local = np.stack([r * np.cos(angles), r * np.sin(angles), np.zeros_like(angles)], 1)
    else:
        hx, hy = shape.length / 2, shape.width / 2
        local = np.array([[hx, hy, 0], [-hx, hy, 0], [-hx, -hy, 0], [hx, -hy, 0]], float)
    return local


COASTER = Shape(height=0.005, radius=0.05)
CUP = Shape(height=0.10, radius=0.04)
PLATE = Shape(height=0.02, radius=0.12)
FORK = Shape(height=0.01, length=0.18, width=0.03)
BOX = Shape(height=0.06, length=0.16, width=0.08)
BLOCK = Shape(height=0.04, length=0.04, width=0.04)


@dataclass(frozen=True)
class Region:
    """A uniform distribution of planar placements: ``x``, ``y`` (m) and yaw (degrees)."""

    x: tuple[float, float] = TABLE_X
    y: tuple[float, float] = TABLE_Y
    yaw: tuple[float, float] = (-180.0, 180.0)

    def sample(self, rng: np.random.Generator) -> tuple[float, float, float]:
        """``(x, y, yaw)``, the yaw in radians."""
        return (
            float(rng.uniform(*self.x)),
            float(rng.uniform(*self.y)),
            float(np.deg2rad(rng.uniform(*self.yaw))),
        )


@dataclass(frozen=True)
class Workspace:
    """A uniform distribution of gripper poses; ``z`` is measured from the table top."""

    x: tuple[float, float]
    y: tuple[float, float]
    z: tuple[float, float]
    yaw: tuple[float, float]

    def sample(self, rng: np.random.Generator, table_z: float) -> np.ndarray:
        """A yaw-only gripper pose ``(7,)``."""
        xyz = [rng.uniform(*self.x), rng.uniform(*self.y), table_z + rng.uniform(*self.z)]
        return pose_from_xyz_yaw(xyz, np.deg2rad(rng.uniform(*self.yaw)))


GRIPPER_WORKSPACE = Workspace(x=(0.30, 0.80), y=(-0.50, 0.50), z=(0.10, 0.40), yaw=(-45.0, 45.0))
HELD_WORKSPACE = replace(GRIPPER_WORKSPACE, z=(0.16, 0.40))
GRIPPER_DEMO_START = Workspace(x=(0.40, 0.60), y=(-0.20, 0.20), z=(0.22, 0.34), yaw=(-15.0, 15.0))


def resting_pose(shape: Shape, x: float, y: float, yaw: float, table_z: float) -> np.ndarray:
    """Pose ``(7,)`` of ``shape`` resting on the table at ``(x, y)`` with ``yaw`` (radians)."""
    return pose_from_xyz_yaw([x, y, table_z + shape.height / 2], yaw)


def on_table(outline: np.ndarray) -> bool:
    """True if every vertex of the footprint ``(N, 2)`` lies inside the table area."""
    x, y = outline[:, 0], outline[:, 1]
    return bool(
        (x >= TABLE_X[0]).all()
        and (x <= TABLE_X[1]).all()
        and (y >= TABLE_Y[0]).all()
        and (y <= TABLE_Y[1]).all()
    )


def edge_normals(polygon: np.ndarray) -> np.ndarray:
    """The unit normals ``(N, 2)`` of a convex polygon's ``(N, 2)`` edges (the axes
    :func:`separated` projects on): computed once, they can be given to it again."""
    return _edge_normals(polygon)


def _edge_normals(polygon: np.ndarray) -> np.ndarray:
    # (layouts test many pairs: plain indexing and ufuncs rather than roll, stack, norm)
    edges = np.concatenate([polygon[1:], polygon[:1]]) - polygon
    normals = edges[:, ::-1] * _PERPENDICULAR
    return normals / np.sqrt((normals * normals).sum(axis=1, keepdims=True))


_PERPENDICULAR = np.array([-1.0, 1.0])  # (x, y) -> (-y, x) after swapping the columns


def separated(
    a: np.ndarray,
    b: np.ndarray,
    clearance: float = 0.0,
    normals: tuple[np.ndarray | None, np.ndarray | None] = (None, None),
) -> bool:
    """True if the convex footprints ``a`` ``(N, 2)`` and ``b`` ``(M, 2)`` are apart.

    Apart means: along some edge normal the gap between their projections is at
    least ``clearance`` (so their distance is at least ``clearance``).  ``normals``:
    the :func:`edge_normals` of ``a`` and of ``b`` where already known (a layout tests
    each placed footprint against many proposals).
    """
    a_normals, b_normals = normals
    axes = np.concatenate(
        [
            _edge_normals(a) if a_normals is None else a_normals,
            _edge_normals(b) if b_normals is None else b_normals,
        ]
    )
    pa, pb = a @ axes.T, b @ axes.T
    gap = np.maximum(pa.min(axis=0) - pb.max(axis=0), pb.min(axis=0) - pa.max(axis=0))
    return bool((gap >= clearance).any())


def fits(outline: np.ndarray, placed: Sequence[np.ndarray], clearance: float = 0.0) -> bool:
    """True if ``outline`` is on the table and apart from every footprint in ``placed``."""
    return on_table(outline) and all(separated(outline, other, clearance) for other in placed)


def sample_until(
    rng: np.random.Generator,
    propose: Callable[[np.random.Generator], T],
    accept: Callable[[T], bool],
    what: str,
    tries: int = 10_000,
) -> T:
    """Rejection sampling: the first proposal ``accept`` takes.

    Raises
    ------
    RuntimeError
        If ``tries`` proposals were all rejected (the ranges cannot be satisfied).
    """
    for _ in range(tries):
        candidate = propose(rng)
        if accept(candidate):
            return candidate
    raise RuntimeError(f"could not place {what} in {tries} tries; are the ranges feasible?")


def sample_table_height(rng: np.random.Generator, height: float, jitter: float) -> float:
    """``height + U(-jitter, jitter)``."""
    return float(height + rng.uniform(-jitter, jitter))


def horizontal_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Distance in the table plane between the positions of poses ``a`` and ``b`` ``(7,)``
    (or ``(N,)`` between batches ``(N, 7)``)."""
    return _number(np.hypot(a[..., 0] - b[..., 0], a[..., 1] - b[..., 1]))


def tilt_deg(pose: np.ndarray) -> float:
    """Angle in degrees between the pose's own z axis and the torso's z axis (``(N,)`` for
    poses ``(N, 7)``)."""
    up = Rotation.from_quat(pose[..., 3:]).apply([0.0, 0.0, 1.0])
    return _number(np.rad2deg(np.arccos(np.clip(up[..., 2], -1.0, 1.0))))
