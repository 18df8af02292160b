"""Reproductions executed in a physics simulator (MuJoCo, the ``imitrec[sim]`` extra).

A goal pose that is geometrically right can still tip a cup over or drop it beside
the coaster.  This package builds a MuJoCo tabletop from a scenario's entities and
a test case's true state (:mod:`._mjcf`), moves a mocap gripper along the
decision's trajectory, releases the held object at the goal and lets the scene
settle (:mod:`._execute`), and judges success on what physics leaves, with one
judge per scenario family (:mod:`._judges`).  Whole tasks (:mod:`._task`) run plan
step by step with fingers that close, grasps that can fail and releases
(:func:`run_task`).  :mod:`._render` draws the start and settled states offscreen
(the evaluation's trial pictures: :mod:`imitrec.evaluation.trial_pictures`),
:func:`render_task` every step of a whole plan (:mod:`._task_render`).

>>> import numpy as np
>>> from imitrec.sim import get_scenario
>>> from imitrec.method.what_to_imitate import WhatToImitate
>>> from imitrec.physics import physical_success
>>> scenario = get_scenario("place_on_coaster")
>>> pool = scenario.demonstration_pool(np.random.default_rng(0))
>>> case = scenario.test_case(np.random.default_rng(1))
>>> decision = WhatToImitate().fit(pool).reproduce(case.scene)
>>> physical_success(scenario, case, decision)  # doctest: +SKIP
True

MuJoCo is imported on first use only; without it these functions raise
``ModuleNotFoundError`` with the install hint.
"""

from __future__ import annotations

from ._execute import Outcome, execute
from ._judges import JUDGES, Judge, judge_for
from ._mjcf import MASSES, SHAPES
from ._task import TaskOutcome, execute_task, run_task

__all__ = [
    "JUDGES",
    "MASSES",
    "SHAPES",
    "Judge",
    "Outcome",
    "TaskOutcome",
    "execute",
    "execute_task",
    "judge_for",
    "physical_success",
    "render_task",
    "run_task",
    "run_trial",
]


def run_trial(scenario, case, decision, on_frame=None) -> tuple[bool, Outcome]:
    """Execute ``decision`` in ``case`` as ``scenario``'s family does; ``(success, outcome)``."""
    judge = judge_for(scenario)
    outcome = execute(scenario, case, decision, release=judge.release, on_frame=on_frame)
    if not outcome.valid or outcome.unstable:
        return False, outcome
    return bool(judge.rule(scenario, case.truth, outcome)), outcome


def physical_success(scenario, case, decision) -> bool:
    """Whether ``decision`` achieves the action in ``case`` once executed in MuJoCo.

    Parameters
    ----------
    scenario : imitrec.sim.Scenario
    case : imitrec.sim.TestCase
        Simulated on its true state (``case.truth``).
    decision : imitrec.method.decision.Decision
        Its gripper trajectory is followed; a trajectory with NaN fails.
    """
    return run_trial(scenario, case, decision)[0]


def render_task(scenario, case, task, path, observe, title: str = ""):
    """Run a whole plan closed loop in MuJoCo and picture the start and every step settled.

    See :func:`imitrec.physics._task_render.render_task`.
    """
    from ._task_render import render_task as render

    return render(scenario, case, task, path, observe, title)
