"""``imitrec reproduce`` through the real command line, on real files."""

from __future__ import annotations

import copy
import gc
import io
import json
import os
import re
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pytest

from imitrec.cli import main
from imitrec.encoding import decision_document
from imitrec.poses import compose, pose_from_xyz_yaw, relative_pose

EXAMPLES = Path(__file__).parents[1] / "examples"
DEMOS = EXAMPLES / "place_cup_on_coaster.json"
SCENE = EXAMPLES / "scene.json"
#: The installed console script, beside the interpreter running the tests.
SCRIPT = Path(sys.executable).parent / "imitrec"
COMMAND = [str(SCRIPT)] if SCRIPT.exists() else [
    sys.executable, "-c", "import sys; from imitrec.cli import main; sys.exit(main())"
]  # fmt: skip


def run(capsys, *argv):
    """Run the command in-process; its exit status, stdout and stderr."""
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def demos_document() -> dict:
    return json.loads(DEMOS.read_text(encoding="utf-8"))


def scene_document() -> dict:
    return json.loads(SCENE.read_text(encoding="utf-8"))


def write_json(path: Path, document, nan_literals: bool = False) -> Path:
    path.write_text(json.dumps(document, allow_nan=nan_literals), encoding="utf-8")
    return path


def array(pose: dict) -> np.ndarray:
    return np.array([*pose["position"], *pose["orientation"]])


def document_of(pose: np.ndarray) -> dict:
    return {"position": list(map(float, pose[:3])), "orientation": list(map(float, pose[3:]))}


def cup_on_coaster_in_demonstrations() -> np.ndarray:
    """The cup's position in the coaster's frame at the demonstrations' ends, on average."""
    ends = [d["samples"][-1]["poses"] for d in demos_document()["demonstrations"]]
    rel = [relative_pose(array(e["cup"]), array(e["coaster"]))[:3] for e in ends]
    return np.mean(rel, axis=0)


def check_on_coaster(decision: dict, scene: dict) -> None:
    coaster = array(scene["poses"]["coaster"])
    expected = compose(coaster, pose_from_xyz_yaw(cup_on_coaster_in_demonstrations()))
    cup = array(decision["goal"]["cup"])
    assert np.linalg.norm(cup[:3] - expected[:3]) < 0.01
    assert np.linalg.norm(cup[:2] - coaster[:2]) < 0.01  # right above the coaster
    assert 0.03 < cup[2] - coaster[2] < 0.08


def moved_scene_document(dx: float, dy: float) -> dict:
    scene = scene_document()
    coaster = array(scene["poses"]["coaster"])
    coaster[:2] += [dx, dy]
    scene["poses"]["coaster"] = document_of(coaster)
    return scene


# ---------------------------------------------------------------- round trips


def test_the_example_round_trip(capsys, tmp_path):
    out = tmp_path / "out.jsonl"
    code, stdout, stderr = run(capsys, "reproduce", DEMOS, SCENE, "-o", out)
    assert (code, stdout, stderr) == (0, "", "")
    lines = out.read_text(encoding="utf-8").splitlines()
    assert len(lines) == 1
    decision = json.loads(lines[0])
    assert decision["format"] == "imitrec/decision@1"
    assert decision["template"] == "gripper_and_held_relative_to_X"
    assert decision["binding"]["X"] == "coaster" and decision["binding"]["held"] == "cup"
    assert decision["demonstration"] in {d["name"] for d in demos_document()["demonstrations"]}
    check_on_coaster(decision, scene_document())
    # the trajectory starts at the scene's gripper and ends at the goal
    trajectory = decision["trajectory"]
    np.testing.assert_allclose(
        trajectory[0]["poses"]["gripper"]["position"],
        scene_document()["poses"]["gripper"]["position"],
        atol=1e-9,
    )
    np.testing.assert_allclose(
        trajectory[-1]["poses"]["gripper"]["position"],
        decision["goal"]["gripper"]["position"],
        atol=1e-9,
    )
    candidates = decision["candidates"]
    scores = [c["score"] for c in candidates]
    assert scores == sorted(scores) and decision["score"] == scores[0]
    assert candidates[0]["template"] == decision["template"]
    for c in candidates:
        assert c["dimensions"] == len(c["features"]) > 0
        for feature in c["features"]:
            assert isinstance(feature["name"], str) and feature["name"]
            assert np.isfinite(feature["entropy"]) and feature["entropy"] >= 0
    names = [f["name"] for f in candidates[0]["features"]]
    assert "rel_x(gripper|coaster)" in names and "rel_yaw(cup|coaster)" in names
    assert [p.name for p in tmp_path.iterdir()] == ["out.jsonl"]  # no temporary left over


