"""Goal regression: the goal conditioned on the start, fitted on the demonstrations.

An improvement (``--method robust``), never used by the paper's method.  Eq. (12)
reproduces the end of the *nearest* demonstration; averaging several neighbours
removes their marker noise but also any systematic dependence of the end on the
start (a person who overshoots further the longer the reach).  Goal regression
keeps both: over the demonstrations that agree on the goal, the mapped goal
positions ``y_j`` are regressed on the chosen candidate's start features ``x_j``
by ridge regression and evaluated at the new start,

.. math:: \\hat y(x^*) = \\bar y + B^\\top (x^* - \\bar x), \\qquad
          B = (X_c^\\top X_c + \\lambda I)^{-1} X_c^\\top Y_c

(``X_c``, ``Y_c`` centred).  The penalty ``lambda`` is chosen on the
demonstrations themselves by exact leave-one-out (the PRESS statistic of the hat
matrix), from a grid that includes ``lambda = inf`` -- the plain mean of the
demonstrations -- with the one-standard-error rule (Hastie, Tibshirani and Friedman,
*The Elements of Statistical Learning*, 7.10), so that a dependence is used only
where held-out demonstrations are predicted clearly better with it.  The new start
is clamped to the demonstrated range of every feature: the regression interpolates,
it never extrapolates.
"""

from __future__ import annotations

import numpy as np

#: Penalties tried, in units of the number of demonstrations (features standardised);
#: ``inf`` is the mean.  Ordered from the simplest model: ties keep the earlier one.
PENALTIES = (np.inf, 1000.0, 100.0, 10.0, 1.0, 0.1, 0.01, 0.001)


def loo_errors(x: np.ndarray, y: np.ndarray, penalties) -> np.ndarray:
    r"""Leave-one-out squared errors of ridge regression with an unpenalised intercept.

    Parameters
    ----------
    x : ndarray, shape (N, P)
        Centred regressors.
    y : ndarray, shape (N, K)
        Centred targets.
    penalties : array_like, shape (L,)
        Ridge penalties ``lambda`` (``inf``: the mean).

    Returns
    -------
    ndarray, shape (L, N)
        :math:`\|r_j / (1 - h_{jj})\|^2` with residuals ``r`` and the hat matrix
        ``H = 11^T / N + X (X^T X + lambda I)^{-1} X^T`` -- exactly the error of
        refitting without demonstration ``j`` (a row's sum is the PRESS statistic).
        All penalties come from one singular value decomposition ``X = U S V^T``:
        ``X (X^T X + lambda I)^{-1} X^T = U diag(s^2 / (s^2 + lambda)) U^T``.
    """
    n = len(y)
    u, s, _ = np.linalg.svd(x, full_matrices=False)
    shrink = _shrinkage(s, np.asarray(penalties, dtype=float))  # (L, r)
    fitted = np.einsum("ir,lr,rk->lik", u, shrink, u.T @ y)
    hat = 1.0 / n + shrink @ (u**2).T  # (L, N)
    leverage = np.clip(1.0 - hat, 1e-12, None)
    return (((y - fitted) / leverage[..., None]) ** 2).sum(axis=2)


def _shrinkage(s: np.ndarray, penalties: np.ndarray) -> np.ndarray:
    """``s^2 / (s^2 + lambda)`` ``(L, r)``: 0 for ``lambda = inf``."""
    with np.errstate(invalid="ignore", divide="ignore"):
        out = s**2 / (s**2 + penalties[:, None])
    return np.where(np.isinf(penalties)[:, None], 0.0, out)


def choose_penalty(x: np.ndarray, y: np.ndarray, penalties=PENALTIES) -> float:
    """The penalty by leave-one-out with the one-standard-error rule.

    The simplest model (the earliest of ``penalties``, in units of ``N``) whose
    leave-one-out error is within one standard error of the smallest: a dependence
    is used only where it predicts held-out demonstrations clearly better than the
    mean.  Shapes as :func:`loo_errors`.
    """
    n = len(y)
    errors = loo_errors(x, y, np.asarray(penalties, dtype=float) * n)  # (L, N)
    press = errors.sum(axis=1)
    best = int(np.argmin(press))
    standard_error = np.sqrt(n) * errors[best].std(ddof=1)
    return penalties[int(np.flatnonzero(press <= press[best] + standard_error)[0])]


def regress_goal(
    start: np.ndarray, goals: np.ndarray, query: np.ndarray, penalties=PENALTIES
) -> tuple[np.ndarray, float]:
    """The goal at a new start, regressed on the demonstrations' starts.

    Parameters
    ----------
    start : ndarray, shape (N, P)
        Start features of the ``N`` demonstrations (angles unwrapped around the
        query's, so that differences are meaningful).
    goals : ndarray, shape (N, K)
        Their goals mapped into the new scene (positions).
    query : ndarray, shape (P,)
        The new start's features (clamped to the demonstrated range).
    penalties : sequence of float
        Candidates for ``lambda`` in units of ``N`` (see :data:`PENALTIES`).

    Returns
    -------
    goal : ndarray, shape (K,)
    penalty : float
        The chosen ``lambda / N`` (``inf`` when the mean is kept).
    """
    start = np.asarray(start, dtype=float)
    goals = np.asarray(goals, dtype=float)
    n = len(goals)
    mean = goals.mean(axis=0)
    if n < 3:
        return mean, np.inf
    scale = start.std(axis=0)
    varying = np.isfinite(scale) & (scale > 1e-12)
    if not varying.any():
        return mean, np.inf
    centre = start[:, varying].mean(axis=0)
    x = (start[:, varying] - centre) / scale[varying]
    q = (np.asarray(query, dtype=float)[varying] - centre) / scale[varying]
    q = np.clip(q, x.min(axis=0), x.max(axis=0))
    y = goals - mean
    penalty = choose_penalty(x, y, penalties)
    if np.isinf(penalty):
        return mean, penalty
    u, s, vt = np.linalg.svd(x, full_matrices=False)
    with np.errstate(invalid="ignore", divide="ignore"):
        inverse = np.where(s > 0, s / (s**2 + penalty * n), 0.0)
    coef = vt.T @ (inverse[:, None] * (u.T @ y))  # (X^T X + lambda I)^-1 X^T Y
    return mean + q @ coef, penalty
