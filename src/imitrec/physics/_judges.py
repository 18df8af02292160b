"""Physical success: one judge per scenario family, on the state physics leaves.

A judge sees the scenario, the true start state and the :class:`~._execute.Outcome`
and decides on the *settled* poses (objects that were pushed are judged where they
ended).  Every judge requires the objects it names to be at rest (slower than
2 cm/s and 0.5 rad/s) and a cup to stand upright (tilt at most 20°, the
scenarios' own rule).

=====================  ========  ==================================================
family                 release   success on the settled state
=====================  ========  ==================================================
place_on_coaster,      yes       the cup's centre within the coaster's radius (5 cm)
heavy_noise                      of the coaster's centre, horizontally; its bottom
                                 within 3 mm of the coaster's top (resting on it)
set_table,             yes       the cup on the table (bottom within 5 mm of the
set_table_no_fork                top) and in the scenario's band beside the settled
                                 plate, opposite the settled fork (either side
                                 without a fork)
align_with_box         yes       the cup on the table, its centre within 3 cm of
                                 the spot 15 cm along the settled box's x axis
place_in_robot_frame   no        a hand-over: the cup, still held, within 3 cm of
                                 the drop-off point
mug_on_saucer          yes       the mug's centre within the saucer's radius (7 cm),
                                 its bottom within 3 mm of the saucer's top
sort_red_block         yes       the held block at rest on the bin's floor (its bottom
                                 within 3 mm), within 4 cm of the bin's centre
reach_red_cup,         --        the gripper ends within the scenario's tolerances
distractors,                     (3 cm) of the pre-grasp pose above the red cup's
new_red_cup                      true start (the new one), and it is untouched: moved
                                 less than 1 cm, still upright
pour_into_bowl         no        the cup, still held, meets the scenario's rule
                                 (tilt, its direction, the mouth over the bowl) on
                                 the settled state, the bowl undisturbed (moved
                                 less than 1 cm)
tilted_insertion       no        the peg, still held, meets the scenario's rule
                                 against the settled holder; the hole is not
                                 modelled (the holder is solid), so the peg's
                                 contact pushes the holder: a lower bound
=====================  ========  ==================================================

:data:`JUDGES` maps each scenario class to its :class:`Judge`; a subclass without
an entry of its own inherits its parent's (looked up along the class's MRO).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from ..sim.place import AlignWithBox, PlaceInRobotFrame, PlaceOnCoaster
from ..sim.reach import ReachRedCup
from ..sim.scenario import GRIPPER
from ..sim.table_setting import SetTable
from ..sim.tabletop import BLOCK, COASTER, CUP, horizontal_distance, tilt_deg
from ..sim.tilt import PourIntoBowl, TiltedInsertion
from ..sim.varying import BIN, SAUCER, MugOnSaucer, SortRedBlock
from ._execute import Outcome

MAX_TILT = 20.0  # degrees
ON_SUPPORT = 0.003  # m: a cup's bottom within this of the coaster's top rests on it
ON_TABLE = 0.005  # m: a cup's bottom within this of the table top stands on the table
UNTOUCHED = 0.01  # m: a target moved less than this was not disturbed


@dataclass(frozen=True)
class Judge:
    """How a family's reproduction is executed (``release``) and judged (``rule``)."""

    rule: Callable[[object, object, Outcome], bool]
    release: bool = True


def upright(pose: np.ndarray) -> bool:
    """Tilt of ``pose`` ``(7,)`` at most :data:`MAX_TILT` degrees."""
    return tilt_deg(pose) <= MAX_TILT


def _standing_cup(outcome: Outcome, name: str) -> np.ndarray | None:
    """The settled pose of cup ``name`` if it is at rest and upright, else None."""
    cup = outcome.settled[name]
    return cup if outcome.at_rest(name) and upright(cup) else None


def cup_on_coaster(scenario, truth, outcome: Outcome) -> bool:
    """The held cup rests upright on the coaster (within the coaster's radius)."""
    cup = _standing_cup(outcome, truth.held)
    if cup is None:
        return False
    coaster = outcome.settled["coaster"]
    return (
        horizontal_distance(cup, coaster) <= COASTER.radius
        and abs(CUP.bottom_z(cup) - COASTER.top_z(coaster)) <= ON_SUPPORT
    )


def mug_on_saucer(scenario, truth, outcome: Outcome) -> bool:
    """The held mug rests upright on the saucer (within the saucer's radius)."""
    mug = _standing_cup(outcome, truth.held)
    if mug is None:
        return False
    saucer = outcome.settled["saucer"]
    return (
        horizontal_distance(mug, saucer) <= SAUCER.radius
        and abs(CUP.bottom_z(mug) - SAUCER.top_z(saucer)) <= ON_SUPPORT
    )


