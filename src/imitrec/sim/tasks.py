"""The built-in whole tasks: grasp, carry, release, withdraw (see :mod:`.task_scenario`).

Every task starts with the fingers open and the gripper in the single-motion
scenarios' start ranges (demonstrations: the central sub-box; test: the whole
workspace), the table at -0.25 m in the demonstrations and ±5 cm at test.
Objects lie where the task says, redrawn until their footprints keep
:attr:`clearance` apart (room for the open fingers) and every spot the task puts
something on is on the table and free.

``task_pick_place``
    Pick the (red) cup up from the table and place it on the coaster, then
    withdraw.  Steps: reach the cup (close), carry it onto the coaster (open),
    withdraw.  Demonstrations: cup and coaster at ``x in [0.55, 0.75]``,
    ``y in [-0.20, 0.20]``; test: anywhere on the table, yaw ±180°.  The carry
    succeeds with the cup within 3 cm of the coaster's centre horizontally and
    its centre within 2 cm of standing on it.
``task_stack_blocks``
    Stack three scattered 4 cm blocks: green on blue, then red on green, then
    withdraw.  Steps: reach green, carry it onto blue, reach red, carry it onto
    green, withdraw.  The teacher aligns each block with the one below
    (±5°).  Demonstrations: ``x in [0.55, 0.75]``, ``y in [-0.25, 0.25]``; test:
    anywhere.  A carry succeeds with the block within 1.5 cm of the lower
    block's centre horizontally and within 1 cm of resting on its top.
``task_set_table``
    Set the table: the fork beside the plate (on its left, the plate's +y, 16 cm
    from its centre, along the plate's x axis), then the cup opposite it (18 cm on
    the other side), then withdraw.  Steps: reach the fork, carry it beside the
    plate, reach the cup, carry it opposite the fork, withdraw.  Demonstrations:
    plate at ``x in [0.60, 0.70]``, ``y in [-0.05, 0.05]``, yaw ±10°; fork and
    cup anywhere free on the table.  Test: plate at ``x in [0.56, 0.74]``,
    ``y in [-0.08, 0.08]``, yaw ±20°.  The fork succeeds within 3 cm of its spot,
    2 cm of lying on the table and 20° of the plate's axis; the cup within 4 cm
    of its spot (plate frame) and 2 cm of standing on the table, on the side
    opposite where the fork actually lies.
``task_hand_over`` (the project's own)
    Pick the cup up from anywhere and hand it over, still held, at a point fixed
    in the robot frame, ``(0.55, -0.45, -0.12)``; a box lies anywhere and plays
    no part.  Steps: reach the cup (close), carry it to the point (the fingers
    stay closed).  Success: the cup's centre within 3 cm of the point horizontally
    and vertically.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..poses import relative_pose, yaw_of
from ..scene import Entity
from .reach import scatter
from .scenario import GRIPPER, entities_from
from .tabletop import (
    BLOCK,
    BOX,
    COASTER,
    CUP,
    FORK,
    PLATE,
    Region,
    on_table,
    point_in,
    resting_pose,
    separated,
)
from .task_scenario import Spot, StepSpec, TaskScenario, TaskState

ANYWHERE = Region(yaw=(-180.0, 180.0))


def _free(outlines: list[np.ndarray], spot_outline: np.ndarray, clearance: float) -> bool:
    return on_table(spot_outline) and all(separated(spot_outline, o, clearance) for o in outlines)


@dataclass(frozen=True, kw_only=True, eq=False)
class ScatteredTask(TaskScenario):
    """A task whose objects are scattered over a region, apart by :attr:`clearance`.

    Subclasses give :meth:`items`, the objects and the region each is drawn from;
    the demonstrations draw from :attr:`demo_region`, the tests from :attr:`test_region`.
    """

    demo_region: Region = Region(x=(0.55, 0.75), y=(-0.20, 0.20), yaw=(-20.0, 20.0))
    test_region: Region = ANYWHERE
    clearance: float = 0.06

    def items(self, region: Region) -> list[tuple[str, object, Region]]:
        """``(name, shape, region)`` of every object, for objects drawn in ``region``."""
        raise NotImplementedError

    def _objects(self, rng, region, table_z):
        return scatter(rng, table_z, self.items(region), lambda a, b: self.clearance)

    def objects_for_demonstration(self, rng, index, table_z):
        return self._objects(rng, self.demo_region, table_z)

    def objects_for_test(self, rng, table_z):
        return self._objects(rng, self.test_region, table_z)


@dataclass(frozen=True, kw_only=True, eq=False)
class PickAndPlace(ScatteredTask):
    """Pick the cup up from the table and place it on the coaster; withdraw."""

    name: str = "task_pick_place"
    description: str = "pick the cup up from the table, place it on the coaster, withdraw"

    @property
    def entities(self) -> dict[str, Entity]:
        return entities_from(
            [
                (GRIPPER, "end_effector", {}),
                ("cup", "object", {"color": "red", "category": "cup"}),
                ("coaster", "object", {"category": "coaster"}),
            ]
        )

    @property
    def steps(self) -> tuple[StepSpec, ...]:
        return (
            StepSpec("reach", "cup", "close", "grasp the cup"),
            StepSpec("carry", "cup", "open", "cup onto the coaster"),
            StepSpec("withdraw", "cup", None, "withdraw"),
        )

    def items(self, region):
        return [("cup", CUP, region), ("coaster", COASTER, region)]

    def spot(self, step: StepSpec, state: TaskState, rng) -> Spot:
        coaster = state.poses["coaster"]
        centre = np.array([coaster[0], coaster[1], COASTER.top_z(coaster) + CUP.height / 2])
        return Spot(centre, horizontal=0.03, vertical=0.02)


BLOCK_COLOURS = ("red", "green", "blue")


@dataclass(frozen=True, kw_only=True, eq=False)
class StackBlocks(ScatteredTask):
    """Stack three scattered blocks in a colour order: green on blue, red on green."""

    name: str = "task_stack_blocks"
    description: str = "stack three scattered blocks: green on blue, then red on green; withdraw"
    demo_region: Region = Region(x=(0.55, 0.75), y=(-0.25, 0.25), yaw=(-45.0, 45.0))
    align: float = 5.0  # degrees, the teacher's alignment with the block below

    @property
    def entities(self) -> dict[str, Entity]:
        return entities_from(
            [(GRIPPER, "end_effector", {})]
            + [(f"{c}_block", "object", {"color": c, "category": "block"}) for c in BLOCK_COLOURS]
        )

    @property
    def steps(self) -> tuple[StepSpec, ...]:
        return (
            StepSpec("reach", "green_block", "close", "grasp green"),
            StepSpec("carry", "green_block", "open", "green onto blue"),
            StepSpec("reach", "red_block", "close", "grasp red"),
            StepSpec("carry", "red_block", "open", "red onto green"),
            StepSpec("withdraw", "red_block", None, "withdraw"),
        )

    def items(self, region):
        return [(f"{c}_block", BLOCK, region) for c in BLOCK_COLOURS]

    def spot(self, step: StepSpec, state: TaskState, rng) -> Spot:
        below = {"green_block": "blue_block", "red_block": "green_block"}[step.obj]
        pose = state.poses[below]
        centre = np.array([pose[0], pose[1], BLOCK.top_z(pose) + BLOCK.height / 2])
        yaw = float(yaw_of(pose[3:]))
        if rng is not None:
            yaw += np.deg2rad(rng.uniform(-self.align, self.align))
        return Spot(centre, horizontal=0.015, vertical=0.01, yaw=yaw)


LEFT = 1.0


@dataclass(frozen=True, kw_only=True, eq=False)
class SetTableTask(TaskScenario):
    """Set the table: the fork beside the plate, then the cup opposite it."""

    name: str = "task_set_table"
    description: str = "set the table: the fork beside the plate, then the cup opposite it"
    plate_demo: Region = Region(x=(0.60, 0.70), y=(-0.05, 0.05), yaw=(-10.0, 10.0))
    plate_test: Region = Region(x=(0.56, 0.74), y=(-0.08, 0.08), yaw=(-20.0, 20.0))
    clearance: float = 0.05
    fork_offset: float = 0.16  # m along the plate's y axis
    cup_offset: float = 0.18
    jitter: float = 0.01  # m, the teacher's choice about the spots
    fork_yaw: float = 5.0  # degrees, the teacher's alignment of the fork

    @property
    def entities(self) -> dict[str, Entity]:
        return entities_from(
            [
                (GRIPPER, "end_effector", {}),
                ("plate", "object", {"category": "plate"}),
                ("fork", "object", {"category": "fork"}),
                ("cup", "object", {"color": "red", "category": "cup"}),
            ]
        )

    @property
    def steps(self) -> tuple[StepSpec, ...]:
        return (
            StepSpec("reach", "fork", "close", "grasp the fork"),
            StepSpec("carry", "fork", "open", "fork beside the plate"),
            StepSpec("reach", "cup", "close", "grasp the cup"),
            StepSpec("carry", "cup", "open", "cup opposite the fork"),
            StepSpec("withdraw", "cup", None, "withdraw"),
        )

    def _spots(self, plate: np.ndarray, table_z: float):
        fork = point_in(plate, [0.0, LEFT * self.fork_offset, 0.0])
        cup = point_in(plate, [0.0, -LEFT * self.cup_offset, 0.0])
        yaw = float(yaw_of(plate[3:]))
        return (
            resting_pose(FORK, fork[0], fork[1], yaw, table_z),
            resting_pose(CUP, cup[0], cup[1], 0.0, table_z),
        )

    def _objects(self, rng, plate_region, table_z):
        for _ in range(1000):
            plate = resting_pose(PLATE, *plate_region.sample(rng), table_z)
            fork_spot, cup_spot = self._spots(plate, table_z)
            taken = [PLATE.outline(plate), FORK.outline(fork_spot), CUP.outline(cup_spot)]
            if not all(on_table(o) for o in taken):
                continue
            poses = {"plate": plate}
            for name, shape in (("fork", FORK), ("cup", CUP)):
                for _ in range(200):
                    pose = resting_pose(shape, *ANYWHERE.sample(rng), table_z)
                    if _free(taken, shape.outline(pose), self.clearance):
                        poses[name] = pose
                        taken.append(shape.outline(pose))
                        break
                else:
                    break
            else:
                return poses
        raise RuntimeError("could not lay the table out")

    def objects_for_demonstration(self, rng, index, table_z):
        return self._objects(rng, self.plate_demo, table_z)

    def objects_for_test(self, rng, table_z):
        return self._objects(rng, self.plate_test, table_z)

    def spot(self, step: StepSpec, state: TaskState, rng) -> Spot:
        plate, table_z = state.poses["plate"], state.table_z
        dx, dy = rng.uniform(-self.jitter, self.jitter, size=2) if rng is not None else (0, 0)
        if step.obj == "fork":
            xy = point_in(plate, [dx, LEFT * self.fork_offset + dy, 0.0])[:2]
            yaw = float(yaw_of(plate[3:]))
            if rng is not None:
                yaw += np.deg2rad(rng.uniform(-self.fork_yaw, self.fork_yaw))
            centre = np.array([*xy, table_z + FORK.height / 2])
            return Spot(centre, 0.03, 0.02, yaw=yaw, yaw_symmetry=180.0, yaw_tolerance=20.0)
        side = np.sign(relative_pose(state.poses["fork"], plate)[1]) or LEFT
        xy = point_in(plate, [dx, -side * self.cup_offset + dy, 0.0])[:2]
        return Spot(np.array([*xy, table_z + CUP.height / 2]), horizontal=0.04, vertical=0.02)


@dataclass(frozen=True, kw_only=True, eq=False)
class HandOver(ScatteredTask):
    """Pick the cup up and hand it over, still held, at a point fixed in the robot frame."""

    name: str = "task_hand_over"
    description: str = "pick the cup up and hand it over at a fixed point in the robot frame"
    dropoff: tuple[float, float, float] = (0.55, -0.45, -0.12)

    @property
    def entities(self) -> dict[str, Entity]:
        return entities_from(
            [
                (GRIPPER, "end_effector", {}),
                ("cup", "object", {"color": "red", "category": "cup"}),
                ("box", "object", {"category": "box"}),
            ]
        )

    @property
    def steps(self) -> tuple[StepSpec, ...]:
        return (
            StepSpec("reach", "cup", "close", "grasp the cup"),
            StepSpec("carry", "cup", None, "hand the cup over"),
        )

    def items(self, region):
        return [("cup", CUP, region), ("box", BOX, ANYWHERE)]

    def spot(self, step: StepSpec, state: TaskState, rng) -> Spot:
        return Spot(np.asarray(self.dropoff, dtype=float), horizontal=0.03, vertical=0.03)
