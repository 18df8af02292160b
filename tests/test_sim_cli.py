"""``imitrec simulate`` through the real command line, on real files."""

import numpy as np
import pytest

from imitrec.cli import main
from imitrec.files import iter_scenes, load_demonstrations
from imitrec.sim import SCENARIOS, get_scenario


def test_demonstrations_file_round_trip(tmp_path):
    out = tmp_path / "demos.json"
    assert main(["simulate", "set_table", "--demos", "7", "--seed", "3", "-o", str(out)]) == 0
    demos = load_demonstrations(out)
    assert len(demos.demonstrations) == 7
    assert demos.frame == "torso" and demos.action == "set_table"
    assert list(demos.entities) == ["gripper", "cup", "plate", "fork"]
    assert demos.entities["cup"].properties == {"color": "red", "category": "cup"}
    pool = get_scenario("set_table").demonstration_pool(np.random.default_rng(3))
    for read, made in zip(demos.demonstrations, pool.demonstrations[:7], strict=True):
        assert read.name == made.name
        assert read.times == pytest.approx(made.times)
        for name, track in made.poses.items():
            assert read.poses[name] == pytest.approx(track, abs=1e-12)


def test_scenes_file_round_trip_and_determinism(tmp_path):
    out, again = tmp_path / "scenes.jsonl", tmp_path / "again.jsonl"
    assert (
        main(["simulate", "set_table_no_fork", "--scenes", "5", "--seed", "4", "-o", str(out)]) == 0
    )
    assert (
        main(["simulate", "set_table_no_fork", "--scenes", "5", "--seed", "4", "-o", str(again)])
        == 0
    )
    assert out.read_bytes() == again.read_bytes()
    scenes = list(iter_scenes(out))
    assert len(scenes) == 5
    cases = get_scenario("set_table_no_fork").test_cases(np.random.default_rng(4), 5)
    for scene, case in zip(scenes, cases, strict=True):
        assert scene.frame == "torso" and set(scene.poses) == {"gripper", "cup", "plate"}
        for name, pose in case.scene.poses.items():
            assert scene.poses[name] == pytest.approx(pose, abs=1e-12)


def test_other_seed_other_file(tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    assert main(["simulate", "reach_red_cup", "--demos", "5", "--seed", "1", "-o", str(a)]) == 0
    assert main(["simulate", "reach_red_cup", "--demos", "5", "--seed", "2", "-o", str(b)]) == 0
    assert a.read_bytes() != b.read_bytes()


def test_standard_output(capsys):
    assert main(["simulate", "place_on_coaster", "--scenes", "2"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 2 and all(
        line.startswith('{"format": "imitrec/scene@1"') for line in lines
    )


def test_list(capsys):
    assert main(["simulate", "--list"]) == 0
    out = capsys.readouterr().out
    for name, scenario in SCENARIOS.items():
        assert name in out and scenario.description in out


@pytest.mark.parametrize(
    "arguments, message",
    [
        (["nope", "--demos", "5"], "unknown scenario 'nope'"),
        (["place_on_coaster", "--demos", "11"], "--demos: must be between 2 and 10"),
        (["place_on_coaster", "--demos", "1"], "--demos: must be between 2 and 10"),
        (["place_on_coaster", "--demos", "five"], "--demos: expected a whole number"),
        (["place_on_coaster", "--scenes", "0"], "--scenes: must be at least 1"),
        (["place_on_coaster", "--demos", "5", "--seed", "-1"], "--seed: must be at least 0"),
        (["place_on_coaster", "--demos", "5", "--scenes", "5"], "exactly one of"),
        (["place_on_coaster"], "exactly one of"),
    ],
)
def test_bad_input_exits_2_with_one_line_and_no_file(tmp_path, capsys, arguments, message):
    out = tmp_path / "out.json"
    assert main(["simulate", *arguments, "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and "Traceback" not in err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_unwritable_output(tmp_path, capsys):
    out = tmp_path / "missing" / "demos.json"
    assert main(["simulate", "place_on_coaster", "--demos", "5", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot write" in err


def test_help_documents_the_options(capsys):
    assert main(["simulate", "--help"]) == 0
    out = capsys.readouterr().out
    for option in ("--demos", "--scenes", "--seed", "--output", "--list"):
        assert option in out