def block_in_bin(scenario, truth, outcome: Outcome) -> bool:
    """The held block rests on the bin's floor, within the tolerance of its centre."""
    block = outcome.settled[truth.held]
    if not outcome.at_rest(truth.held):
        return False
    floor = outcome.settled["bin"]
    return (
        horizontal_distance(block, floor) <= scenario.horizontal_tolerance
        and abs(BLOCK.bottom_z(block) - BIN.top_z(floor)) <= ON_SUPPORT
    )


def _on_table(cup: np.ndarray, outcome: Outcome) -> bool:
    return abs(CUP.bottom_z(cup) - outcome.table_z) <= ON_TABLE


def cup_beside_plate(scenario, truth, outcome: Outcome) -> bool:
    """The cup stands on the table in the scenario's band beside the settled plate."""
    cup = _standing_cup(outcome, truth.held)
    if cup is None or not _on_table(cup, outcome):
        return False
    settled = outcome.settled
    return scenario.beside_plate(cup, settled["plate"], settled.get("fork"))


def cup_by_box(scenario, truth, outcome: Outcome) -> bool:
    """The cup stands on the table within tolerance of the spot along the settled box."""
    cup = _standing_cup(outcome, truth.held)
    if cup is None or not _on_table(cup, outcome):
        return False
    spot = scenario.spot(outcome.settled["box"])
    return horizontal_distance(cup, spot) <= scenario.horizontal_tolerance


def cup_handed_over(scenario, truth, outcome: Outcome) -> bool:
    """The cup, still held and upright, within tolerance (3-D) of the drop-off point."""
    cup = outcome.settled[truth.held]
    distance = np.linalg.norm(cup[:3] - np.asarray(scenario.dropoff))
    return bool(distance <= scenario.tolerance and upright(cup))


def gripper_at_target(scenario, truth, outcome: Outcome) -> bool:
    """The gripper at the pre-grasp pose above the target, the target undisturbed."""
    target = scenario.target_in(truth)
    start, end = outcome.start[target], outcome.settled[target]
    moved = np.linalg.norm(end[:3] - start[:3])
    if moved >= UNTOUCHED or not upright(end) or not outcome.at_rest(target):
        return False
    gripper, cup = outcome.settled[GRIPPER], truth.poses[target]
    return bool(
        horizontal_distance(gripper, cup) <= scenario.horizontal_tolerance
        and abs(gripper[2] - cup[2] - scenario.approach_height) <= scenario.vertical_tolerance
    )


def cup_pours_into_bowl(scenario, truth, outcome: Outcome) -> bool:
    """The held cup meets the pouring rule over the undisturbed bowl."""
    bowl = outcome.settled["bowl"]
    if np.linalg.norm(bowl[:3] - outcome.start["bowl"][:3]) >= UNTOUCHED:
        return False
    settled = replace(truth, poses={**truth.poses, "bowl": bowl})
    return scenario.judge(settled, {truth.held: outcome.settled[truth.held]})


def peg_in_hole(scenario, truth, outcome: Outcome) -> bool:
    """The held peg meets the insertion rule against the settled holder."""
    settled = replace(truth, poses={**truth.poses, "holder": outcome.settled["holder"]})
    return scenario.judge(settled, {truth.held: outcome.settled[truth.held]})


JUDGES: dict[type, Judge] = {
    PourIntoBowl: Judge(cup_pours_into_bowl, release=False),
    TiltedInsertion: Judge(peg_in_hole, release=False),
    PlaceOnCoaster: Judge(cup_on_coaster),
    MugOnSaucer: Judge(mug_on_saucer),
    SortRedBlock: Judge(block_in_bin),
    SetTable: Judge(cup_beside_plate),
    AlignWithBox: Judge(cup_by_box),
    PlaceInRobotFrame: Judge(cup_handed_over, release=False),
    ReachRedCup: Judge(gripper_at_target, release=False),
}
"""The physical judge of every scenario family, by scenario class."""


def judge_for(scenario) -> Judge:
    """The :class:`Judge` of ``scenario``'s family (nearest class in its MRO).

    Raises
    ------
    ValueError
        If no class of the scenario has a judge.
    """
    for cls in type(scenario).__mro__:
        if cls in JUDGES:
            return JUDGES[cls]
    raise ValueError(f"scenario {scenario.name!r}: no physical judge for {type(scenario).__name__}")
