"""The built-in simulator of tabletop scenarios (paper section V and more).

It produces only :class:`~imitrec.scene.DemonstrationSet` and
:class:`~imitrec.scene.Scene` objects, and judges goal poses on the true state;
nothing scenario-specific reaches the method.

>>> import numpy as np
>>> from imitrec.sim import get_scenario
>>> scenario = get_scenario("place_on_coaster")
>>> pool = scenario.demonstration_pool(np.random.default_rng(0))
>>> case = scenario.test_case(np.random.default_rng(1))
>>> len(pool.demonstrations), sorted(case.scene.poses)
(10, ['coaster', 'cup', 'gripper'])

Modules: :mod:`~imitrec.sim.scenario` (the base class and the protocol),
:mod:`~imitrec.sim.teacher` (paths, imprecision, grasp), :mod:`~imitrec.sim.noise`
(observation noise), :mod:`~imitrec.sim.tabletop` (table, workspace, sizes), one
module per family (:mod:`~imitrec.sim.place`, :mod:`~imitrec.sim.reach`,
:mod:`~imitrec.sim.table_setting`) and :mod:`~imitrec.sim.registry`; whole tasks
(grasp, carry, release) in :mod:`~imitrec.sim.task_scenario` and :mod:`~imitrec.sim.tasks`.
"""

from .noise import MarkerNoise
from .registry import SCENARIOS, TASK_SCENARIOS, get_scenario
from .scenario import DemonstrationTruth, Scenario, TestCase, WorldState
from .task_scenario import TaskCase, TaskScenario, TaskState
from .teacher import Grasp, Teacher

__all__ = [
    "SCENARIOS",
    "TASK_SCENARIOS",
    "DemonstrationTruth",
    "Grasp",
    "MarkerNoise",
    "Scenario",
    "TaskCase",
    "TaskScenario",
    "TaskState",
    "Teacher",
    "TestCase",
    "WorldState",
    "get_scenario",
]
