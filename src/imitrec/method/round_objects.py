"""Objects whose heading means nothing: round objects and poses without orientation.

A bowl, a plate or a round cup looks the same whatever its marker's yaw, so a
relation expressed in its own axes turns with an arbitrary angle.  Such an
object's frame keeps its position and takes other axes:

* the *robot's axes* (the object's axis tilt kept, its heading dropped: the
  *swing* of its rotation, :func:`swing_matrix`; for an object upright on the
  table, exactly the robot's axes) -- "the cup tilted over the bowl, always
  towards the same side of the robot";
* or, where that explains the demonstrations better, the *gripper's heading* at the
  start of the demonstration (a yaw-only frame) -- "in front of the plate, on the
  side the gripper comes from".

An entity is round when

1. its declaration says so: the entity property ``"round": true``;
2. the file gives it no orientation (:attr:`~imitrec.scene.Entity.oriented`
   False; then its frame is the robot's axes and no feature sees its orientation);
3. or, with the option ``round_objects`` (``robust``), the demonstrations show it
   (:func:`detect_round`): the relation of the gripper or of the held object to it
   turns one for one with its yaw, while its position relative to it is as tight in
   the other axes as in its own.

A round entity's ``yaw`` features are not features (:func:`without_headings`); an
entity without orientation has no ``roll`` or ``pitch`` either.  The held object is
never re-framed (its grasp is what its pose means), only its heading dropped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from ..poses import (
    IDENTITY_POSE,
    matrix_from_pose,
    matrix_from_rotvec,
    rotation_means,
    yaw_of,
    yaw_of_matrix,
)
from ..scene import Demonstration, DemonstrationSet, Scene
from .templates import CandidateArrays

ROUND_PROPERTY = "round"
"""The entity property that declares an object round: ``"properties": {"round": true}``."""

ROBOT_AXES, GRIPPER_HEADING = "robot", "gripper"
HEADING_FUNCTIONS = ("yaw",)
ORIENTATION_FUNCTIONS = ("yaw", "roll", "pitch")


@dataclass(frozen=True)
class RoundObjects:
    """Which entities have no meaningful heading, and the axes their frames take.

    Attributes
    ----------
    axes : dict of str to str
        Object -> :data:`ROBOT_AXES` or :data:`GRIPPER_HEADING` (the frames at it).
    gripper : dict of str to str
        For objects in the gripper's heading, the end effector whose start yaw it is.
    headless : frozenset of str
        Every entity whose ``yaw`` is not a feature (the above, round held objects,
        entities without orientation).
    unoriented : frozenset of str
        Entities the file gives no orientation (no ``roll``/``pitch`` features either).
    detected : frozenset of str
        The objects found round from the data (not declared).
    """

    axes: dict[str, str]
    gripper: dict[str, str]
    headless: frozenset[str]
    unoriented: frozenset[str]
    detected: frozenset[str] = frozenset()

    @property
    def empty(self) -> bool:
        return not self.headless

    def frame_poses(self, poses: np.ndarray, names: list[str], gripper_start: dict) -> np.ndarray:
        """Poses ``(..., E, 7)`` with each round object's orientation replaced by its frame's.

        ``gripper_start`` maps an end effector to its start poses ``(..., 7)`` (one per
        leading index) for objects in the gripper's heading.
        """
        out = np.array(poses, dtype=float, copy=True)
        index = {n: i for i, n in enumerate(names)}
        for name, axes in self.axes.items():
            e = index[name]
            quat = out[..., e, 3:]
            seen = ~np.isnan(quat).any(axis=-1)
            if axes == GRIPPER_HEADING:
                start = np.asarray(gripper_start[self.gripper[name]], dtype=float)
                yaw = np.broadcast_to(np.nan_to_num(yaw_of(start[..., 3:])), seen.shape)
                new = (
                    Rotation.from_euler("z", yaw.reshape(-1, 1))
                    .as_quat()
                    .reshape(seen.shape + (4,))
                )
            elif name in self.unoriented:
                new = np.broadcast_to(IDENTITY_POSE[3:], quat.shape)
            else:
                filled = np.where(seen[..., None], quat, IDENTITY_POSE[3:])
                matrices = Rotation.from_quat(filled.reshape(-1, 4)).as_matrix()
                swing = Rotation.from_matrix(swing_matrix(matrices)).as_quat()
                new = swing.reshape(quat.shape)
            out[..., e, 3:] = np.where(seen[..., None], new, np.nan)
        return out

    def demonstrations(self, demos: DemonstrationSet) -> DemonstrationSet:
        """``demos`` with every round object's orientation that of its frame."""
        if not self.axes:
            return demos
        out = []
        for demo in demos.demonstrations:
            names = list(demo.poses)
            stacked = np.stack([demo.poses[n] for n in names], axis=1)  # (T, E, 7)
            starts = {g: demo.poses[g][0] for g in set(self.gripper.values()) if g in demo.poses}
            framed = self.frame_poses(stacked, names, starts)
            poses = {n: framed[:, i] for i, n in enumerate(names)}
            out.append(Demonstration(demo.name, demo.times, poses, demo.openings))
        return DemonstrationSet(demos.action, demos.frame, demos.entities, out, demos.source)

    def scene(self, poses: np.ndarray, names: list[str]) -> np.ndarray:
        """A scene's poses ``(E, 7)`` (in the order ``names``) with the round objects re-framed."""
        if not self.axes:
            return poses
        index = {n: i for i, n in enumerate(names)}
        starts = {g: poses[index[g]] for g in set(self.gripper.values())}
        return self.frame_poses(poses, names, starts)


