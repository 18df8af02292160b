"""Settling: objects that move at a recording's start, then rest (imitrec.task.settling)."""

from __future__ import annotations

import numpy as np

from imitrec.scene import Demonstration, Entity
from imitrec.task.settling import settled_index

ENTITIES = {"gripper": Entity("gripper", "end_effector"), "cube": Entity("cube", "object")}
RATE = 20.0  # robosuite's Panda recordings


def recording(cube: np.ndarray, gripper_still: int = 0) -> Demonstration:
    """Ten seconds at 20 Hz: the hand still for ``gripper_still`` samples, then going down
    30 cm to the cube; the cube's positions ``(T, 3)`` given; the fingers open."""
    samples = len(cube)
    times = np.arange(samples) / RATE
    hand = np.tile([0.45, 0.0, 0.10, 0.0, 0.0, 0.0, 1.0], (samples, 1))
    hand[gripper_still:, 2] -= np.linspace(0.0, 0.3, samples - gripper_still)
    quat = np.tile([0.0, 0.0, 0.0, 1.0], (samples, 1))
    poses = {"gripper": hand, "cube": np.concatenate([cube, quat], axis=1)}
    return Demonstration("demo_1", times, poses, {"gripper": np.full(samples, 0.097)})


def test_a_cube_pushed_up_by_2_mm_in_the_first_samples_settles():
    # the Panda recording: the reset leaves the cube 2.3 mm in the table
    cube = np.tile([0.56, -0.016, -0.0915], (200, 1))
    cube[:3, 2] = [-0.0938, -0.0925, -0.0917]
    # at rest (within 1 % of the opening, 1 mm) from sample 2
    assert settled_index(recording(cube), ENTITIES, 150) == (2, ("cube",))


def test_nuts_falling_for_a_second_while_the_hand_waits_settle():
    cube = np.tile([0.56, 0.1, 0.82], (200, 1))
    cube[:20, 2] += 0.2 * (1 - np.arange(20) / 20) ** 2
    start, settled = settled_index(recording(cube, gripper_still=30), ENTITIES, 150)
    assert settled == ("cube",) and 17 <= start <= 20


def test_a_still_object_with_marker_noise_does_not_settle():
    rng = np.random.default_rng(0)
    for _ in range(50):
        cube = np.tile([0.56, 0.1, 0.82], (200, 1)) + rng.normal(0.0, 0.003, (200, 3))
        assert settled_index(recording(cube), ENTITIES, 150) == (0, ())


def test_an_object_moved_once_the_gripper_moves_does_not_settle():
    # pushed after the hand has gone a third of its way: the person's doing, not settling
    cube = np.tile([0.56, 0.1, 0.82], (200, 1))
    cube[:60, 0] -= 0.02
    assert settled_index(recording(cube), ENTITIES, 150) == (0, ())


def test_without_openings_nothing_is_examined():
    cube = np.tile([0.56, -0.016, -0.0915], (200, 1))
    cube[:3, 2] = [-0.0938, -0.0925, -0.0917]
    demo = recording(cube)
    plain = Demonstration(demo.name, demo.times, demo.poses)
    assert settled_index(plain, ENTITIES, 150) == (0, ())
