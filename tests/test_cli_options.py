"""Every shared option acts or says why not, for every registered method."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from imitrec.cli import main
from imitrec.commands import unused_options
from imitrec.methods import make_method, method_names

EXAMPLES = Path(__file__).parents[1] / "examples"
DEMOS = EXAMPLES / "place_cup_on_coaster.json"
SCENE = EXAMPLES / "scene.json"

EXPERTS = """\
templates:
  - name: gripper_above_X
    description: the gripper's height over X alone
    features: ["rel_z(gripper|X)"]
    frames: [X]
experts:
  - name: heights
    description: only heights
    rules:
      - templates: [gripper_above_X]
        when: [gripper_moves]
"""

OPTIONS = {
    "--alpha": "3",
    "--bin-length": "0.2",
    "--bin-angle": "45",
    "--experts": None,  # a file, written below
}


_BEFORE: dict[str, tuple[dict, str]] = {}  # method -> its decision without options


def _decide(capsys, *argv: str) -> tuple[dict, str]:
    assert main(["reproduce", str(DEMOS), str(SCENE), *argv]) == 0
    out, err = capsys.readouterr()
    return json.loads(out), err


@pytest.mark.parametrize("method", method_names())
@pytest.mark.parametrize("flag", list(OPTIONS))
def test_an_option_changes_the_decision_or_a_warning_names_it(capsys, tmp_path, method, flag):
    value = OPTIONS[flag]
    if flag == "--experts":
        value = str(tmp_path / "experts.yaml")
        Path(value).write_text(EXPERTS)
    if method not in _BEFORE:
        _BEFORE[method] = _decide(capsys, "--method", method)
    before, err = _BEFORE[method]
    assert err == ""
    after, err = _decide(capsys, "--method", method, flag, value)
    warned = [line for line in err.splitlines() if flag in line]
    if after == before:
        assert warned, f"{flag} changed nothing for {method} and nothing said so"
        assert all(line.startswith("imitrec: warning: ") for line in warned)
    else:
        assert not warned, f"{flag} acted for {method}, yet a warning says it does not"


def test_bin_length_with_robust_says_why(capsys):
    _, err = _decide(capsys, "--bin-length", "0.05")  # robust, the default
    assert "--bin-length: not used by --method robust, which scales its length bins" in err
    assert len(err.splitlines()) == 1


def test_paper_uses_every_shared_option():
    given = {"alpha": 1.0, "bin_length": 0.05, "bin_angle": 20.0, "library": object()}
    assert unused_options("paper", make_method("paper"), given) == []
    lines = unused_options("nearest", make_method("nearest"), given)
    assert len(lines) == 1 and "--alpha, --bin-length, --bin-angle, --experts" in lines[0]


def test_evaluate_defaults_to_robust_and_warns_outside_the_range(capsys):
    code = main(["evaluate", "set_table", "--demos", "3", "--trials", "4", "--json", "-j", "1"])
    out, err = capsys.readouterr()
    assert code == 0
    assert json.loads(out)["method"] == "robust"
    assert "--demos: 3 outside set_table's range (5-12" in err
