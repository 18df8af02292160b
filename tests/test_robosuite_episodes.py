"""The cells of robosuite run (imitrec.robosuite.episodes): success rates and intervals."""

from __future__ import annotations

import pytest

from imitrec.robosuite.episodes import wilson_interval


def test_the_interval_holds_the_rate():
    for successes, trials in [(0, 10), (10, 10), (0, 1), (3, 7), (50, 50)]:
        low, high = wilson_interval(successes, trials)
        assert 0.0 <= low <= successes / trials <= high <= 1.0
    low, high = wilson_interval(20, 20)
    assert low == pytest.approx(0.839, abs=0.001) and high == 1.0
