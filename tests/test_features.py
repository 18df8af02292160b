"""Feature functions, Eq. (1)-(5): pairwise relations, unary poses, properties, names."""

from __future__ import annotations

import numpy as np
import pytest

from imitrec.method.features import (
    ANGLE,
    CATEGORY,
    LENGTH,
    NUMBER,
    Feature,
    FeatureTable,
    pairwise_pose_features,
)
from imitrec.poses import IDENTITY_POSE, pose_from_xyz_yaw

NAMES = ["torso", "gripper", "cup", "coaster"]
TORSO = IDENTITY_POSE
GRIPPER = pose_from_xyz_yaw([0.4, -0.1, 0.3], np.radians(-170))
COASTER = pose_from_xyz_yaw([1.0, 2.0, 0.5], np.radians(90))
CUP = pose_from_xyz_yaw([0.5, 2.3, 0.7], np.radians(120))


def features(*specs):
    return [Feature(*spec) for spec in specs]


def test_pairwise_pose_features_in_a_rotated_frame_by_hand():
    out = pairwise_pose_features(np.stack([TORSO, GRIPPER, CUP, COASTER]))
    assert out.shape == (4, 4, 7)
    # the cup in the coaster's frame (turned +90 deg about z, at (1, 2, 0.5)):
    # world offset (-0.5, 0.3, 0.2) -> (0.3, 0.5, 0.2); yaw 120 - 90 = 30 deg
    x, y, z, yaw, dist = out[2, 3, :5]
    assert (x, y, z) == pytest.approx((0.3, 0.5, 0.2))
    assert yaw == pytest.approx(np.radians(30))
    assert dist == pytest.approx(np.sqrt(0.3**2 + 0.5**2 + 0.2**2))
    # and the coaster in the cup's frame (turned 120 deg): offset (0.5, -0.3, -0.2)
    c, s = np.cos(np.radians(120)), np.sin(np.radians(120))
    expected = [c * 0.5 + s * -0.3, -s * 0.5 + c * -0.3, -0.2]
    np.testing.assert_allclose(out[3, 2, :3], expected, atol=1e-12)
    assert out[3, 2, 3] == pytest.approx(np.radians(-30))
    # an entity in its own frame is the origin
    np.testing.assert_allclose(out[1, 1], 0.0, atol=1e-12)


def test_unary_features_are_relative_to_the_robot_frame():
    out = pairwise_pose_features(np.stack([TORSO, GRIPPER, CUP, COASTER]))
    np.testing.assert_allclose(out[1, 0, :3], [0.4, -0.1, 0.3], atol=1e-12)
    assert out[1, 0, 3] == pytest.approx(np.radians(-170))
    assert out[1, 0, 4] == pytest.approx(np.sqrt(0.16 + 0.01 + 0.09))


def test_relative_yaw_lives_on_the_circle():
    a = pose_from_xyz_yaw([0.0, 0.0, 0.0], np.radians(-170))
    b = pose_from_xyz_yaw([0.0, 0.0, 0.0], np.radians(170))
    out = pairwise_pose_features(np.stack([a, b]))
    assert out[0, 1, 3] == pytest.approx(np.radians(20))  # -170 - 170 = -340 = +20
    assert out[1, 0, 3] == pytest.approx(np.radians(-20))
    assert np.all(np.abs(out[..., 3]) <= np.pi)


def test_a_missing_entity_gives_nan_features_only_where_it_is_needed():
    poses = np.stack([TORSO, GRIPPER, np.full(7, np.nan), COASTER])
    out = pairwise_pose_features(poses)
    assert np.isnan(out[2]).all() and np.isnan(out[:, 2]).all()
    assert not np.isnan(out[1, 3]).any()
    table = FeatureTable(
        features(("x", "cup", "coaster"), ("x", "gripper", "coaster"), ("property:color", "cup")),
        NAMES,
        {"cup": {"color": "red"}},
    )
    values = table.values(poses)
    assert np.isnan(values[0]) and np.isnan(values[2])  # the cup is missing
    assert not np.isnan(values[1])


def test_feature_names():
    assert Feature("x", "cup", "coaster").name("torso") == "rel_x(cup|coaster)"
    assert Feature("yaw", "cup", "coaster").name("torso") == "rel_yaw(cup|coaster)"
    assert Feature("z", "gripper", "torso").name("torso") == "pos_z(gripper)"
    assert Feature("dist", "cup", "coaster").name("torso") == "dist(cup|coaster)"
    assert Feature("dist", "cup", "torso").name("torso") == "dist(cup)"
    assert Feature("property:color", "cup").name("torso") == "color(cup)"


def test_feature_kinds():
    assert Feature("x", "cup", "coaster").kind() == LENGTH
    assert Feature("dist", "cup", "coaster").kind() == LENGTH
    assert Feature("yaw", "cup", "coaster").kind() == ANGLE
    assert Feature("property:color", "cup").kind("red") == CATEGORY
    assert Feature("property:empty", "cup").kind(True) == CATEGORY
    assert Feature("property:size", "cup").kind(0.08) == NUMBER