def test_stdout_by_default(capsys):
    code, stdout, stderr = run(capsys, "reproduce", DEMOS, SCENE)
    assert (code, stderr) == (0, "")
    decision = json.loads(stdout)
    assert decision["template"] == "gripper_and_held_relative_to_X"


def test_json_lines_give_one_decision_per_line_in_order(capsys, tmp_path):
    moves = [(0.0, 0.0), (-0.25, 0.2), (-0.1, 0.45)]
    scenes = [moved_scene_document(dx, dy) for dx, dy in moves]
    path = tmp_path / "scenes.jsonl"
    path.write_text("\n".join(json.dumps(s) for s in scenes) + "\n", encoding="utf-8")
    out = tmp_path / "decisions.jsonl"
    code, _, stderr = run(capsys, "reproduce", DEMOS, path, "-o", out)
    assert (code, stderr) == (0, "")
    decisions = [json.loads(line) for line in out.read_text(encoding="utf-8").splitlines()]
    assert len(decisions) == 3
    for decision, scene in zip(decisions, scenes, strict=True):
        check_on_coaster(decision, scene)  # each on its own coaster: the order is kept


def test_explain_prints_the_rating_matrix_and_the_choice(capsys):
    code, stdout, stderr = run(capsys, "reproduce", DEMOS, SCENE, "--explain")
    assert (code, stderr) == (0, "")
    assert "Rating matrix" in stdout
    assert "Decision" in stdout and "gripper_and_held_relative_to_X" in stdout
    assert "coaster" in stdout
    # robust (the default) says which demonstrations its goal combines
    assert "The goal combines 6 demonstrations (demo-03, " in stdout
    code, stdout, _ = run(capsys, "reproduce", DEMOS, SCENE, "--explain", "--method", "paper")
    assert code == 0 and "combines" not in stdout and "The goal is the end of demo-" in stdout


def test_explain_with_an_output_file_still_writes_decisions(capsys, tmp_path):
    out = tmp_path / "out.jsonl"
    code, stdout, _ = run(capsys, "reproduce", DEMOS, SCENE, "--explain", "-o", out)
    assert code == 0 and "Rating matrix" in stdout
    assert json.loads(out.read_text(encoding="utf-8"))["format"] == "imitrec/decision@1"


def test_shared_options_reach_the_method(capsys):
    _, stdout, _ = run(capsys, "reproduce", DEMOS, SCENE, "--alpha", "0")
    for c in json.loads(stdout)["candidates"]:
        assert c["score"] == pytest.approx(-2 * c["log_likelihood"])
    _, stdout, _ = run(capsys, "reproduce", DEMOS, SCENE, "--alpha", "1.5")
    n = len(demos_document()["demonstrations"])
    for c in json.loads(stdout)["candidates"]:
        assert c["score"] == pytest.approx(
            -2 * c["log_likelihood"] - 1.5 * c["dimensions"] * np.log(n)
        )


def test_a_user_experts_file_through_the_command(capsys, tmp_path, monkeypatch):
    site = tmp_path / "site"  # an installed module: on the path, not beside the experts file
    site.mkdir()
    (site / "cli_rules_for_test.py").write_text(
        "def always(candidate, context):\n    return True\n", encoding="utf-8"
    )
    monkeypatch.syspath_prepend(str(site))
    experts = tmp_path / "experts.yaml"
    experts.write_text(
        textwrap.dedent(
            """
            replace_defaults: true
            templates:
              - name: held_over_X
                features: ["rel_{x,y,z}(held|X)"]
                frames: [X]
            experts:
              - name: mine
                rules: [{templates: [held_over_X], when: ["cli_rules_for_test:always"]}]
            """
        ),
        encoding="utf-8",
    )
    code, stdout, stderr = run(capsys, "reproduce", DEMOS, SCENE, "--experts", experts)
    assert (code, stderr) == (0, "")
    decision = json.loads(stdout)
    assert decision["template"] == "held_over_X"
    assert [c["template"] for c in decision["candidates"]] == ["held_over_X"]
    check_on_coaster(decision, scene_document())


