"""Whole plans in MuJoCo: the rule's plan succeeds, a grasp that misses carries nothing."""

from types import SimpleNamespace

import numpy as np
import pytest

from imitrec.physics._backend import configure_gl

configure_gl()  # the offscreen OpenGL backend, before MuJoCo's first import
pytest.importorskip("mujoco")

from imitrec.physics import execute_task  # noqa: E402
from imitrec.sim import TASK_SCENARIOS  # noqa: E402
from imitrec.sim.scenario import GRIPPER  # noqa: E402
from imitrec.sim.teacher import minimum_jerk  # noqa: E402


def _planner(scenario, case, shift=None):
    """Plans each step straight to the rule's goal from the gripper's observed pose,
    coming down from 8 cm above it (``shift`` moves step 1's goal)."""
    goals = scenario.teacher_goals(case)

    def plan_step(k, scene):
        goal, grip = goals[k - 1]
        goal = goal.copy()
        if k == 1 and shift is not None:
            goal[:3] += shift
        start = scene.poses[GRIPPER]
        above = goal[:3] + [0.0, 0.0, 0.08]
        tau = np.linspace(0.0, 1.0, 21)
        path = np.vstack([minimum_jerk(start[:3], above, tau), minimum_jerk(above, goal[:3], tau)])
        trajectory = np.hstack([path, np.repeat(goal[None, 3:], len(path), axis=0)])
        decision = SimpleNamespace(
            goal={GRIPPER: goal}, trajectory={GRIPPER: trajectory}, times=np.arange(42) * 0.1
        )
        return SimpleNamespace(decision=decision, grip=grip)

    return plan_step


def test_the_rules_plan_picks_and_places_the_cup():
    scenario = TASK_SCENARIOS["task_pick_place"]
    case = scenario.test_case(np.random.default_rng(0))
    outcome = execute_task(scenario, case, _planner(scenario, case), np.random.default_rng)
    assert outcome.verdicts == [True, True, True]
    cup, coaster = outcome.states[-1].poses["cup"], outcome.states[-1].poses["coaster"]
    assert np.hypot(*(cup[:2] - coaster[:2])) < 0.03 and outcome.states[-1].held is None


def test_fingers_that_miss_the_cup_do_not_carry_it():
    scenario = TASK_SCENARIOS["task_pick_place"]
    case = scenario.test_case(np.random.default_rng(0))
    start = case.truth.poses["cup"].copy()
    # 3 cm too high: the fingertips close above the cup's rim
    plan = _planner(scenario, case, shift=np.array([0.0, 0.0, 0.03]))
    outcome = execute_task(scenario, case, plan, np.random.default_rng)
    assert outcome.verdicts == [False, None, None]
    assert outcome.states[-1].held is None
    np.testing.assert_allclose(outcome.states[-1].poses["cup"][:2], start[:2], atol=0.01)


def test_every_step_is_seen_settled_and_pictured(tmp_path):
    from imitrec.physics._task_render import TaskRenderer, save_panels

    scenario = TASK_SCENARIOS["task_pick_place"]
    case = scenario.test_case(np.random.default_rng(0))
    seen = []

    def on_step(k, step, model, data, verdict):
        seen.append((k, verdict, step is None))
        renderer(k, step, model, data, verdict)

    renderer = TaskRenderer(scenario, case)
    execute_task(scenario, case, _planner(scenario, case), np.random.default_rng, on_step)
    assert seen == [(0, None, True), (1, True, False), (2, True, False), (3, True, False)]
    assert [title for title, _ in renderer.panels] == [
        "start",
        "1. grasp the cup, close: success",
        "2. cup onto the coaster, open: success",
        "3. withdraw: success",
    ]
    assert all(image.shape == (300, 400, 3) and image.std() > 5 for _, image in renderer.panels)
    path = save_panels(renderer.panels, tmp_path / "plan.png", "task_pick_place in MuJoCo")
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20000
    assert [p.name for p in tmp_path.iterdir()] == ["plan.png"]  # nothing left beside it
    # a grasp that misses: the start and the failed step, nothing after it
    renderer = TaskRenderer(scenario, case)
    plan = _planner(scenario, case, shift=np.array([0.0, 0.0, 0.03]))
    execute_task(scenario, case, plan, np.random.default_rng, renderer)
    assert [title for title, _ in renderer.panels] == ["start", "1. grasp the cup, close: failure"]


@pytest.mark.slow
def test_the_cup_is_reached_from_above_and_not_pushed_away():
    """task_set_table, five demonstrations, trial 5 of seed 0 (subset 5 of 10): the
    fork let go beside the plate leaves the gripper low beside the cup; the warped
    path came in sideways and the fingers pushed the cup away before closing.  With
    the demonstrated approach (reached from above) the cup is grasped."""
    from imitrec.evaluation.trials import draw, subset, subset_indices
    from imitrec.physics import run_task
    from imitrec.sim import get_scenario
    from imitrec.task import Task

    scenario = get_scenario("task_set_table")
    pool, cases = draw(scenario, 6, 0)
    demos = subset(pool, subset_indices(0, scenario.pool_size, 5, 5))
    verdicts = {}
    for shaped in (True, False):
        task = Task("robust", grasp_approach=shaped).fit(demos)
        outcome = run_task(scenario, cases[5], task, lambda k: np.random.default_rng([0, 4, 5, k]))
        verdicts[shaped] = outcome.verdicts[:3]
    assert verdicts[True] == [True, True, True]
    assert verdicts[False] == [True, True, False]
