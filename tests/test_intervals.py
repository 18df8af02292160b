"""Exact binomial intervals of the report's rates."""

import pytest

from imitrec.evaluation.intervals import all_succeeded, interval, precision, widest


def test_every_success_gives_the_known_lower_ends():
    # (alpha / 2) ** (1 / n): the exact lower end when all n trials succeed
    for n in (10, 20, 100, 500):
        assert all_succeeded(n) == pytest.approx(0.025 ** (1 / n))
    assert interval(0, 20) == (0.0, pytest.approx(1 - 0.025 ** (1 / 20)))


def test_the_interval_holds_the_rate_and_narrows_with_trials():
    for k, n in [(1, 10), (5, 10), (37, 100), (250, 500)]:
        low, high = interval(k, n)
        assert 0 <= low < k / n < high <= 1
    assert widest(500) < widest(100) < widest(20)
    assert widest(100) == pytest.approx(0.1, abs=0.005)  # the familiar +-10 points


def test_the_reports_sentence_names_the_count():
    assert precision(100) == "100 trials: within ±10 points, and 100/100 means at least 96.4 %"