def test_help(capsys):
    code, stdout, _ = run(capsys, "reproduce", "--help")
    assert code == 0 and "DEMOS" in stdout and "--experts" in stdout


# ------------------------------------------------------------------ bad input


def demos_with(mutate, nan_literals=False):
    def make(tmp_path):
        doc = demos_document()
        mutate(doc)
        return write_json(tmp_path / "demos.json", doc, nan_literals), SCENE

    return make


def scene_with(mutate, nan_literals=False):
    def make(tmp_path):
        doc = scene_document()
        mutate(doc)
        return DEMOS, write_json(tmp_path / "scene.json", doc, nan_literals)

    return make


def cup_of_sample(doc):
    return doc["demonstrations"][0]["samples"][1]["poses"]["cup"]


def broken_file(name, text, which):
    def make(tmp_path):
        path = tmp_path / name
        path.write_text(text, encoding="utf-8")
        return (path, SCENE) if which == "demos" else (DEMOS, path)

    return make


def jsonl_with_bad_third_line(third):
    def make(tmp_path):
        good = json.dumps(scene_document())
        path = tmp_path / "scenes.jsonl"
        path.write_text(f"{good}\n{good}\n{third}\n", encoding="utf-8")
        return DEMOS, path

    return make


def missing(which):
    def make(tmp_path):
        path = tmp_path / "absent.json"
        return (path, SCENE) if which == "demos" else (DEMOS, path)

    return make


def set_pose(doc, value):
    doc["poses"]["plate"] = value


STRAY = {"position": [0.5, 0.0, 0.0], "orientation": [0.0, 0.0, 0.0, 1.0]}
SCENE_WITH_PLATE = {"format": "imitrec/scene@1", "frame": "torso", "poses": {"plate": STRAY}}

BAD_INPUTS = {
    "missing demonstrations": (missing("demos"), "demos", r"absent\.json: no such file"),
    "missing scene": (missing("scene"), "scene", r"absent\.json: no such file"),
    "broken JSON": (
        broken_file("demos.json", '{"format": "imitrec/demonstrations@1",\n  "frame": ]', "demos"),
        "demos",
        r"demos\.json: line 2 column 12: broken JSON",
    ),
    "wrong type": (
        demos_with(lambda d: d["demonstrations"][0]["samples"][0].__setitem__("time", "zero")),
        "demos",
        r"demos\.json: demonstrations\[0\]\.samples\[0\]\.time: Input should be a valid number",
    ),
    "wrong type of a list": (
        demos_with(lambda d: d.__setitem__("demonstrations", {"demo-01": []})),
        "demos",
        r"demos\.json: demonstrations: Input should be a valid list",
    ),
    "NaN literal": (
        demos_with(lambda d: cup_of_sample(d)["position"].__setitem__(0, float("nan")), True),
        "demos",
        r"demos\.json: demonstrations\[0\]\.samples\[1\]\.poses\.cup\.position\[0\]: "
        r"Input should be a finite number",
    ),
    "zero quaternion": (
        demos_with(lambda d: cup_of_sample(d).__setitem__("orientation", [0, 0, 0, 0])),
        "demos",
        r"demos\.json: demonstrations\[0\]\.samples\[1\]\.poses\.cup\.orientation: zero quaternion",
    ),
    "unknown entity in a sample": (
        demos_with(
            lambda d: d["demonstrations"][2]["samples"][1]["poses"].__setitem__("plate", STRAY)
        ),
        "demos",
        r"demos\.json: demonstrations\[2\]\.samples\[1\]\.poses\.plate: unknown entity 'plate'",
    ),
    "too few demonstrations": (
        demos_with(lambda d: d.__setitem__("demonstrations", d["demonstrations"][:1])),
        "demos",
        r"demos\.json: demonstrations: too few demonstrations \((1; )?need 2\)",
    ),
    "demonstrations file is a scene": (
        lambda tmp_path: (write_json(tmp_path / "demos.json", scene_document()), SCENE),
        "demos",
        r"demos\.json: format: not an imitrec file of this kind",
    ),
    "broken YAML": (
        broken_file("demos.yaml", "format: imitrec/demonstrations@1\nframe: [torso\n", "demos"),
        "demos",
        r"demos\.yaml: line \d+ column \d+: broken YAML",
    ),
    "NaN literal in the scene": (
        scene_with(lambda s: s["poses"]["coaster"]["position"].__setitem__(2, float("nan")), True),
        "scene",
        r"scene\.json: poses\.coaster\.position\[2\]: Input should be a finite number",
    ),
    "zero quaternion in the scene": (
        scene_with(lambda s: s["poses"]["cup"].__setitem__("orientation", [0.0, 0.0, 0.0, 0.0])),
        "scene",
        r"scene\.json: poses\.cup\.orientation: zero quaternion",
    ),
    "unknown entity in the scene": (
        scene_with(lambda s: set_pose(s, STRAY)),
        "scene",
        r"scene\.json: poses\.plate: unknown entity 'plate'",
    ),
    "scene in another frame": (
        scene_with(lambda s: s.__setitem__("frame", "base_link")),
        "scene",
        r"scene\.json: frame: frame 'base_link' differs from the demonstrations' 'torso'",
    ),
    "scene no candidate can explain": (
        scene_with(lambda s: [s["poses"].pop("coaster"), s["poses"].pop("cup")]),
        "scene",
        r"scene\.json: poses: no candidate can explain this scene \(missing: coaster, cup\)",
    ),
    "broken third line of JSON Lines": (
        jsonl_with_bad_third_line('{"format": "imitrec/scene@1", "frame": '),
        "scene",
        r"scenes\.jsonl: line 3 column \d+: broken JSON",
    ),
    "unknown entity on the third line": (
        jsonl_with_bad_third_line(json.dumps(SCENE_WITH_PLATE)),
        "scene",
        r"scenes\.jsonl: line 3: poses\.plate: unknown entity 'plate'",
    ),
    "other frame on the third line": (
        jsonl_with_bad_third_line(json.dumps({**scene_document(), "frame": "map"})),
        "scene",
        r"scenes\.jsonl: line 3: frame: frame 'map' differs",
    ),
    "no candidate on the third line": (
        jsonl_with_bad_third_line(json.dumps({**SCENE_WITH_PLATE, "poses": {}})),
        "scene",
        r"scenes\.jsonl: line 3: poses: no candidate can explain this scene",
    ),
}


