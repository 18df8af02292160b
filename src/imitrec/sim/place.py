"""Place actions: the gripper carries a cup and sets it down where the rule says.

Common to every place scenario: the gripper holds ``cup`` (radius 4 cm, height
10 cm, pose at its centre; ``color=red``, ``category=cup``) throughout, with the
grasp of :class:`~imitrec.sim.teacher.Grasp` (about 7 cm below the gripper); the
path is lifted over a via-point 8-10 cm above the straight line; the teacher's
gripper yaw at the goal is a comfortable ``U(-10°, 10°)`` in the torso frame (the
cup is round).  A placed cup counts as upright when tilted at most 20°.

``place_on_coaster`` (paper section V-A)
    Entities ``gripper``, ``cup`` (held), ``coaster`` (radius 5 cm, 5 mm thick,
    ``category=coaster``).  Goal: the cup centred on the coaster, its bottom on the
    coaster's top.  Demonstrations: coaster ``x in [0.55, 0.75]``,
    ``y in [-0.20, 0.20]``, yaw ±20°.  Test: the coaster anywhere on the table, yaw
    ±180°; gripper anywhere in the workspace; table height ±5 cm.  Success: the
    cup's true final centre within 3 cm horizontally of the coaster's centre and its
    bottom within 2 cm of the coaster's top.  Pool 10, 5-10 demonstrations.  Oracle
    ``gripper_and_held_relative_to_X`` with ``X = coaster``.  Paper: 75.8 % with 5,
    93.6 % with 10 demonstrations.
``heavy_noise``
    ``place_on_coaster`` with every marker and kinematics sigma tripled
    (9 mm / 4.5° for objects, 3 mm / 1.5° for the gripper).
``place_in_robot_frame``
    Entities ``gripper``, ``cup`` (held), and three tracked objects that play no
    part: ``coaster``, ``plate`` (radius 12 cm, 2 cm), ``box`` (16 x 8 x 6 cm);
    they lie anywhere on the table (yaw ±180°, 1 cm apart) in every demonstration
    and test.  Goal: hand the cup over at a point fixed in the robot frame,
    cup centre at ``(0.55, -0.45, -0.12)`` (beside the table's right edge).
    Success: the cup's true final centre within 3 cm (3-D) of that point.  Oracle
    ``gripper_and_held_relative_to_robot``.
``align_with_box``
    Entities ``gripper``, ``cup`` (held), ``box`` (16 x 8 x 6 cm,
    ``category=box``).  Goal: the cup on the table 15 cm along the box's own x
    axis.  Demonstrations: box ``x in [0.55, 0.70]``, ``y in [-0.15, 0.15]``, yaw
    ±90°; test: anywhere, yaw ±180°; the target spot must be on the table.
    Success: cup centre within 3 cm horizontally of that spot, bottom within 2 cm
    of the table.  Oracle ``gripper_and_held_relative_to_X`` with ``X = box``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ..scene import Entity
from .noise import MarkerNoise
from .scenario import GRIPPER, Scenario, WorldState, entities_from, gripper_holding_at
from .tabletop import (
    BOX,
    COASTER,
    CUP,
    HELD_WORKSPACE,
    PLATE,
    Region,
    Shape,
    Workspace,
    fits,
    horizontal_distance,
    on_table,
    point_in,
    resting_pose,
    sample_until,
    tilt_deg,
)

CUP_PROPERTIES = {"color": "red", "category": "cup"}


@dataclass(frozen=True, kw_only=True, eq=False)
class HeldPlacement(Scenario):
    """A place action with a held cup; the shared goal maker and judge."""

    gripper_test: Workspace = HELD_WORKSPACE
    horizontal_tolerance: float = 0.03  # m
    vertical_tolerance: float = 0.02  # m
    max_tilt: float = 20.0  # degrees

    held: ClassVar[str | None] = "cup"
    lifted: ClassVar[bool] = True

    def _place_cup(
        self, state: WorldState, xy: np.ndarray, surface_z: float, rng: np.random.Generator
    ) -> np.ndarray:
        """The gripper goal that stands the held cup at ``xy`` on a surface at ``surface_z``."""
        target = np.array([xy[0], xy[1], surface_z + CUP.height / 2])
        return gripper_holding_at(target, self.teacher.choose_yaw(rng), state.grasp)

    def _cup_on(self, cup: np.ndarray, xy: np.ndarray, surface_z: float) -> bool:
        """The cup at ``cup`` ``(7,)`` stands upright on a surface at ``surface_z`` near ``xy``
        (``(N,)`` for a batch: cups ``(N, 7)``, ``xy`` ``(N, 2)``, ``surface_z`` ``(N,)``)."""
        return (
            (horizontal_distance(cup, np.asarray(xy)) <= self.horizontal_tolerance)
            & (abs(CUP.bottom_z(cup) - surface_z) <= self.vertical_tolerance)
            & (tilt_deg(cup) <= self.max_tilt)
        )


def _place_one(
    rng: np.random.Generator, shape: Shape, region: Region, table_z: float, what: str
) -> np.ndarray:
    """One object resting on the table, drawn from ``region`` with its footprint on the table."""
    return sample_until(
        rng,
        lambda r: resting_pose(shape, *region.sample(r), table_z),
        lambda pose: on_table(shape.outline(pose)),
        what,
    )


@dataclass(frozen=True, kw_only=True, eq=False)
class PlaceOnCoaster(HeldPlacement):
    """Place the grasped cup on the coaster (paper section V-A)."""

    batch_judge: ClassVar[bool] = True

    name: str = "place_on_coaster"
    description: str = "place the grasped cup on the coaster"
    oracle: tuple[str, dict[str, str]] = field(
        default_factory=lambda: (
            "gripper_and_held_relative_to_X",
            {"gripper": GRIPPER, "held": "cup", "X": "coaster"},
        )
    )
    paper_success: dict[int, float] = field(default_factory=lambda: {5: 0.758, 10: 0.936})
    coaster_demo: Region = Region(x=(0.55, 0.75), y=(-0.20, 0.20), yaw=(-20.0, 20.0))
    coaster_test: Region = Region(yaw=(-180.0, 180.0))

    @property
    def entities(self) -> dict[str, Entity]:
        return entities_from(
            [
                (GRIPPER, "end_effector", {}),
                ("cup", "object", CUP_PROPERTIES),
                ("coaster", "object", {"category": "coaster"}),
            ]
        )

    def objects_for_demonstration(
        self, rng: np.random.Generator, index: int, table_z: float
    ) -> dict[str, np.ndarray]:
        return {"coaster": _place_one(rng, COASTER, self.coaster_demo, table_z, "the coaster")}

    def objects_for_test(self, rng: np.random.Generator, table_z: float) -> dict[str, np.ndarray]:
        return {"coaster": _place_one(rng, COASTER, self.coaster_test, table_z, "the coaster")}

    def intended_goal(self, state: WorldState, rng: np.random.Generator) -> np.ndarray:
        coaster = state.poses["coaster"]
        return self._place_cup(state, coaster[:2], COASTER.top_z(coaster), rng)

    def judge(self, truth: WorldState, final: dict[str, np.ndarray]) -> bool:
        coaster = truth.poses["coaster"]
        return self._cup_on(final["cup"], coaster[..., :2], COASTER.top_z(coaster))


HEAVY_NOISE = MarkerNoise().scaled(3.0)


@dataclass(frozen=True, kw_only=True, eq=False)
class PlaceInRobotFrame(HeldPlacement):
    """Hand the cup over at a point fixed in the robot frame, among moving objects."""

    batch_judge: ClassVar[bool] = True

    name: str = "place_in_robot_frame"
    description: str = (
        "hand the grasped cup over at a fixed point in the robot frame; "
        "three other objects move at random"
    )
    oracle: tuple[str, dict[str, str]] = field(
        default_factory=lambda: (
            "gripper_and_held_relative_to_robot",
            {"gripper": GRIPPER, "held": "cup"},
        )
    )
    dropoff: tuple[float, float, float] = (0.55, -0.45, -0.12)
    objects_region: Region = Region(yaw=(-180.0, 180.0))
    clearance: float = 0.01  # m between object footprints
    tolerance: float = 0.03  # m, 3-D

    _SHAPES: ClassVar[dict[str, Shape]] = {"coaster": COASTER, "plate": PLATE, "box": BOX}

    @property
    def entities(self) -> dict[str, Entity]:
        return entities_from(
            [
                (GRIPPER, "end_effector", {}),
                ("cup", "object", CUP_PROPERTIES),
                ("coaster", "object", {"category": "coaster"}),
                ("plate", "object", {"category": "plate"}),
                ("box", "object", {"category": "box"}),
            ]
        )

    def _scatter(self, rng, table_z):
        poses: dict[str, np.ndarray] = {}
        for name, shape in self._SHAPES.items():
            placed = [self._SHAPES[n].outline(p) for n, p in poses.items()]
            poses[name] = sample_until(
                rng,
                lambda r, s=shape: resting_pose(s, *self.objects_region.sample(r), table_z),
                lambda pose, s=shape, o=placed: fits(s.outline(pose), o, self.clearance),
                f"the {name}",
            )
        return poses

    def objects_for_demonstration(
        self, rng: np.random.Generator, index: int, table_z: float
    ) -> dict[str, np.ndarray]:
        return self._scatter(rng, table_z)

    def objects_for_test(self, rng: np.random.Generator, table_z: float) -> dict[str, np.ndarray]:
        return self._scatter(rng, table_z)

    def intended_goal(self, state: WorldState, rng: np.random.Generator) -> np.ndarray:
        return gripper_holding_at(
            np.asarray(self.dropoff), self.teacher.choose_yaw(rng), state.grasp
        )

    def judge(self, truth: WorldState, final: dict[str, np.ndarray]) -> bool:
        cup = final["cup"]
        distance = np.linalg.norm(cup[..., :3] - np.asarray(self.dropoff), axis=-1)
        return (distance <= self.tolerance) & (tilt_deg(cup) <= self.max_tilt)


@dataclass(frozen=True, kw_only=True, eq=False)
class AlignWithBox(HeldPlacement):
    """Put the cup on the table 15 cm along the box's own x axis."""

    batch_judge: ClassVar[bool] = True

    name: str = "align_with_box"
    description: str = "place the grasped cup on the table 15 cm along the box's own x axis"
    oracle: tuple[str, dict[str, str]] = field(
        default_factory=lambda: (
            "gripper_and_held_relative_to_X",
            {"gripper": GRIPPER, "held": "cup", "X": "box"},
        )
    )
    offset: float = 0.15  # m along the box's x axis
    box_demo: Region = Region(x=(0.55, 0.70), y=(-0.15, 0.15), yaw=(-90.0, 90.0))
    box_test: Region = Region(yaw=(-180.0, 180.0))

    @property
    def entities(self) -> dict[str, Entity]:
        return entities_from(
            [
                (GRIPPER, "end_effector", {}),
                ("cup", "object", CUP_PROPERTIES),
                ("box", "object", {"category": "box"}),
            ]
        )

    def spot(self, box: np.ndarray) -> np.ndarray:
        """Where the cup belongs, ``(2,)``, for the box at ``box`` ``(7,)``."""
        return point_in(box, [self.offset, 0.0, 0.0])[..., :2]

    def _box(self, rng, region, table_z):
        def feasible(box):
            cup = resting_pose(CUP, *self.spot(box), 0.0, table_z)
            return on_table(BOX.outline(box)) and on_table(CUP.outline(cup))

        return sample_until(
            rng, lambda r: resting_pose(BOX, *region.sample(r), table_z), feasible, "the box"
        )

    def objects_for_demonstration(
        self, rng: np.random.Generator, index: int, table_z: float
    ) -> dict[str, np.ndarray]:
        return {"box": self._box(rng, self.box_demo, table_z)}

    def objects_for_test(self, rng: np.random.Generator, table_z: float) -> dict[str, np.ndarray]:
        return {"box": self._box(rng, self.box_test, table_z)}

    def intended_goal(self, state: WorldState, rng: np.random.Generator) -> np.ndarray:
        return self._place_cup(state, self.spot(state.poses["box"]), state.table_z, rng)

    def judge(self, truth: WorldState, final: dict[str, np.ndarray]) -> bool:
        return self._cup_on(final["cup"], self.spot(truth.poses["box"]), truth.table_z)
