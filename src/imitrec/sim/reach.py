"""Reach actions: the empty gripper goes to a pre-grasp pose above one object.

``reach_red_cup`` (paper section V-B)
    Entities ``gripper``, ``red_cup``, ``green_cup``, ``blue_cup`` (radius 4 cm,
    height 10 cm, pose at the centre; properties ``color`` and ``category=cup``).
    Nothing is held; the path goes straight (with the teacher's wobble).  Goal: the
    gripper 12 cm above the red cup's centre, yaw a comfortable ``U(-10°, 10°)`` in
    the torso frame.  Demonstrations: the red cup at ``x in [0.50, 0.72]``,
    ``y in [-0.20, 0.20]``, yaw ±20°; the green and blue cups fixed at
    ``(0.80, 0.28)`` and ``(0.80, -0.28)``, yaw 0 (they differ between
    demonstrations only by marker noise).  Test: all three cups anywhere on the
    table (yaw ±180°, centres at least 12 cm apart), the gripper anywhere in the
    workspace, table height ±5 cm.  Success: the gripper goal within 3 cm
    horizontally of the red cup's true centre and within 3 cm of 12 cm above it.
    Pool 10, 5-10 demonstrations.  Oracle ``gripper_relative_to_X`` with
    ``X = red_cup``.  Paper: 74 % with 5, 88.8 % with 10 demonstrations (its Fig. 6
    shows up to 92.6 %).
``distractors``
    The same reach among twenty distractors: six cups (green, blue, yellow, white,
    black, orange) and fourteen 4 cm blocks (two of each of red, green, blue,
    yellow, white, black, orange; ``category=block``), lying anywhere on the table
    (yaw ±180°) in every demonstration and test.  The red cup keeps 4 cm from every
    other footprint (so 12 cm between cup centres), the others 1 cm.  Success and
    oracle as ``reach_red_cup``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ..poses import pose_from_xyz_yaw
from ..scene import Entity
from .scenario import GRIPPER, Scenario, WorldState, entities_from
from .tabletop import (
    BLOCK,
    CUP,
    Region,
    Shape,
    edge_normals,
    fits,
    horizontal_distance,
    on_table,
    resting_pose,
    sample_until,
    separated,
)

_COLORS = ("red", "green", "blue", "yellow", "white", "black", "orange")


def scatter(
    rng: np.random.Generator,
    table_z: float,
    items: list[tuple[str, Shape, Region]],
    clearance,
    fixed: dict[str, np.ndarray] | None = None,
    tries: int = 200,
    restarts: int = 200,
) -> dict[str, np.ndarray]:
    """Rest the ``(name, shape, region)`` items on the table, one after the other.

    ``clearance(a, b)`` gives the minimum gap (m) between the footprints of the
    objects named ``a`` and ``b``.  ``fixed`` poses are placed first and kept.  An
    item that finds no room in ``tries`` proposals restarts the whole layout.

    Returns
    -------
    dict of str to ndarray, shape (7,)
        The fixed poses followed by the items, in order.
    """
    shapes = {name: shape for name, shape, _ in items}
    for _ in range(restarts):
        poses = dict(fixed or {})
        outlines = {name: shapes[name].outline(p) for name, p in poses.items()}
        normals = {name: edge_normals(outline) for name, outline in outlines.items()}
        for name, shape, region in items:
            for _ in range(tries):
                pose = resting_pose(shape, *region.sample(rng), table_z)
                outline = shape.outline(pose)
                if not on_table(outline):
                    continue
                own = edge_normals(outline)
                if all(
                    separated(outline, other, clearance(name, o), (own, normals[o]))
                    for o, other in outlines.items()
                ):
                    poses[name], outlines[name], normals[name] = pose, outline, own
                    break
            else:
                break
        else:
            return poses
    raise RuntimeError(f"could not lay out {len(items)} objects on the table")


@dataclass(frozen=True, kw_only=True, eq=False)
class ReachRedCup(Scenario):
    """Reach for the red cup; the green and blue cups stay put in the demonstrations."""

    batch_judge: ClassVar[bool] = True

    name: str = "reach_red_cup"
    description: str = "reach for the red cup (green and blue cups fixed in the demonstrations)"
    oracle: tuple[str, dict[str, str]] = field(
        default_factory=lambda: ("gripper_relative_to_X", {"gripper": GRIPPER, "X": "red_cup"})
    )
    paper_success: dict[int, float] = field(default_factory=lambda: {5: 0.74, 10: 0.888})
    red_demo: Region = Region(x=(0.50, 0.72), y=(-0.20, 0.20), yaw=(-20.0, 20.0))
    fixed_cups: tuple[tuple[str, float, float], ...] = (
        ("green_cup", 0.80, 0.28),
        ("blue_cup", 0.80, -0.28),
    )
    cups_test: Region = Region(yaw=(-180.0, 180.0))
    cup_spacing: float = 0.12  # m between cup centres
    approach_height: float = 0.12  # m above the target's centre
    horizontal_tolerance: float = 0.03  # m
    vertical_tolerance: float = 0.03  # m

    target: str = "red_cup"

    @property
    def entities(self) -> dict[str, Entity]:
        return entities_from(
            [(GRIPPER, "end_effector", {})]
            + [
                (f"{color}_cup", "object", {"color": color, "category": "cup"})
                for color in ("red", "green", "blue")
            ]
        )

    def _clearance(self, a: str, b: str) -> float:
        return self.cup_spacing - 2 * CUP.radius

    def target_in(self, truth: WorldState) -> str:
        """The object reached for in ``truth`` (:attr:`target`)."""
        return self.target

    def objects_for_demonstration(
        self, rng: np.random.Generator, index: int, table_z: float
    ) -> dict[str, np.ndarray]:
        fixed = {name: resting_pose(CUP, x, y, 0.0, table_z) for name, x, y in self.fixed_cups}
        red = sample_until(
            rng,
            lambda r: resting_pose(CUP, *self.red_demo.sample(r), table_z),
            lambda pose: fits(
                CUP.outline(pose),
                [CUP.outline(p) for p in fixed.values()],
                self._clearance(self.target, ""),
            ),
            "the red cup",
        )
        return {self.target: red, **fixed}

    def objects_for_test(self, rng: np.random.Generator, table_z: float) -> dict[str, np.ndarray]:
        names = [name for name in self.entities if name != GRIPPER]
        return scatter(rng, table_z, [(n, CUP, self.cups_test) for n in names], self._clearance)

    def intended_goal(self, state: WorldState, rng: np.random.Generator) -> np.ndarray:
        cup = state.poses[self.target]
        position = cup[:3] + np.array([0.0, 0.0, self.approach_height])
        return pose_from_xyz_yaw(position, self.teacher.choose_yaw(rng))

    def judge(self, truth: WorldState, final: dict[str, np.ndarray]) -> bool:
        gripper, cup = final[GRIPPER], truth.poses[self.target]
        return (horizontal_distance(gripper, cup) <= self.horizontal_tolerance) & (
            abs(gripper[..., 2] - cup[..., 2] - self.approach_height) <= self.vertical_tolerance
        )


def _distractor_specs() -> list[tuple[str, Shape, dict]]:
    cups = [
        (f"{c}_cup", CUP, {"color": c, "category": "cup"})
        for c in ("green", "blue", "yellow", "white", "black", "orange")
    ]
    blocks = [
        (f"{c}_block_{k}", BLOCK, {"color": c, "category": "block"})
        for k in (1, 2)
        for c in _COLORS
    ]
    return cups + blocks


@dataclass(frozen=True, kw_only=True, eq=False)
class ReachAmongDistractors(ReachRedCup):
    """Reach for the red cup among twenty distractors scattered anew in every demonstration."""

    name: str = "distractors"
    description: str = "reach for the red cup among twenty distractor objects"
    paper_success: dict[int, float] = field(default_factory=dict)
    distractor_region: Region = Region(yaw=(-180.0, 180.0))
    clearance: float = 0.01  # m between footprints not involving the red cup

    @property
    def entities(self) -> dict[str, Entity]:
        specs = [
            (GRIPPER, "end_effector", {}),
            (self.target, "object", {"color": "red", "category": "cup"}),
        ]
        specs += [(name, "object", props) for name, _, props in _distractor_specs()]
        return entities_from(specs)

    def _clearance(self, a: str, b: str) -> float:
        if self.target in (a, b):
            return self.cup_spacing - 2 * CUP.radius
        return self.clearance

    def _layout(self, rng, table_z, red_region):
        items = [(self.target, CUP, red_region)]
        items += [(name, shape, self.distractor_region) for name, shape, _ in _distractor_specs()]
        return scatter(rng, table_z, items, self._clearance)

    def objects_for_demonstration(
        self, rng: np.random.Generator, index: int, table_z: float
    ) -> dict[str, np.ndarray]:
        return self._layout(rng, table_z, self.red_demo)

    def objects_for_test(self, rng: np.random.Generator, table_z: float) -> dict[str, np.ndarray]:
        return self._layout(rng, table_z, self.cups_test)