def swing_matrix(rotations: np.ndarray) -> np.ndarray:
    """The swing of rotations ``(..., 3, 3)``: the smallest rotation taking z to their z axis.

    ``R = S(R) Rz(phi)``: the swing ``S`` keeps where the object's own axis points (its
    tilt and the direction of the tilt) and drops the turn ``phi`` about that axis (its
    heading).  An upright rotation's swing is the identity; one upside down turns
    about the x axis.
    """
    rotations = np.asarray(rotations, dtype=float)
    axis = rotations[..., :, 2]
    cross = np.stack([-axis[..., 1], axis[..., 0], np.zeros(axis.shape[:-1])], axis=-1)
    sine = np.linalg.norm(cross, axis=-1)
    angle = np.arctan2(sine, axis[..., 2])
    direction = np.where(
        sine[..., None] > 1e-12, cross / np.where(sine > 1e-12, sine, 1.0)[..., None], [1, 0, 0]
    )
    return matrix_from_rotvec(direction * angle[..., None])


def rotation_spread(matrices: np.ndarray) -> float:
    """RMS angle (radians) of rotations ``(N, 3, 3)`` about their chordal mean."""
    return float(rotation_spreads(np.asarray(matrices)[None])[0])


def rotation_spreads(matrices: np.ndarray) -> np.ndarray:
    """:func:`rotation_spread` ``(...)`` of every stack of rotations ``(..., N, 3, 3)``,
    in one batch (the means by :func:`~imitrec.poses.rotation_means`)."""
    matrices = np.asarray(matrices, dtype=float)
    shape, n = matrices.shape[:-3], matrices.shape[-3]
    rotations = Rotation.from_matrix(matrices.reshape(-1, 3, 3))
    mean = rotation_means(rotations.as_quat().reshape(shape + (n, 4)))
    turns = Rotation(np.repeat(mean.reshape(-1, 4), n, axis=0), normalize=False).inv()
    angles = (turns * rotations).magnitude().reshape(shape + (n,))
    return np.sqrt(np.mean(angles**2, axis=-1))


#: Turns about an object's own z axis under which common objects look the same: none,
#: a half turn (a fork, a box, a plate's rim of cutlery) and a quarter turn (a square block).
SYMMETRIES = (1, 2, 4)


def folded_spread(rotations: np.ndarray, folds: tuple[int, ...] = SYMMETRIES) -> float:
    """The smallest :func:`rotation_spread` of rotations ``(N, 3, 3)`` (relations in an
    object's own axes) once each is turned back by whole ``2 pi / k`` turns about z.

    An object grasped in two of its equivalent ways (a fork from either end) gives
    relations a half turn apart in its own axes: they spread widely, yet its axes
    explain them up to its symmetry.  Turning each back to the nearest of the
    ``k``-fold turns of their circular mean heading folds that symmetry away.
    """
    return float(folded_spreads(np.asarray(rotations)[None], folds)[0])