def test_feature_table_matches_the_pairwise_array_and_broadcasts(rng):
    specs = [
        ("x", "cup", "coaster"),
        ("y", "cup", "coaster"),
        ("yaw", "gripper", "cup"),
        ("dist", "coaster", "gripper"),
        ("z", "gripper", "torso"),
    ]
    table = FeatureTable(features(*specs), NAMES, {})
    poses = np.stack([TORSO, GRIPPER, CUP, COASTER])
    many = np.stack([poses] * 3)  # (D, E, 7)
    many[1, 3, :3] += rng.normal(size=3)
    values = table.values(many)
    assert values.shape == (3, 5)
    pair = pairwise_pose_features(many)
    idx = {n: i for i, n in enumerate(NAMES)}
    comp = {"x": 0, "y": 1, "z": 2, "yaw": 3, "dist": 4}
    for column, (function, a, b) in enumerate(specs):
        np.testing.assert_allclose(values[:, column], pair[:, idx[a], idx[b], comp[function]])
    assert values[0, 0] == pytest.approx(0.3)
    assert values[0, 4] == pytest.approx(0.3)


def test_property_features_code_categories_and_keep_numbers():
    table = FeatureTable(
        features(
            ("property:color", "cup"), ("property:color", "coaster"), ("property:size", "cup")
        ),
        NAMES,
        {"cup": {"color": "red", "size": 0.08}, "coaster": {"color": "green"}},
    )
    poses = np.stack([TORSO, GRIPPER, CUP, COASTER])
    values = table.values(poses)
    assert values[2] == pytest.approx(0.08)
    # codes are per feature; within one, a new category gets a new code, a known one its own
    blue = table.values(poses, properties={"cup": {"color": "blue"}})
    assert blue[0] != values[0]
    assert blue[2] == pytest.approx(0.08)  # undeclared by the scene: the declared value
    assert table.values(poses, properties={"cup": {"color": "red"}})[0] == values[0]
    assert table.kinds == [CATEGORY, CATEGORY, NUMBER]


def test_a_table_of_feature_ids_is_the_table_of_their_features():
    from imitrec.method.features import FeatureIndex

    index = FeatureIndex(["cup", "torso", "coaster", "gripper"], ["property:color"])
    rng = np.random.default_rng(3)
    function = rng.integers(0, len(index.functions), 60)
    entity = rng.integers(0, 4, 60)
    reference = np.where(function == index.function["property:color"], -1, rng.integers(0, 4, 60))
    colors = index.ids(index.function["property:color"], [0, 2, 3], -1)  # red, 3, none
    ids = np.unique(np.concatenate([index.ids(function, entity, reference), colors]))
    properties = {"cup": {"color": "red"}, "coaster": {"color": 3}}
    by_id = FeatureTable.of_ids(index, ids, NAMES, properties)
    features = FeatureTable(index.features(ids), NAMES, properties)
    poses = np.stack([pose_from_xyz_yaw([0.1 * i, -0.2, 0.3 * i], 0.4 * i) for i in range(4)])
    assert by_id.kinds == features.kinds and CATEGORY in by_id.kinds and NUMBER in by_id.kinds
    np.testing.assert_array_equal(by_id.values(poses), features.values(poses))
    assert by_id.features == index.features(ids)


def test_pose_feature_components_asked_for_are_those_of_all_of_them():
    from imitrec.method.features import pose_feature_components
    from imitrec.poses import matrix_from_pose

    rng = np.random.default_rng(4)
    poses = np.concatenate([rng.normal(size=(30, 3)), rng.normal(size=(30, 4))], axis=1)
    poses[:, 3:] /= np.linalg.norm(poses[:, 3:], axis=1, keepdims=True)
    relative = matrix_from_pose(poses)
    every = pose_feature_components(relative)
    for wanted in ([0, 1, 2, 3], [4], [5, 6], [3, 0]):
        some = pose_feature_components(relative, wanted)
        np.testing.assert_array_equal(some[:, wanted], every[:, wanted])
        assert np.isnan(np.delete(some, wanted, axis=1)).all()


def test_a_table_of_some_columns_gives_those_columns():
    from imitrec.method.features import Feature, FeatureTable

    rng = np.random.default_rng(0)
    names = ["gripper", "cup", "coaster"]
    features = [Feature(k, e, r) for k in ("x", "yaw", "z") for e in names for r in names if e != r]
    table = FeatureTable(features, names, {})
    poses = np.concatenate([rng.normal(size=(5, 3, 3)), rng.normal(size=(5, 3, 4))], axis=-1)
    columns = np.array([4, 0, 9])
    np.testing.assert_array_equal(
        table.take(columns).values(poses), table.values(poses)[:, columns]
    )
