"""Tabletop geometry: footprints, overlap, the table, object sizes."""

import numpy as np
import pytest

from imitrec.poses import pose_from_xyz_yaw
from imitrec.sim.tabletop import (
    BOX,
    COASTER,
    CUP,
    FORK,
    PLATE,
    TABLE_X,
    TABLE_Y,
    Region,
    edge_normals,
    fits,
    on_table,
    point_in,
    resting_pose,
    sample_until,
    separated,
    tilt_deg,
)


def test_sizes():
    assert (COASTER.radius, COASTER.height) == (0.05, 0.005)
    assert (CUP.radius, CUP.height) == (0.04, 0.10)
    assert PLATE.radius == 0.12
    assert (FORK.length, FORK.width) == (0.18, 0.03)


def test_resting_pose_and_faces():
    cup = resting_pose(CUP, 0.6, 0.1, 0.4, -0.25)
    assert cup[2] == pytest.approx(-0.20)
    assert CUP.bottom_z(cup) == pytest.approx(-0.25)
    assert CUP.top_z(cup) == pytest.approx(-0.15)
    assert COASTER.top_z(resting_pose(COASTER, 0.6, 0.1, 0.0, -0.25)) == pytest.approx(-0.245)
    assert tilt_deg(cup) == pytest.approx(0.0, abs=1e-6)
    assert point_in(pose_from_xyz_yaw([1, 0, 0], np.pi / 2), [0.1, 0, 0]) == pytest.approx(
        [1, 0.1, 0]
    )


def test_disc_overlap_and_clearance():
    a = CUP.outline(resting_pose(CUP, 0.6, 0.0, 0.0, 0.0))
    for distance, clearance, expected in [
        (0.07, 0.0, False),
        (0.085, 0.0, True),
        (0.115, 0.04, False),
        (0.125, 0.04, True),
    ]:
        b = CUP.outline(resting_pose(CUP, 0.6 + distance, 0.0, 1.0, 0.0))
        assert separated(a, b, clearance) is expected
        assert separated(b, a, clearance) is expected


def test_separated_with_normals_given_is_separated():
    """A layout gives the normals it already knows: the same verdict, seeded over many
    pairs (every pair of shapes, positions and turns)."""
    rng = np.random.default_rng(0)
    shapes = [CUP, PLATE, FORK, BOX, COASTER]
    for _ in range(300):
        a, b = rng.choice(len(shapes), size=2)
        pa = shapes[a].outline(
            resting_pose(shapes[a], *rng.uniform(0.4, 0.8, 2), rng.uniform(-3, 3), 0)
        )
        pb = shapes[b].outline(
            resting_pose(shapes[b], *rng.uniform(0.4, 0.8, 2), rng.uniform(-3, 3), 0)
        )
        clearance = rng.uniform(0.0, 0.05)
        expected = separated(pa, pb, clearance)
        assert separated(pa, pb, clearance, (edge_normals(pa), edge_normals(pb))) is expected
        assert separated(pa, pb, clearance, (None, edge_normals(pb))) is expected


def test_outlines_are_the_same_every_time():
    """The corners in the object's frame are computed once per shape."""
    pose = resting_pose(CUP, 0.6, 0.1, 0.3, 0.0)
    first = CUP.outline(pose)
    np.testing.assert_array_equal(CUP.outline(pose), first)
    assert first.shape == (24, 2) and FORK.outline(pose).shape == (4, 2)


def test_rectangle_overlap_depends_on_rotation():
    plate = PLATE.outline(resting_pose(PLATE, 0.6, 0.0, 0.0, 0.0))
    # a fork along x beside the plate clears it; turned by 90 degrees it pokes into it
    beside = FORK.outline(resting_pose(FORK, 0.6, 0.15, 0.0, 0.0))
    across = FORK.outline(resting_pose(FORK, 0.6, 0.15, np.pi / 2, 0.0))
    assert separated(plate, beside)
    assert not separated(plate, across)
    box = BOX.outline(resting_pose(BOX, 0.6, 0.0, 0.0, 0.0))
    cup_end = CUP.outline(resting_pose(CUP, 0.6 + 0.15, 0.0, 0.0, 0.0))
    cup_side = CUP.outline(resting_pose(CUP, 0.6, 0.07, 0.0, 0.0))
    assert separated(box, cup_end) and not separated(box, cup_side)


def test_on_table():
    assert on_table(CUP.outline(resting_pose(CUP, 0.6, 0.0, 0.0, 0.0)))
    assert not on_table(CUP.outline(resting_pose(CUP, TABLE_X[1] - 0.02, 0.0, 0.0, 0.0)))
    assert not on_table(PLATE.outline(resting_pose(PLATE, 0.6, TABLE_Y[0] + 0.1, 0.0, 0.0)))
    assert fits(CUP.outline(resting_pose(CUP, 0.6, 0.0, 0.0, 0.0)), [])


def test_region_sampling_ranges():
    rng = np.random.default_rng(21)
    samples = np.array([Region((0.5, 0.6), (-0.1, 0.1), (-20, 20)).sample(rng) for _ in range(500)])
    assert samples[:, 0].min() >= 0.5 and samples[:, 0].max() <= 0.6
    assert samples[:, 1].min() >= -0.1 and samples[:, 1].max() <= 0.1
    assert np.abs(np.rad2deg(samples[:, 2])).max() <= 20


def test_sample_until_gives_up_with_a_clear_error():
    with pytest.raises(RuntimeError, match="could not place the impossible"):
        sample_until(
            np.random.default_rng(0),
            lambda r: r.uniform(),
            lambda x: x > 2,
            "the impossible",
            tries=50,
        )
