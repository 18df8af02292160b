"""Whole-task scenarios: consistent openings, the teacher's rule succeeds, wrong goals fail."""

import numpy as np
import pytest

from imitrec.poses import compose, pose_from_xyz_yaw, relative_pose
from imitrec.sim import TASK_SCENARIOS, get_scenario
from imitrec.sim.scenario import GRIPPER
from imitrec.sim.task_scenario import OPEN, TaskCase

NAMES = list(TASK_SCENARIOS)


@pytest.fixture(scope="module", params=NAMES)
def pool(request):
    scenario = TASK_SCENARIOS[request.param]
    demos, truths = scenario.demonstration_pool(np.random.default_rng(3), return_truth=True)
    return scenario, demos, truths


def test_registered_and_found_by_name():
    assert {"task_pick_place", "task_stack_blocks", "task_set_table", "task_hand_over"} <= set(
        NAMES
    )
    assert get_scenario("task_pick_place") is TASK_SCENARIOS["task_pick_place"]


def test_openings_close_at_each_grasp_and_open_at_each_release(pool):
    scenario, demos, truths = pool
    assert demos.has_openings
    grips = [s.grip for s in scenario.steps if s.grip is not None]
    for demo, states in zip(demos.demonstrations, truths, strict=True):
        opening = demo.openings[GRIPPER]
        assert opening.shape == demo.times.shape and (opening >= 0).all()
        closed = opening < OPEN - 0.01
        changes = np.flatnonzero(np.diff(closed.astype(int)))
        kinds = ["close" if closed[c + 1] else "open" for c in changes]
        assert kinds == grips
        assert opening[0] == pytest.approx(OPEN, abs=0.003)
        # the object named by each reach is held after it, and the task ends as the rule says
        for k, step in enumerate(scenario.steps):
            if step.kind == "reach":
                assert states[k + 1].held == step.obj
            assert scenario.step_success(k, states[k], states[k + 1])


def test_held_object_moves_with_the_gripper_only_while_closed(pool):
    scenario, demos, _ = pool
    demo = demos.demonstrations[0]
    reach = next(s for s in scenario.steps if s.kind == "reach")
    obj, gripper = demo.poses[reach.obj], demo.poses[GRIPPER]
    closed = demo.openings[GRIPPER] < 0.09
    first = int(np.argmax(closed))
    # before the grasp the object stays put (marker noise only)
    assert np.abs(obj[:first, :3] - obj[0, :3]).max() < 0.02
    # while held, its pose in the gripper frame is constant up to the noise
    held = np.flatnonzero(closed)[: np.argmax(~closed[first:]) or None]
    relative = relative_pose(obj[held], gripper[held])
    assert np.abs(relative[:, :3] - relative[:, :3].mean(axis=0)).max() < 0.02
    assert np.linalg.norm(obj[held[-1], :3] - obj[held[0], :3]) > 0.05


def test_demonstrations_are_deterministic_and_independent_of_the_pool_size():
    scenario = TASK_SCENARIOS["task_pick_place"]
    a = scenario.demonstration_pool(np.random.default_rng(5))
    b = scenario.demonstration_pool(np.random.default_rng(5))
    np.testing.assert_array_equal(
        a.demonstrations[2].poses["cup"], b.demonstrations[2].poses["cup"]
    )
    np.testing.assert_array_equal(
        a.demonstrations[2].openings[GRIPPER], b.demonstrations[2].openings[GRIPPER]
    )


@pytest.mark.parametrize("name", NAMES)
def test_the_rule_succeeds_on_test_cases(name):
    scenario = TASK_SCENARIOS[name]
    for t in range(10):
        case = scenario.test_case(np.random.default_rng([9, t]))
        assert case.scene.openings[GRIPPER] == pytest.approx(OPEN, abs=0.003)
        outcomes = scenario.run(case, scenario.teacher_goals(case))
        assert [o.success for o in outcomes] == [True] * len(scenario.steps)


def _shifted(goals, k, dxyz):
    goals = list(goals)
    pose = goals[k][0].copy()
    pose[:3] += dxyz
    goals[k] = (pose, goals[k][1])
    return goals


