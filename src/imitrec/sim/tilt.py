"""Tilted actions: pouring into a round bowl, inserting a peg into a slanted hole.

Both hold an object in the gripper (the grasp of :class:`~imitrec.sim.teacher.Grasp`,
about 7 cm below the gripper) and end tilted, so a goal that keeps only the yaw
fails them; their success rules check the tilt on the true final pose.

``pour_into_bowl``
    Entities ``gripper``, ``cup`` (held; radius 4 cm, height 10 cm; ``color=red``,
    ``category=cup``) and ``bowl`` (radius 8 cm, height 6 cm, ``category=bowl``).
    The bowl is round: its marker's yaw is arbitrary, ``U(-180°, 180°)`` in every
    demonstration and test.  Goal: the cup tilted ``U(100°, 120°)`` from upright,
    its mouth turned towards the robot's right (``-y`` of the torso) whatever the
    bowl's yaw, the centre of its mouth 5 cm above the bowl's centre; the gripper's
    twist about the cup's axis is the teacher's comfortable ``U(-10°, 10°)``.
    Demonstrations: bowl ``x in [0.55, 0.75]``, ``y in [-0.20, 0.20]``; test: anywhere
    on the table.  Success (true final cup pose): tilted between 80° and 150°, the
    horizontal direction of its axis within 30° of ``-y``, the centre of its mouth
    within 4 cm horizontally of the bowl's centre and 1-10 cm above the bowl's top.
    Oracle ``gripper_and_held_relative_to_X`` with ``X = bowl`` (the bowl's position,
    the robot's axes).
``tilted_insertion``
    Entities ``gripper``, ``peg`` (held; radius 1 cm, height 12 cm,
    ``category=peg``) and ``holder`` (10 x 10 x 8 cm, ``category=holder``) with a
    hole whose entry is 2 cm along the holder's ``-x`` from the centre of its top
    and whose axis leans 30° from vertical towards the holder's ``-x``.  Goal: the
    peg 3 cm deep in the hole along its axis; the twist about the peg's axis is the
    teacher's comfortable ``U(-10°, 10°)``.  Demonstrations: holder
    ``x in [0.55, 0.75]``, ``y in [-0.20, 0.20]``, yaw ±90°; test: anywhere, yaw
    ±180°.  Success: the peg's axis within 10° of the hole's and the centre of its
    bottom within 1.5 cm (3-D) of where it belongs.  Oracle
    ``gripper_and_held_relative_to_X`` with ``X = holder``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from scipy.spatial.transform import Rotation

from ..scene import Entity
from .place import CUP_PROPERTIES, HeldPlacement, _place_one
from .scenario import GRIPPER, WorldState, entities_from
from .tabletop import CUP, Region, Shape, horizontal_distance, point_in, tilt_deg

BOWL = Shape(height=0.06, radius=0.08)
PEG = Shape(height=0.12, radius=0.01)
HOLDER = Shape(height=0.08, length=0.10, width=0.10)


def gripper_for_held(
    held_rotation: Rotation, held_point: np.ndarray, local_point, grasp: np.ndarray
) -> np.ndarray:
    """The gripper pose ``(7,)`` whose held object (grasp ``(7,)``) has the rotation
    ``held_rotation`` and the point ``local_point`` (object frame) at ``held_point`` ``(3,)``."""
    grasp_rotation = Rotation.from_quat(grasp[3:])
    gripper_rotation = held_rotation * grasp_rotation.inv()
    # object = gripper * grasp: the point sits at p_g + R_g (t_grasp + R_grasp local)
    offset = gripper_rotation.apply(grasp[:3] + grasp_rotation.apply(np.asarray(local_point)))
    position = np.asarray(held_point, dtype=float) - offset
    return np.concatenate([position, gripper_rotation.as_quat()])


def axis_of(pose: np.ndarray) -> np.ndarray:
    """The own z axis ``(3,)`` of a pose ``(7,)``, in the torso frame."""
    return Rotation.from_quat(pose[3:]).apply([0.0, 0.0, 1.0])


@dataclass(frozen=True, kw_only=True, eq=False)
class PourIntoBowl(HeldPlacement):
    """Pour from the grasped cup into a round bowl, always towards the robot's right."""

    name: str = "pour_into_bowl"
    description: str = (
        "pour from the grasped cup into the round bowl, tilted towards the robot's right"
    )
    oracle: tuple[str, dict[str, str]] = field(
        default_factory=lambda: (
            "gripper_and_held_relative_to_X",
            {"gripper": GRIPPER, "held": "cup", "X": "bowl"},
        )
    )
    bowl_demo: Region = Region(x=(0.55, 0.75), y=(-0.20, 0.20), yaw=(-180.0, 180.0))
    bowl_test: Region = Region(yaw=(-180.0, 180.0))
    tilt: tuple[float, float] = (100.0, 120.0)  # degrees from upright
    mouth_height: float = 0.05  # m above the bowl's top
    direction_tolerance: float = 30.0  # degrees
    tilt_range: tuple[float, float] = (80.0, 150.0)  # degrees
    mouth_tolerance: float = 0.04  # m, horizontally
    mouth_heights: tuple[float, float] = (0.01, 0.10)  # m above the bowl's top

    held: ClassVar[str | None] = "cup"

    @property
    def entities(self) -> dict[str, Entity]:
        return entities_from(
            [
                (GRIPPER, "end_effector", {}),
                ("cup", "object", CUP_PROPERTIES),
                ("bowl", "object", {"category": "bowl"}),
            ]
        )

    def objects_for_demonstration(
        self, rng: np.random.Generator, index: int, table_z: float
    ) -> dict[str, np.ndarray]:
        return {"bowl": _place_one(rng, BOWL, self.bowl_demo, table_z, "the bowl")}

    def objects_for_test(self, rng: np.random.Generator, table_z: float) -> dict[str, np.ndarray]:
        return {"bowl": _place_one(rng, BOWL, self.bowl_test, table_z, "the bowl")}

    def intended_goal(self, state: WorldState, rng: np.random.Generator) -> np.ndarray:
        bowl = state.poses["bowl"]
        tilt = np.deg2rad(rng.uniform(*self.tilt))
        # about the torso's x axis: the cup's axis turns towards -y; then a twist about it
        cup = Rotation.from_euler("x", tilt) * Rotation.from_euler(
            "z", self.teacher.choose_yaw(rng)
        )
        mouth = np.array([bowl[0], bowl[1], BOWL.top_z(bowl) + self.mouth_height])
        return gripper_for_held(cup, mouth, [0.0, 0.0, CUP.height / 2], state.grasp)

    def judge(self, truth: WorldState, final: dict[str, np.ndarray]) -> bool:
        bowl, cup = truth.poses["bowl"], final["cup"]
        axis = axis_of(cup)
        heading = np.rad2deg(np.arctan2(axis[1], axis[0]))
        towards_right = abs((heading + 90.0 + 180.0) % 360.0 - 180.0) <= self.direction_tolerance
        mouth = point_in(cup, [0.0, 0.0, CUP.height / 2])
        above = mouth[2] - BOWL.top_z(bowl)
        return bool(
            self.tilt_range[0] <= tilt_deg(cup) <= self.tilt_range[1]
            and towards_right
            and horizontal_distance(mouth, bowl) <= self.mouth_tolerance
            and self.mouth_heights[0] <= above <= self.mouth_heights[1]
        )


