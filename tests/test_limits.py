"""The limits of :mod:`imitrec.limits`: their values, raising them, and what they refuse."""

from __future__ import annotations

import numpy as np
import pytest
from factories import place_on_coaster

from imitrec import consistency
from imitrec.errors import InputError
from imitrec.limits import DEFAULTS, check_decision_size, check_leave_one_out_size, limit
from imitrec.methods import make_method


def test_a_limit_is_raised_by_its_environment_variable(monkeypatch):
    assert limit("ENTITIES") == DEFAULTS["ENTITIES"]
    monkeypatch.setenv("IMITREC_LIMIT_ENTITIES", "1_000")
    assert limit("ENTITIES") == 1000
    for bad in ("0", "-1", "1e3", "many", "9" * 30):
        monkeypatch.setenv("IMITREC_LIMIT_ENTITIES", bad)
        with pytest.raises(InputError, match="IMITREC_LIMIT_ENTITIES: must be a positive whole"):
            limit("ENTITIES")


def test_decisions_are_refused_beyond_the_size_limits_naming_them(monkeypatch):
    demos = place_on_coaster(np.random.default_rng(0), n=6)
    check_decision_size(demos)
    check_leave_one_out_size(demos)
    monkeypatch.setenv("IMITREC_LIMIT_PAIRS_BY_DEMONSTRATIONS", "10")
    with pytest.raises(InputError, match="IMITREC_LIMIT_PAIRS_BY_DEMONSTRATIONS=10"):
        check_decision_size(demos)
    monkeypatch.delenv("IMITREC_LIMIT_PAIRS_BY_DEMONSTRATIONS")
    monkeypatch.setenv("IMITREC_LIMIT_LEAVE_ONE_OUT_DEMONSTRATIONS", "5")
    with pytest.raises(InputError, match="6 demonstrations: leave-one-out fits once"):
        check_leave_one_out_size(demos)


def test_own_choices_in_chunks_are_those_of_one_batch(monkeypatch):
    """The demonstrations' own choices are scored a few starts at a time (memory linear in
    the demonstrations), to the same choices as all starts at once."""
    demos = place_on_coaster(np.random.default_rng(2), n=8)
    whole = consistency.own_choices(make_method("paper").fit(demos))
    monkeypatch.setattr(consistency, "OWN_CHOICES_PAIRS", 1)  # one start per batch
    chunked = consistency.own_choices(make_method("paper").fit(demos))
    assert [c.row for c in chunked] == [c.row for c in whole] and len(whole) == 8
