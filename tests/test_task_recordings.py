"""Whole tasks from recordings as they come, through the command line: recordings that
stop early, a gripper reset half-open, objects that settle (imitrec.task.steps,
imitrec.task.settling, imitrec.task.observed)."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from factories import write_demonstrations, write_scene
from taskfactory import (
    ON_CUP,
    expected_goals,
    pick_and_place,
    pick_and_place_scene,
    stopped_at,
    with_reset_start,
)
from test_cli_reproduce import run

from imitrec.files import load_scene

#: Samples of the factory's demonstration: the grasp closes at 20-25, the carry runs
#: to 51, the release opens at 51-56, the withdrawal ends at 71.
MID_CARRY, MID_RELEASE = 40, 54
#: The held object and the grip of every step of the whole task.
WHOLE = [(None, "close"), ("cup", "open"), (None, None)]


def plan(capsys, *argv) -> dict:
    code, out, err = run(capsys, "reproduce", *argv)
    assert (code, err) == (0, ""), err
    return json.loads(out)


def goal(step: dict, name: str) -> np.ndarray:
    return np.array(step["goal"][name]["position"])


@pytest.fixture(scope="module")
def stopping(tmp_path_factory):
    """Eight demonstrations: two stop while carrying the cup, one during the release."""
    folder = tmp_path_factory.mktemp("stopping")
    demos = pick_and_place(np.random.default_rng(41), n=8)
    recordings = list(demos.demonstrations)
    recordings[1] = stopped_at(recordings[1], MID_CARRY)
    recordings[4] = stopped_at(recordings[4], MID_CARRY)
    recordings[6] = stopped_at(recordings[6], MID_RELEASE)
    path = write_demonstrations(folder / "demos.json", replace(demos, demonstrations=recordings))
    scene = write_scene(folder / "scene.json", pick_and_place_scene(np.random.default_rng(42)))
    return path, scene


def test_recordings_that_stop_early_plan_every_step(capsys, stopping):
    demos, scene = stopping
    steps = plan(capsys, demos, scene)["steps"]
    assert [(s["held"], s["grip"]) for s in steps] == WHOLE
    expected = expected_goals(load_scene(scene))
    assert np.linalg.norm(goal(steps[0], "gripper") - expected["reach"]) < 0.005
    assert np.linalg.norm(goal(steps[1], "cup") - expected["carry"]) < 0.005
    assert np.linalg.norm(goal(steps[2], "gripper") - expected["withdraw"]) < 0.03
    # the later steps learn from the demonstrations that show them
    assert "demo-02" not in {steps[1]["demonstration"], steps[2]["demonstration"]}


def test_explain_says_which_demonstrations_stop_early(capsys, stopping):
    demos, scene = stopping
    code, out, err = run(capsys, "reproduce", demos, scene, "--explain")
    assert code == 0, err
    text = " ".join(out.split())
    # the one that stops during the release shows the carry: its release is seen
    assert (
        "Step 2 is learnt from the 6 of 8 demonstrations that show it: 'demo-02' and "
        "'demo-05' stop before its end." in text
    )
    assert (
        "Step 3 is learnt from the 5 of 8 demonstrations that show it: 'demo-02', "
        "'demo-05' and 'demo-07' stop before its end." in text
    )


def test_a_step_only_one_recording_shows_is_learnt_from_it_by_contact_with_a_warning(
    tmp_path, capsys
):
    # two of three stop while carrying the cup: the placing and the withdrawal are shown
    # by 'demo-03' alone
    demos = pick_and_place(np.random.default_rng(43), n=3)
    recordings = [stopped_at(d, MID_CARRY) for d in demos.demonstrations[:2]]
    recordings.append(demos.demonstrations[2])
    path = write_demonstrations(tmp_path / "demos.json", replace(demos, demonstrations=recordings))
    scene = write_scene(tmp_path / "scene.json", pick_and_place_scene(np.random.default_rng(1)))
    code, out, err = run(capsys, "reproduce", path, scene)
    assert code == 0 and err.count("\n") == 1
    assert "warning: " in err and "steps 2-3 of the task are learnt from 'demo-03' alone" in err
    steps = json.loads(out)["steps"]
    assert [(s["held"], s["grip"]) for s in steps] == WHOLE
    # every relation ties in one recording: the cup goes where it ends on (the coaster),
    # the withdrawal stays by the cup let go of
    assert steps[1]["binding"]["X"] == "coaster" and steps[2]["binding"]["X"] == "cup"
    expected = expected_goals(load_scene(scene))
    assert np.linalg.norm(goal(steps[1], "cup") - expected["carry"]) < 0.01
    assert np.linalg.norm(goal(steps[2], "gripper") - expected["withdraw"]) < 0.03
    code, out, _ = run(capsys, "reproduce", path, scene, "--explain")
    text = " ".join(out.split())
    assert "Steps 2-3 are learnt from 'demo-03' alone, the one of 3 demonstrations" in text
    assert text.count("learnt from 'demo-03' alone") == 1
    assert "One demonstration shows gripper and cup relative to the coaster at its end" in text
    assert "could not tell these apart, and the choice is the relation to the coaster" in text
    # the paper's method cannot tell one relation from another in one recording: refused
    code, _, err = run(capsys, "reproduce", path, scene, "--method", "paper")
    assert code == 2 and err.count("\n") == 1
    assert "demonstrations[2]: 'demo-03' shows grasp at" in err
    assert "its step 2 would be learnt from it alone" in err


@pytest.fixture(scope="module")
def reset(tmp_path_factory):
    """Six demonstrations: four start with the fingers reset half-open (0.04) for 1 s,
    the cup standing; two start open.  Their first scene, from make-scene."""
    folder = tmp_path_factory.mktemp("reset")
    demos = pick_and_place(np.random.default_rng(44), n=6)
    recordings = [
        with_reset_start(d, opening=0.04) if k % 3 else d
        for k, d in enumerate(demos.demonstrations)
    ]
    return write_demonstrations(folder / "demos.json", replace(demos, demonstrations=recordings))


def test_a_half_open_start_is_no_event_and_a_scene_there_is_a_start(capsys, tmp_path, reset):
    code, out, err = run(capsys, "make-scene", reset, "--demo", "demo-02")
    assert code == 0 and err == ""
    assert json.loads(out)["opening"]["gripper"] == pytest.approx(0.04, abs=0.002)
    scene = tmp_path / "start.json"
    scene.write_text(out, encoding="utf-8")
    steps = plan(capsys, reset, scene)["steps"]
    assert [(s["held"], s["grip"]) for s in steps] == WHOLE
    # a gripper already closed at the start is still no start
    document = json.loads(out)
    document["opening"]["gripper"] = ON_CUP
    scene.write_text(json.dumps(document), encoding="utf-8")
    code, _, err = run(capsys, "reproduce", reset, scene)
    assert code == 2 and "opening.gripper (step 1)" in err and "shows it closed" in err


def test_a_release_of_an_object_carried_from_the_start_stays_an_event(capsys, tmp_path):
    # demonstrations that start holding the cup and put it down: release, then withdraw
    demos = pick_and_place(np.random.default_rng(45), n=4)
    carried = [stopped_at(d, 71) for d in demos.demonstrations]
    carried = [
        replace(
            d,
            times=d.times[22:] - d.times[22],
            poses={n: t[22:] for n, t in d.poses.items()},
            openings={n: o[22:] for n, o in d.openings.items()},
        )
        for d in carried
    ]
    path = write_demonstrations(tmp_path / "demos.json", replace(demos, demonstrations=carried))
    code, out, err = run(capsys, "make-scene", path)
    scene = tmp_path / "scene.json"
    scene.write_text(out, encoding="utf-8")
    steps = plan(capsys, path, scene)["steps"]
    assert [(s["held"], s["grip"]) for s in steps] == [("cup", "open"), (None, None)]


@pytest.fixture(scope="module")
def settling(tmp_path_factory):
    """Five demonstrations whose coaster falls 3 cm onto the table in the first 0.3 s of a
    1 s reset, while the hand waits."""
    folder = tmp_path_factory.mktemp("settling")
    demos = pick_and_place(np.random.default_rng(46), n=5)
    recordings = [with_reset_start(d, falling={"coaster": 0.03}) for d in demos.demonstrations]
    return write_demonstrations(folder / "demos.json", replace(demos, demonstrations=recordings))


def test_make_scene_takes_the_start_once_objects_settle_and_says_so(capsys, settling):
    from imitrec.files import load_demonstrations

    code, out, err = run(capsys, "make-scene", settling, "--demo", "demo-03")
    assert code == 0
    assert err.startswith(f"imitrec: note: {settling}: 'demo-03': 'coaster' settles before the ")
    assert "the scene is taken once it rests, at 0." in err and err.count("\n") == 1
    rested = load_demonstrations(settling).demonstrations[2].poses["coaster"][-1]
    z = json.loads(out)["poses"]["coaster"]["position"][2]
    assert abs(z - rested[2]) < 0.005  # not 3 cm in the air


def test_settling_objects_do_not_define_the_start_and_explain_says_so(capsys, tmp_path, settling):
    scene = write_scene(tmp_path / "scene.json", pick_and_place_scene(np.random.default_rng(47)))
    steps = plan(capsys, settling, scene)["steps"]
    expected = expected_goals(load_scene(scene))
    assert np.linalg.norm(goal(steps[1], "cup") - expected["carry"]) < 0.005
    code, out, _ = run(capsys, "reproduce", settling, scene, "--explain")
    text = " ".join(out.split())
    assert "In 'demo-01', 'coaster' settles before the gripper moves: its first step starts" in text


def test_a_scene_of_recordings_without_settling_is_their_first_sample(capsys, reset):
    from imitrec.files import load_demonstrations

    code, out, err = run(capsys, "make-scene", reset, "--demo", "demo-01")
    assert (code, err) == (0, "")
    first = load_demonstrations(reset).demonstrations[0]
    document = json.loads(out)
    assert document["opening"]["gripper"] == pytest.approx(first.openings["gripper"][0])
    assert document["poses"]["cup"]["position"] == pytest.approx(first.poses["cup"][0, :3])


# ------------------------------------------------------------------ robosuite's own recordings

TELEOP = next(
    (
        p / "shared/data/robosuite-teleop"
        for p in Path(__file__).resolve().parents
        if (p / "shared/data/robosuite-teleop/SawyerLift/demo.hdf5").is_file()
    ),
    None,
)
needs_teleop = pytest.mark.skipif(TELEOP is None, reason="robosuite's recordings not present")


@needs_teleop
def test_robosuites_lift_recordings_of_both_robots_import_cut_and_check(tmp_path, capsys):
    # one command for both robots: a map per file, the Sawyer's jittered time column, the
    # Panda's single demonstration, every recording stopping with the cube held
    demos = tmp_path / "lift.json"
    files = [TELEOP / "SawyerLift/demo.hdf5", TELEOP / "lift/panda/demo.hdf5"]
    code, _, err = run(capsys, "import-hdf5", *files, "-o", demos)
    assert code == 0, err
    code, out, err = run(capsys, "leave-one-out", demos, "--methods", "robust", "--json")
    assert code == 0, err
    document = json.loads(out)
    assert [(s["kind"], s["grip"]) for s in document["steps"]] == [
        ("reach", "close"),
        ("carry", None),
    ]
    (robust,) = document["results"]
    names = [t["demonstration"] for t in robust["trials"]]
    assert names == ["SawyerLift-demo_1", "SawyerLift-demo_2", "panda-demo_1"]
    for trial in robust["trials"]:  # each recording cut into the reach and the lift
        reach, carry = trial["steps"]
        assert reach["object"] == reach["expected_object"] == "cube"
        assert carry["object"] == carry["expected_object"] == "cube"
        # observed 2026-12-22 (docs/whole-tasks.md): grasps 2.0, 2.3 and 0.6 cm from the
        # person's (the cube was nudged 1.4 cm before the Sawyer's grasps); lifts 1.4,
        # 7.9, 6.5 cm (how high the person lifted varies)
        assert reach["error"] < 0.05
    code, out, err = run(capsys, "make-scene", demos, "--demo", "panda-demo_1")
    assert "'cube' settles before the gripper moves" in err  # pushed up out of the table
    scene = tmp_path / "panda.json"
    scene.write_text(out, encoding="utf-8")
    code, out, err = run(capsys, "make-scene", demos, "--demo", "SawyerLift-demo_1")
    assert code == 0 and err == ""
    sawyer = json.loads(out)
    assert sawyer["opening"]["gripper"] == pytest.approx(0.0375, abs=0.001)  # the reset
    start = tmp_path / "sawyer.json"
    start.write_text(out, encoding="utf-8")
    for path in (scene, start):  # a start at the reset's opening is a start
        assert run(capsys, "reproduce", demos, path)[0] == 0


def _two_whole(home: np.ndarray | None = None):
    """Five demonstrations, three stopping while carrying the cup: the withdrawal is
    learnt from two.  ``home``: the whole ones withdraw to that pose of the robot's
    frame instead of straight up from the cup."""
    demos = pick_and_place(np.random.default_rng(43), n=5)
    recordings = list(demos.demonstrations)
    for d in (1, 2, 4):
        recordings[d] = stopped_at(recordings[d], MID_CARRY)
    if home is not None:
        for d in (0, 3):
            demo = recordings[d]
            gripper = demo.poses["gripper"].copy()
            s = np.linspace(0.0, 1.0, len(gripper) - 57)[:, None]
            gripper[57:, :3] = (1 - s) * gripper[56, :3] + s * home[:3]
            recordings[d] = replace(demo, poses={**demo.poses, "gripper": gripper})
    return replace(demos, demonstrations=recordings)


def test_a_withdrawal_learnt_from_two_recordings_stays_in_the_released_cups_frame(tmp_path, capsys):
    """robust's released_frame: the two whole recordings cannot tell the cup's frame from
    the robot's by their entropies; the withdrawal is kept in the frame of the cup just
    let go of, and ends above the cup in the new scene."""
    from imitrec.task import Task

    demos = _two_whole()
    path = write_demonstrations(tmp_path / "demos.json", demos)
    scene_path = write_scene(
        tmp_path / "scene.json", pick_and_place_scene(np.random.default_rng(44))
    )
    steps = plan(capsys, path, scene_path)["steps"]
    assert [(c["template"], c["binding"].get("X")) for c in steps[2]["candidates"]] == [
        ("gripper_relative_to_X", "cup")
    ]
    expected = expected_goals(load_scene(scene_path))["withdraw"]
    assert np.linalg.norm(goal(steps[2], "gripper") - expected) < 0.01
    task = Task("robust").fit(demos)
    assert task.step_demonstrations_[2].released == {"gripper": "cup"}
    without = Task("robust", released_frame=False).fit(demos).steps_[2]
    assert len(without.fitted_.theta) > len(task.steps_[2].fitted_.theta)


def test_a_withdrawal_to_a_home_pose_keeps_the_robots_frame(tmp_path, capsys):
    """The restriction holds unless the ends agree far better in another frame: two
    recordings that withdraw to one pose of the robot's frame (ends 0 apart there, the
    cups' positions apart in the cup's frame) keep every candidate and go home."""
    home = np.array([0.35, 0.0, 0.25, 0.0, 0.0, 0.0, 1.0])
    path = write_demonstrations(tmp_path / "demos.json", _two_whole(home))
    scene_path = write_scene(
        tmp_path / "scene.json", pick_and_place_scene(np.random.default_rng(44))
    )
    steps = plan(capsys, path, scene_path)["steps"]
    assert steps[2]["template"] == "gripper_relative_to_robot"
    assert len(steps[2]["candidates"]) > 1
    assert np.linalg.norm(goal(steps[2], "gripper") - home[:3]) < 0.01
