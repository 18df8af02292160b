"""Whole tasks through the real command line: plans from ``imitrec reproduce`` and ``show``."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
from factories import write_demonstrations, write_scene
from taskfactory import ON_CUP, OPEN, expected_goals, pick_and_place, pick_and_place_scene
from test_cli_reproduce import COMMAND, DEMOS, SCENE, run

from imitrec.encoding import decision_document, dumps_line, plan_document
from imitrec.errors import InputError
from imitrec.files import load_demonstrations, load_scene, scene_to_dict
from imitrec.methods import make_method
from imitrec.scene import Scene
from imitrec.task import Task


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    """A whole-task demonstrations file, one scene, and a JSON Lines file of four scenes."""
    folder = tmp_path_factory.mktemp("task")
    rng = np.random.default_rng(31)
    demos = write_demonstrations(folder / "pick_and_place.json", pick_and_place(rng))
    scene = write_scene(folder / "scene.json", pick_and_place_scene(rng))
    lines = [json.dumps(scene_to_dict(pick_and_place_scene(rng))) for _ in range(4)]
    scenes = folder / "scenes.jsonl"
    scenes.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return {"demos": demos, "scene": scene, "scenes": scenes}


def plan_of(capsys, *argv) -> dict:
    code, out, err = run(capsys, "reproduce", *argv)
    assert (code, err) == (0, ""), err
    lines = out.splitlines()
    assert len(lines) == 1
    return json.loads(lines[0])


def pose(document: dict) -> np.ndarray:
    return np.array([*document["position"], *document["orientation"]])


def test_a_whole_task_gives_one_plan_with_its_steps(capsys, files):
    plan = plan_of(capsys, files["demos"], files["scene"])
    assert plan["format"] == "imitrec/decision@1" and plan["method"] == "robust"
    steps = plan["steps"]
    assert [s["step"] for s in steps] == [1, 2, 3]
    assert [(s["held"], s["grip"]) for s in steps] == [
        (None, "close"),
        ("cup", "open"),
        (None, None),
    ]
    assert plan["goal"] == steps[-1]["goal"]
    for step in steps:  # each step a decision as today
        assert step["format"] == "imitrec/decision@1"
        for field in ("template", "binding", "score", "candidates", "demonstration", "trajectory"):
            assert field in step
        assert step["candidates"][0]["template"] == step["template"]
    expected = expected_goals(load_scene(files["scene"]))
    reach, carry, withdraw = steps
    assert np.linalg.norm(pose(reach["goal"]["gripper"])[:3] - expected["reach"]) < 0.005
    assert np.linalg.norm(pose(carry["goal"]["cup"])[:3] - expected["carry"]) < 0.005
    assert np.linalg.norm(pose(withdraw["goal"]["gripper"])[:3] - expected["withdraw"]) < 0.03
    # each step's trajectory starts where the one before ended
    for before, after in zip(steps, steps[1:], strict=False):
        end = before["trajectory"][-1]["poses"]["gripper"]["position"]
        np.testing.assert_allclose(after["trajectory"][0]["poses"]["gripper"]["position"], end)
    # the whole trajectory: the steps' one after the other
    assert len(plan["trajectory"]) == sum(len(s["trajectory"]) for s in steps) - 2


def scene_after(plan: dict, step: int, scene: Path) -> dict:
    """The scene a robot observes after ``step`` when everything went as planned:
    every goal reached, the fingers closed on the cup after a grasp, open after a release."""
    document = json.loads(scene.read_text(encoding="utf-8"))
    for done in plan["steps"][:step]:
        document["poses"].update(done["goal"])
        if done["grip"] is not None:
            document["opening"] = {"gripper": ON_CUP if done["grip"] == "close" else OPEN}
    return document


@pytest.mark.slow
def test_closing_the_loop_with_nothing_moved_gives_the_same_steps(capsys, files, tmp_path):
    full = plan_of(capsys, files["demos"], files["scene"])
    for k in (2, 3):
        observed = tmp_path / f"after-{k - 1}.json"
        observed.write_text(json.dumps(scene_after(full, k - 1, files["scene"])), encoding="utf-8")
        plan = plan_of(capsys, files["demos"], observed, "--step", k)
        assert [s["step"] for s in plan["steps"]] == list(range(k, 4))
        for mine, theirs in zip(plan["steps"], full["steps"][k - 1 :], strict=True):
            for field in ("step", "template", "binding", "demonstration", "held", "grip"):
                assert mine[field] == theirs[field]
            assert mine["score"] == pytest.approx(theirs["score"], abs=1e-9)
            for name, goal in theirs["goal"].items():
                np.testing.assert_allclose(pose(mine["goal"][name]), pose(goal), atol=1e-9)
        assert plan["goal"].keys() == full["goal"].keys()


def test_closing_the_loop_after_a_disturbance_replans(capsys, files, tmp_path):
    full = plan_of(capsys, files["demos"], files["scene"])
    observed = scene_after(full, 1, files["scene"])
    coaster = pose(observed["poses"]["coaster"])
    coaster[:2] += [0.05, -0.04]  # somebody moved the coaster during the reach
    observed["poses"]["coaster"] = {
        "position": coaster[:3].tolist(),
        "orientation": coaster[3:].tolist(),
    }
    path = tmp_path / "moved.json"
    path.write_text(json.dumps(observed), encoding="utf-8")
    plan = plan_of(capsys, files["demos"], path, "--step", "2")
    cup = pose(plan["steps"][0]["goal"]["cup"])
    expected = expected_goals(load_scene(path))["carry"]
    assert np.linalg.norm(cup[:3] - expected) < 0.005
    assert np.linalg.norm(cup[:3] - pose(full["steps"][1]["goal"]["cup"])[:3]) > 0.05


def write_observed(tmp_path: Path, name: str, document: dict) -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(document), encoding="utf-8")
    return path


def test_a_scene_that_disagrees_with_the_step_is_refused(capsys, files, tmp_path):
    full = plan_of(capsys, files["demos"], files["scene"])
    # the grasp missed: the gripper closed on nothing beside the cup, which stayed put
    missed = json.loads(files["scene"].read_text(encoding="utf-8"))
    gripper = pose(full["steps"][0]["goal"]["gripper"])
    gripper[:2] += [0.12, 0.0]
    missed["poses"]["gripper"] = {"position": gripper[:3].tolist(),
                                  "orientation": gripper[3:].tolist()}  # fmt: skip
    missed["opening"] = {"gripper": 0.0}
    path = write_observed(tmp_path, "missed.json", missed)
    line = one_line_error(capsys, "reproduce", files["demos"], path, "--step", "2")
    assert line.startswith(f"imitrec: {path}: poses.cup (step 2): step 2 carries 'cup', but it ")
    assert line.endswith("did the grasp fail?")
    # the fingers open where step 2 holds the cup, closed where step 3 withdraws
    for step, opening, state in (("2", OPEN, "open"), ("3", ON_CUP, "closed")):
        observed = scene_after(full, int(step) - 1, files["scene"])
        observed["opening"] = {"gripper": opening}
        path = write_observed(tmp_path, f"fingers-{step}.json", observed)
        line = one_line_error(capsys, "reproduce", files["demos"], path, "--step", step)
        assert line.startswith(f"imitrec: {path}: opening.gripper (step {step}): step {step} ")
        assert f"but the scene shows it {state} ({opening:.3g};" in line
    # a scene without openings is not checked for the fingers
    observed = scene_after(full, 1, files["scene"])
    del observed["opening"]
    plan_of(capsys, files["demos"], write_observed(tmp_path, "no-opening.json", observed),
            "--step", "2")  # fmt: skip


def test_the_check_in_python_and_for_many_scenes(files):
    task = Task("robust").fit(load_demonstrations(files["demos"]))
    scene = load_scene(files["scene"])
    assert len(task.reproduce(scene).steps) == 3  # the fingers open: step 1 reaches
    closed = Scene(scene.frame, scene.poses, openings={"gripper": ON_CUP})
    with pytest.raises(
        InputError, match=r"opening.gripper \(step 1\): step 1 reaches.*is it the task.s start\?"
    ):
        task.reproduce(closed)
    plans = task.reproduce_many([scene, closed], errors="return")
    assert len(plans[0].steps) == 3
    assert isinstance(plans[1], InputError) and plans[1].index == 1


@pytest.mark.slow
def test_json_lines_and_worker_processes_give_the_same_plans(capsys, files, tmp_path):
    code, one, _ = run(capsys, "reproduce", files["demos"], files["scenes"])
    assert code == 0 and len(one.splitlines()) == 4
    assert all(len(json.loads(line)["steps"]) == 3 for line in one.splitlines())
    code, two, _ = run(capsys, "reproduce", files["demos"], files["scenes"], "--jobs", "2")
    assert code == 0 and two == one
    out = tmp_path / "plans.jsonl"
    code, _, _ = run(capsys, "reproduce", files["demos"], files["scenes"], "-j", "2", "-o", out)
    assert code == 0 and out.read_text(encoding="utf-8") == one
    code, three, _ = run(
        capsys, "reproduce", files["demos"], files["scenes"], "-j", "2", "--step", "3"
    )
    assert code == 0
    assert [len(json.loads(line)["steps"]) for line in three.splitlines()] == [1] * 4


@pytest.mark.slow
def test_the_installed_command_plans_scenes_from_stdin(files):
    stdin = files["scenes"].read_text(encoding="utf-8")
    done = subprocess.run(
        [*COMMAND, "reproduce", str(files["demos"]), "-", "--method", "paper"],
        input=stdin,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    plans = [json.loads(line) for line in done.stdout.splitlines()]
    assert len(plans) == 4 and all(p["method"] == "paper" for p in plans)
    assert all([s["held"] for s in p["steps"]] == [None, "cup", None] for p in plans)


def test_explain_goes_step_by_step(capsys, files):
    code, out, err = run(capsys, "reproduce", files["demos"], files["scene"], "--explain")
    assert (code, err) == (0, "")
    for text in ("Step 1 of 3", "reaching, then the gripper closes", "Step 2 of 3",
                 "carrying cup, then the gripper opens", "Step 3 of 3", "the last step",
                 "(predicted)", "The plan (robust)"):  # fmt: skip
        assert text in out
    assert out.count("Rating matrix E") == 3


@pytest.mark.slow
def test_show_draws_one_panel_per_step(files, tmp_path, capsys):
    out = tmp_path / "plan.png"
    code, stdout, _ = run(capsys, "show", files["demos"], files["scene"], "-o", out)
    assert code == 0 and stdout.strip() == f"wrote {out}"
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    from PIL import Image

    width, height = Image.open(out).size
    assert width > 2.2 * height  # three panels side by side
    code, _, _ = run(capsys, "show", files["demos"], files["scene"], "-o", out, "--step", "3")
    assert code == 0
    assert [p.name for p in tmp_path.iterdir()] == ["plan.png"]


# ------------------------------------------------ files without openings


@pytest.mark.parametrize("method", ["robust", "paper", "nearest"])
def test_files_without_openings_decide_byte_identically(capsys, method):
    code, out, err = run(capsys, "reproduce", DEMOS, SCENE, "--method", method)
    assert (code, err) == (0, "")
    direct = make_method(method).fit(load_demonstrations(DEMOS)).reproduce(load_scene(SCENE))
    assert out == dumps_line(decision_document(direct)) + "\n"
    assert json.loads(out) == json.loads(json.dumps(decision_document(direct), allow_nan=False))
    assert "steps" not in json.loads(out)
    code, again, _ = run(capsys, "reproduce", DEMOS, SCENE, "--method", method, "--step", "1")
    assert (code, again) == (0, out)


def test_openings_that_never_change_are_one_step(capsys, tmp_path):
    document = json.loads(DEMOS.read_text(encoding="utf-8"))
    for demo in document["demonstrations"]:
        for sample in demo["samples"]:
            sample["opening"] = {"gripper": 0.06}
    path = tmp_path / "held_throughout.json"
    path.write_text(json.dumps(document), encoding="utf-8")
    plan = plan_of(capsys, path, SCENE)
    assert len(plan["steps"]) == 1 and plan["steps"][0]["grip"] is None
    code, single, _ = run(capsys, "reproduce", DEMOS, SCENE)
    decision = json.loads(single)
    step = plan["steps"][0]
    assert {k: v for k, v in step.items() if k not in ("step", "held", "grip")} == decision
    assert step["held"] == "cup"


# ------------------------------------------------------------------ errors


def one_line_error(capsys, *argv) -> str:
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("imitrec: "), err
    return lines[0]


def test_a_demonstration_with_another_sequence_exits_2_naming_it(capsys, files, tmp_path):
    document = json.loads(files["demos"].read_text(encoding="utf-8"))
    for sample in document["demonstrations"][3]["samples"][-8:]:
        sample["opening"] = {"gripper": 0.03}  # closes again at the end
    path = tmp_path / "odd.json"
    path.write_text(json.dumps(document), encoding="utf-8")
    out = tmp_path / "plan.json"
    argv = ("reproduce", path, files["scene"], "-o", out, "--method", "paper")
    line = one_line_error(capsys, *argv)
    assert line.startswith(f"imitrec: {path}: demonstrations[3]: 'demo-04' shows grasp at ")
    assert line.count("release at") == 2 and "'demo-01' shows grasp at" in line
    assert not out.exists()
    # robust learns a step that one recording shows from it (steps_from_one): not in
    # silence, the recording named
    code, _, err = run(capsys, *argv[:-2])
    assert code == 0 and err.count("\n") == 1
    assert "warning: " in err and "steps 3-4 of the task are learnt from 'demo-04' alone" in err


@pytest.mark.parametrize(
    "step, message",
    [("0", "--step: must be at least 1, got 0"), ("4", "--step: the task has 3 steps; got 4")],
)
def test_a_step_that_is_not_one(capsys, files, step, message):
    line = one_line_error(capsys, "reproduce", files["demos"], files["scene"], "--step", step)
    assert line == f"imitrec: {message}"


def test_a_later_step_without_openings(capsys):
    line = one_line_error(capsys, "reproduce", DEMOS, SCENE, "--step", "2")
    assert "--step: the demonstrations have no openings, so a single step; got 2" in line


def test_a_scene_that_a_later_step_cannot_use_names_the_step(capsys, files, tmp_path):
    document = json.loads(files["scene"].read_text(encoding="utf-8"))
    del document["poses"]["cup"]
    path = tmp_path / "no_cup.json"
    path.write_text(json.dumps(document), encoding="utf-8")
    line = one_line_error(capsys, "reproduce", files["demos"], path, "--step", "2")
    assert line.startswith(f"imitrec: {path}: ") and "(step 2)" in line


def test_a_bad_opening_in_a_whole_task_file(capsys, files, tmp_path):
    document = json.loads(files["demos"].read_text(encoding="utf-8"))
    document["demonstrations"][1]["samples"][4]["opening"] = {"gripper": -0.01}
    path = tmp_path / "negative.json"
    path.write_text(json.dumps(document), encoding="utf-8")
    line = one_line_error(capsys, "reproduce", path, files["scene"])
    assert line.startswith(f"imitrec: {path}: demonstrations[1].samples[4].opening.gripper: ")


def test_show_and_reproduce_share_the_step_errors(capsys, files, tmp_path):
    out = tmp_path / "x.png"
    line = one_line_error(capsys, "show", files["demos"], files["scene"], "-o", out, "--step", "9")
    assert line == "imitrec: --step: the task has 3 steps; got 9"
    assert not out.exists()


def test_the_python_api_matches_the_command(capsys, files):
    from imitrec.task import Task

    plan = (
        Task("robust")
        .fit(load_demonstrations(files["demos"]))
        .reproduce(load_scene(files["scene"]))
    )
    assert plan_document(plan) == plan_of(capsys, files["demos"], files["scene"])
    assert isinstance(plan.steps[0].scene, Scene)


def test_fields_give_a_compact_plan_step_by_step(capsys, files):
    full = plan_of(capsys, files["demos"], files["scene"])
    compact = plan_of(capsys, files["demos"], files["scene"], "--fields", "score,goal")
    assert list(compact) == ["score", "goal", "steps"]
    assert compact["goal"] == full["goal"] and compact["score"] == full["score"]
    for step, whole in zip(compact["steps"], full["steps"], strict=True):
        assert list(step) == ["step", "score", "goal", "held", "grip"]
        assert all(step[k] == whole[k] for k in step)
