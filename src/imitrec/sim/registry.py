"""The built-in scenarios, registered by name in this one place.

The four of the paper's section V come first (``place_on_coaster``,
``reach_red_cup``, ``set_table``, ``set_table_no_fork``), then the project's own
(``place_in_robot_frame``, ``align_with_box``, ``distractors``, ``heavy_noise``,
``pour_into_bowl``, ``tilted_insertion``), then those whose objects vary
(``mug_on_saucer``, ``new_red_cup``, ``sort_red_block``: :mod:`~imitrec.sim.varying`).
The whole tasks (:mod:`.tasks`, recordings with grasps and releases) are in
:data:`TASK_SCENARIOS`; :func:`get_scenario` finds both kinds.
"""

from __future__ import annotations

from dataclasses import replace

from ..errors import InputError
from .place import HEAVY_NOISE, AlignWithBox, PlaceInRobotFrame, PlaceOnCoaster
from .reach import ReachAmongDistractors, ReachRedCup
from .scenario import Scenario
from .table_setting import SetTable, SetTableNoFork
from .task_scenario import TaskScenario
from .tasks import HandOver, PickAndPlace, SetTableTask, StackBlocks
from .tilt import PourIntoBowl, TiltedInsertion
from .varying import MugOnSaucer, NewRedCup, SortRedBlock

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
        PourIntoBowl(),
        TiltedInsertion(),
        MugOnSaucer(),
        NewRedCup(),
        SortRedBlock(),
    )
}
"""Every built-in single-motion scenario by name, in the order above."""

TASK_SCENARIOS: dict[str, TaskScenario] = {
    scenario.name: scenario
    for scenario in (PickAndPlace(), StackBlocks(), SetTableTask(), HandOver())
}
"""Every built-in whole-task scenario by name."""


#: The variation a whole-task scenario's name may carry: ``task_pick_place@stop-early=0.4``.
STOP_EARLY = "@stop-early="


def stop_early_name(name: str, fraction: float) -> str:
    """The name of whole task ``name`` with ``fraction`` of its recordings stopping early
    (:attr:`~imitrec.sim.task_scenario.TaskScenario.stop_early`); ``name`` for 0."""
    return name if fraction == 0 else f"{name}{STOP_EARLY}{fraction:g}"


def get_scenario(name: str) -> Scenario | TaskScenario:
    """The registered scenario (single motion or whole task) called ``name``.

    A whole task's name may end with ``@stop-early=F`` (:func:`stop_early_name`): the
    same scenario, a share ``F`` (0 to 1) of its recordings stopping early.

    Raises
    ------
    InputError
        ``<scenario>: unknown scenario 'x' (known: ...)`` for an unknown name.
    """
    if name in TASK_SCENARIOS:
        return TASK_SCENARIOS[name]
    base, marker, value = name.partition(STOP_EARLY)
    if marker and base in TASK_SCENARIOS:
        try:
            fraction = float(value)
        except ValueError:
            fraction = -1.0
        if not 0 <= fraction <= 1:
            raise InputError(
                "<scenario>", "", f"{name!r}: the share stopping early is 0 to 1, got {value!r}"
            )
        return replace(TASK_SCENARIOS[base], name=name, stop_early=fraction)
    try:
        return SCENARIOS[name]
    except KeyError:
        known = ", ".join([*SCENARIOS, *TASK_SCENARIOS])
        raise InputError("<scenario>", "", f"unknown scenario {name!r} (known: {known})") from None
