"""A two-finger hand's grasps a half turn apart are one grasp (imitrec.task.symmetric_grasps)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from factories import CUP_ON_COASTER
from taskfactory import pick_and_place, pick_and_place_scene

from imitrec.errors import InputError
from imitrec.poses import (
    compose,
    inverse,
    matrix_from_pose,
    pose_from_xyz_yaw,
    relative_pose,
    rotation_angle,
)
from imitrec.scene import Entity
from imitrec.task import Task
from imitrec.task.symmetric_grasps import (
    SYMMETRY_PROPERTY,
    HandSymmetry,
    align_step,
    hand_symmetries,
    heading_turns,
    turned_about_z,
)

#: the hand's frame off the fingers' middle: the cup held 5 cm to the hand's side, as a
#: nut is held by its handle (a half turn of the hand puts it on the other side).
SIDE = pose_from_xyz_yaw([0.0, 0.05, 0.0])
HAND = HandSymmetry("gripper", "z")


def _sided(demos, mirrored: set[int], declared: bool = True):
    """The pick-and-place demonstrations with the hand's frame 5 cm beside the grasp, the
    hand turned by a half turn in the demonstrations ``mirrored``."""
    out = []
    for d, demo in enumerate(demos.demonstrations):
        hand = compose(demo.poses["gripper"], inverse(SIDE))
        if d in mirrored:
            hand = HAND.turned(hand)
        out.append(replace(demo, poses={**demo.poses, "gripper": hand}))
    entities = dict(demos.entities)
    if declared:
        entities["gripper"] = Entity("gripper", "end_effector", {SYMMETRY_PROPERTY: "z"})
    return replace(demos, demonstrations=out, entities=entities)


def _carrying_scene(rng, turned: bool):
    """A scene for step 2: the cup held as the demonstrations hold it (or the hand turned)."""
    scene = pick_and_place_scene(rng)
    gripper = scene.poses["gripper"]
    hand = compose(gripper, inverse(SIDE))
    hand = HAND.turned(hand) if turned else hand
    cup = compose(gripper, pose_from_xyz_yaw([0.0, 0.0, -0.07]))
    return replace(
        scene, poses={**scene.poses, "gripper": hand, "cup": cup}, openings={"gripper": 0.065}
    )


def test_a_half_turn_keeps_the_position_turns_two_axes_and_is_its_own_inverse():
    pose = pose_from_xyz_yaw([0.3, -0.1, 0.2], 0.4)
    turned = HAND.turned(pose)
    assert np.allclose(turned[:3], pose[:3])
    m, t = matrix_from_pose(pose), matrix_from_pose(turned)
    assert np.allclose(t[:3, 0], -m[:3, 0]) and np.allclose(t[:3, 1], -m[:3, 1])
    assert np.allclose(t[:3, 2], m[:3, 2])
    back = HAND.turned(turned)
    assert np.allclose(matrix_from_pose(back), m)
    assert np.isnan(HAND.turned(np.full(7, np.nan))).all()


def test_the_declared_axis_must_be_one_of_the_hands():
    good = {"hand": Entity("hand", "end_effector", {SYMMETRY_PROPERTY: "z"})}
    assert hand_symmetries(good, "f.json") == {"hand": HandSymmetry("hand", "z")}
    cup = {"cup": Entity("cup", "object", {SYMMETRY_PROPERTY: "z"})}
    assert hand_symmetries(cup, "f.json") == {}
    bad = {"hand": Entity("hand", "end_effector", {SYMMETRY_PROPERTY: "w"})}
    with pytest.raises(InputError) as caught:
        hand_symmetries(bad, "f.json")
    assert "symmetric_about" in caught.value.where and "'w'" in caught.value.what


def test_aligned_demonstrations_hold_the_object_one_way():
    rng = np.random.default_rng(3)
    demos = _sided(pick_and_place(rng, 6), mirrored={1, 3, 4})
    task = Task("robust").fit(demos)
    part = task.step_demonstrations_[1]  # the carry
    sides = []
    for demo in part.demonstrations:
        middle = len(demo.times) // 2
        sides.append(relative_pose(demo.poses["cup"][middle], demo.poses["gripper"][middle])[1])
    # the cup 5 cm to the same side of the hand in every demonstration
    assert np.allclose(sides, sides[0], atol=0.005) and abs(sides[0]) == pytest.approx(
        0.05, abs=0.005
    )
    (grasp,) = task.hands_[1].carrying
    assert grasp.held == "cup" and grasp.mean[1] == pytest.approx(sides[0], abs=0.005)
    assert task.starts_[1].grasps[0].radius < 0.01
    # the step's other entities as the demonstrations show them
    aligned, _ = align_step(part, HAND, "cup", carrying=True)
    assert aligned is part
    for a, b in zip(task.step_demonstrations_[0].demonstrations, demos.demonstrations, strict=True):
        assert np.array_equal(a.poses["coaster"], b.poses["coaster"][: len(a.times)])


def test_a_mirrored_grasp_is_held_and_carried_to_the_goal():
    rng = np.random.default_rng(5)
    demos = _sided(pick_and_place(rng, 6), mirrored={0, 2, 5})
    one_way = _sided(pick_and_place(np.random.default_rng(5), 6), set(), declared=False)
    task = Task("robust").fit(demos)
    for turned in (False, True):
        scene = _carrying_scene(np.random.default_rng(11), turned)
        plan = task.reproduce(scene, step=2)
        decision = plan.steps[0].decision
        cup_goal = compose(scene.poses["coaster"], CUP_ON_COASTER)
        assert np.linalg.norm(decision.goal["cup"][:3] - cup_goal[:3]) < 0.02
        # the hand's goal holds the cup as the scene's hand does (its own axes kept)
        grasp = relative_pose(scene.poses["cup"], scene.poses["gripper"])
        carried = compose(decision.goal["gripper"], grasp)
        assert np.linalg.norm(carried[:3] - decision.goal["cup"][:3]) < 0.005
        start = decision.trajectory["gripper"][0]
        assert (
            rotation_angle(matrix_from_pose(start), matrix_from_pose(scene.poses["gripper"])) < 0.05
        )
    # demonstrations that all hold it one way: without the declaration the other way is
    # refused as not held; with it, it is held
    mirrored = _carrying_scene(np.random.default_rng(11), True)
    with pytest.raises(InputError, match="did the grasp fail"):
        Task("robust").fit(one_way).reproduce(mirrored, step=2)
    declared = replace(one_way, entities=demos.entities)
    goal = Task("robust").fit(declared).reproduce(mirrored, step=2).steps[0].decision.goal
    assert np.linalg.norm(goal["cup"][:3] - cup_goal[:3]) < 0.02


def test_a_reach_turns_the_hand_the_least_way():
    rng = np.random.default_rng(7)
    demos = _sided(pick_and_place(rng, 6), mirrored={1, 2, 4})
    task = Task("robust").fit(demos)
    for seed in range(6):
        scene = pick_and_place_scene(np.random.default_rng(100 + seed))
        scene = replace(
            scene, poses={**scene.poses, "gripper": compose(scene.poses["gripper"], inverse(SIDE))}
        )
        for start in (
            scene,
            replace(scene, poses={**scene.poses, "gripper": HAND.turned(scene.poses["gripper"])}),
        ):
            goal = task.reproduce(start, step=1).steps[0].decision.goal["gripper"]
            turn = rotation_angle(matrix_from_pose(goal), matrix_from_pose(start.poses["gripper"]))
            assert turn <= np.pi / 2 + 0.2
            # at the cup with it 5 cm to one side or the other of the hand
            held = relative_pose(start.poses["cup"], goal)
            assert abs(abs(held[1]) - 0.05) < 0.01


def test_reproduce_many_plans_as_reproduce_does():
    rng = np.random.default_rng(9)
    task = Task("robust").fit(_sided(pick_and_place(rng, 6), mirrored={0, 3}))
    scenes = [_carrying_scene(np.random.default_rng(20 + i), i % 2 == 1) for i in range(4)]
    many = task.reproduce_many(scenes, step=2)
    for scene, plan in zip(scenes, many, strict=True):
        one = task.reproduce(scene, step=2)
        for a, b in zip(one.steps, plan.steps, strict=True):
            assert np.allclose(a.decision.goal["gripper"], b.decision.goal["gripper"])
            assert np.allclose(a.decision.trajectory["gripper"], b.decision.trajectory["gripper"])


def test_switched_off_or_undeclared_nothing_changes():
    rng = np.random.default_rng(13)
    demos = pick_and_place(rng, 6)
    declared = replace(
        demos,
        entities={
            **demos.entities,
            "gripper": Entity("gripper", "end_effector", {SYMMETRY_PROPERTY: "z"}),
        },
    )
    scene = pick_and_place_scene(np.random.default_rng(2))
    a = Task("robust").fit(demos).reproduce(scene)
    b = Task("robust", symmetric_grasps=False).fit(declared).reproduce(scene)
    for x, y in zip(a.steps, b.steps, strict=True):
        assert np.array_equal(x.decision.goal["gripper"], y.decision.goal["gripper"])


def _round_cup(demos, rng, declared: bool):
    """The demonstrations with the cup's marker turned about its axis by a random angle in
    each (a round cup's heading means nothing), declared round or not."""
    out = []
    for demo in demos.demonstrations:
        cup = turned_about_z(demo.poses["cup"], np.full(len(demo.times), rng.uniform(-3, 3)))
        out.append(replace(demo, poses={**demo.poses, "cup": cup}))
    entities = dict(demos.entities)
    if declared:
        entities["cup"] = replace(
            entities["cup"], properties={**entities["cup"].properties, "round": True}
        )
    return replace(demos, demonstrations=out, entities=entities)


def test_a_round_object_is_carried_as_the_demonstrations_carry_it_whatever_its_heading():
    base = _sided(pick_and_place(np.random.default_rng(17), 6), set())
    scene = _carrying_scene(np.random.default_rng(11), False)
    headings = (0.0, 1.2, -2.5)
    goals = {}
    for declared in (True, False):
        task = Task("robust").fit(_round_cup(base, np.random.default_rng(4), declared))
        goals[declared] = []
        for heading in headings:
            cup = turned_about_z(scene.poses["cup"], heading)
            turned = replace(scene, poses={**scene.poses, "cup": cup})
            decision = task.reproduce(turned, step=2).steps[0].decision
            cup_goal = compose(scene.poses["coaster"], CUP_ON_COASTER)
            assert np.linalg.norm(decision.goal["cup"][:3] - cup_goal[:3]) < 0.02
            goals[declared].append(matrix_from_pose(decision.goal["gripper"]))
    # declared round: the hand's goal is the same whatever the cup's marker says
    for goal in goals[True][1:]:
        assert rotation_angle(goal, goals[True][0]) < 0.02
    # undeclared, the hand turns with the marker's heading
    assert max(rotation_angle(g, goals[False][0]) for g in goals[False][1:]) > 0.5


def test_a_turn_about_z_is_what_heading_turns_finds():
    pose = pose_from_xyz_yaw([0.1, 0.2, 0.3], 0.7)
    turned = turned_about_z(pose, 0.4)
    assert np.allclose(turned[:3], pose[:3])
    assert heading_turns(pose, turned) == pytest.approx(0.4)
    assert np.isnan(turned_about_z(np.full(7, np.nan), 0.3)).all()