def _bad_input_cases() -> list:
    """Every bad input, decided to an output file and to standard output.  ``make test``
    keeps standard output only where decisions are written before the bad line (the
    JSON Lines cases); elsewhere the output-file case checks the same line and more."""
    cases = []
    for case in BAD_INPUTS:
        for with_output in (False, True):
            slow = not with_output and "line" not in case.split()
            marks = pytest.mark.slow if slow else ()
            name = f"{case}-{'output-file' if with_output else 'stdout'}"
            cases.append(pytest.param(case, with_output, marks=marks, id=name))
    return cases


@pytest.mark.parametrize(("case", "with_output"), _bad_input_cases())
def test_bad_input_exits_2_with_one_line_naming_the_file_and_place(
    capsys, tmp_path, case, with_output
):
    make, culprit, message = BAD_INPUTS[case]
    demos, scene = make(tmp_path)
    outdir = tmp_path / "out"
    outdir.mkdir()
    argv = ["reproduce", demos, scene] + (["-o", outdir / "decisions.jsonl"] if with_output else [])
    code, _, stderr = run(capsys, *argv)
    assert code == 2
    lines = stderr.splitlines()
    assert len(lines) == 1, stderr
    assert "Traceback" not in stderr
    assert str(demos if culprit == "demos" else scene) in lines[0]
    assert lines[0].startswith("imitrec: ")
    assert re.search(message, lines[0]), lines[0]
    assert list(outdir.iterdir()) == []  # no output file, not even a partial one


@pytest.mark.parametrize(
    ("option", "value", "message"),
    [
        ("--alpha", "nan", r"--alpha: must be a finite number"),
        ("--alpha", "-1", r"--alpha: must be at least 0 and at most 1000, got -1"),
        ("--bin-length", "0", r"--bin-length: must be at least 1e-06"),
        ("--bin-angle", "400", r"--bin-angle: must be .*at most 360 degrees"),
        ("--method", "magic", r"--method: unknown method 'magic'"),
    ],
)
def test_bad_options(capsys, option, value, message):
    code, _, stderr = run(capsys, "reproduce", DEMOS, SCENE, option, value)
    assert code == 2
    assert len(stderr.splitlines()) == 1
    assert re.search(message, stderr)


