"""The built-in scenarios, registered by name in this one place.

The four of the paper's section V come first (``place_on_coaster``,
``reach_red_cup``, ``set_table``, ``set_table_no_fork``), then the project's own
(``place_in_robot_frame``, ``align_with_box``, ``distractors``, ``heavy_noise``).
"""

from __future__ import annotations

from ..errors import InputError
from .place import HEAVY_NOISE, AlignWithBox, PlaceInRobotFrame, PlaceOnCoaster
from .reach import ReachAmongDistractors, ReachRedCup
from .scenario import Scenario
from .table_setting import SetTable, SetTableNoFork

SCENARIOS: dict[str, Scenario] = {
    scenario.name: scenario
    for scenario in (
        PlaceOnCoaster(),
        ReachRedCup(),
        SetTable(),
        SetTableNoFork(),
        PlaceInRobotFrame(),
        AlignWithBox(),
        ReachAmongDistractors(),
        PlaceOnCoaster(
            name="heavy_noise",
            description="place_on_coaster with three times the marker and kinematics noise",
            noise=HEAVY_NOISE,
            paper_success={},
        ),
    )
}
"""Every built-in scenario by name, in the order above."""


def get_scenario(name: str) -> Scenario:
    """The registered scenario called ``name``.

    Raises
    ------
    InputError
        ``<scenario>: unknown scenario 'x' (known: ...)`` for an unknown name.
    """
    try:
        return SCENARIOS[name]
    except KeyError:
        known = ", ".join(SCENARIOS)
        raise InputError("<scenario>", "", f"unknown scenario {name!r} (known: {known})") from None
