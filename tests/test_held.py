"""Detection of the held object: rigidly attached to the gripper throughout, and moved."""

from __future__ import annotations

import numpy as np
import pytest
from factories import GRASP, TABLE, random_gripper_start, straight_track
from marks import fast_first
from scipy.spatial.transform import Rotation

from imitrec.method.held import HeldDetection
from imitrec.poses import compose, pose_from_xyz_yaw, pose_is_missing, relative_pose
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


@pytest.mark.parametrize("cases", fast_first([50, 200]))  # make test 50 cases, CI 200
def test_the_check_passes_every_simulated_test_case(cases):
    from imitrec.method.grasps import demonstrated_grasps
    from imitrec.sim import get_scenario

    for name in ("place_on_coaster", "heavy_noise", "set_table"):
        scenario = get_scenario(name)
        pool = scenario.demonstration_pool(np.random.default_rng(0))
        detection = HeldDetection()
        grasps = demonstrated_grasps(pool, detection.detect(pool), detection)
        assert grasps, name
        rng = np.random.default_rng(1)
        for _ in range(cases):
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
    assert make_method("paper").fit(with_openings).fitted_.prepared.grasps == []


def occluded(demos, rng, fraction=0.3):
    """``demos`` with random samples of every track missing and the last demonstration shorter."""
    out = []
    for d, demo in enumerate(demos.demonstrations):
        keep = slice(None) if d < len(demos.demonstrations) - 1 else slice(0, -5)
        poses = {}
        for name, track in demo.poses.items():
            track = track[keep].copy()
            track[rng.random(len(track)) < fraction] = np.nan
            poses[name] = track
        out.append(Demonstration(demo.name, demo.times[keep], poses))
    return DemonstrationSet(demos.action, demos.frame, demos.entities, out)


def one_deviation(track, gripper):
    """The deviation of one object in one demonstration, one scipy call at a time."""
    seen = ~pose_is_missing(track) & ~pose_is_missing(gripper)
    if seen.sum() < 2:
        return np.inf, np.inf
    rel = relative_pose(track[seen], gripper[seen])
    position = rel[:, :3] - rel[:, :3].mean(axis=0)
    rotations = Rotation.from_quat(rel[:, 3:])
    angles = (rotations.mean().inv() * rotations).magnitude()
    return np.sqrt((position**2).sum(axis=1).mean()), np.degrees(np.sqrt((angles**2).mean()))


def test_rigidity_of_every_object_at_once_is_each_ones_deviation(rng):
    demos = occluded(carrying(rng, n=6), rng)
    del demos.demonstrations[2].poses["box"]  # an object a demonstration does not show
    demos.demonstrations[3].poses["coaster"][:] = np.nan  # one it never sees
    found = HeldDetection().rigidity(demos, "gripper")
    assert found.objects == ["cup", "coaster", "box"]
    for d, demo in enumerate(demos.demonstrations):
        for o, name in enumerate(found.objects):
            if name not in demo.poses:
                assert found.length[d, o] == np.inf and np.isnan(found.travel[d, o])
                continue
            length, angle = one_deviation(demo.poses[name], demo.poses["gripper"])
            np.testing.assert_allclose([found.length[d, o], found.angle[d, o]], [length, angle],
                                       rtol=1e-12)  # fmt: skip
            assert (length, angle) == HeldDetection().deviation(
                demo.poses[name], demo.poses["gripper"]
            )
    assert HeldDetection().detect(demos) == {"gripper": "cup"}
    assert HeldDetection().held_in_each(demos, "gripper") == ["cup"] * 6


def test_grasp_statistics_with_missing_samples_are_those_of_each_demonstration(rng):
    from imitrec.method.grasps import demonstrated_grasps, grasp_prior

    demos = occluded(carrying(rng, n=5), rng)
    rels = []
    for demo in demos.demonstrations:
        track, hand = demo.poses["cup"], demo.poses["gripper"]
        seen = ~pose_is_missing(track) & ~pose_is_missing(hand)
        rels.append(relative_pose(track[seen], hand[seen]))
    means = np.array([rel[:, :3].mean(axis=0) for rel in rels])
    (grasp,) = demonstrated_grasps(demos, {"gripper": "cup"}, HeldDetection())
    np.testing.assert_allclose(grasp.mean, means.mean(axis=0), rtol=1e-12)
    np.testing.assert_allclose(grasp.radius, np.linalg.norm(means - means.mean(0), axis=1).max())
    prior = grasp_prior(demos, "gripper", "cup")
    rotations = [Rotation.from_quat(rel[:, 3:]) for rel in rels]
    residual = np.concatenate([rel[:, :3] - rel[:, :3].mean(axis=0) for rel in rels])
    scatter = np.concatenate([(r.mean().inv() * r).magnitude() for r in rotations])
    np.testing.assert_allclose(prior.noise[:3], (residual**2).mean(axis=0), rtol=1e-12)
    np.testing.assert_allclose(prior.noise[3], (scatter**2).mean() / 3.0, rtol=1e-12)
    np.testing.assert_allclose(prior.between[:3], means.var(axis=0), rtol=1e-12)
    mean_rotation = Rotation.from_quat(np.array([r.mean().as_quat() for r in rotations])).mean()
    assert (mean_rotation.inv() * Rotation.from_quat(prior.mean[3:])).magnitude() < 1e-12