def test_a_broken_experts_file(capsys, tmp_path):
    experts = tmp_path / "experts.yaml"
    experts.write_text("experts:\n  - name: [oops\n", encoding="utf-8")
    out = tmp_path / "out.jsonl"
    code, _, stderr = run(capsys, "reproduce", DEMOS, SCENE, "--experts", experts, "-o", out)
    assert code == 2
    assert len(stderr.splitlines()) == 1
    assert f"{experts}: line" in stderr and "broken YAML" in stderr
    assert not out.exists()


def test_a_bad_expert_in_a_file_is_named(capsys, tmp_path):
    experts = tmp_path / "experts.yaml"
    experts.write_text("experts: [{name: e, rules: [{templates: [nope]}]}]\n", encoding="utf-8")
    code, _, stderr = run(capsys, "reproduce", DEMOS, SCENE, "--experts", experts)
    assert code == 2
    assert stderr == f"imitrec: {experts}: experts[0].rules[0].templates: unknown template 'nope'\n"


# ---------------------------------------------------------------- subprocess


def test_the_installed_command_reads_scenes_from_stdin(tmp_path):
    scenes = [moved_scene_document(0.0, 0.0), moved_scene_document(-0.2, 0.3)]
    stdin = "".join(json.dumps(s) + "\n" for s in scenes)
    done = subprocess.run(
        [*COMMAND, "reproduce", str(DEMOS), "-"],
        input=stdin,
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
        env={**os.environ, "PYTHONWARNINGS": "ignore"},
    )
    assert done.returncode == 0, done.stderr
    decisions = [json.loads(line) for line in done.stdout.splitlines()]
    assert len(decisions) == 2
    for decision, scene in zip(decisions, scenes, strict=True):
        check_on_coaster(decision, scene)
    assert list(tmp_path.iterdir()) == []


