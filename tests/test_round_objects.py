"""Round objects (their heading means nothing) and the tilt features."""

from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from imitrec.method.features import Feature, FeatureTable, pose_feature_components
from imitrec.method.held import HeldDetection
from imitrec.method.robust import RobustWhatToImitate
from imitrec.method.round_objects import (
    GRIPPER_HEADING,
    ROBOT_AXES,
    detect_round,
    round_objects,
    swing_matrix,
)
from imitrec.method.stages.candidates import with_tilt
from imitrec.method.templates import default_templates, instantiate_all
from imitrec.method.what_to_imitate import WhatToImitate
from imitrec.poses import matrix_from_pose
from imitrec.scene import Demonstration, DemonstrationSet, Entity, Scene
from imitrec.sim import SCENARIOS, get_scenario


def pool(name: str, seed: int = 0) -> DemonstrationSet:
    return get_scenario(name).demonstration_pool(np.random.default_rng(seed))


def held_of(demos):
    return HeldDetection().detect(demos)


# ---------------------------------------------------------------- swing


def test_the_swing_of_an_upright_rotation_is_the_identity():
    upright = Rotation.from_euler("z", [[0.0], [1.0], [-2.5], [3.1]]).as_matrix()
    np.testing.assert_allclose(
        swing_matrix(upright), np.broadcast_to(np.eye(3), (4, 3, 3)), atol=1e-12
    )


def test_the_swing_keeps_the_axis_and_drops_the_turn_about_it():
    rng = np.random.default_rng(0)
    rotations = Rotation.random(50, random_state=1).as_matrix()
    swing = swing_matrix(rotations)
    np.testing.assert_allclose(swing[:, :, 2], rotations[:, :, 2], atol=1e-9)  # same axis
    # the swing has no turn about z: its rotation vector lies in the table plane
    rotvec = Rotation.from_matrix(swing).as_rotvec()
    np.testing.assert_allclose(rotvec[:, 2], 0.0, atol=1e-9)
    # a turn about the own axis changes nothing
    turned = rotations @ Rotation.from_euler("z", rng.uniform(-3, 3, (50, 1))).as_matrix()
    np.testing.assert_allclose(swing_matrix(turned), swing, atol=1e-9)
    # upside down: a half turn about x
    flipped = Rotation.from_euler("x", np.pi).as_matrix()
    np.testing.assert_allclose(swing_matrix(flipped)[:, 2], [0, 0, -1], atol=1e-12)


# ---------------------------------------------------------------- detection


def test_the_bowl_is_found_round_and_the_box_and_holder_are_not():
    demos = pool("pour_into_bowl")
    axes, _ = detect_round(demos, held_of(demos))
    assert axes == {"bowl": ROBOT_AXES}
    others = [n for n in SCENARIOS if n != "pour_into_bowl"]
    for name in others:
        demos = pool(name)
        axes, _ = detect_round(demos, held_of(demos))
        assert axes == {}, name


def heading_demonstrations(rng, n=8) -> DemonstrationSet:
    """Reach 10 cm beyond a round plate along the gripper's own start heading."""
    demos = []
    for d in range(n):
        plate = np.array([rng.uniform(0.5, 0.8), rng.uniform(-0.3, 0.3), -0.24])
        plate_pose = np.concatenate([plate, Rotation.from_euler("z", rng.uniform(-3, 3)).as_quat()])
        turn = Rotation.from_euler("z", rng.uniform(-1.2, 1.2))
        start = np.concatenate([[0.45, rng.uniform(-0.2, 0.2), 0.0], turn.as_quat()])
        end = np.concatenate([plate + turn.apply([0.10, 0.0, 0.12]), turn.as_quat()])
        times = np.linspace(0.0, 2.0, 5)
        gripper = np.stack([start + (end - start) * s for s in np.linspace(0, 1, 5)])
        gripper[:, 3:] = turn.as_quat()
        poses = {"gripper": gripper, "plate": np.repeat(plate_pose[None], 5, axis=0)}
        demos.append(Demonstration(f"demo-{d + 1:02d}", times, poses))
    entities = {
        "gripper": Entity("gripper", "end_effector"),
        "plate": Entity("plate", "object", {"category": "plate"}),
    }
    return DemonstrationSet("beyond_the_plate", "torso", entities, demos)


