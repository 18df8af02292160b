"""``imitrec make-scene`` and the hand-written example, through the real command line."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from imitrec import load_demonstrations, load_scene
from imitrec.cli import main

HANDWRITTEN = Path(__file__).parents[1] / "examples" / "handwritten"
DEMOS = HANDWRITTEN / "put_block_in_box.json"


def test_the_handwritten_example_puts_the_block_in_the_box(capsys):
    assert main(["reproduce", str(DEMOS), str(HANDWRITTEN / "scene.json")]) == 0
    decision = json.loads(capsys.readouterr().out)
    assert decision["binding"]["X"] == "box" and decision["binding"]["held"] == "block"
    scene = load_scene(HANDWRITTEN / "scene.json")
    box = scene.poses["box"]
    goal = np.array(decision["goal"]["block"]["position"])
    # three centimetres above the box's origin, as in every demonstration
    assert np.allclose(goal, box[:3] + [0, 0, 0.03], atol=1e-6)


def test_static_objects_are_given_once_and_sizes_are_read():
    demos = load_demonstrations(DEMOS)
    for demo in demos.demonstrations:
        box = demo.poses["box"]
        assert len(demo.times) == 3 and np.isfinite(box).all() and (box == box[0]).all()
    assert demos.entities["box"].size.tolist() == [0.2, 0.15, 0.1]
    assert demos.entities["mug"].size is None


def test_make_scene_is_a_demonstrations_start_and_leave_one_out_by_hand(tmp_path, capsys):
    scene, rest = tmp_path / "scene.json", tmp_path / "rest.json"
    argv = ["make-scene", str(DEMOS), "--demo", "demo-3", "-o", str(scene), "--rest", str(rest)]
    assert main(argv) == 0
    demos = load_demonstrations(DEMOS)
    start = load_scene(scene)
    demo = demos.demonstrations[2]
    assert set(start.poses) == {"gripper", "block", "box", "mug"}
    for name, pose in start.poses.items():
        assert np.allclose(pose, demo.poses[name][0])
    others = load_demonstrations(rest)
    assert [d.name for d in others.demonstrations] == ["demo-1", "demo-2", "demo-4", "demo-5"]
    assert main(["reproduce", str(rest), str(scene)]) == 0
    decision = json.loads(capsys.readouterr().out)
    # learnt from the other four, reproduced from demo-3's start: where demo-3 ended
    end = demo.poses["block"][-1]
    assert np.allclose(decision["goal"]["block"]["position"], end[:3], atol=1e-6)


def test_make_scene_to_stdout_defaults_to_the_first_demonstration(capsys):
    assert main(["make-scene", str(DEMOS)]) == 0
    out = capsys.readouterr().out
    document = json.loads(out)
    assert document["format"] == "imitrec/scene@1"
    first = load_demonstrations(DEMOS).demonstrations[0]
    assert np.allclose(document["poses"]["block"]["position"], first.poses["block"][0, :3])


def test_make_scene_errors_are_one_line(tmp_path, capsys):
    assert main(["make-scene", str(DEMOS), "--demo", "demo-9"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("imitrec: --demo: no demonstration 'demo-9'") and err.count("\n") == 1
    two = tmp_path / "two.json"
    document = json.loads(DEMOS.read_text())
    document["demonstrations"] = document["demonstrations"][:2]
    two.write_text(json.dumps(document))
    out = tmp_path / "s.json"
    assert main(["make-scene", str(two), "-o", str(out), "--rest", str(tmp_path / "r.json")]) == 2
    assert "only 1 demonstration would remain" in capsys.readouterr().err
    assert not out.exists()