@pytest.mark.parametrize("name", NAMES)
def test_a_missed_grasp_carries_nothing_and_fails_the_task(name):
    scenario = TASK_SCENARIOS[name]
    case = scenario.test_case(np.random.default_rng(2))
    goals = scenario.teacher_goals(case)
    obj = scenario.steps[0].obj
    across = scenario.graspable(obj).across
    # beside the object across the fingers: they close on one side of it
    side = compose(goals[0][0], pose_from_xyz_yaw([0.0, across + 0.01, 0.0]))[:3] - goals[0][0][:3]
    outcomes = scenario.run(case, _shifted(goals, 0, side))
    assert not outcomes[0].success and outcomes[0].state.held is None
    assert not outcomes[1].success
    start = case.truth.poses[obj]
    np.testing.assert_allclose(outcomes[1].state.poses[obj][:3], start[:3], atol=1e-9)
    # too high: the fingertips close above it
    high = scenario.graspable(obj).vertical + 0.005
    assert not scenario.run(case, _shifted(goals, 0, [0, 0, high]))[0].success


@pytest.mark.parametrize("name", NAMES)
def test_a_wrong_carry_goal_fails_that_step_only(name):
    scenario = TASK_SCENARIOS[name]
    case = scenario.test_case(np.random.default_rng(4))
    goals = scenario.teacher_goals(case)
    k = next(i for i, s in enumerate(scenario.steps) if s.kind == "carry")
    outcomes = scenario.run(case, _shifted(goals, k, [0.06, 0.0, 0.0]))
    assert [o.success for o in outcomes[:k]] == [True] * k
    assert not outcomes[k].success


def test_a_block_grasped_across_its_diagonal_slips():
    scenario = TASK_SCENARIOS["task_stack_blocks"]
    case = scenario.test_case(np.random.default_rng(1))
    goal = scenario.teacher_goals(case)[0][0]
    turned = compose(goal, pose_from_xyz_yaw([0.0, 0.0, 0.0], np.deg2rad(45.0)))
    assert scenario.run(case, [(turned, "close")])[0].state.held is None


def test_released_object_rests_on_what_is_under_it():
    scenario = TASK_SCENARIOS["task_stack_blocks"]
    case = scenario.test_case(np.random.default_rng(6))
    goals = scenario.teacher_goals(case)
    lifted = _shifted(goals, 1, [0.0, 0.0, 0.012])  # let go 1.2 cm above the blue block
    state = scenario.run(case, lifted)[1].state
    blue, green = state.poses["blue_block"], state.poses["green_block"]
    assert green[2] == pytest.approx(blue[2] + 0.04)


def test_task_cases_pickle():
    import pickle

    case = TASK_SCENARIOS["task_set_table"].test_case(np.random.default_rng(0))
    again = pickle.loads(pickle.dumps(case))
    assert isinstance(again, TaskCase) and again.truth.table_z == case.truth.table_z


# ------------------------------------------------------------------ recordings that stop early


@pytest.mark.parametrize("name", ["task_pick_place", "task_set_table"])
def test_a_share_of_the_recordings_stops_before_the_last_release(name):
    from imitrec.task import task_events

    whole = get_scenario(name).demonstration_pool(np.random.default_rng(3))
    stopping = get_scenario(f"{name}@stop-early=0.4").demonstration_pool(np.random.default_rng(3))
    events = task_events(stopping)
    full = len(task_events(whole)[0])
    stopped = [d for d, e in enumerate(events) if len(e) < full]
    assert stopped == [2, 4, 7, 9]  # 4 of 10, spread over the pool
    for d, (a, b) in enumerate(zip(stopping.demonstrations, whole.demonstrations, strict=True)):
        # each a start of the whole recording, the others the same to the bit
        np.testing.assert_array_equal(a.poses["gripper"], b.poses["gripper"][: len(a.times)])
        assert (len(a.times) < len(b.times)) == (d in stopped)
        if d in stopped:  # holding an object, or between steps: never before the first grasp
            assert events[d] and events[d][0].kind == "grasp"


def test_a_task_without_a_release_and_bad_shares():
    from imitrec.errors import InputError

    same = get_scenario("task_hand_over@stop-early=0.4").demonstration_pool(
        np.random.default_rng(1)
    )
    whole = get_scenario("task_hand_over").demonstration_pool(np.random.default_rng(1))
    assert [len(d.times) for d in same.demonstrations] == [
        len(d.times) for d in whole.demonstrations
    ]
    with pytest.raises(InputError, match="the share stopping early is 0 to 1, got '2'"):
        get_scenario("task_pick_place@stop-early=2")