def test_an_object_reached_along_the_gripper_heading_takes_that_heading():
    demos = heading_demonstrations(np.random.default_rng(3))
    axes, grippers = detect_round(demos, {"gripper": None})
    assert axes == {"plate": GRIPPER_HEADING} and grippers == {"plate": "gripper"}
    # and the reproduction follows the new start heading
    model = RobustWhatToImitate().fit(demos)
    turn = Rotation.from_euler("z", 0.9)
    scene = Scene(
        "torso",
        {
            "gripper": np.concatenate([[0.45, 0.0, 0.0], turn.as_quat()]),
            "plate": np.concatenate([[0.6, 0.1, -0.24], Rotation.from_euler("z", 2.0).as_quat()]),
        },
    )
    goal = model.reproduce(scene).goal["gripper"]
    np.testing.assert_allclose(
        goal[:3], [0.6, 0.1, -0.24] + turn.apply([0.10, 0.0, 0.12]), atol=0.01
    )


def test_declared_and_unoriented_objects_are_round_for_every_method():
    demos = pool("place_on_coaster")
    declared = dict(demos.entities)
    declared["coaster"] = replace(declared["coaster"], properties={"round": True})
    found = round_objects(replace(demos, entities=declared), held_of(demos), detect=False)
    assert found.axes == {"coaster": ROBOT_AXES} and found.detected == frozenset()
    unoriented = dict(demos.entities)
    unoriented["coaster"] = replace(unoriented["coaster"], oriented=False)
    found = round_objects(replace(demos, entities=unoriented), held_of(demos), detect=False)
    assert found.unoriented == {"coaster"}
    model = WhatToImitate().fit(replace(demos, entities=declared))
    names = {f.name("torso") for f in model.fitted_.features.features}
    assert not any(n.startswith(("rel_yaw(coaster", "pos_yaw(coaster")) for n in names)
    assert "rel_yaw(gripper|coaster)" in names  # the gripper's heading in the robot's axes


def test_frames_at_a_round_object_have_the_robots_axes():
    demos = pool("pour_into_bowl")
    model = RobustWhatToImitate().fit(demos)
    assert model.fitted_.prepared.round.axes == {"bowl": ROBOT_AXES}
    bowl = model.fitted_.prepared.entity_index["bowl"]
    rotations = matrix_from_pose(model.fitted_.features.start_poses[:, bowl])[:, :3, :3]
    np.testing.assert_allclose(rotations, np.broadcast_to(np.eye(3), rotations.shape), atol=0.05)
    case = get_scenario("pour_into_bowl").test_case(np.random.default_rng(5))
    poses = model.check_scene(case.scene)
    np.testing.assert_allclose(matrix_from_pose(poses[bowl])[:3, :3], np.eye(3), atol=0.05)


@pytest.mark.slow
def test_where_nothing_is_round_paper_and_robust_keep_their_candidates():
    for name in ("place_in_robot_frame", "align_with_box", "set_table"):
        demos = pool(name)
        for cls in (WhatToImitate, RobustWhatToImitate):
            on = cls().fit(demos)
            assert on.fitted_.prepared.round.empty, name
        off = RobustWhatToImitate(tilt=False, round_objects=False).fit(demos)
        on = RobustWhatToImitate(tilt=False).fit(demos)
        assert [c.features for c in on.fitted_.theta] == [c.features for c in off.fitted_.theta]


def test_paper_sees_no_tilt_and_finds_nothing_round():
    demos = pool("pour_into_bowl")
    model = WhatToImitate().fit(demos)
    assert model.fitted_.prepared.round.empty
    assert {f.function for f in model.fitted_.features.features} <= {"x", "y", "z", "yaw"}


# ---------------------------------------------------------------- tilt


def test_roll_and_pitch_by_hand():
    def components(rotation):
        matrix = np.eye(4)
        matrix[:3, :3] = rotation.as_matrix()
        return pose_feature_components(matrix)

    out = components(Rotation.from_euler("ZYX", [40, 20, 30], degrees=True))
    yaw, roll, pitch = np.rad2deg(out[[3, 5, 6]])
    assert (yaw, pitch, roll) == pytest.approx((40, 20, 30))
    assert np.rad2deg(components(Rotation.from_euler("x", 110, degrees=True))[5]) == pytest.approx(
        110
    )