def folded_spreads(rotations: np.ndarray, folds: tuple[int, ...] = SYMMETRIES) -> np.ndarray:
    """:func:`folded_spread` ``(G,)`` of ``G`` stacks of rotations ``(G, N, 3, 3)`` at once."""
    rotations = np.asarray(rotations, dtype=float)
    yaw = yaw_of_matrix(rotations)  # (G, N)
    best = rotation_spreads(rotations)
    for k in folds:
        if k == 1:
            continue
        step = 2 * np.pi / k
        centre = np.arctan2(np.sin(k * yaw).mean(axis=-1), np.cos(k * yaw).mean(axis=-1)) / k
        turns = np.round((yaw - centre[:, None]) / step) * step
        back = Rotation.from_euler("z", -turns.reshape(-1, 1)).as_matrix()
        best = np.minimum(best, rotation_spreads(back.reshape(rotations.shape) @ rotations))
    return best


def position_spread(points: np.ndarray) -> float:
    """RMS distance of points ``(N, 3)`` from their mean."""
    return float(position_spreads(np.asarray(points)[None])[0])


def position_spreads(points: np.ndarray) -> np.ndarray:
    """:func:`position_spread` ``(...)`` of every stack of points ``(..., N, 3)``."""
    centred = points - points.mean(axis=-2, keepdims=True)
    return np.sqrt(np.mean(np.sum(centred**2, axis=-1), axis=-1))


def detect_round(
    demos: DemonstrationSet,
    held: dict[str, str | None],
    min_heading_spread: float = 15.0,
    ratio: float = 0.5,
) -> tuple[dict[str, str], dict[str, str]]:
    """The objects whose heading the demonstrations show to mean nothing.

    For every object ``X`` (not held) and every *mover* ``m`` (each end effector and
    the object it holds), the end poses of ``m`` are expressed in three frames at
    ``X``'s position: ``X``'s own axes (``a``), the robot's axes (``b``), and the
    gripper's start heading (``c``).  ``X`` is round when, for some mover and for
    ``b`` or ``c``:

    * ``X``'s heading varied over the demonstrations (RMS at least
      ``min_heading_spread`` degrees), so that there is something to tell;
    * the rotation of ``m`` spreads at most ``ratio`` times as much in the other
      axes as in ``X``'s own, up to a half or a quarter turn of ``X``
      (:func:`folded_spread`) -- the relation's yaw follows ``X``'s yaw one for one,
      and not because ``X`` was taken in two of its equivalent ways;
    * its position spreads at most ``ratio`` times as much as ``m``'s own end
      positions in the robot frame (``X`` is where ``m`` goes), and not more than
      in ``X``'s own axes plus a tenth of that (the own axes explain no offset).

    The gripper's heading is taken only when it halves the robot axes' spread.  The
    first mover (end effectors in order, each before its held object) for which ``X``
    is round decides its axes.  Every object seen at the same demonstrations' ends is
    tested against a mover in one batch.

    Returns
    -------
    axes : dict of str to str
        Object -> :data:`ROBOT_AXES` or :data:`GRIPPER_HEADING`.
    gripper : dict of str to str
        Object in the gripper's heading -> that end effector.
    """
    names = demos.entity_names
    index = {n: i for i, n in enumerate(names)}
    start, end = demos.stacked(0), demos.stacked(-1)
    end_m = matrix_from_pose(end)
    end_effectors = [n for n, e in demos.entities.items() if e.kind == "end_effector"]
    held_objects = {o for o in held.values() if o is not None}
    objects = [n for n, e in demos.entities.items() if e.kind == "object" and n not in held_objects]
    axes: dict[str, str] = {}
    grippers: dict[str, str] = {}
    seen = ~np.isnan(end[..., :3]).any(axis=-1)  # (D, E)
    for gripper in end_effectors:
        movers = [gripper] + ([held[gripper]] if held.get(gripper) else [])
        for mover in movers:
            mi, gi = index[mover], index[gripper]
            pending = [x for x in objects if x not in axes]
            ok = seen[:, [index[x] for x in pending]] & seen[:, [mi]]  # (D, X)
            ok &= ~np.isnan(start[:, gi, :3]).any(axis=1)[:, None]
            alike: dict[bytes, list[int]] = {}  # objects seen at the same ends, together
            for j in range(len(pending)):
                if ok[:, j].sum() >= 3:
                    alike.setdefault(ok[:, j].tobytes(), []).append(j)
            for js in alike.values():
                rows = ok[:, js[0]]
                xs = [pending[j] for j in js]
                found = _round_axes(
                    end_m[rows][:, [index[x] for x in xs]].swapaxes(0, 1),
                    end_m[rows, mi],
                    start[rows, gi],
                    min_heading_spread,
                    ratio,
                )
                for x, best in zip(xs, found, strict=True):
                    if best is not None:
                        axes[x] = best
                        if best == GRIPPER_HEADING:
                            grippers[x] = gripper
    ordered = [x for x in objects if x in axes]  # in the objects' order
    return {x: axes[x] for x in ordered}, {x: grippers[x] for x in ordered if x in grippers}


