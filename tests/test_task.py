"""The task layer: events, steps, Task.fit / reproduce and the plan (imitrec.task)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from taskfactory import (
    OPEN,
    expected_goals,
    pick_and_place,
    pick_and_place_demonstration,
    pick_and_place_scene,
)

from imitrec.encoding import decision_document, plan_document, step_document
from imitrec.errors import InputError
from imitrec.methods import make_method
from imitrec.poses import compose, relative_pose
from imitrec.scene import Demonstration, Scene
from imitrec.task import EventDetection, Task, predict_scene, segment, task_events
from imitrec.task.events import clean_opening

TIMES = np.arange(60) * 0.1


def kinds(events):
    return [e.kind for e in events]


# ------------------------------------------------------------------ events


def square(levels_and_lengths):
    return np.concatenate([np.full(n, level) for level, n in levels_and_lengths])


def test_a_grasp_and_a_release_at_the_middle_of_their_changes():
    opening = square([(0.08, 20), (0.04, 20), (0.08, 20)])
    events = EventDetection().detect(opening, TIMES, "gripper")
    assert kinds(events) == ["grasp", "release"]
    # the carrying samples are exactly the closed ones
    assert events[0].index == 20 and events[1].index == 39
    assert events[0].grip == "close" and events[1].grip == "open"
    assert events[0].time == pytest.approx(2.0)


def test_a_slow_close_is_one_grasp():
    closing = np.linspace(0.08, 0.02, 15)  # 1.5 s, never a big change between two samples
    opening = np.concatenate([np.full(20, 0.08), closing, np.full(25, 0.02)])
    events = EventDetection().detect(opening, TIMES, "gripper")
    assert kinds(events) == ["grasp"]
    # the first sample at or below the middle of the two levels
    assert opening[events[0].index] <= 0.05 < opening[events[0].index - 1]


def test_noise_and_spikes_make_no_event(rng):
    for _ in range(20):
        opening = 0.08 + rng.normal(0.0, 0.002, 60)
        opening[rng.integers(0, 60)] = 0.0  # one dropped reading
        assert EventDetection().detect(opening, TIMES, "gripper") == []


def test_noisy_grasps_are_found_in_every_seeded_trial(rng):
    for _ in range(20):
        opening = square([(0.085, 20), (0.065, 20), (0.085, 20)]) + rng.normal(0, 0.001, 60)
        assert kinds(EventDetection().detect(opening, TIMES, "gripper")) == ["grasp", "release"]


def test_a_brief_regrip_is_no_event():
    opening = square([(0.08, 20), (0.03, 10), (0.07, 2), (0.03, 8), (0.08, 20)])
    assert kinds(EventDetection().detect(opening, TIMES, "gripper")) == ["grasp", "release"]
    # the same opening held long enough is a release and a grasp
    opening = square([(0.08, 15), (0.03, 10), (0.07, 10), (0.03, 10), (0.08, 15)])
    assert kinds(EventDetection().detect(opening, TIMES, "gripper")) == [
        "grasp", "release", "grasp", "release"
    ]  # fmt: skip


def test_a_wide_and_a_thin_object_in_one_demonstration():
    # the fingers stop early on a wide cup, late on a thin fork
    opening = square([(0.085, 12), (0.068, 12), (0.085, 12), (0.01, 12), (0.085, 12)])
    assert kinds(EventDetection().detect(opening, TIMES, "gripper")) == [
        "grasp", "release", "grasp", "release"
    ]  # fmt: skip


def test_a_gripper_that_barely_moves_has_no_event():
    opening = square([(0.08, 30), (0.079, 30)])
    assert EventDetection().detect(opening, TIMES, "gripper") == []


def test_gaps_are_interpolated_and_too_few_openings_give_none():
    opening = square([(0.08, 20), (0.04, 20), (0.08, 20)])
    opening[5:15] = np.nan
    assert kinds(EventDetection().detect(opening, TIMES, "gripper")) == ["grasp", "release"]
    assert clean_opening(np.array([np.nan, 0.02, np.nan])) is None


def test_a_start_in_the_closed_state():
    opening = square([(0.03, 30), (0.08, 30)])
    assert kinds(EventDetection().detect(opening, TIMES, "gripper")) == ["release"]


# ------------------------------------------------------------------ steps


@pytest.fixture
def whole_task():
    return pick_and_place(np.random.default_rng(11))


def test_segment_cuts_every_demonstration_into_three_steps(whole_task):
    steps = segment(whole_task)
    assert len(steps) == 3
    assert [s.action for s in steps] == [f"pick_and_place step {k}" for k in (1, 2, 3)]
    parts = [s.demonstrations for s in steps]
    for demo, first, second, third in zip(whole_task.demonstrations, *parts, strict=True):
        assert first.name == second.name == third.name == demo.name
        # one step's end is the next one's start; together they are the demonstration
        assert first.times[-1] == second.times[0] and second.times[-1] == third.times[0]
        assert first.times[0] == demo.times[0] and third.times[-1] == demo.times[-1]
        assert len(first.times) + len(second.times) + len(third.times) == len(demo.times) + 2
        grasped = demo.poses["cup"][len(first.times) - 1]
        np.testing.assert_array_equal(second.poses["cup"][0], grasped)


def test_robust_detection_on_slow_closes_and_regrips():
    rng = np.random.default_rng(5)
    demos = pick_and_place(rng, close_samples=12, opening_noise=0.001, regrip=True)
    events = task_events(demos)
    assert all(kinds(e) == ["grasp", "release"] for e in events)


def test_a_demonstration_with_another_sequence_is_named(whole_task):
    odd = pick_and_place_demonstration("odd-one", np.random.default_rng(3))
    opening = odd.openings["gripper"].copy()
    opening[-12:] = 0.03  # closes again at the end, and stays closed
    odd = Demonstration(odd.name, odd.times, odd.poses, {"gripper": opening})
    demos = replace(whole_task, demonstrations=[*whole_task.demonstrations, odd])
    with pytest.raises(InputError) as caught:
        task_events(demos)
    message = str(caught.value)
    assert "demonstrations[6]" in message and "'odd-one' shows grasp at" in message
    assert message.count("grasp at") == 3 and "'demo-01' shows grasp at" in message
    # the others may have stopped early, but a step needs two demonstrations
    assert "its step 3 would be learnt from it alone" in message
    # or one (steps_from_one): then the odd one's steps 3-4 are its own
    assert [len(e) for e in task_events(demos, fewest=1)] == [2] * 6 + [3]


def test_a_demonstration_without_openings_among_others_is_named(whole_task):
    plain = whole_task.demonstrations[2]
    plain = Demonstration(plain.name, plain.times, plain.poses, {})
    others = whole_task.demonstrations
    demos = replace(whole_task, demonstrations=[*others[:2], plain, *others[3:]])
    shows = r"demonstrations\[2\].*'demo-03' shows no grasp or release"
    with pytest.raises(InputError, match=shows):
        Task("paper").fit(demos)


# ------------------------------------------------------------------ the task


@pytest.fixture
def fitted(whole_task):
    return Task("robust").fit(whole_task)


def test_every_step_is_learnt_by_the_method_itself(fitted, whole_task):
    assert fitted.events_ == [("grasp", "gripper"), ("release", "gripper")]
    assert fitted.grips_ == ["close", "open", None]
    assert [type(m).__name__ for m in fitted.steps_] == ["RobustWhatToImitate"] * 3
    # reaching, carrying (the cup moves with the gripper), reaching
    assert [h["gripper"] for h in fitted.held_] == [None, "cup", None]
    # the task layer wraps the method: step k decides as the method fitted on step k
    # alone, from the scene with the resting objects' heights fused; the trajectory
    # of a step that ends with a grasp ends with the demonstrated approach
    scene = pick_and_place_scene(np.random.default_rng(8))
    method = make_method("robust").fit(fitted.step_demonstrations_[0])
    alone = method.reproduce(fitted.resting_[0].fuse(scene))
    first = fitted.reproduce(scene).steps[0].decision
    approach = fitted.approaches_[0]
    shaped = alone if approach is None else approach.shape(alone)
    assert decision_document(first) == decision_document(shaped)
    assert decision_document(first)["goal"] == decision_document(alone)["goal"]
    # without the two task-layer options, exactly the method's decision on the scene
    plain = Task("robust", resting_heights=False, grasp_approach=False).fit(whole_task)
    assert plain.resting_ == [None] * 3 and plain.approaches_ == [None] * 3
    assert decision_document(plain.reproduce(scene).steps[0].decision) == decision_document(
        method.reproduce(scene)
    )


def test_a_step_ending_with_a_grasp_knows_the_object_it_closes_on(fitted, whole_task):
    # from the object the next step holds; the other steps end with no grasp
    assert [s.grasped for s in fitted.step_demonstrations_] == [{"gripper": "cup"}, {}, {}]
    assert [s.grasped for s in segment(whole_task)] == [{}, {}, {}]
    # robust reaches in the cup's frame alone; the paper's method knows nothing of it
    assert {c.frames for c in fitted.steps_[0].fitted_.theta} == {("cup",)}
    paper = Task("paper").fit(whole_task)
    alone = make_method("paper").fit(segment(whole_task)[0])
    assert paper.steps_[0].fitted_.theta == alone.fitted_.theta
    assert {c.frames for c in alone.fitted_.theta} > {("cup",)}


def test_the_cup_is_reached_in_its_frame_after_the_fork_was_set():
    """Five demonstrations of task_set_table (pool seed 2): with the grasp unknown,
    the cup's grasp, which varies, looked less certain than the gripper's relation to
    the fork or the plate just set, and robust reached for those in most scenes."""
    from imitrec.evaluation.trials import draw, subset, subset_indices
    from imitrec.sim import get_scenario

    scenario = get_scenario("task_set_table")
    pool, cases = draw(scenario, 8, 2)
    demos = subset(pool, subset_indices(2, scenario.pool_size, 5, 0))
    informed = Task("robust").fit(demos)
    # contact_ties off too: it takes the cup, nearest the gripper's end, where they tie
    blind = Task("robust", grasped_frame=False, contact_ties=False).fit(demos)
    frames = [informed.reproduce(c.scene).steps[2].decision.binding["X"] for c in cases]
    assert frames == ["cup"] * len(cases)
    frames = [blind.reproduce(c.scene).steps[2].decision.binding.get("X") for c in cases]
    assert frames.count("cup") < len(cases) / 2


def test_the_plan_reaches_grasps_carries_and_withdraws(fitted):
    task = fitted
    rng = np.random.default_rng(21)
    for _ in range(5):
        scene = pick_and_place_scene(rng)
        plan = task.reproduce(scene)
        expected = expected_goals(scene)
        reach, carry, withdraw = plan.steps
        assert [s.held for s in plan.steps] == [None, "cup", None]
        assert [s.grip for s in plan.steps] == ["close", "open", None]
        assert [s.number for s in plan.steps] == [1, 2, 3]
        tolerance = 0.005
        assert np.linalg.norm(reach.decision.goal["gripper"][:3] - expected["reach"]) < tolerance
        assert np.linalg.norm(carry.decision.goal["cup"][:3] - expected["carry"]) < tolerance
        assert np.linalg.norm(withdraw.decision.goal["gripper"][:3] - expected["withdraw"]) < 0.03
        assert plan.goal is withdraw.decision.goal


def test_later_scenes_are_predicted(fitted):
    scene = pick_and_place_scene(np.random.default_rng(4))
    reach, carry, withdraw = fitted.reproduce(scene).steps
    assert reach.scene is scene
    # after the reach: the gripper at its goal, the cup still where it stood
    np.testing.assert_array_equal(carry.scene.poses["gripper"], reach.decision.goal["gripper"])
    np.testing.assert_array_equal(carry.scene.poses["cup"], scene.poses["cup"])
    assert carry.scene.openings["gripper"] < OPEN - 0.01  # closed on the cup
    # after the carry: the cup where it was put, the coaster untouched
    np.testing.assert_array_equal(withdraw.scene.poses["cup"], carry.decision.goal["cup"])
    np.testing.assert_array_equal(withdraw.scene.poses["coaster"], scene.poses["coaster"])
    assert withdraw.scene.openings["gripper"] == pytest.approx(OPEN, abs=0.002)


def test_predict_scene_moves_the_held_object_by_its_grasp_when_the_goal_omits_it(fitted):
    scene = pick_and_place_scene(np.random.default_rng(4))
    carry = fitted.reproduce(scene).steps[1]
    decision = replace(carry.decision, goal={"gripper": carry.decision.goal["gripper"]})
    after = predict_scene(carry.scene, decision, "gripper", "cup")
    grasp = relative_pose(carry.scene.poses["cup"], carry.scene.poses["gripper"])
    expected = compose(decision.goal["gripper"], grasp)
    np.testing.assert_allclose(after.poses["cup"], expected, atol=1e-12)
    np.testing.assert_array_equal(after.poses["gripper"], decision.goal["gripper"])


def test_predict_scene_keeps_what_the_scene_gives_without_orientation(fitted):
    carry = fitted.reproduce(pick_and_place_scene(np.random.default_rng(4))).steps[1]
    scene = replace(carry.scene, unoriented=frozenset({"cup"}))
    after = predict_scene(scene, carry.decision, "gripper", "cup")
    assert after.unoriented == frozenset({"cup"})


def test_closing_the_loop_with_nothing_moved_gives_the_same_steps(fitted):
    scene = pick_and_place_scene(np.random.default_rng(6))
    plan = fitted.reproduce(scene)
    for k in (2, 3):
        observed = plan.steps[k - 1].scene
        again = fitted.reproduce(Scene(observed.frame, dict(observed.poses)), step=k)
        assert [s.number for s in again.steps] == list(range(k, 4))
        for mine, full in zip(again.steps, plan.steps[k - 1 :], strict=True):
            assert step_document(mine) == step_document(full)


def test_a_step_out_of_range_and_an_unknown_method(fitted, whole_task):
    scene = pick_and_place_scene(np.random.default_rng(6))
    with pytest.raises(ValueError, match="between 1 and 3, got 4"):
        fitted.reproduce(scene, step=4)
    with pytest.raises(ValueError, match="unknown method 'nope'"):
        Task("nope").fit(whole_task)


def test_an_unfitted_estimator_is_copied_for_every_step(whole_task):
    estimator = make_method("paper", alpha=0.3)
    task = Task(estimator).fit(whole_task)
    assert len({id(m) for m in task.steps_}) == 3 and not hasattr(estimator, "held_")
    assert all(m.alpha == 0.3 for m in task.steps_) and task.method_name == "paper"


@pytest.mark.parametrize("method", ["paper", "nearest", "tpgmm", "all-features"])
def test_the_baselines_plan_step_by_step(method, whole_task):
    plan = Task(method).fit(whole_task).reproduce(pick_and_place_scene(np.random.default_rng(2)))
    assert len(plan.steps) == 3 and plan_document(plan)["method"] == method
    assert [s.held for s in plan.steps] == [None, "cup", None]


def test_errors_of_a_later_step_name_it(fitted):
    scene = pick_and_place_scene(np.random.default_rng(6))
    observed = fitted.reproduce(scene).steps[1].scene
    del observed.poses["gripper"]
    with pytest.raises(InputError, match=r"\(step 2\)"):
        fitted.reproduce(observed, step=2)


def test_the_plan_document(fitted):
    plan = fitted.reproduce(pick_and_place_scene(np.random.default_rng(9)))
    doc = plan_document(plan)
    assert doc["format"] == "imitrec/decision@1" and doc["method"] == "robust"
    assert doc["goal"] == decision_document(plan.steps[-1].decision)["goal"]
    assert doc["template"] == " > ".join(s.decision.template for s in plan.steps)
    assert doc["score"] == pytest.approx(sum(s.decision.score for s in plan.steps))
    assert doc["binding"]["held"] == "cup" and "X" not in doc["binding"]
    assert doc["candidates"] == []
    lengths = [len(s.decision.times) for s in plan.steps]
    assert len(doc["trajectory"]) == sum(lengths) - 2
    times = [sample["time"] for sample in doc["trajectory"]]
    assert all(b > a for a, b in zip(times, times[1:], strict=False))
    # the carrying samples move the cup too
    assert "cup" in doc["trajectory"][lengths[0]]["poses"]
    assert "cup" not in doc["trajectory"][0]["poses"]
    for step, expected in zip(doc["steps"], plan.steps, strict=True):
        assert step == step_document(expected)
        assert (step["held"], step["grip"]) == (expected.held, expected.grip)


def test_openings_without_events_are_one_step_deciding_as_without_openings(place_demos, rng):
    from factories import place_scene

    with_openings = replace(
        place_demos,
        demonstrations=[
            Demonstration(d.name, d.times, d.poses, {"gripper": np.full(len(d.times), 0.06)})
            for d in place_demos.demonstrations
        ],
    )
    task = Task("robust").fit(with_openings)
    assert task.events_ == [] and task.grips_ == [None]
    scene = place_scene(rng)
    plan = task.reproduce(scene)
    alone = make_method("robust").fit(place_demos).reproduce(scene)
    expected = {"step": 1, **decision_document(alone), "held": "cup", "grip": None}
    assert step_document(plan.steps[0]) == expected


def test_every_seeded_variation_of_the_task_shows_one_grasp_and_one_release():
    rng = np.random.default_rng(404)
    for _ in range(30):
        demo = pick_and_place_demonstration(
            "demo",
            rng,
            noise=rng.uniform(0.0, 0.003),
            opening_noise=rng.uniform(0.0, 0.0015),
            close_samples=int(rng.integers(1, 15)),
            regrip=bool(rng.integers(0, 2)),
        )
        events = EventDetection().detect(demo.openings["gripper"], demo.times, "gripper")
        assert kinds(events) == ["grasp", "release"]
        # the carrying samples hold the cup: it moves with the gripper, not before, not after
        grasp, release = events[0].index, events[1].index
        assert 20 <= grasp <= 20 + 16 and release >= grasp + 25


def test_events_of_two_end_effectors_are_ordered_and_named(whole_task):
    from imitrec.task.steps import demonstration_events

    demo = whole_task.demonstrations[0]
    late = np.roll(demo.openings["gripper"], 5)
    late[:5] = late[5]
    two = Demonstration(demo.name, demo.times, demo.poses, {"gripper": demo.openings["gripper"],
                                                            "left": late})  # fmt: skip
    events = demonstration_events(two)
    assert [(e.kind, e.end_effector) for e in events] == [
        ("grasp", "gripper"), ("grasp", "left"), ("release", "gripper"), ("release", "left")
    ]  # fmt: skip
    from imitrec.task.events import sequence_text

    assert sequence_text(events[:1], several=True).startswith("grasp (gripper) at ")


def test_events_that_leave_a_step_without_motion_are_an_error(whole_task):
    times = np.arange(6.0)
    opening = np.array([0.08, 0.08, 0.03, 0.08, 0.08, 0.08])
    demos = replace(
        whole_task,
        demonstrations=[
            Demonstration(f"d{k}", times, {"gripper": np.zeros((6, 7))}, {"gripper": opening})
            for k in range(2)
        ],
    )
    sharp = EventDetection(median_window=1, min_dwell=0.0)
    with pytest.raises(InputError, match=r"'d0': step 2 ends where it starts \(sample 2, 2.00 s\)"):
        task_events(demos, sharp)
    assert task_events(demos) == [[], []]  # the default rule sees a one-sample spike only


def test_a_recording_that_stops_during_the_release_shows_it():
    opening = square([(0.08, 20), (0.04, 37), (0.06, 1), (0.08, 2)])  # stops 0.2 s into it
    detection = EventDetection()
    assert kinds(detection.detect(opening, TIMES, "gripper")) == ["grasp"]
    events, ending = detection.detect_ending(opening, TIMES, "gripper")
    assert kinds(events) == ["grasp"] and ending.kind == "release" and ending.at_end
    assert ending.index == 57  # the last sample at or below the middle (cleaned: 0.06)


def test_a_placing_step_ends_with_the_demonstrated_approach_when_asked():
    rng = np.random.default_rng(21)
    demos = [pick_and_place_demonstration(f"d{i}", rng, from_above=0.2) for i in range(6)]
    demos = replace(pick_and_place(np.random.default_rng(0), 2), demonstrations=demos)
    plain = Task("robust").fit(demos)
    placing = Task("robust", place_approach=True).fit(demos)
    assert plain.approaches_[1] is None
    approach = placing.approaches_[1]
    assert approach is not None and approach.share < 0.5
    # 20 cm straight up from where the hand lets go
    scene = pick_and_place_scene(np.random.default_rng(22))
    a, b = (t.reproduce(scene).steps[1].decision for t in (plain, placing))
    assert np.array_equal(a.goal["gripper"], b.goal["gripper"])  # goals do not change
    goal = np.asarray(b.goal["gripper"])
    pre = compose(goal, np.concatenate([approach.offset, [0.0, 0.0, 0.0, 1.0]]))[:3]
    assert pre[2] - goal[2] == pytest.approx(0.2, abs=0.01)
    end = np.asarray(b.trajectory["gripper"])[-4:, :3] - goal[:3]
    line = (pre - goal[:3]) / np.linalg.norm(pre - goal[:3])
    assert np.abs(end - np.outer(end @ line, line)).max() < 1e-9  # straight down onto it