def test_the_installed_command_fails_cleanly(tmp_path):
    doc = copy.deepcopy(scene_document())
    doc["poses"]["cup"]["orientation"] = [0, 0, 0, 0]
    scene = write_json(tmp_path / "scene.json", doc)
    out = tmp_path / "out.jsonl"
    done = subprocess.run(
        [*COMMAND, "reproduce", str(DEMOS), str(scene), "-o", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 2
    assert done.stderr == f"imitrec: {scene}: poses.cup.orientation: zero quaternion\n"
    assert done.stdout == ""
    assert not out.exists()


@pytest.mark.parametrize("target", ["missing/out.jsonl", "."], ids=["no-directory", "a-directory"])
def test_an_output_that_cannot_be_written(capsys, tmp_path, target):
    out = tmp_path / target
    code, stdout, stderr = run(capsys, "reproduce", DEMOS, SCENE, "-o", out)
    assert code == 2 and stdout == ""
    assert len(stderr.splitlines()) == 1 and "Traceback" not in stderr
    assert re.search(r"(cannot write|is a directory)", stderr)
    assert [p.name for p in tmp_path.iterdir()] == []


def test_without_the_coaster_only_the_robot_frame_explains_the_scene(capsys, tmp_path):
    scene = scene_document()
    del scene["poses"]["coaster"]
    path = write_json(tmp_path / "scene.json", scene)
    code, stdout, stderr = run(capsys, "reproduce", DEMOS, path)
    assert code == 0
    decision = json.loads(stdout)
    assert decision["template"] == "gripper_and_held_relative_to_robot"
    # decided, with one line saying it is the fallback (imitrec.consistency)
    assert stderr.count("\n") == 1 and "'coaster' is not in the scene" in stderr
    assert "decided by the fallback gripper_and_held_relative_to_robot" in stderr
    assert all("coaster" not in c["binding"].values() for c in decision["candidates"])
    # with experts that only know relations to objects, nothing explains it
    experts = tmp_path / "experts.yaml"
    experts.write_text(
        textwrap.dedent(
            """
            replace_defaults: true
            templates:
              - name: gripper_and_held_relative_to_X
                features: ["rel_{x,y,z,yaw}(gripper|X)", "rel_{x,y,z,yaw}(held|X)"]
                frames: [X]
            experts:
              - name: objects-only
                rules: [{templates: "*", when: [held_object, features_change]}]
            """
        ),
        encoding="utf-8",
    )
    out = tmp_path / "out.jsonl"
    code, _, stderr = run(capsys, "reproduce", DEMOS, path, "--experts", experts, "-o", out)
    assert code == 2
    assert stderr == (
        f"imitrec: {path}: poses: no candidate can explain this scene (missing: coaster)\n"
    )
    assert not out.exists()


@pytest.mark.slow
def test_worker_processes_give_the_same_decisions_in_order(capsys, tmp_path, monkeypatch):
    import imitrec.commands.reproduce as command

    monkeypatch.setattr(command, "CHUNK", 4)  # several chunks from a short file
    scenes = [moved_scene_document(0.02 * (k % 5) - 0.05, 0.03 * (k % 7) - 0.1) for k in range(17)]
    path = tmp_path / "scenes.jsonl"
    path.write_text("\n".join(json.dumps(s) for s in scenes) + "\n", encoding="utf-8")
    code, one, _ = run(capsys, "reproduce", DEMOS, path, "--jobs", "1")
    assert code == 0
    code, two, _ = run(capsys, "reproduce", DEMOS, path, "--jobs", "2")
    assert code == 0 and two == one and len(two.splitlines()) == 17
    code, _, _ = run(capsys, "reproduce", DEMOS, path, "--jobs", "2", "-o", tmp_path / "out.jsonl")
    assert code == 0 and (tmp_path / "out.jsonl").read_text(encoding="utf-8") == one


def test_worker_processes_stop_at_the_first_bad_line(capsys, tmp_path, monkeypatch):
    import imitrec.commands.reproduce as command

    monkeypatch.setattr(command, "CHUNK", 3)
    lines = [json.dumps(moved_scene_document(0.01 * k, 0.0)) for k in range(10)]
    lines[6] = json.dumps({**scene_document(), "frame": "map"})
    path = tmp_path / "scenes.jsonl"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        results = [run(capsys, "reproduce", DEMOS, path, "--jobs", str(j)) for j in (1, 2)]
        out = tmp_path / "out.jsonl"
        assert run(capsys, "reproduce", DEMOS, path, "--jobs", "2", "-o", out)[0] == 2
        gc.collect()  # an abandoned joblib generator would be aborted (and warn) only now
    assert results[0] == results[1]  # the same six decisions, then the same one line
    code, stdout, stderr = results[1]
    assert code == 2 and len(stdout.splitlines()) == 6
    assert re.search(r"scenes\.jsonl: line 7: frame: frame 'map' differs", stderr)
    assert not out.exists()
    # the chunks after the bad line were cancelled at once, without a word (joblib warns
    # when a generator of results is dropped unfinished, and aborts it in whatever thread
    # the garbage collector runs: under load, while the next command uses the workers)
    assert [str(w.message) for w in caught] == []


def test_a_coaster_given_without_orientation_is_a_point_with_the_robots_axes(capsys, tmp_path):
    demos, scene = demos_document(), scene_document()
    for demo in demos["demonstrations"]:
        for sample in demo["samples"]:
            sample["poses"]["coaster"].pop("orientation", None)
        for pose in demo.get("static", {}).values():
            pose.pop("orientation", None)
    scene["poses"]["coaster"].pop("orientation")
    out = tmp_path / "out.json"
    code, stdout, stderr = run(
        capsys, "reproduce", write_json(tmp_path / "d.json", demos),
        write_json(tmp_path / "s.json", scene), "-o", out,
    )  # fmt: skip
    assert (code, stderr) == (0, "")
    decision = json.loads(out.read_text(encoding="utf-8"))
    assert decision["binding"].get("X") == "coaster"
    check_on_coaster(decision, scene_document())
    names = {f["name"] for c in decision["candidates"] for f in c["features"]}
    assert not any(n.startswith(("rel_yaw(coaster", "pos_yaw(coaster")) for n in names)


def test_a_scene_without_an_orientation_that_matters_is_refused(capsys, tmp_path):
    scene = scene_document()
    scene["poses"]["cup"].pop("orientation")
    code, stdout, stderr = run(
        capsys, "reproduce", DEMOS, write_json(tmp_path / "s.json", scene), "--method", "paper"
    )
    assert code == 2 and stdout == ""
    assert stderr.count("\n") == 1 and "s.json: poses.cup: no orientation" in stderr


# ------------------------------------------------ JSON Lines in chunks, compact decisions


def test_a_scene_the_method_refuses_ends_the_output_where_line_by_line_ends_it(
    capsys, tmp_path, monkeypatch
):
    import imitrec.commands.reproduce as command

    lines = [json.dumps(moved_scene_document(0.01 * k, 0.0)) for k in range(10)]
    teapot = scene_document()
    teapot["poses"]["teapot"] = teapot["poses"]["coaster"]
    lines[4] = json.dumps(teapot)  # readable, but the method refuses it
    path = tmp_path / "scenes.jsonl"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    monkeypatch.setattr("sys.stdin", io.StringIO(path.read_text()))
    by_line = run(capsys, "reproduce", DEMOS, "-")
    for chunk in (3, 250):
        monkeypatch.setattr(command, "CHUNK", chunk)
        code, stdout, stderr = run(capsys, "reproduce", DEMOS, path)
        assert (code, stdout) == by_line[:2]
        assert stderr == by_line[2].replace("<stdin>", str(path))
    assert code == 2 and len(stdout.splitlines()) == 4
    assert stderr == (f"imitrec: {path}: line 5: poses.teapot: unknown entity 'teapot'\n")


def test_a_batch_that_fails_otherwise_is_decided_again_scene_by_scene(
    capsys, tmp_path, monkeypatch
):
    import imitrec.commands.reproduce as command

    def broken(self, scenes, **options):
        raise RuntimeError("a batch that cannot be decided at once")

    monkeypatch.setattr(command, "CHUNK", 4)
    scenes = [moved_scene_document(0.01 * k, 0.0) for k in range(9)]
    path = tmp_path / "scenes.jsonl"
    path.write_text("\n".join(json.dumps(s) for s in scenes) + "\n", encoding="utf-8")
    expected = run(capsys, "reproduce", DEMOS, path)
    from imitrec.method.what_to_imitate import WhatToImitate

    monkeypatch.setattr(WhatToImitate, "reproduce_many", broken)
    assert run(capsys, "reproduce", DEMOS, path) == expected
    assert expected[0] == 0 and len(expected[1].splitlines()) == 9


def test_json_lines_read_back_as_the_decisions_documents(capsys, tmp_path):
    scenes = [moved_scene_document(0.02 * k, -0.01 * k) for k in range(3)]
    path = tmp_path / "scenes.jsonl"
    path.write_text("\n".join(json.dumps(s) for s in scenes) + "\n", encoding="utf-8")
    code, out, _ = run(capsys, "reproduce", DEMOS, path, "--method", "paper")
    assert code == 0
    from imitrec.files import load_demonstrations, scene_from_dict
    from imitrec.methods import make_method

    estimator = make_method("paper").fit(load_demonstrations(DEMOS))
    for line, scene in zip(out.splitlines(), scenes, strict=True):
        decision = estimator.reproduce(scene_from_dict(scene))
        document = decision_document(decision)
        assert json.loads(line) == json.loads(json.dumps(document, allow_nan=False))


def test_fields_give_a_compact_decision(capsys, tmp_path):
    code, out, err = run(
        capsys, "reproduce", DEMOS, SCENE, "--fields", "goal,template,binding,score"
    )
    assert (code, err) == (0, "")
    compact = json.loads(out)
    full = json.loads(run(capsys, "reproduce", DEMOS, SCENE)[1])
    assert list(compact) == ["template", "binding", "score", "goal"]
    assert compact == {k: full[k] for k in compact}
    assert len(out) < len(json.dumps(full)) / 20
    path = tmp_path / "scenes.jsonl"
    path.write_text(json.dumps(scene_document()) + "\n", encoding="utf-8")
    code, two, _ = run(
        capsys, "reproduce", DEMOS, path, "--fields", "goal,template,binding,score", "--jobs", "2"
    )
    assert (code, two) == (0, out)


@pytest.mark.parametrize(
    "value, message",
    [
        ("goal,pose", r"--fields: unknown field 'pose' \(fields: format, method, template,"),
        (",", "--fields: no field named"),
    ],
)
def test_an_unknown_field_exits_2_with_one_line(capsys, value, message):
    code, out, err = run(capsys, "reproduce", DEMOS, SCENE, "--fields", value)
    assert code == 2 and out == "" and len(err.splitlines()) == 1
    assert re.match("imitrec: " + message, err), err


def test_fields_and_explain_do_not_go_together(capsys):
    code, _, err = run(capsys, "reproduce", DEMOS, SCENE, "--fields", "goal", "--explain")
    assert code == 2 and err.startswith("imitrec: --fields: ") and len(err.splitlines()) == 1