def _round_axes(frame, pose, gripper_start, min_heading_spread, ratio) -> list[str | None]:
    """:func:`detect_round`'s test of ``G`` objects against one mover over ``N`` ends.

    ``frame`` ``(G, N, 4, 4)``: the objects' end poses; ``pose`` ``(N, 4, 4)``: the
    mover's; ``gripper_start`` ``(N, 7)``: the end effector's start poses.  Each
    object's axes (:data:`ROBOT_AXES` or :data:`GRIPPER_HEADING`), or None if not round.
    """
    heading_spread = np.rad2deg(rotation_spreads(frame[..., :3, :3]))
    own = np.linalg.inv(frame) @ pose
    offset = pose[:, :3, 3] - frame[..., :3, 3]  # (G, N, 3)
    heading = Rotation.from_euler("z", yaw_of(gripper_start[:, 3:])[:, None]).as_matrix()
    rotations = {
        ROBOT_AXES: pose[:, :3, :3],
        GRIPPER_HEADING: np.swapaxes(heading, 1, 2) @ pose[:, :3, :3],
    }
    spreads = {k: rotation_spreads(r[None])[0] for k, r in rotations.items()}
    best = ROBOT_AXES
    if spreads[GRIPPER_HEADING] <= ratio * spreads[ROBOT_AXES]:
        best = GRIPPER_HEADING
        offset = np.stack([np.einsum("nji,nj->ni", heading, o) for o in offset])
    own_rotation = folded_spreads(own[..., :3, :3])
    own_position = position_spreads(own[..., :3, 3])
    robot_position = position_spreads(pose[:, :3, 3])
    rotation, position = spreads[best], position_spreads(offset)
    round_ = (
        (heading_spread >= min_heading_spread)
        & (rotation <= ratio * own_rotation)
        & (position <= ratio * robot_position)
        & (position <= own_position + 0.1 * robot_position)
    )
    return [best if r else None for r in round_.tolist()]


def round_objects(
    demos: DemonstrationSet, held: dict[str, str | None], detect: bool
) -> RoundObjects:
    """Every entity of ``demos`` without a meaningful heading (declared, unoriented, detected)."""
    held_objects = {o for o in held.values() if o is not None}
    declared = {n for n, e in demos.entities.items() if e.properties.get(ROUND_PROPERTY) is True}
    unoriented = {n for n, e in demos.entities.items() if not e.oriented}
    axes = {n: ROBOT_AXES for n in sorted(declared | unoriented) if n not in held_objects}
    grippers: dict[str, str] = {}
    detected: set[str] = set()
    if detect:
        found, found_grippers = detect_round(demos, held)
        for name, kind in found.items():
            if name in unoriented:
                continue
            if name not in axes:
                detected.add(name)
            axes[name] = kind
            if kind == GRIPPER_HEADING:
                grippers[name] = found_grippers[name]
    headless = frozenset(declared | unoriented | set(axes))
    return RoundObjects(axes, grippers, headless, frozenset(unoriented), frozenset(detected))


def without_headings(candidates: CandidateArrays, found: RoundObjects) -> CandidateArrays:
    """The candidates without the orientation features that mean nothing.

    ``yaw`` of every headless entity, and ``roll``/``pitch`` of entities without
    orientation, are dropped; a candidate left with no feature is dropped.
    """
    if found.empty:
        return candidates
    drop = candidates.dropping(HEADING_FUNCTIONS, found.headless)
    drop |= candidates.dropping(ORIENTATION_FUNCTIONS, found.unoriented)
    return candidates.with_features(candidates.features, candidates.present & ~drop)


def scene_unoriented_problem(scene: Scene, found: RoundObjects, demos: DemonstrationSet):
    """The first entity the scene gives no orientation whose orientation matters, or None."""
    for name in sorted(scene.unoriented):
        if name in demos.entities and name not in found.axes and name not in found.unoriented:
            return name
    return None
