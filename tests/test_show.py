"""``imitrec show``: a decision drawn from above, through the real command line."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from marks import fast_first

from imitrec.cli import main
from imitrec.drawing import mapped_goals
from imitrec.method.what_to_imitate import WhatToImitate
from imitrec.sim import get_scenario

EXAMPLES = Path(__file__).parents[1] / "examples"
DEMOS = str(EXAMPLES / "place_cup_on_coaster.json")
SCENE = str(EXAMPLES / "scene.json")
PNG = b"\x89PNG\r\n\x1a\n"


def test_show_the_shipped_example(tmp_path, capsys):
    out = tmp_path / "show.png"
    assert main(["show", DEMOS, SCENE, "-o", str(out)]) == 0
    data = out.read_bytes()
    assert data[:8] == PNG and len(data) > 20_000
    assert [p.name for p in tmp_path.iterdir()] == ["show.png"]  # no temporary file left
    assert capsys.readouterr().out.strip() == f"wrote {out}"


@pytest.mark.parametrize("method", fast_first(["nearest", "all-features"]))
def test_show_a_baseline(tmp_path, method):
    out = tmp_path / f"{method}.png"
    assert main(["show", DEMOS, SCENE, "-o", str(out), "--method", method, "--alpha", "1"]) == 0
    assert out.read_bytes()[:8] == PNG


def test_show_one_scene_of_a_json_lines_file(tmp_path):
    demos, scenes, out = tmp_path / "d.json", tmp_path / "s.jsonl", tmp_path / "third.png"
    assert main(["simulate", "set_table", "--demos", "8", "--seed", "2", "-o", str(demos)]) == 0
    assert main(["simulate", "set_table", "--scenes", "3", "--seed", "3", "-o", str(scenes)]) == 0
    argv = ["show", str(demos), str(scenes), "-o", str(out), "--scene-index", "2"]
    assert main([*argv, "--bin-length", "0.03", "--bin-angle", "15"]) == 0
    assert out.read_bytes()[:8] == PNG


@pytest.mark.parametrize(
    "argv, message",
    [
        (["show", "missing.json", SCENE], "missing.json: no such file"),
        (["show", DEMOS, "missing-scene.json"], "missing-scene.json: no such file"),
        (["show", DEMOS, SCENE, "--scene-index", "1"], "no scene at --scene-index 1"),
        (["show", DEMOS, SCENE, "--method", "magic"], "unknown method 'magic'"),
    ],
)
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys, argv, message):
    out = tmp_path / "picture.png"
    assert main([*argv, "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and message in err
    assert list(tmp_path.iterdir()) == []


def test_a_missing_output_directory_exits_2(tmp_path, capsys):
    assert main(["show", DEMOS, SCENE, "-o", str(tmp_path / "no" / "p.png")]) == 2
    assert "cannot write" in capsys.readouterr().err


def test_mapped_goals_follow_the_chosen_frame():
    """Each demonstration's cup end, carried into a new scene by the coaster's frame,
    lands on the new coaster (the teacher's imprecision and marker noise apart)."""
    scenario = get_scenario("place_on_coaster")
    pool = scenario.demonstration_pool(np.random.default_rng(0))
    model = WhatToImitate().fit(pool)
    for t in range(3):
        case = scenario.test_case(np.random.default_rng([4, t]))
        decision = model.reproduce(case.scene)
        names, goals, what = mapped_goals(model, case.scene, decision)
        assert names == [d.name for d in pool.demonstrations]
        assert "coaster" in what and goals.shape == (len(names), 7)
        coaster = case.truth.poses["coaster"]
        assert np.hypot(*(goals[:, :2] - coaster[:2]).T).max() < 0.03
        # the nearest demonstration's mapped goal is the decision's own
        k = names.index(decision.demonstration)
        assert decision.template.endswith("relative_to_X")
        assert goals[k] == pytest.approx(decision.goal["cup"], abs=1e-9)


def test_the_picture_marks_the_demonstrations_combined_into_the_goal():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from imitrec.drawing import _draw
    from imitrec.files import load_demonstrations, load_scene
    from imitrec.methods import make_method

    demos, scene = load_demonstrations(DEMOS), load_scene(SCENE)
    for method, combined in (("robust", "also combined into the goal (5)"), ("paper", None)):
        model = make_method(method).fit(demos)
        decision = model.reproduce(scene)
        names, goals, what = mapped_goals(model, scene, decision)
        figure, axis = plt.subplots()
        _draw(axis, model, scene, decision, goals, names, what, labels=False)
        labels = axis.get_legend_handles_labels()[1]
        plt.close(figure)
        assert f"demonstration reproduced ({decision.demonstration})" in labels
        assert (combined in labels) if combined else not any("combined" in x for x in labels)


@pytest.mark.parametrize(
    "suffix, magic",
    [
        pytest.param(".pdf", b"%PDF", marks=pytest.mark.slow),
        pytest.param(".svg", b"<?xml", marks=pytest.mark.slow),
        (".PNG", PNG),
    ],
)
def test_the_format_follows_the_suffix(tmp_path, suffix, magic):
    out = tmp_path / f"picture{suffix}"
    assert main(["show", DEMOS, SCENE, "-o", str(out)]) == 0
    assert out.read_bytes()[: len(magic)] == magic
    assert [p.name for p in tmp_path.iterdir()] == [out.name]


def test_an_unknown_picture_format_exits_2_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "picture.jpg"
    assert main(["show", DEMOS, SCENE, "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "picture.jpg" in err[0] and "unknown picture format" in err[0]
    assert list(tmp_path.iterdir()) == []


def _decision(method="robust"):
    from imitrec.files import load_demonstrations, load_scene
    from imitrec.methods import make_method

    demos, scene = load_demonstrations(DEMOS), load_scene(SCENE)
    model = make_method(method).fit(demos)
    decision = model.reproduce(scene)
    return model, scene, decision, mapped_goals(model, scene, decision)


def test_the_side_view_draws_heights_and_the_top_view_the_heading():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from imitrec.drawing import _draw

    model, scene, decision, (names, goals, what) = _decision()
    figure, (top, side) = plt.subplots(1, 2)
    top_points = _draw(top, model, scene, decision, goals, names, what, labels=True, zoom=True)
    side_points = _draw(side, model, scene, decision, goals, names, what, True, view="side")
    gripper, cup = decision.goal["gripper"], decision.goal["cup"]
    # top: (y, x); side: (x, z) -- the gripper's goal 7 cm above the cup's shows only there
    assert np.isclose(top_points, gripper[[1, 0]]).all(axis=1).any()
    assert np.isclose(side_points, gripper[[0, 2]]).all(axis=1).any()
    # the cup's silhouette at its goal: its bottom 5 cm below its centre
    bottom = np.isclose(side_points[:, 1], cup[2] - 0.05) & (abs(side_points[:, 0] - cup[0]) < 0.05)
    assert bottom.sum() >= 2
    top_labels, side_labels = (
        top.get_legend_handles_labels()[1],
        side.get_legend_handles_labels()[1],
    )
    heading = "gripper heading (its x axis) now and at the goal"
    assert heading in top_labels and heading not in side_labels
    for labels in (top_labels, side_labels):
        assert "chosen goal (gripper)" in labels and "chosen goal (cup)" in labels
    # the goal star is drawn above every marker and every label
    star = next(line for line in top.get_lines() if line.get_label() == "chosen goal (gripper)")
    others = [a for a in [*top.get_lines(), *top.texts, *top.patches] if a is not star]
    assert all(star.get_zorder() > a.get_zorder() for a in others)
    plt.close(figure)


def test_the_zoom_keeps_objects_as_outlines():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from imitrec.drawing import _draw

    model, scene, decision, (names, goals, what) = _decision("paper")
    figure, (whole, zoom) = plt.subplots(1, 2)
    _draw(whole, model, scene, decision, goals, names, what, labels=False)
    _draw(zoom, model, scene, decision, goals, names, what, labels=True, zoom=True)
    assert max(p.get_facecolor()[3] for p in zoom.patches) <= 0.1
    assert min(p.get_facecolor()[3] for p in whole.patches) >= 0.3
    plt.close(figure)


def test_a_size_property_sets_the_shape_drawn():
    from imitrec.drawing import shape_of
    from imitrec.physics import SHAPES

    assert shape_of({"category": "box"}) == SHAPES["box"]
    assert shape_of({}) is None
    box = shape_of({"category": "box", "size": [0.3, 0.2, 0.1]})
    assert (box.length, box.width, box.height, box.radius) == (0.3, 0.2, 0.1, None)
    cube = shape_of({"category": "block", "size": 0.05})
    assert (cube.length, cube.width, cube.height) == (0.05, 0.05, 0.05)
    cup = shape_of({"category": "cup", "size": 0.09})
    assert (cup.radius, cup.height) == (0.045, SHAPES["cup"].height)
    tall = shape_of({"category": "cup", "size": [0.07, 0.07, 0.15]})
    assert (tall.radius, tall.height) == (0.035, 0.15)
    unknown = shape_of({"size": 0.1})
    assert unknown.length == 0.1


@pytest.mark.parametrize("size", ["big", -0.1, [0.1, 0.2], [0.1, 0.0, 0.1], True, None])
def test_a_bad_size_exits_2_with_one_line(tmp_path, capsys, size):
    import json

    scene = json.loads(Path(SCENE).read_text())
    entities = scene.setdefault("entities", {})
    entities["coaster"] = {"kind": "object", "properties": {"category": "coaster", "size": size}}
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(scene))
    out = tmp_path / "p.png"
    code = main(["show", DEMOS, str(path), "-o", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert "size" in err[0] and not out.exists()
