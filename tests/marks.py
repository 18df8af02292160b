"""Which cases of a parametrized test run in ``make test``, and which only in CI (slow)."""

from __future__ import annotations

import pytest


def fast_first(values: list, fast=None) -> list:
    """``values`` for ``pytest.mark.parametrize``: ``fast`` (default the first value) runs in
    ``make test``, every other one is marked ``slow`` (``make test-all`` and CI run all).

    A tuple is the values of several argument names."""
    keep = values[0] if fast is None else fast
    slow = pytest.mark.slow
    return [
        v if v == keep else pytest.param(*v if isinstance(v, tuple) else (v,), marks=slow)
        for v in values
    ]


def fast_few(values, count: int) -> list:
    """``values`` for ``pytest.mark.parametrize``: the first ``count`` run in ``make test``,
    the others are marked ``slow`` (seeds of a property: a few in ``make test``, all in CI)."""
    slow = pytest.mark.slow
    return [v if k < count else pytest.param(v, marks=slow) for k, v in enumerate(values)]
