"""Goal regression (:mod:`imitrec.method.regression`): exact leave-one-out, and what it chooses."""

from __future__ import annotations

import numpy as np
import pytest

from imitrec.method.regression import PENALTIES, choose_penalty, loo_errors, regress_goals


def regress_goal(start, goals, query, angle=None, penalties=PENALTIES):
    """:func:`regress_goals` of one scene (a batch of one): its goal and penalty."""
    goal, penalty = regress_goals(
        np.asarray(start)[None], np.asarray(goals)[None], np.asarray(query)[None], angle, penalties
    )
    return goal[0], float(penalty[0])


def brute_force_errors(x: np.ndarray, y: np.ndarray, penalty: float) -> np.ndarray:
    """Leave-one-out by refitting ridge with intercept ``N`` times: ``(N,)`` errors."""
    out = []
    for j in range(len(y)):
        keep = np.arange(len(y)) != j
        xm, ym = x[keep].mean(axis=0), y[keep].mean(axis=0)
        xc, yc = x[keep] - xm, y[keep] - ym
        if np.isinf(penalty):
            coef = np.zeros((x.shape[1], y.shape[1]))
        else:
            coef = np.linalg.solve(xc.T @ xc + penalty * np.eye(x.shape[1]), xc.T @ yc)
        out.append(float(((y[j] - ym - (x[j] - xm) @ coef) ** 2).sum()))
    return np.array(out)


@pytest.mark.parametrize("penalty", [np.inf, 50.0, 3.0, 0.5])
def test_loo_errors_are_those_of_refitting_without_each_demonstration(penalty):
    """The hat-matrix shortcut equals N refits (ridge with an unpenalised intercept)."""
    rng = np.random.default_rng(0)
    for _ in range(10):
        x = rng.normal(size=(7, 3))
        x -= x.mean(axis=0)
        y = x @ rng.normal(size=(3, 2)) + rng.normal(0.0, 0.3, size=(7, 2))
        y -= y.mean(axis=0)
        np.testing.assert_allclose(
            loo_errors(x, y, [penalty])[0], brute_force_errors(x, y, penalty), rtol=1e-9
        )


@pytest.mark.parametrize("shape", [(3, 1), (4, 6), (6, 3)])
def test_loo_errors_hold_for_few_demonstrations_and_rank_deficient_features(shape):
    """N <= P, and a feature that copies another: still the refits' errors."""
    rng = np.random.default_rng(4)
    x = rng.normal(size=shape)
    if shape[1] > 1:
        x[:, -1] = x[:, 0]
    x -= x.mean(axis=0)
    y = rng.normal(size=(shape[0], 2))
    y -= y.mean(axis=0)
    np.testing.assert_allclose(
        loo_errors(x, y, [5.0, 0.5])[1], brute_force_errors(x, y, 0.5), rtol=1e-8
    )


def test_press_of_the_mean_by_hand():
    """Three points 0, 1, 5: leaving each out, the mean of the other two misses by
    3, 1.5, 4.5 -- PRESS 9 + 2.25 + 20.25 = 31.5."""
    y = np.array([[0.0], [1.0], [5.0]])
    y -= y.mean()
    np.testing.assert_allclose(loo_errors(np.zeros((3, 1)), y, [np.inf])[0], [9.0, 2.25, 20.25])
    np.testing.assert_allclose(loo_errors(np.zeros((3, 1)), y, [1.0])[0], [9.0, 2.25, 20.25])


def test_a_linear_dependence_is_recovered_and_used():
    """The goal moves 0.1 per unit of the start: the regression follows it, the mean cannot."""
    rng = np.random.default_rng(1)
    start = rng.uniform(-20.0, 20.0, size=(8, 2))
    goals = 0.1 * start[:, :1] + rng.normal(0.0, 0.05, size=(8, 1))
    query = np.array([0.8 * start[:, 0].max(), 0.0])
    goal, penalty = regress_goal(start - query, goals, np.zeros(2))
    assert np.isfinite(penalty)
    assert goal[0] == pytest.approx(0.1 * query[0], abs=0.1)
    assert abs(goals.mean() - 0.1 * query[0]) > 0.5


