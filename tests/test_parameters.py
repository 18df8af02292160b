"""The hyper-parameters, declared once: presets, keyword-only, ranges checked by
``make_method``, ``Task`` and ``fit`` from Python as the command line checks them."""

from __future__ import annotations

import inspect
from pathlib import Path

import pytest

from imitrec import load_demonstrations
from imitrec.cli import main
from imitrec.errors import InputError
from imitrec.method.parameters import BY_NAME, PARAMETERS, PRESETS
from imitrec.method.robust import RobustWhatToImitate
from imitrec.method.what_to_imitate import WhatToImitate
from imitrec.methods import make_method
from imitrec.options import BOUNDS
from imitrec.task import Task

EXAMPLES = Path(__file__).parents[1] / "examples"
DEMOS = EXAMPLES / "place_cup_on_coaster.json"


def test_paper_and_robust_are_one_estimator_with_two_presets():
    assert RobustWhatToImitate.__mro__[1] is WhatToImitate
    assert "__init__" not in RobustWhatToImitate.__dict__
    for cls, preset in ((WhatToImitate, "paper"), (RobustWhatToImitate, "robust")):
        signature = inspect.signature(cls).parameters
        assert [p.name for p in PARAMETERS] == list(signature)
        assert {n: p.default for n, p in signature.items()} == PRESETS[preset]
        assert cls().get_params() == PRESETS[preset]


def test_hyper_parameters_are_keywords_only():
    with pytest.raises(TypeError):
        WhatToImitate(0.5)  # type: ignore[misc]
    with pytest.raises(TypeError, match="WhatToImitate has no parameter 'alpah'"):
        WhatToImitate(alpah=0.5)


def test_the_command_line_ranges_are_the_declared_ones():
    for name in ("alpha", "bin_length", "bin_angle"):
        assert BOUNDS["--" + name.replace("_", "-")] is BY_NAME[name].bound


@pytest.mark.parametrize(
    ("name", "value", "flag", "text"),
    [
        ("alpha", -1.0, "--alpha", "-1"),
        ("alpha", float("nan"), "--alpha", "nan"),
        ("bin_length", 1e-300, "--bin-length", "1e-300"),
        ("bin_angle", 400.0, "--bin-angle", "400"),
    ],
)
def test_python_refuses_what_the_command_line_refuses(capsys, name, value, flag, text):
    demos = load_demonstrations(DEMOS)
    with pytest.raises(InputError) as raised:
        make_method("robust", **{name: value}).fit(demos)
    assert main(["reproduce", str(DEMOS), str(EXAMPLES / "scene.json"), flag, text]) == 2
    err = capsys.readouterr().err
    assert f"{flag}: {raised.value.what}" in err
    assert str(raised.value) == f"{name}: {raised.value.what}"


@pytest.mark.parametrize(
    ("params", "message"),
    [
        ({"neighbours": 0}, "neighbours: must be at least 1"),
        ({"neighbours": 2.5}, "neighbours: must be a whole number"),
        ({"denoise": "yes"}, "denoise: must be True or False"),
        ({"smoothing": -1.0}, "smoothing: must be at least 0"),
        ({"bin_scale": float("inf")}, "bin_scale: must be a finite number"),
        ({"trajectory_smoothing": "0.1"}, "trajectory_smoothing: must be a number"),
    ],
)
def test_fit_checks_every_declared_range(params, message):
    with pytest.raises(InputError, match=message):
        make_method("paper", **params).fit(load_demonstrations(DEMOS))


def test_the_off_values_are_admitted():
    demos = load_demonstrations(DEMOS)
    make_method("robust", bin_scale=0, neighbours=1, smoothing=0.0, denoise=False).fit(demos)


def test_make_method_refuses_out_of_range_values_as_the_command_line_does(capsys):
    scene = str(EXAMPLES / "scene.json")
    for name, value, flag in (("alpha", -1.0, "--alpha"), ("bin_angle", 400.0, "--bin-angle")):
        with pytest.raises(InputError) as raised:
            make_method("robust", **{name: value})  # refused when made, before any fit
        assert main(["reproduce", str(DEMOS), scene, flag, f"{value:g}"]) == 2
        assert f"{flag}: {raised.value.what}" in capsys.readouterr().err
    with pytest.raises(InputError, match="bin_length: must be at least 1e-06"):
        make_method("all-features", bin_length=0.0)
    with pytest.raises(InputError, match="regularisation: must be more than 0"):
        make_method("tpgmm", regularisation=-0.1).fit(load_demonstrations(DEMOS))


def test_task_refuses_unknown_names_and_checks_ranges():
    with pytest.raises(TypeError, match=r"Task\('robust'\) has no parameter 'alpah'"):
        Task("robust", alpah=9)
    # refused when made, in the command line's words (not at step 2 of its fit)
    with pytest.raises(InputError) as raised:
        Task("robust", alpha=-1)
    assert str(raised.value) == "alpha: must be at least 0 and at most 1000, got -1"
    with pytest.raises(InputError, match="neighbours: must be a whole number"):
        Task("paper", neighbours=2.5)
    with pytest.raises(ValueError, match="unknown method 'magic'"):
        Task("magic")
    task = Task("robust", resting_heights=False)
    assert task.resting_heights is False and task.params == {}


def test_the_stage_map_names_every_option_in_its_stage_s_row():
    """docs/development.md's one-page map: each hyper-parameter in the row of the stage
    that reads it (a new option not added there fails here)."""
    text = (Path(__file__).parents[1] / "docs" / "development.md").read_text()
    order = [
        "preprocessing",
        "candidates",
        "features",
        "entropy",
        "selection",
        "nearest",
        "goal",
        "trajectory",
    ]
    rows = {}
    for line in text.splitlines():
        cells = [c.strip() for c in line.split("|")]
        if len(cells) > 3 and cells[1].isdigit() and 1 <= int(cells[1]) <= len(order):
            rows[order[int(cells[1]) - 1]] = cells[3]
    assert set(rows) == set(order)
    for p in PARAMETERS:
        assert f"`{p.name}`" in rows[p.stage], (p.name, p.stage)
