"""A carrying step whose object travels less than a single motion's held test asks
(imitrec.task.carried): robosuite's Sawyer lifts the cube 3-3.5 cm (4 cm here: the
experts ask a feature to change by more than 3 cm)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from taskfactory import pick_and_place

from imitrec.method.held import HeldDetection
from imitrec.scene import Demonstration
from imitrec.task import Task
from imitrec.task.carried import carrying_detection
from imitrec.task.steps import segment

GRASPED = 26  # the factory's fingers have closed on the cup by this sample


def lift(demo: Demonstration, height: float, rng) -> Demonstration:
    """``demo`` up to its grasp, then the cup lifted ``height`` up (and 1-2 cm aside) over
    2 s, and the recording stops holding it (as robosuite's Lift recordings do)."""
    s = np.linspace(0.0, 1.0, 21)[1:, None]
    move = s * np.array([*rng.uniform(-0.015, 0.015, 2), height])

    def lifted(track):
        up = np.repeat(track[GRASPED - 1 : GRASPED], 20, axis=0)
        up[:, :3] += move
        return np.concatenate([track[:GRASPED], up])

    poses = {
        "gripper": lifted(demo.poses["gripper"]),
        "cup": lifted(demo.poses["cup"]),
        "coaster": demo.poses["coaster"][: GRASPED + 20],
    }
    opening = demo.openings["gripper"]
    openings = {"gripper": np.concatenate([opening[:GRASPED], np.full(20, opening[GRASPED - 1])])}
    return Demonstration(demo.name, np.arange(GRASPED + 20) * 0.1, poses, openings)


def lifts(height: float, n: int = 4):
    rng = np.random.default_rng(61)
    demos = pick_and_place(rng, n=n)
    return replace(demos, demonstrations=[lift(d, height, rng) for d in demos.demonstrations])


def test_a_cup_lifted_4_cm_is_carried():
    demos = lifts(0.04)
    _, carry = segment(demos)
    assert HeldDetection().detect(carry)["gripper"] is None  # 4 cm < the 5 cm of one motion
    detection = carrying_detection(carry, "gripper")
    assert detection.min_travel < 0.03 and detection.detect(carry)["gripper"] == "cup"
    task = Task("robust").fit(demos)
    assert task.held_[1] == {"gripper": "cup"}
    # so the reach ends in the cup's frame: the grasp it closes on
    assert task.step_demonstrations_[0].grasped == {"gripper": "cup"}


def test_a_long_carry_keeps_the_methods_own_test():
    demos = lifts(0.12)
    _, carry = segment(demos)
    assert carrying_detection(carry, "gripper") is None
    assert Task("robust").fit(demos).steps_[1].held_detection is None


def test_an_object_lying_still_by_a_short_carry_is_not_carried():
    demos = lifts(0.04)
    recordings = []
    for demo in demos.demonstrations:  # the cup stays on the table: the fingers closed on air
        poses = dict(demo.poses)
        poses["cup"] = np.repeat(demo.poses["cup"][:1], len(demo.times), axis=0)
        recordings.append(replace(demo, poses=poses))
    _, carry = segment(replace(demos, demonstrations=recordings))
    assert carrying_detection(carry, "gripper") is None


def test_grasp_by_contact_is_a_task_option_on_for_robust():
    """A grasp the next step's held test does not confirm (here: a held test of 5 mm on a
    cup read with 4 mm of noise) takes the object that stays with the gripper as the
    reach's grasped object with ``grasp_by_contact`` (robust's task preset), not without."""
    demos = lifts(0.04)
    rng = np.random.default_rng(3)
    noisy = []
    for demo in demos.demonstrations:
        cup = demo.poses["cup"].copy()
        cup[GRASPED:, :3] += rng.normal(0.0, 0.004, (len(cup) - GRASPED, 3))
        noisy.append(replace(demo, poses={**demo.poses, "cup": cup}))
    demos = replace(demos, demonstrations=noisy)
    tight = HeldDetection(tolerance_length=0.005)
    for option, grasped in ((None, {"gripper": "cup"}), (True, {"gripper": "cup"}), (False, {})):
        task = Task("robust", grasp_by_contact=option, held_detection=tight).fit(demos)
        assert task.held_[1] == {"gripper": None}
        assert task.step_demonstrations_[0].grasped == grasped
    assert Task("paper", held_detection=tight).fit(demos).step_demonstrations_[0].grasped == {}