def test_no_dependence_keeps_the_mean_mostly_and_never_costs_much():
    """Goals that do not depend on the start (8 demonstrations, 3 features): over 200
    seeded draws the one-standard-error rule keeps the mean in at least 90 %, and the
    error stays within 3 % of the mean's (observed: 0.4 %)."""
    regressed, averaged, chose_mean = [], [], 0
    for seed in range(200):
        rng = np.random.default_rng([2, seed])
        start = rng.normal(size=(8, 3))
        goals = rng.normal(0.0, 1.0, size=(8, 3))
        query = rng.normal(size=3)
        goal, penalty = regress_goal(start - query, goals, np.zeros(3))
        chose_mean += np.isinf(penalty)
        regressed.append(np.linalg.norm(goal))  # the truth is 0
        averaged.append(np.linalg.norm(goals.mean(axis=0)))
    assert chose_mean >= 180, chose_mean
    assert np.mean(regressed) <= 1.03 * np.mean(averaged), (np.mean(regressed), chose_mean)


def test_the_new_start_is_clamped_to_the_demonstrated_range():
    """Exactly linear goals: far outside the demonstrated starts the prediction stops at
    the edge instead of running off."""
    start = np.linspace(0.0, 10.0, 6)[:, None]
    goals = 2.0 * start
    near, _ = regress_goal(start - 10.0, goals, np.zeros(1))
    far, _ = regress_goal(start - 1000.0, goals, np.zeros(1))
    np.testing.assert_allclose(far, near)
    assert near[0] == pytest.approx(20.0, abs=0.05)


def test_too_few_or_constant_starts_give_the_mean():
    goals = np.array([[1.0, 2.0], [3.0, 4.0]])
    assert regress_goal(np.array([[0.0], [1.0]]), goals, np.zeros(1))[1] == np.inf
    goals = np.array([[1.0], [2.0], [6.0]])
    goal, penalty = regress_goal(np.ones((3, 2)), goals, np.zeros(2))
    assert penalty == np.inf and goal[0] == pytest.approx(3.0)


def test_penalties_start_with_the_mean():
    assert PENALTIES[0] == np.inf
    assert np.all(np.diff(PENALTIES[1:]) < 0)


def test_one_standard_error_rule_prefers_the_simpler_model():
    """A weak dependence buried in noise: the smallest leave-one-out error may belong to
    a slope, but within one standard error the mean (the first penalty) is kept."""
    rng = np.random.default_rng(3)
    x = rng.normal(size=(6, 1))
    x -= x.mean()
    y = 0.05 * x + rng.normal(0.0, 1.0, size=(6, 1))
    y -= y.mean()
    assert choose_penalty(x, y) == np.inf
    strong = 3.0 * x + rng.normal(0.0, 0.1, size=(6, 1))
    assert np.isfinite(choose_penalty(x, strong - strong.mean()))


def test_angles_across_pi_are_one_cluster():
    """Demonstrated yaws pi + u (u in [-0.5, 0.5], so both signs after wrapping), goal
    0.1 u.  Inside the cluster the goal follows u; asked at yaw 0.3, 0 or -0.3 -- across the
    circle from it -- the prediction is clamped to one of the cluster's edges (|goal| =
    0.05), never a value from inside it."""
    u = np.linspace(-0.5, 0.5, 9)
    yaw = (np.pi + u + np.pi) % (2 * np.pi) - np.pi  # wrapped: both signs near pi
    goals = 0.1 * u[:, None]
    angle = np.array([True])
    inside, _ = regress_goal(yaw[:, None], goals, np.array([np.pi + 0.2 - 2 * np.pi]), angle)
    assert inside[0] == pytest.approx(0.02, abs=1e-3)
    for query in (0.3, 0.0, -0.3):
        edge, penalty = regress_goal(yaw[:, None], goals, np.array([query]), angle)
        assert np.isfinite(penalty)
        assert abs(edge[0]) == pytest.approx(0.05, abs=1e-3), query


@pytest.mark.parametrize(
    "start, goals, query, penalties, message",
    [
        (np.zeros((3, 1)), np.array([[0.0], [np.nan], [1.0]]), np.zeros(1), PENALTIES, "finite"),
        (np.zeros((3, 1)), np.zeros(3), np.zeros(1), PENALTIES, "finite"),
        (np.zeros((2, 1)), np.zeros((3, 1)), np.zeros(1), PENALTIES, "start must be"),
        (np.zeros((3, 2)), np.zeros((3, 1)), np.zeros(1), PENALTIES, "start must be"),
        (np.zeros((3, 1)), np.zeros((3, 1)), np.zeros(1), (), "penalties"),
        (np.zeros((3, 1)), np.zeros((3, 1)), np.zeros(1), (1.0, 10.0), "penalties"),
        (np.zeros((3, 1)), np.zeros((3, 1)), np.zeros(1), (np.inf, 0.0), "penalties"),
    ],
)
def test_bad_arguments_are_refused_with_a_message(start, goals, query, penalties, message):
    with pytest.raises(ValueError, match=message):
        regress_goal(start, goals, query, penalties=penalties)
