"""``imitrec show``: a decision drawn from above, through the real command line."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from imitrec.cli import main
from imitrec.commands.show import mapped_goals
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


@pytest.mark.parametrize("method", ["nearest", "all-features"])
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

    from imitrec.commands.show import _draw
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
