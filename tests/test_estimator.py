"""Every registered method is a scikit-learn-style estimator: repr, get_params, set_params."""

from __future__ import annotations

import inspect
from pathlib import Path

import pytest

from imitrec import load_demonstrations
from imitrec.baselines.oracle import Oracle
from imitrec.methods import make_method, method_class, method_names

DEMOS = Path(__file__).parents[1] / "examples" / "place_cup_on_coaster.json"


@pytest.mark.parametrize("name", method_names())
def test_repr_names_the_class_and_only_the_changed_parameters(name):
    method = make_method(name)
    assert repr(method) == f"{type(method).__name__}()"
    assert "object at 0x" not in repr(method)
    params = method.get_params()
    for key, value in params.items():
        if isinstance(value, float) and value > 0:
            changed = make_method(name).set_params(**{key: value * 2})
            assert repr(changed) == f"{type(method).__name__}({key}={value * 2!r})"
            break


@pytest.mark.parametrize("name", method_names())
def test_get_params_round_trips_through_the_constructor(name):
    method = make_method(name)
    params = method.get_params()
    assert params == method.get_params(deep=True)
    clone = type(method)(**params)
    assert clone.get_params() == params and repr(clone) == repr(method)
    signature = inspect.signature(method_class(name)).parameters
    assert list(params) == list(signature)
    assert all(p.kind is p.KEYWORD_ONLY for p in signature.values())


def test_set_params_returns_the_estimator_and_refuses_unknown_names():
    method = make_method("robust")
    assert method.set_params(alpha=0.25, smoothing=0.0) is method
    assert method.alpha == 0.25 and method.smoothing == 0.0
    assert repr(method) == "RobustWhatToImitate(alpha=0.25, smoothing=0.0)"
    with pytest.raises(ValueError, match="no parameter 'alhpa'"):
        method.set_params(alhpa=1)
    with pytest.raises(ValueError, match="its parameters: none"):
        make_method("nearest").set_params(alpha=1)


def test_set_params_acts_on_the_next_fit():
    demos = load_demonstrations(DEMOS)
    method = make_method("paper").fit(demos)
    before = method.fitted_.features.quantisation.bin_length
    method.set_params(bin_length=0.1).fit(demos)
    assert method.fitted_.features.quantisation.bin_length == 0.1 != before


def test_oracle_exposes_the_paper_parameters_it_forwards():
    oracle = Oracle("gripper_relative_to_X", {"X": "coaster"}, alpha=0.1)
    params = oracle.get_params()
    assert params["template"] == "gripper_relative_to_X" and params["alpha"] == 0.1
    assert "bin_length" in params
    expected = "Oracle(template='gripper_relative_to_X', binding={'X': 'coaster'}, alpha=0.1)"
    assert repr(oracle) == expected
