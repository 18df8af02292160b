"""A place relative to an object that is the same turned about its axis is one place in each
turn (imitrec.task.symmetric_places)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from factories import CUP_ON_COASTER
from scipy.spatial.transform import Rotation
from taskfactory import pick_and_place, pick_and_place_scene

from imitrec.errors import InputError
from imitrec.poses import compose, pose_from_xyz_yaw, wrap_angle
from imitrec.scene import Entity
from imitrec.task import Task
from imitrec.task.symmetric_places import (
    SYMMETRY_PROPERTY,
    StepPlace,
    TurnSymmetry,
    align_places,
    heading_in,
    turn_symmetries,
    turned_about_z,
)

SQUARE = TurnSymmetry("coaster", 4)
ROUND = TurnSymmetry("coaster", None)


def _turned_coasters(demos, quarter_turns: list[int], declared=4):
    """The demonstrations with each one's coaster recorded turned by its quarter turns (the
    cup placed on it the same: its heading relative to the coaster turned the other way)."""
    out = []
    for demo, k in zip(demos.demonstrations, quarter_turns, strict=True):
        coaster = turned_about_z(demo.poses["coaster"], k * np.pi / 2)
        out.append(replace(demo, poses={**demo.poses, "coaster": coaster}))
    entities = dict(demos.entities)
    if declared is not None:
        entities["coaster"] = Entity("coaster", "object", {SYMMETRY_PROPERTY: declared})
    return replace(demos, demonstrations=out, entities=entities)


def _carrying_scene(rng, heading: float):
    """A scene for step 2: the cup held 7 cm under the hand, the hand turned about the
    vertical so that the cup's heading relative to the coaster is ``heading``."""
    scene = pick_and_place_scene(rng)
    hand = scene.poses["gripper"]
    cup = compose(hand, pose_from_xyz_yaw([0.0, 0.0, -0.07]))
    turn = Rotation.from_euler("z", heading - heading_in(cup, scene.poses["coaster"]))
    hand = np.concatenate([hand[:3], (turn * Rotation.from_quat(hand[3:])).as_quat()])
    cup = compose(hand, pose_from_xyz_yaw([0.0, 0.0, -0.07]))
    return replace(
        scene, poses={**scene.poses, "gripper": hand, "cup": cup}, openings={"gripper": 0.065}
    )


def test_the_declared_turns_are_a_whole_number_of_at_least_two_or_any():
    made = turn_symmetries(
        {
            "peg": Entity("peg", "object", {SYMMETRY_PROPERTY: 4.0}),
            "post": Entity("post", "object", {SYMMETRY_PROPERTY: "any"}),
            "cup": Entity("cup", "object", {}),
        },
        "f.json",
    )
    assert made == {"peg": TurnSymmetry("peg", 4), "post": TurnSymmetry("post", None)}
    for bad in (1, 2.5, "x", True, float("inf")):
        with pytest.raises(InputError) as caught:
            turn_symmetries({"peg": Entity("peg", "object", {SYMMETRY_PROPERTY: bad})}, "f.json")
        assert "symmetric_turns" in caught.value.where and repr(bad) in caught.value.what


def test_turning_the_frame_takes_the_turn_from_the_heading():
    rng = np.random.default_rng(0)
    for _ in range(20):
        frame = pose_from_xyz_yaw(rng.uniform(-1, 1, 3), rng.uniform(-np.pi, np.pi))
        carried = pose_from_xyz_yaw(rng.uniform(-1, 1, 3), rng.uniform(-np.pi, np.pi))
        turn = rng.uniform(-np.pi, np.pi)
        turned = turned_about_z(frame, turn)
        assert np.allclose(turned[:3], frame[:3])
        before, after = heading_in(carried, frame), heading_in(carried, turned)
        assert wrap_angle(before - turn - after) == pytest.approx(0.0, abs=1e-9)
    assert np.isnan(turned_about_z(np.full(7, np.nan), 0.3)).all()
    # the symmetric turn nearest an offset
    assert SQUARE.turn(np.radians(50)) == pytest.approx(np.pi / 2)
    assert SQUARE.turn(np.radians(-40)) == 0.0
    assert ROUND.turn(0.3) == 0.3


