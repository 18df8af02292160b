"""Ambiguity decided by contact (``robust``'s ``contact_ties``), through the command line.

NutAssembly as recorded: two demonstrations, the pegs never move, the round nut already
lies on its peg, and the gripper carries the square nut onto the square peg.  Relative to
the square peg, to the round nut and to the round peg (all still) the carried nut ends
the same way in both: every relation explains the demonstrations equally.  In a new scene
the round nut lies elsewhere; the goal must still be on the square peg.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from factories import TABLE, random_gripper_start, straight_track, write_demonstrations, write_scene

from imitrec.cli import main
from imitrec.method.contact import by_contact, resolution
from imitrec.poses import compose, inverse, pose_from_xyz_yaw
from imitrec.scene import Demonstration, DemonstrationSet, Entity, Scene

GRASP = pose_from_xyz_yaw([0.0, 0.0, -0.05])
SQUARE_PEG = pose_from_xyz_yaw([0.62, -0.12, TABLE])
ROUND_PEG = pose_from_xyz_yaw([0.62, 0.14, TABLE])
ON_PEG = pose_from_xyz_yaw([0.0, 0.0, 0.03])
NAMES = [("gripper", "end_effector"), ("round_nut", "object"), ("square_nut", "object")]
NAMES += [("round_peg", "object"), ("square_peg", "object")]


def nut_demonstration(name: str, rng: np.random.Generator) -> Demonstration:
    start = random_gripper_start(rng)
    track = straight_track(start, compose(compose(SQUARE_PEG, ON_PEG), inverse(GRASP)), 30)
    still = {
        "round_nut": compose(ROUND_PEG, ON_PEG),
        "round_peg": ROUND_PEG,
        "square_peg": SQUARE_PEG,
    }
    poses = {"gripper": track, "square_nut": compose(track, GRASP)}
    poses |= {n: np.repeat(p[None], len(track), axis=0) for n, p in still.items()}
    return Demonstration(name, np.arange(len(track)) * 0.1, poses)


def files(tmp_path):
    rng = np.random.default_rng(0)
    entities = {n: Entity(n, kind) for n, kind in NAMES}
    demos = DemonstrationSet(
        "nut_on_peg", "base", entities, [nut_demonstration(f"demo-{i + 1}", rng) for i in (0, 1)]
    )
    start = random_gripper_start(rng)
    scene = Scene(
        "base",
        {
            "gripper": start,
            "square_nut": compose(start, GRASP),
            "round_nut": pose_from_xyz_yaw([0.5, 0.3, TABLE + 0.03]),  # off its peg
            "round_peg": ROUND_PEG,
            "square_peg": SQUARE_PEG,
        },
    )
    return (
        write_demonstrations(tmp_path / "nuts.json", demos),
        write_scene(tmp_path / "scene.json", scene),
    )


def nut_off_its_peg(decision: dict) -> float:
    goal = np.array(decision["goal"]["square_nut"]["position"])
    return float(np.linalg.norm(goal - compose(SQUARE_PEG, ON_PEG)[:3]))


def test_equal_explanations_go_to_the_peg_the_nut_ends_on(tmp_path, capsys):
    demos, scene = files(tmp_path)
    out = tmp_path / "decision.json"
    assert main(["reproduce", str(demos), str(scene), "-o", str(out)]) == 0
    decision = json.loads(out.read_text(encoding="utf-8"))
    assert decision["binding"]["X"] == "square_peg" and "Y" not in decision["binding"]
    assert nut_off_its_peg(decision) < 1e-6
    # the paper's tie-break (library and declaration order) fuses the round nut's frame in
    assert main(["reproduce", str(demos), str(scene), "--method", "paper", "-o", str(out)]) == 0
    assert nut_off_its_peg(json.loads(out.read_text(encoding="utf-8"))) > 0.05
    capsys.readouterr()


def test_explain_says_the_demonstrations_could_not_tell_them_apart(tmp_path, capsys):
    demos, scene = files(tmp_path)
    assert main(["reproduce", str(demos), str(scene), "--explain"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "they could not tell these apart" in text
    assert "the round_nut" in text and "the round_peg" in text
    assert (
        "the choice is the relation to the square_peg, nearest to where the square_nut ends" in text
    )


def test_by_contact_reorders_only_the_candidates_that_explain_equally():
    ranked = np.array([[0, 1, 2, 3]])
    log_likelihood = np.array([[0.0, 0.0, -1.0, 0.0]])
    dimensions = np.array([8, 4, 4, 4])
    contact = np.array([0.3, 0.05, 0.0, np.inf])
    # 0, 1 and 3 have no entropy: 1 is nearest, then 0, then 3 (the robot); 2 follows
    assert by_contact(ranked, log_likelihood, dimensions, contact, 5).tolist() == [[1, 0, 3, 2]]
    # within what 5 demonstrations can tell apart (0.50 nats over the best's 8 features):
    # 0's 0.0125 nats per feature is a tie with 0
    log_likelihood = np.array([[-0.1, 0.0, -1.0, 0.0]])
    assert by_contact(ranked, log_likelihood, dimensions, contact, 5).tolist() == [[1, 0, 3, 2]]
    # a best candidate apart from the rest by more keeps the ranking
    log_likelihood = np.array([[-1.0, 0.0, -3.0, 0.0]])
    assert by_contact(ranked, log_likelihood, dimensions, contact, 5).tolist() == [[0, 1, 2, 3]]
    assert resolution(5) == pytest.approx(0.5004, abs=1e-4)