def test_grasp_statistics_in_small_batches_are_the_same(rng, monkeypatch):
    """Segments padded in one batch or in many (a bound on the padding) give the same."""
    from imitrec.method import held

    demos = occluded(carrying(rng, n=6), rng)
    whole = HeldDetection().rigidity(demos, "gripper")
    monkeypatch.setattr(held, "PADDED_QUATERNIONS", 40)
    batches = HeldDetection().rigidity(demos, "gripper")
    np.testing.assert_array_equal(whole.length, batches.length)
    np.testing.assert_array_equal(whole.angle, batches.angle)


@pytest.mark.parametrize("gripper_moves", [True, False])
def test_only_objects_that_travel_may_be_held_and_are_measured(rng, gripper_moves):
    """``movable`` leaves out the objects that never travel min_travel (the coaster, the
    box), and their rigidity changes nothing that ``detect`` or ``held_in_each`` find."""
    demos = occluded(carrying(rng, n=6, gripper_moves=gripper_moves), rng)
    del demos.demonstrations[2].poses["box"]
    detection = HeldDetection()
    movable = detection.movable(demos)
    assert movable == (["cup"] if gripper_moves else [])
    everything = {"gripper": detection.rigidity(demos, "gripper")}
    moving = {"gripper": detection.rigidity(demos, "gripper", movable)}
    assert moving["gripper"].objects == movable
    cup = everything["gripper"].objects.index("cup")
    if movable:
        np.testing.assert_array_equal(
            moving["gripper"].length[:, 0], everything["gripper"].length[:, cup]
        )
    assert detection.detect(demos, moving) == detection.detect(demos, everything)
    for found in (moving, everything):
        each = detection.held_in_each(demos, "gripper", found["gripper"])
        assert each == (["cup"] * 6 if gripper_moves else [None] * 6)
    # a travel just below the limit is left out, one at it kept
    demos = carrying(rng, n=3, gripper_moves=gripper_moves)
    coaster = demos.demonstrations[0].poses["coaster"]
    coaster[:] = coaster[0]
    coaster[-1, 0] += detection.min_travel
    assert "coaster" in detection.movable(demos)
    coaster[-1, 0] -= 2e-3
    assert "coaster" not in detection.movable(demos)


def test_travels_less_is_the_travel_below_the_limit(rng):
    """Decided at once (one norm per segment only near the limit), ``travels_less`` is
    ``travel < limit`` exactly, also a hair's breadth from it and for unseen objects."""
    from imitrec.method.held import Segments

    demos = occluded(carrying(rng, n=6), rng)
    demos.demonstrations[3].poses["coaster"][:] = np.nan
    samples = Segments.collect(demos, ["cup", "coaster", "box"])
    for limit in [0.0, 0.01, 0.05, *samples.travel[np.isfinite(samples.travel)].tolist()]:
        for near in (np.nextafter(limit, -1), limit, np.nextafter(limit, 1)):
            np.testing.assert_array_equal(samples.travels_less(near), samples.travel < near)


def test_one_objects_samples_of_several_are_those_collected_alone(rng):
    """``Segments.only`` (what the fit hands the grasp statistics and the denoising from
    the rigidity's samples) is ``collect`` of that object alone, number for number."""
    from imitrec.method.denoising import denoise
    from imitrec.method.grasps import demonstrated_grasps, grasp_prior
    from imitrec.method.held import Segments

    demos = occluded(carrying(rng, n=6), rng)
    del demos.demonstrations[2].poses["cup"]
    several = Segments.collect(demos, ["coaster", "cup", "box"], "gripper")
    for name in ("coaster", "cup", "box"):
        alone, only = Segments.collect(demos, [name], "gripper"), several.only(name)
        for field in ("rows", "demo", "obj", "start", "count", "ends"):
            np.testing.assert_array_equal(getattr(only, field), getattr(alone, field))
        assert only.objects == alone.objects == [name]
    detection = HeldDetection()
    found = detection.rigidity(demos, "gripper", ["cup", "box"])
    assert found.grasps("coaster") is None
    collected = {"gripper": found.grasps("cup")}
    held = {"gripper": "cup"}
    assert demonstrated_grasps(demos, held, detection, collected)[0].radius == (
        demonstrated_grasps(demos, held, detection)[0].radius
    )
    prior, again = (
        grasp_prior(demos, "gripper", "cup", collected["gripper"]),
        grasp_prior(demos, "gripper", "cup"),
    )
    np.testing.assert_array_equal(prior.noise, again.noise)
    np.testing.assert_array_equal(prior.mean, again.mean)
    fewer, more = denoise(demos, held, detection, collected), denoise(demos, held, detection)
    for a, b in zip(fewer.demonstrations, more.demonstrations, strict=True):
        assert a.poses.keys() == b.poses.keys()
        for name in a.poses:
            np.testing.assert_array_equal(a.poses[name], b.poses[name])