def test_with_tilt_adds_roll_and_pitch_beside_every_yaw():
    template = next(t for t in default_templates() if t.name == "gripper_and_held_relative_to_X")
    arrays = instantiate_all([template], ["gripper"], ["cup", "bowl"], {"gripper": "cup"}, "torso")
    (candidate,) = arrays.candidates()
    (tilted,) = with_tilt(arrays).candidates()
    added = set(tilted.features) - set(candidate.features)
    assert added == {Feature(f, e, "bowl") for f in ("roll", "pitch") for e in ("gripper", "cup")}
    assert tilted.dimensions == candidate.dimensions + 4


def test_tilt_features_tell_pouring_from_an_upright_carry():
    upright = np.array([0.6, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    poured = np.concatenate([upright[:3], Rotation.from_euler("x", 110, degrees=True).as_quat()])
    table = FeatureTable(
        [Feature(f, "cup", "torso") for f in ("x", "y", "z", "yaw", "roll", "pitch")],
        ["torso", "cup"],
        {},
    )
    torso = np.array([0, 0, 0, 0, 0, 0, 1.0])
    a, b = table.values(np.stack([torso, upright])), table.values(np.stack([torso, poured]))
    np.testing.assert_allclose(a[:4], b[:4], atol=1e-12)  # x, y, z, yaw cannot tell them apart
    assert abs(b[4] - a[4]) == pytest.approx(np.radians(110))


# ---------------------------------------------------------------- end to end


@pytest.mark.parametrize("name", ["pour_into_bowl", "tilted_insertion"])
def test_robust_pours_and_inserts_from_five_demonstrations(name):
    scenario = get_scenario(name)
    demos = scenario.demonstration_pool(np.random.default_rng(1))
    demos = replace(demos, demonstrations=demos.demonstrations[:5])
    model = RobustWhatToImitate().fit(demos)
    cases = scenario.test_cases(np.random.default_rng(2), 20)
    wins = sum(scenario.success(case, model.reproduce(case.scene).goal) for case in cases)
    assert wins >= 19


def test_the_goal_keeps_the_demonstrated_tilt():
    scenario = get_scenario("pour_into_bowl")
    demos = scenario.demonstration_pool(np.random.default_rng(1))
    model = RobustWhatToImitate().fit(demos)
    case = scenario.test_case(np.random.default_rng(4))
    goal = model.reproduce(case.scene).goal["cup"]
    axis = Rotation.from_quat(goal[3:]).apply([0, 0, 1])
    assert np.rad2deg(np.arccos(axis[2])) == pytest.approx(110, abs=15)
    assert axis[1] < -0.8  # towards the robot's right


def test_an_object_taken_in_two_equivalent_ways_is_not_round():
    """A fork grasped from either end: relations a half turn apart in its own axes."""
    from imitrec.method.round_objects import folded_spread

    rng = np.random.default_rng(3)
    yaw = np.pi * rng.integers(0, 2, 12) + rng.normal(0.0, 0.03, 12)
    own = Rotation.from_euler("z", yaw[:, None]).as_matrix()
    assert folded_spread(own) < 0.05
    uniform = Rotation.from_euler("z", rng.uniform(-np.pi, np.pi, (200, 1))).as_matrix()
    assert folded_spread(uniform) > 0.3


def test_spreads_of_many_stacks_are_each_stacks_spread(rng):
    from imitrec.method.round_objects import (
        folded_spread,
        folded_spreads,
        position_spread,
        position_spreads,
        rotation_spread,
        rotation_spreads,
    )

    rotations = Rotation.from_rotvec(rng.normal(size=(4, 9, 3))).as_matrix()
    points = rng.normal(size=(4, 9, 3))
    for g in range(4):
        np.testing.assert_allclose(rotation_spreads(rotations)[g], rotation_spread(rotations[g]))
        np.testing.assert_allclose(folded_spreads(rotations)[g], folded_spread(rotations[g]))
        np.testing.assert_allclose(position_spreads(points)[g], position_spread(points[g]))
        # scipy's mean of the one stack, one call
        turns = Rotation.from_matrix(rotations[g])
        angles = (turns.mean().inv() * turns).magnitude()
        np.testing.assert_allclose(rotation_spread(rotations[g]), np.sqrt(np.mean(angles**2)))
