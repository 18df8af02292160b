"""Detection of the held object: rigidly attached to the gripper throughout, and moved."""

from __future__ import annotations

import numpy as np
from factories import GRASP, TABLE, random_gripper_start, straight_track
from scipy.spatial.transform import Rotation

from imitrec.method.held import HeldDetection
from imitrec.poses import compose, pose_from_xyz_yaw
from imitrec.scene import Demonstration, DemonstrationSet, Entity

ENTITIES = {
    "gripper": Entity("gripper", "end_effector"),
    "cup": Entity("cup", "object"),
    "coaster": Entity("coaster", "object"),
    "box": Entity("box", "object"),
}


def marker_noise(track, rng, metres=0.005, degrees=2.5):
    """Marker noise: ``metres`` per position axis, ``degrees`` per rotation axis."""
    out = track.copy()
    out[:, :3] += rng.normal(0.0, metres, (len(track), 3))
    wobble = Rotation.from_rotvec(rng.normal(0.0, np.radians(degrees), (len(track), 3)))
    out[:, 3:] = (Rotation.from_quat(track[:, 3:]) * wobble).as_quat()
    return out


def carrying(rng, n=5, samples=20, gripper_moves=True):
    """The gripper carries the cup; the coaster rests on the table; the box never moves."""
    demos = []
    for d in range(n):
        start = random_gripper_start(rng)
        goal = start.copy()
        if gripper_moves:
            goal = pose_from_xyz_yaw(
                [rng.uniform(0.5, 0.8), rng.uniform(-0.3, 0.3), TABLE + 0.13], rng.uniform(-1, 1)
            )
        gripper = straight_track(start, goal, samples)
        coaster = pose_from_xyz_yaw([rng.uniform(0.5, 0.8), rng.uniform(-0.3, 0.3), TABLE])
        still = np.ones((samples, 1))
        poses = {
            "gripper": marker_noise(gripper, rng),
            "cup": marker_noise(compose(gripper, GRASP), rng),
            "coaster": marker_noise(still * coaster, rng),
            "box": marker_noise(still * pose_from_xyz_yaw([0.4, 0.4, TABLE]), rng),
        }
        demos.append(Demonstration(f"d{d}", np.linspace(0, 2, samples), poses))
    return DemonstrationSet("carry", "torso", ENTITIES, demos)


def test_a_cup_rigidly_attached_with_marker_noise_is_held(rng):
    demos = carrying(rng)
    assert HeldDetection().detect(demos) == {"gripper": "cup"}


def test_the_deviation_measures_the_noise(rng):
    demos = carrying(rng)
    demo = demos.demonstrations[0]
    length, angle = HeldDetection().deviation(demo.poses["cup"], demo.poses["gripper"])
    # two markers of 5 mm per axis: about sqrt(2 * 3) * 5 mm = 12 mm RMS, well below 3 cm
    assert 0.005 < length < 0.025
    assert 1.0 < angle < 12.0
    length, _ = HeldDetection().deviation(demo.poses["coaster"], demo.poses["gripper"])
    assert length > 0.03


def test_an_object_resting_while_the_gripper_moves_is_not_held(rng):
    demos = carrying(rng)
    for demo in demos.demonstrations:
        del demo.poses["cup"]
    assert HeldDetection().detect(demos) == {"gripper": None}


def test_an_object_that_never_moves_is_not_held(rng):
    # the gripper stays where it is: the cup is rigid with it, but never travels
    demos = carrying(rng, gripper_moves=False)
    assert HeldDetection().detect(demos) == {"gripper": None}
    # it is the travel rule that excludes it: without it, a static object looks held
    assert HeldDetection(min_travel=0.0).detect(demos)["gripper"] is not None


def test_an_object_rigid_in_only_some_demonstrations_is_not_held(rng):
    demos = carrying(rng)
    last = demos.demonstrations[-1]
    last.poses["cup"] = np.ones((len(last.times), 1)) * last.poses["cup"][0]  # left behind
    assert HeldDetection().detect(demos) == {"gripper": None}


def test_demonstrations_where_the_object_is_unseen_do_not_count(rng):
    demos = carrying(rng)
    demos.demonstrations[0].poses["cup"][:] = np.nan
    assert HeldDetection().detect(demos) == {"gripper": "cup"}
    assert HeldDetection().deviation(np.full((3, 7), np.nan), np.zeros((3, 7))) == (np.inf, np.inf)


# ----------------------------------------------------------- a scene whose held object is not held


def _put_block_in_box():
    from pathlib import Path

    from imitrec.files import load_demonstrations, load_scene

    here = Path(__file__).parents[1] / "examples" / "handwritten"
    return load_demonstrations(here / "put_block_in_box.json"), load_scene(here / "scene.json")


def test_a_held_object_far_from_the_gripper_is_refused_by_every_method():
    import pytest

    from imitrec.errors import InputError
    from imitrec.methods import make_method, method_names

    demos, scene = _put_block_in_box()
    scene.poses["block"] = scene.poses["block"].copy()
    scene.poses["block"][:2] += [0.30, 0.29]  # on the table, 42 cm from the gripper
    for name in method_names():
        method = make_method(name).fit(demos)
        with pytest.raises(InputError, match="'block' is not held: it lies 0.419 from 'gripper'"):
            method.reproduce(scene)


def test_a_grasp_within_the_tolerance_is_accepted():
    from imitrec.methods import make_method

    demos, scene = _put_block_in_box()
    scene.poses["block"] = scene.poses["block"].copy()
    scene.poses["block"][:3] += [0.02, -0.02, 0.01]  # 3 cm off: a sloppy grasp, still held
    decision = make_method("robust").fit(demos).reproduce(scene)
    assert decision.binding["held"] == "block"


def test_the_check_passes_every_simulated_test_case():
    from imitrec.method.held import demonstrated_grasps
    from imitrec.sim import get_scenario

    for name in ("place_on_coaster", "heavy_noise", "set_table"):
        scenario = get_scenario(name)
        pool = scenario.demonstration_pool(np.random.default_rng(0))
        detection = HeldDetection()
        grasps = demonstrated_grasps(pool, detection.detect(pool), detection)
        assert grasps, name
        rng = np.random.default_rng(1)
        for _ in range(200):
            case = scenario.test_case(rng)
            for grasp in grasps:
                grasp.check(case.scene)  # raises if refused


def test_whole_tasks_are_not_checked():
    from dataclasses import replace

    from imitrec.methods import make_method

    demos, scene = _put_block_in_box()
    with_openings = replace(
        demos,
        demonstrations=[
            replace(d, openings={"gripper": np.full(len(d.times), 0.04)})
            for d in demos.demonstrations
        ],
    )
    assert make_method("paper").fit(with_openings).grasps_ == []
