"""Observation noise: its statistics match its configuration."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from imitrec.poses import pose_from_xyz_yaw
from imitrec.sim import MarkerNoise, get_scenario
from imitrec.sim.noise import observe, perturb


def _rotation_errors(observed, true):
    """Rotation vectors ``(N, 3)`` of ``R_true^-1 R_observed``, in degrees."""
    error = Rotation.from_quat(true[:, 3:]).inv() * Rotation.from_quat(observed[:, 3:])
    return np.rad2deg(error.as_rotvec())


@pytest.mark.parametrize(
    "position_sigma, rotation_sigma", [(0.003, 1.5), (0.001, 0.5), (0.009, 4.5)]
)
def test_perturb_statistics(position_sigma, rotation_sigma):
    rng = np.random.default_rng(11)
    true = np.tile(pose_from_xyz_yaw([0.6, -0.1, -0.2], 0.7), (5000, 1))
    observed = perturb(true, position_sigma, rotation_sigma, rng)
    assert np.std(observed[:, :3] - true[:, :3], axis=0) == pytest.approx(
        [position_sigma] * 3, rel=0.05
    )
    assert np.mean(observed[:, :3] - true[:, :3], axis=0) == pytest.approx([0] * 3, abs=1e-3)
    assert np.std(_rotation_errors(observed, true), axis=0) == pytest.approx(
        [rotation_sigma] * 3, rel=0.05
    )
    assert np.linalg.norm(observed[:, 3:], axis=1) == pytest.approx(1.0)


def test_defaults_scaling_and_kinds():
    noise = MarkerNoise()
    assert noise.sigmas("object") == (0.003, 1.5)
    assert noise.sigmas("end_effector") == (0.001, 0.5)
    assert noise.sigmas("frame") == (0.0, 0.0)
    assert noise.scaled(3.0).sigmas("object") == pytest.approx((0.009, 4.5))
    assert noise.scaled(3.0).sigmas("end_effector") == pytest.approx((0.003, 1.5))


def test_observe_keeps_shapes_and_leaves_input_alone():
    rng = np.random.default_rng(12)
    track = np.tile(pose_from_xyz_yaw([0.5, 0.0, 0.0]), (20, 1))
    copy = track.copy()
    out = observe(
        {"cup": track, "gripper": track},
        {"cup": "object", "gripper": "end_effector"},
        MarkerNoise(),
        rng,
    )
    assert out["cup"].shape == (20, 7) and out["gripper"].shape == (20, 7)
    assert np.array_equal(track, copy)
    # independent per sample and per entity
    assert not np.allclose(out["cup"][0], out["cup"][1])
    assert not np.allclose(out["cup"], out["gripper"])


@pytest.mark.parametrize("name, factor", [("place_on_coaster", 1.0), ("heavy_noise", 3.0)])
def test_demonstrations_are_observed_with_the_configured_noise(name, factor):
    scenario = get_scenario(name)
    errors = {"object": [], "end_effector": []}
    rotations = {"object": [], "end_effector": []}
    for seed in range(6):
        pool, truths = scenario.demonstration_pool(np.random.default_rng(seed), return_truth=True)
        for demo, truth in zip(pool.demonstrations, truths, strict=True):
            for entity, observed in demo.poses.items():
                kind = pool.entities[entity].kind
                errors[kind].append(observed[:, :3] - truth.poses[entity][:, :3])
                rotations[kind].append(_rotation_errors(observed, truth.poses[entity]))
    for kind, (position_sigma, rotation_sigma) in {
        "object": (0.003 * factor, 1.5 * factor),
        "end_effector": (0.001 * factor, 0.5 * factor),
    }.items():
        position = np.concatenate(errors[kind])
        rotation = np.concatenate(rotations[kind])
        assert np.std(position, axis=0) == pytest.approx([position_sigma] * 3, rel=0.2)
        assert np.std(rotation, axis=0) == pytest.approx([rotation_sigma] * 3, rel=0.2)


@pytest.mark.slow
def test_test_scenes_are_observed_with_the_configured_noise():
    scenario = get_scenario("reach_red_cup")
    rng = np.random.default_rng(13)
    position, rotation = [], []
    for case in scenario.test_cases(rng, 400):
        for name in ("red_cup", "green_cup", "blue_cup"):
            observed, true = case.scene.poses[name][None], case.truth.poses[name][None]
            position.append(observed[:, :3] - true[:, :3])
            rotation.append(_rotation_errors(observed, true))
    assert np.std(np.concatenate(position), axis=0) == pytest.approx([0.003] * 3, rel=0.2)
    assert np.std(np.concatenate(rotation), axis=0) == pytest.approx([1.5] * 3, rel=0.2)


def test_noise_is_configurable_on_the_scenario():
    from dataclasses import replace

    scenario = replace(get_scenario("place_on_coaster"), noise=MarkerNoise(0, 0, 0, 0))
    case = scenario.test_case(np.random.default_rng(14))
    for name, pose in case.scene.poses.items():
        assert pose == pytest.approx(case.truth.poses[name], abs=1e-12)


def test_observe_is_perturb_entity_by_entity_to_the_bit():
    """observe draws each entity's noise in order and perturbs every rotation in one
    batch: the same values as :func:`perturb` one entity after the other, seeded over
    many tracks (a sample or many, every kind, missing poses)."""
    noise = MarkerNoise()
    kinds = {"torso": "frame", "gripper": "end_effector", "cup": "object", "plate": "object"}
    for seed in range(40):
        rng = np.random.default_rng(seed)
        length = int(rng.integers(1, 30))
        tracks = {}
        for name in kinds:
            xyz = rng.uniform(-1, 1, size=(length, 3))
            track = pose_from_xyz_yaw(xyz, rng.uniform(-3, 3, size=length))
            tracks[name] = track[0] if length == 1 and name == "cup" else track
        tracks["plate"][0, :3] = np.nan  # not seen at the first sample
        one = np.random.default_rng([seed, 1])
        expected = {
            name: perturb(track, *noise.sigmas(kinds[name]), one).reshape(np.shape(track))
            for name, track in tracks.items()
        }
        observed = observe(tracks, kinds, noise, np.random.default_rng([seed, 1]))
        assert list(observed) == list(expected)
        for name in tracks:
            np.testing.assert_array_equal(observed[name], expected[name])