def test_aligned_demonstrations_place_the_object_one_way():
    demos = pick_and_place(np.random.default_rng(3), 6)
    turns = [0, 1, 2, 3, -1, 2]
    task = Task("robust").fit(_turned_coasters(demos, turns))
    part = task.step_demonstrations_[1]  # the carry
    ends = [heading_in(d.poses["cup"][-1], d.poses["coaster"][-1]) for d in part.demonstrations]
    assert np.allclose(wrap_angle(np.array(ends) - ends[0]), 0.0, atol=0.05)
    (place,) = task.places_[1].places
    assert place.carried == "cup" and place.heading == pytest.approx(ends[0], abs=0.05)
    assert not task.places_[0] and not task.places_[2]
    # round: every end heading 0
    unaligned = Task("robust", symmetric_places=False).fit(_turned_coasters(demos, turns))
    aligned, round_place = align_places(unaligned.step_demonstrations_[1], ROUND, "cup")
    assert round_place.heading == pytest.approx(0.0, abs=1e-9)
    for d in aligned.demonstrations:
        assert heading_in(d.poses["cup"][-1], d.poses["coaster"][-1]) == pytest.approx(0, abs=1e-9)


@pytest.mark.parametrize("declared", [4, None])
def test_the_carried_object_is_turned_the_least_way_onto_its_place(declared):
    demos = pick_and_place(np.random.default_rng(5), 6)
    task = Task("robust").fit(_turned_coasters(demos, [0, 2, 2, 1, 3, 2], declared))
    turns = []
    for i, heading in enumerate(np.radians([10.0, 60.0, -100.0, 170.0, -30.0, 95.0])):
        scene = _carrying_scene(np.random.default_rng(30 + i), heading)
        goal = task.reproduce(scene, step=2).steps[0].decision.goal
        cup_goal = compose(scene.poses["coaster"], CUP_ON_COASTER)
        assert np.linalg.norm(goal["cup"][:3] - cup_goal[:3]) < 0.02
        turn = wrap_angle(heading_in(goal["cup"], scene.poses["coaster"]) - heading)
        turns.append(abs(float(turn)))
    if declared:  # squared with the coaster the least way: at most an eighth of a turn
        assert max(turns) < np.pi / 4 + 0.1
    else:  # as the nearest demonstration: some of them a half turn
        assert max(turns) > np.pi / 2


def test_switched_off_or_undeclared_nothing_changes():
    demos = pick_and_place(np.random.default_rng(13), 6)
    declared = _turned_coasters(demos, [0] * 6)
    scene = _carrying_scene(np.random.default_rng(40), 0.7)
    plain = Task("robust").fit(demos).reproduce(scene, step=2).steps[0].decision
    off = Task("robust", symmetric_places=False).fit(declared)
    assert not any(off.places_)
    same = off.reproduce(scene, step=2).steps[0].decision
    assert np.array_equal(plain.goal["gripper"], same.goal["gripper"])


def test_only_the_places_the_demonstrations_show_are_taken():
    square = StepPlace(SQUARE, "cup", 0.0, (0.0, np.pi / 2))
    assert square.shown_turn(np.pi) == pytest.approx(np.pi / 2)  # not the half turn
    assert square.shown_turn(-np.pi / 2 + 0.1) == 0.0
    assert StepPlace(SQUARE, "cup", 0.0).shown_turn(np.pi - 0.1) == pytest.approx(np.pi)
    round_ = StepPlace(ROUND, "cup", 0.0, (-0.5, 0.2, 0.4))
    assert round_.shown_turn(0.1) == pytest.approx(0.1)  # within the arc shown: itself
    assert round_.shown_turn(1.0) == pytest.approx(0.4)
    assert round_.shown_turn(-1.0) == pytest.approx(-0.5)
    assert round_.shown_turn(3.0) == pytest.approx(0.4)  # the nearer end
    across = StepPlace(ROUND, "cup", 0.0, (3.0, -3.0))  # an arc across the half turn
    assert across.shown_turn(np.pi) == pytest.approx(np.pi)
    assert across.shown_turn(0.0) in (pytest.approx(3.0), pytest.approx(-3.0))
