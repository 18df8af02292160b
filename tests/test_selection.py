"""Model selection, Eq. (10)-(11), and its documented tie-breaking."""

from __future__ import annotations

import numpy as np
import pytest
from factories import reaching_scene

from imitrec.method.features import Feature
from imitrec.method.selection import (
    DEFAULT_ALPHA,
    model_selection_score,
    ranking,
    uninformative_features,
)
from imitrec.method.what_to_imitate import WhatToImitate


def test_beta_by_hand_for_two_candidates():
    # candidate A: ln p = -1, L = 4; candidate B: ln p = -3, L = 8; |D| = 6
    ll, dims = np.array([-1.0, -3.0]), np.array([4, 8])
    beta = model_selection_score(ll, dims, 6, alpha=0.5)
    np.testing.assert_allclose(beta, [2.0 - 2.0 * np.log(6), 6.0 - 4.0 * np.log(6)])
    assert list(ranking(beta, dims, np.arange(2))) == [0, 1]  # the better fit wins
    # with alpha = 1 the reward for more features wins
    beta = model_selection_score(ll, dims, 6, alpha=1.0)
    np.testing.assert_allclose(beta, [2.0 - 4.0 * np.log(6), 6.0 - 8.0 * np.log(6)])
    assert list(ranking(beta, dims, np.arange(2))) == [1, 0]
    # alpha = 0: the likelihood alone
    np.testing.assert_allclose(model_selection_score(ll, dims, 6, alpha=0.0), [2.0, 6.0])


def test_default_alpha_is_documented():
    assert DEFAULT_ALPHA == 0.5
    assert WhatToImitate().alpha == DEFAULT_ALPHA


def test_ties_more_dimensions_win_then_library_order():
    beta = np.array([1.0, 1.0, 1.0 + 1e-12, 0.5, 1.0])
    dims = np.array([4, 8, 8, 4, 4])
    order = np.array([0, 1, 2, 3, 4])
    # 3 is best; 1 and 2 tie (to 1e-9) with 8 dimensions, 1 is earlier; then 0 before 4
    assert list(ranking(beta, dims, order)) == [3, 1, 2, 0, 4]
    # library order decides among equal scores and dimensions
    assert list(ranking(np.array([2.0, 2.0]), np.array([4, 4]), np.array([1, 0]))) == [1, 0]


def test_a_real_difference_is_not_a_tie():
    beta = np.array([1.0, 1.0 - 1e-6])
    assert list(ranking(beta, np.array([8, 4]), np.arange(2))) == [1, 0]


def test_candidates_the_scene_cannot_instantiate_rank_last():
    beta = np.array([np.nan, 3.0, -1.0])
    assert list(ranking(beta, np.array([8, 4, 4]), np.arange(3))) == [2, 1, 0]


def test_the_method_scores_with_eq_10(reaching_demos):
    model = WhatToImitate(alpha=0.7).fit(reaching_demos)
    decision = model.reproduce(reaching_scene(np.random.default_rng(11)))
    n = len(reaching_demos.demonstrations)
    for c in decision.candidates:
        h = np.array([f.entropy for f in c.features])
        assert c.dimensions == len(c.features)
        assert c.log_likelihood == pytest.approx(-h.sum())
        assert c.score == pytest.approx(-2 * c.log_likelihood - 0.7 * c.dimensions * np.log(n))
    scores = [c.score for c in decision.candidates]
    assert scores == sorted(scores)
    assert decision.score == scores[0]
    assert (decision.template, decision.binding) == (
        decision.candidates[0].template,
        decision.candidates[0].binding,
    )


def test_a_function_constant_in_every_frame_is_uninformative_and_one_varying_frame_saves_it():
    features = [
        Feature("roll", "cup", "plate"),
        Feature("roll", "cup", "torso"),
        Feature("x", "cup", "plate"),
        Feature("x", "cup", "torso"),
        Feature("property:color", "cup"),
    ]
    rng = np.random.default_rng(0)
    start = np.column_stack(
        [
            rng.normal(0, 0.01, 6),
            rng.normal(0, 0.01, 6),
            rng.uniform(-1, 1, 6),
            rng.uniform(-1, 1, 6),
            np.zeros(6),
        ]
    )
    end = start.copy()
    end[:, 2] = 0.3 + rng.normal(
        0, 0.001, 6
    )  # the cup ends beside the plate: x varies in the torso's frame only
    widths = np.array([0.17, 0.17, 0.02, 0.02, 1.0])
    assert uninformative_features(features, start, end, widths).tolist() == [
        True,
        True,
        False,
        False,
        False,
    ]
    end[0, 1] = 0.5  # tilted once, in one frame: roll is informative in every frame
    assert not uninformative_features(features, start, end, widths).any()
    unseen = np.full_like(start, np.nan)
    assert not uninformative_features(features, unseen, unseen, widths).any()
