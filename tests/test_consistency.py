"""No silent wrong answer, through ``imitrec reproduce`` on files written like the real ones:
a scene or one demonstration in millimetres or with quaternions in ``wxyz`` is refused
naming it; a scene without the object every demonstration's choice is about is decided
with a warning naming the fallback; a whole pick-and-place recorded without openings is
decided with a warning that it looks like one."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import taskfactory
from factories import write_demonstrations

from imitrec.cli import main
from imitrec.consistency import tilts, unit_problem
from imitrec.scene import Demonstration

EXAMPLES = Path(__file__).parents[1] / "examples"
DEMOS = EXAMPLES / "place_cup_on_coaster.json"
SCENE = EXAMPLES / "scene.json"


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def written(path: Path, document: dict) -> Path:
    path.write_text(json.dumps(document), encoding="utf-8")
    return path


def scene_document() -> dict:
    return json.loads(SCENE.read_text(encoding="utf-8"))


def demos_document() -> dict:
    return json.loads(DEMOS.read_text(encoding="utf-8"))


def in_millimetres(poses: dict) -> None:
    for pose in poses.values():
        pose["position"] = [1000.0 * v for v in pose["position"]]


def in_wxyz(poses: dict) -> None:
    for pose in poses.values():
        q = pose["orientation"]
        pose["orientation"] = [q[3], *q[:3]]


def test_a_scene_in_millimetres_is_refused_naming_the_unit(tmp_path, capsys):
    scene = scene_document()
    in_millimetres(scene["poses"])
    out = tmp_path / "decision.json"
    code, _, err = run(capsys, "reproduce", DEMOS, written(tmp_path / "mm.json", scene), "-o", out)
    assert code == 2 and not out.exists()
    assert err.count("\n") == 1
    assert "mm.json: poses: its positions are" in err and "is it in millimetres?" in err


def test_a_scene_with_quaternions_in_wxyz_is_refused_naming_the_order(tmp_path, capsys):
    scene = scene_document()
    in_wxyz(scene["poses"])
    code, _, err = run(capsys, "reproduce", DEMOS, written(tmp_path / "wxyz.json", scene))
    assert code == 2 and err.count("\n") == 1
    assert "wxyz.json: poses:" in err and "upright if read as [w, x, y, z]" in err


def test_one_demonstration_in_millimetres_or_wxyz_is_named(tmp_path, capsys):
    for convert, expected in ((in_millimetres, "is it in millimetres?"), (in_wxyz, "[w, x, y, z]")):
        document = demos_document()
        for sample in document["demonstrations"][2]["samples"]:
            convert(sample["poses"])
        path = written(tmp_path / "demos.json", document)
        code, _, err = run(capsys, "reproduce", path, SCENE)
        assert code == 2 and err.count("\n") == 1
        assert "demos.json: demonstrations[2]: 'demo-03':" in err and expected in err


def test_files_all_in_millimetres_are_consistent_and_decided(tmp_path, capsys):
    document, scene = demos_document(), scene_document()
    for demo in document["demonstrations"]:
        for sample in demo["samples"]:
            in_millimetres(sample["poses"])
    in_millimetres(scene["poses"])
    demos, scene_path = written(tmp_path / "d.json", document), written(tmp_path / "s.json", scene)
    code, out, err = run(capsys, "reproduce", demos, scene_path)
    # not refused (the held test's tolerances are metres: see docs/robust.md)
    assert code == 0 and json.loads(out)["template"] and "another unit" not in err


def test_a_scene_without_the_goal_object_is_decided_with_a_warning_naming_the_fallback(
    tmp_path, capsys
):
    scene = scene_document()
    del scene["poses"]["coaster"]
    code, out, err = run(capsys, "reproduce", DEMOS, written(tmp_path / "no-coaster.json", scene))
    assert code == 0
    decision = json.loads(out)
    assert err.count("\n") == 1
    assert "warning: " in err and "'coaster' is not in the scene" in err
    assert f"decided by the fallback {decision['template']}" in err
    # the scene with the coaster: no warning, and the same decision as without the check
    code, _, err = run(capsys, "reproduce", DEMOS, SCENE)
    assert code == 0 and err == ""


def test_a_whole_task_without_openings_warns_that_it_looks_like_one(tmp_path, capsys):
    demos = taskfactory.pick_and_place(np.random.default_rng(0))
    without = replace(
        demos,
        demonstrations=[Demonstration(d.name, d.times, d.poses, {}) for d in demos.demonstrations],
    )
    path = write_demonstrations(tmp_path / "pick_and_place.json", without)
    scene = tmp_path / "scene.json"
    assert main(["make-scene", str(path), "-o", str(scene)]) == 0
    capsys.readouterr()
    code, _, err = run(capsys, "reproduce", path, scene)
    assert code == 0
    assert "warning: " in err and "'cup' moves" in err
    assert "looks like a whole task (reach, carry, release) recorded without openings" in err
    # with its openings it is cut into steps: no warning
    code, _, err = run(capsys, "reproduce", write_demonstrations(tmp_path / "w.json", demos), scene)
    assert "without openings" not in err


def test_the_checks_compare_with_the_other_files_not_with_an_absolute_unit():
    assert unit_problem(0.6, 0.62) == "" and unit_problem(600.0, 610.0) == ""
    assert "millimetres" in unit_problem(612.0, 0.61)
    assert unit_problem(float("nan"), 1.0) == ""
    upright = [0.0, 0.0, np.sin(0.4), np.cos(0.4)]
    assert tilts(np.array(upright)) < 1e-6
    assert tilts(np.array([upright[3], *upright[:3]])) > 50  # wxyz read as xyzw
    assert tilts(np.array([upright[3], *upright[:3]]), "wxyz") < 1e-6


def test_no_warning_where_each_demonstration_holds_another_object_or_an_alias_stands_in(
    tmp_path, capsys
):
    """sort_red_block (a different red block held in each demonstration: each is held
    throughout its own) and new_red_cup (the scene's red_cup_new found by the alias of the
    demonstrated red cup): decided without a warning."""
    from imitrec.evaluation.trials import draw, subset
    from imitrec.files import save_demonstrations, save_scenes
    from imitrec.sim import get_scenario

    for name in ("sort_red_block", "new_red_cup"):
        pool, cases = draw(get_scenario(name), 1, 0)
        demos, scene = tmp_path / f"{name}.json", tmp_path / f"{name}-scene.json"
        save_demonstrations(subset(pool, range(5)), demos)
        save_scenes([cases[0].scene], scene)
        code, _, err = run(capsys, "reproduce", demos, scene, "-o", tmp_path / "out.json")
        assert (code, err) == (0, ""), name


def test_a_whole_task_scene_without_a_later_steps_goal_object_warns_naming_the_step(
    tmp_path, capsys
):
    """The check is made per step: the coaster is not what step 1 (reach the cup) is
    about, but every demonstration's step 2 puts the cup relative to it."""
    demos = EXAMPLES / "whole_task" / "pick_and_place.json"
    scene = json.loads((EXAMPLES / "whole_task" / "scene.json").read_text(encoding="utf-8"))
    del scene["poses"]["coaster"]
    code, out, err = run(capsys, "reproduce", demos, written(tmp_path / "no-coaster.json", scene))
    assert code == 0 and err.count("\n") == 1
    step = json.loads(out)["steps"][1]
    assert "no-coaster.json (step 2): 'coaster' is not in the scene" in err
    assert f"decided by the fallback {step['template']}" in err
    code, _, err = run(capsys, "reproduce", demos, EXAMPLES / "whole_task" / "scene.json")
    assert code == 0 and err == ""