@dataclass(frozen=True, kw_only=True, eq=False)
class TiltedInsertion(HeldPlacement):
    """Insert the grasped peg into the holder's slanted hole."""

    name: str = "tilted_insertion"
    description: str = "insert the grasped peg into the holder's hole, slanted 30 degrees"
    oracle: tuple[str, dict[str, str]] = field(
        default_factory=lambda: (
            "gripper_and_held_relative_to_X",
            {"gripper": GRIPPER, "held": "peg", "X": "holder"},
        )
    )
    holder_demo: Region = Region(x=(0.55, 0.75), y=(-0.20, 0.20), yaw=(-90.0, 90.0))
    holder_test: Region = Region(yaw=(-180.0, 180.0))
    lean: float = 30.0  # degrees from vertical, towards the holder's -x
    entry: tuple[float, float] = (-0.02, 0.0)  # m, on the holder's top, in its frame
    depth: float = 0.03  # m along the hole's axis
    angle_tolerance: float = 10.0  # degrees
    tolerance: float = 0.015  # m, 3-D

    held: ClassVar[str | None] = "peg"

    @property
    def entities(self) -> dict[str, Entity]:
        return entities_from(
            [
                (GRIPPER, "end_effector", {}),
                ("peg", "object", {"category": "peg"}),
                ("holder", "object", {"category": "holder"}),
            ]
        )

    def hole(self, holder: np.ndarray) -> tuple[Rotation, np.ndarray]:
        """The hole's frame (z along its axis, out of the hole) and where the peg's bottom
        belongs ``(3,)``, for the holder at ``holder`` ``(7,)``."""
        rotation = Rotation.from_quat(holder[3:]) * Rotation.from_euler("y", -np.deg2rad(self.lean))
        entry = point_in(holder, [self.entry[0], self.entry[1], HOLDER.height / 2])
        return rotation, entry - rotation.apply([0.0, 0.0, self.depth])

    def objects_for_demonstration(
        self, rng: np.random.Generator, index: int, table_z: float
    ) -> dict[str, np.ndarray]:
        return {"holder": _place_one(rng, HOLDER, self.holder_demo, table_z, "the holder")}

    def objects_for_test(self, rng: np.random.Generator, table_z: float) -> dict[str, np.ndarray]:
        return {"holder": _place_one(rng, HOLDER, self.holder_test, table_z, "the holder")}

    def intended_goal(self, state: WorldState, rng: np.random.Generator) -> np.ndarray:
        rotation, bottom = self.hole(state.poses["holder"])
        peg = rotation * Rotation.from_euler("z", self.teacher.choose_yaw(rng))
        return gripper_for_held(peg, bottom, [0.0, 0.0, -PEG.height / 2], state.grasp)

    def judge(self, truth: WorldState, final: dict[str, np.ndarray]) -> bool:
        rotation, bottom = self.hole(truth.poses["holder"])
        peg = final["peg"]
        cosine = np.clip(axis_of(peg) @ rotation.apply([0.0, 0.0, 1.0]), -1.0, 1.0)
        reached = point_in(peg, [0.0, 0.0, -PEG.height / 2])
        return bool(
            np.rad2deg(np.arccos(cosine)) <= self.angle_tolerance
            and np.linalg.norm(reached - bottom) <= self.tolerance
        )
