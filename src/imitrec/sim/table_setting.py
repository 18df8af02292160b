"""Setting a table: the held cup goes beside the plate, on the side opposite the fork.

Entities ``gripper``, ``cup`` (held; radius 4 cm, height 10 cm), ``plate`` (radius
12 cm, 2 cm high, ``category=plate``) and ``fork`` (18 x 3 cm, 1 cm high, its long
side along its own x axis, ``category=fork``).  "Left" is the plate's +y side.

``set_table`` (paper section V-C)
    Demonstrations: plate at ``x in [0.55, 0.70]``, ``y in [-0.15, 0.15]``, yaw
    ±10°; the fork beside it, its centre at ``(U(-1, 1) cm, side * (16 ± 1) cm)``
    in the plate frame, its yaw the plate's ``± 10°`` (layouts where the fork
    touches the plate are redrawn).  The side alternates with the demonstration's
    index: ``demo-01`` (index 0) has the fork on the left, ``demo-02`` on the right,
    and so on, so the pool of 12 holds 6 of each and every prefix is balanced
    within one; the order is deterministic (the evaluation draws subsets).  The
    teacher stands the cup on the table on the other side, its centre at
    ``(U(-1, 1) cm, -side * (18 ± 1) cm)`` in the plate frame.

    Test: the plate anywhere plausible, its centre drawn from
    ``x in [0.56, 0.74]``, ``y in [-0.19, 0.19]`` with yaw ±20°; the fork always
    on the left; table height ±5 cm.  The gripper starts from the demonstrations'
    range: the paper varies "the poses of the objects" and the table height only
    (section V-C).  Every layout, demonstration or test, is redrawn until the
    plate, the fork and both cup spots (18 cm either side) lie on the table.

    Success: the cup's true final centre, in the plate's frame, has
    ``y in [-0.26, -0.10]`` (the side opposite the fork), ``|x| < 0.08``, its
    bottom within 2 cm of the table and a tilt of at most 20°.  Pool 12, 5-12
    demonstrations.  Oracle ``held_relative_to_X`` with ``X = plate`` (the rule's
    frame; the fork's side is the context of the oracle's reproduction).  Paper:
    65 % with 5, 96 % with 12 demonstrations.
``set_table_no_fork``
    The same demonstrations (the fork present); the test scenes have no fork at
    all.  Success: the cup on either side, ``|y| in [0.10, 0.26]``, the rest as
    above.  Pool 12, 12 demonstrations.  Oracle ``held_relative_to_X`` with
    ``X = plate``.  Paper: 82 % with 12 demonstrations.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ..poses import relative_pose, yaw_of
from ..scene import Entity
from .place import CUP_PROPERTIES, HeldPlacement
from .scenario import GRIPPER, WorldState, entities_from
from .tabletop import (
    CUP,
    FORK,
    GRIPPER_DEMO_START,
    PLATE,
    Region,
    Workspace,
    on_table,
    point_in,
    resting_pose,
    sample_until,
    separated,
    tilt_deg,
)

LEFT, RIGHT = 1.0, -1.0


@dataclass(frozen=True, kw_only=True, eq=False)
class SetTable(HeldPlacement):
    """Put the cup beside the plate, opposite the fork (the fork on the left at test)."""

    batch_judge: ClassVar[bool] = True

    name: str = "set_table"
    description: str = "place the grasped cup beside the plate, on the side opposite the fork"
    pool_size: int = 12
    demo_counts: tuple[int, ...] = (5, 6, 7, 8, 9, 10, 11, 12)
    # the success rule is the cup's place in the plate's frame; the fork only says
    # which side, which the oracle reads from the arrangement (its context)
    oracle: tuple[str, dict[str, str]] = field(
        default_factory=lambda: (
            "held_relative_to_X",
            {"gripper": GRIPPER, "held": "cup", "X": "plate"},
        )
    )
    paper_success: dict[int, float] = field(default_factory=lambda: {5: 0.65, 12: 0.96})
    plate_demo: Region = Region(x=(0.55, 0.70), y=(-0.15, 0.15), yaw=(-10.0, 10.0))
    plate_test: Region = Region(x=(0.56, 0.74), y=(-0.19, 0.19), yaw=(-20.0, 20.0))
    fork_offset: float = 0.16  # m along the plate's y axis
    fork_yaw: float = 10.0  # degrees about the plate's yaw
    cup_offset: float = 0.18  # m along the plate's y axis
    jitter: float = 0.01  # m, half-width of the uniform jitter of both offsets (x and y)
    side_band: tuple[float, float] = (0.10, 0.26)  # m, |y| of the cup in the plate frame
    along_tolerance: float = 0.08  # m, |x| of the cup in the plate frame
    fork_at_test: bool = True
    gripper_test: Workspace = GRIPPER_DEMO_START  # the paper varies only objects and table here

    @property
    def entities(self) -> dict[str, Entity]:
        return entities_from(
            [
                (GRIPPER, "end_effector", {}),
                ("cup", "object", CUP_PROPERTIES),
                ("plate", "object", {"category": "plate"}),
                ("fork", "object", {"category": "fork"}),
            ]
        )

    @staticmethod
    def _spot(plate: np.ndarray, x: float, y: float) -> np.ndarray:
        """The table point ``(2,)`` at ``(x, y)`` in the frame of the plate at ``plate``."""
        return point_in(plate, [x, y, 0.0])[:2]

    def _beside(self, plate: np.ndarray, y: float, rng: np.random.Generator) -> np.ndarray:
        """A point ``(2,)`` at plate-frame ``(U(-j, j), y + U(-j, j))``."""
        dx, dy = rng.uniform(-self.jitter, self.jitter, size=2)
        return self._spot(plate, dx, y + dy)

    def _layout(
        self, rng: np.random.Generator, region: Region, side: float, table_z: float
    ) -> dict[str, np.ndarray]:
        def propose(r):
            plate = resting_pose(PLATE, *region.sample(r), table_z)
            fork_yaw = yaw_of(plate[3:]) + np.deg2rad(r.uniform(-self.fork_yaw, self.fork_yaw))
            fork_xy = self._beside(plate, side * self.fork_offset, r)
            return {"plate": plate, "fork": resting_pose(FORK, *fork_xy, fork_yaw, table_z)}

        def plausible(poses):
            plate, fork = PLATE.outline(poses["plate"]), FORK.outline(poses["fork"])
            spots = [
                CUP.outline(
                    resting_pose(CUP, *self._spot(poses["plate"], 0.0, s * self.cup_offset), 0, 0)
                )
                for s in (LEFT, RIGHT)
            ]
            return all(on_table(o) for o in [plate, fork, *spots]) and separated(plate, fork)

        return sample_until(rng, propose, plausible, "the plate and the fork")

    def objects_for_demonstration(
        self, rng: np.random.Generator, index: int, table_z: float
    ) -> dict[str, np.ndarray]:
        return self._layout(rng, self.plate_demo, LEFT if index % 2 == 0 else RIGHT, table_z)

    def objects_for_test(self, rng: np.random.Generator, table_z: float) -> dict[str, np.ndarray]:
        poses = self._layout(rng, self.plate_test, LEFT, table_z)
        if not self.fork_at_test:
            del poses["fork"]
        return poses

    def intended_goal(self, state: WorldState, rng: np.random.Generator) -> np.ndarray:
        plate = state.poses["plate"]
        side = np.sign(relative_pose(state.poses["fork"], plate)[1])
        xy = self._beside(plate, -side * self.cup_offset, rng)
        return self._place_cup(state, xy, state.table_z, rng)

    def beside_plate(self, cup: np.ndarray, plate: np.ndarray, fork: np.ndarray | None) -> bool:
        """The cup ``(7,)`` in the band beside the plate: opposite the fork, or either side
        without one (``fork`` None); ``|x| < along_tolerance`` in the plate frame.  Also
        for a batch (poses ``(N, 7)``, every one with a fork or none): ``(N,)``."""
        relative = relative_pose(cup, plate)
        x, y = relative[..., 0], relative[..., 1]
        low, high = self.side_band
        if fork is not None:
            y = -np.sign(relative_pose(fork, plate)[..., 1]) * y
        else:
            y = abs(y)
        beside = (low <= y) & (y <= high) & (abs(x) < self.along_tolerance)
        return bool(beside) if np.ndim(beside) == 0 else beside

    def judge(self, truth: WorldState, final: dict[str, np.ndarray]) -> bool:
        cup = final["cup"]
        return (
            self.beside_plate(cup, truth.poses["plate"], truth.poses.get("fork"))
            & (abs(CUP.bottom_z(cup) - truth.table_z) <= self.vertical_tolerance)
            & (tilt_deg(cup) <= self.max_tilt)
        )


@dataclass(frozen=True, kw_only=True, eq=False)
class SetTableNoFork(SetTable):
    """:class:`SetTable`'s demonstrations; test scenes without the fork, either side succeeds."""

    name: str = "set_table_no_fork"
    description: str = (
        "set_table's demonstrations; the fork is removed at test time (cup on either side)"
    )
    demo_counts: tuple[int, ...] = (12,)
    oracle: tuple[str, dict[str, str]] = field(
        default_factory=lambda: (
            "held_relative_to_X",
            {"gripper": GRIPPER, "held": "cup", "X": "plate"},
        )
    )
    paper_success: dict[int, float] = field(default_factory=lambda: {12: 0.82})
    fork_at_test: bool = False
