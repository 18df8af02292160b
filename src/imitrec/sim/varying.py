"""Scenarios whose objects vary from one demonstration to the next (issue 12).

``mug_on_saucer`` (objects that come and go)
    Entities ``gripper``, ``mug`` (held; radius 4 cm, height 10 cm, ``color=white``,
    ``category=cup``), ``saucer`` (radius 7 cm, 1 cm thick, ``category=saucer``) and
    ``plate`` (radius 12 cm, 2 cm, ``category=plate``).  Goal: the mug centred on the
    saucer, its bottom on the saucer's top.  The plate plays no part: it lies on the
    table (anywhere, yaw ±180°, 2 cm from the saucer) in each demonstration with
    probability 1/3 and in each new scene with probability 1/2; absent, it is simply
    not in the recording (nor in the scene).  Demonstrations: saucer
    ``x in [0.55, 0.75]``, ``y in [-0.20, 0.20]``, yaw ±20°.  Test: the saucer
    anywhere on the table, yaw ±180°.  Success: the mug's true final centre within
    3 cm horizontally of the saucer's centre, its bottom within 2 cm of the saucer's
    top, tilted at most 20°.  Oracle ``gripper_and_held_relative_to_X`` with
    ``X = saucer``.
``new_red_cup`` (a new instance)
    The demonstrations of ``reach_red_cup`` (``red_cup`` moving, ``green_cup`` and
    ``blue_cup`` fixed).  In every new scene the demonstrated red cup is gone and a
    red cup never seen before, ``red_cup_new`` (``color=red``, ``category=cup``), is
    declared in the scene's ``entities``; the three cups lie anywhere.  Success: the
    gripper 12 cm above the new red cup's centre (3 cm horizontally and vertically).
    Oracle ``gripper_relative_to_X`` with ``X`` the rule ``color=red``.
``sort_red_block`` (sorting by colour)
    Entities ``gripper``, a shallow ``bin`` (18 x 12 cm, its floor 2 cm high, ``category=bin``) and
    twelve 4 cm blocks, ``red_block_1`` ... ``red_block_6`` (``color=red``) and two
    each of green, blue and yellow (``green_block_1`` ...), all ``category=block``.
    Demonstration ``i`` holds ``red_block_j`` with ``j = i mod 6 + 1`` (a different red
    block from one demonstration to the next) and shows two blocks of each of the other
    colours lying around it, together with the bin (``x in [0.55, 0.75]``,
    ``y in [-0.20, 0.20]``, yaw ±30°); the other red blocks are not in it.  Goal: the
    held block 1 cm above the bin's floor, at its centre.  Test: the gripper holds one
    of the six red blocks drawn at random, the others of other colours and the bin lie
    anywhere (yaw ±180°).  Success: the block's true final centre within 4 cm
    horizontally of the bin's centre and within 2 cm vertically of 1 cm above the
    floor.  Oracle ``gripper_and_held_relative_to_X`` with ``held`` the rule
    ``color=red`` and ``X = bin``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ..scene import Entity
from .place import HeldPlacement, _place_one
from .reach import ReachRedCup, scatter
from .scenario import GRIPPER, WorldState, entities_from, gripper_holding_at
from .tabletop import (
    BLOCK,
    CUP,
    HELD_WORKSPACE,
    PLATE,
    Region,
    Shape,
    fits,
    horizontal_distance,
    resting_pose,
    sample_table_height,
    sample_until,
    tilt_deg,
)
from .teacher import carried

SAUCER = Shape(height=0.01, radius=0.07)
BIN = Shape(height=0.02, length=0.18, width=0.12)  # a shallow bin: its floor, as a slab


@dataclass(frozen=True, kw_only=True, eq=False)
class MugOnSaucer(HeldPlacement):
    """Put the grasped mug on the saucer; a plate comes and goes."""

    batch_judge: ClassVar[bool] = True

    name: str = "mug_on_saucer"
    description: str = (
        "place the grasped mug on the saucer; a plate lies in a third of the "
        "demonstrations and in half of the new scenes"
    )
    oracle: tuple[str, dict[str, str]] = field(
        default_factory=lambda: (
            "gripper_and_held_relative_to_X",
            {"gripper": GRIPPER, "held": "mug", "X": "saucer"},
        )
    )
    saucer_demo: Region = Region(x=(0.55, 0.75), y=(-0.20, 0.20), yaw=(-20.0, 20.0))
    saucer_test: Region = Region(yaw=(-180.0, 180.0))
    plate_region: Region = Region(yaw=(-180.0, 180.0))
    plate_in_demonstrations: float = 1 / 3
    plate_in_scenes: float = 1 / 2
    clearance: float = 0.02  # m between the saucer's and the plate's footprints

    held: ClassVar[str | None] = "mug"

    @property
    def entities(self) -> dict[str, Entity]:
        return entities_from(
            [
                (GRIPPER, "end_effector", {}),
                ("mug", "object", {"color": "white", "category": "cup"}),
                ("saucer", "object", {"category": "saucer"}),
                ("plate", "object", {"category": "plate"}),
            ]
        )

    def _objects(self, rng, table_z, region, plate_probability):
        saucer = _place_one(rng, SAUCER, region, table_z, "the saucer")
        poses = {"saucer": saucer}
        if rng.random() < plate_probability:
            poses["plate"] = sample_until(
                rng,
                lambda r: resting_pose(PLATE, *self.plate_region.sample(r), table_z),
                lambda pose: fits(PLATE.outline(pose), [SAUCER.outline(saucer)], self.clearance),
                "the plate",
            )
        return poses

    def objects_for_demonstration(
        self, rng: np.random.Generator, index: int, table_z: float
    ) -> dict[str, np.ndarray]:
        return self._objects(rng, table_z, self.saucer_demo, self.plate_in_demonstrations)

    def objects_for_test(self, rng: np.random.Generator, table_z: float) -> dict[str, np.ndarray]:
        return self._objects(rng, table_z, self.saucer_test, self.plate_in_scenes)

    def intended_goal(self, state: WorldState, rng: np.random.Generator) -> np.ndarray:
        saucer = state.poses["saucer"]
        return self._place_cup(state, saucer[:2], SAUCER.top_z(saucer), rng)

    def judge(self, truth: WorldState, final: dict[str, np.ndarray]) -> bool:
        saucer = truth.poses["saucer"]
        return self._cup_on(final["mug"], saucer[..., :2], SAUCER.top_z(saucer))


@dataclass(frozen=True, kw_only=True, eq=False)
class NewRedCup(ReachRedCup):
    """Reach for the red cup; at test time it is a red cup the demonstrations never saw."""

    name: str = "new_red_cup"
    description: str = (
        "reach for the red cup; in the new scenes the demonstrated red cup is gone and "
        "a never-seen red cup is declared in the scene"
    )
    oracle: tuple[str, dict[str, str]] = field(
        default_factory=lambda: ("gripper_relative_to_X", {"gripper": GRIPPER, "X": "color=red"})
    )
    paper_success: dict[int, float] = field(default_factory=dict)
    new_target: str = "red_cup_new"

    @property
    def scene_entities(self) -> dict[str, Entity]:
        return entities_from([(self.new_target, "object", {"color": "red", "category": "cup"})])

    def objects_for_test(self, rng: np.random.Generator, table_z: float) -> dict[str, np.ndarray]:
        names = [self.new_target] + [n for n in self.entities if n not in (GRIPPER, self.target)]
        return scatter(rng, table_z, [(n, CUP, self.cups_test) for n in names], self._clearance)

    def target_in(self, truth: WorldState) -> str:
        return self.new_target if self.new_target in truth.poses else self.target

    def judge(self, truth: WorldState, final: dict[str, np.ndarray]) -> bool:
        target = self.target_in(truth)
        gripper, cup = final[GRIPPER], truth.poses[target]
        return (horizontal_distance(gripper, cup) <= self.horizontal_tolerance) & (
            abs(gripper[..., 2] - cup[..., 2] - self.approach_height) <= self.vertical_tolerance
        )


_OTHER_COLOURS = ("green", "blue", "yellow")


@dataclass(frozen=True, kw_only=True, eq=False)
class SortRedBlock(HeldPlacement):
    """Put the grasped red block into the bin; a different red block every time."""

    name: str = "sort_red_block"
    description: str = (
        "put the grasped red block into the bin; a different red block in each "
        "demonstration, blocks of other colours around"
    )
    oracle: tuple[str, dict[str, str]] = field(
        default_factory=lambda: (
            "gripper_and_held_relative_to_X",
            {"gripper": GRIPPER, "held": "color=red", "X": "bin"},
        )
    )
    red_blocks: int = 6
    bin_demo: Region = Region(x=(0.55, 0.75), y=(-0.20, 0.20), yaw=(-30.0, 30.0))
    bin_test: Region = Region(yaw=(-180.0, 180.0))
    blocks_region: Region = Region(yaw=(-180.0, 180.0))
    clearance: float = 0.02  # m between footprints
    drop_height: float = 0.01  # m, the block's bottom above the bin's floor
    horizontal_tolerance: float = 0.04  # m

    held: ClassVar[str | None] = None  # a different block each time: see _holding

    @property
    def entities(self) -> dict[str, Entity]:
        specs = [(GRIPPER, "end_effector", {}), ("bin", "object", {"category": "bin"})]
        specs += [
            (f"red_block_{k}", "object", {"color": "red", "category": "block"})
            for k in range(1, self.red_blocks + 1)
        ]
        specs += [
            (f"{c}_block_{k}", "object", {"color": c, "category": "block"})
            for c in _OTHER_COLOURS
            for k in (1, 2)
        ]
        return entities_from(specs)

    def _holding(self, rng, table_z, workspace, held, region) -> WorldState:
        others = [f"{c}_block_{k}" for c in _OTHER_COLOURS for k in (1, 2)]
        items = [("bin", BIN, region)] + [(n, BLOCK, self.blocks_region) for n in others]
        objects = scatter(rng, table_z, items, lambda a, b: self.clearance)
        gripper = workspace.sample(rng, table_z)
        grasp = self.grasp.sample(rng)
        poses = {GRIPPER: gripper, held: carried(gripper, grasp), **objects}
        return WorldState(poses, table_z, held, grasp)

    def demonstration_state(self, rng: np.random.Generator, index: int) -> WorldState:
        held = f"red_block_{index % self.red_blocks + 1}"
        return self._holding(rng, self.table_height, self.gripper_demo, held, self.bin_demo)

    def test_state(self, rng: np.random.Generator) -> WorldState:
        table_z = sample_table_height(rng, self.table_height, self.table_height_jitter)
        held = f"red_block_{int(rng.integers(self.red_blocks)) + 1}"
        return self._holding(rng, table_z, HELD_WORKSPACE, held, self.bin_test)

    def objects_for_demonstration(self, rng, index, table_z):  # pragma: no cover - see _holding
        raise NotImplementedError

    def objects_for_test(self, rng, table_z):  # pragma: no cover - see _holding
        raise NotImplementedError

    def _drop_point(self, bin_pose: np.ndarray) -> np.ndarray:
        floor = BIN.top_z(bin_pose)
        return np.array([bin_pose[0], bin_pose[1], floor + self.drop_height + BLOCK.height / 2])

    def intended_goal(self, state: WorldState, rng: np.random.Generator) -> np.ndarray:
        target = self._drop_point(state.poses["bin"])
        return gripper_holding_at(target, self.teacher.choose_yaw(rng), state.grasp)

    def judge(self, truth: WorldState, final: dict[str, np.ndarray]) -> bool:
        block, target = final[truth.held], self._drop_point(truth.poses["bin"])
        return (
            horizontal_distance(block, target) <= self.horizontal_tolerance
            and abs(block[2] - target[2]) <= self.vertical_tolerance
            and tilt_deg(block) <= self.max_tilt
        )
