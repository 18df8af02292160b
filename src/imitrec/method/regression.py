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

from ..poses import wrap_angle

#: Penalties tried, in units of the number of demonstrations (features standardised);
#: ``inf`` is the mean.  Ordered from the simplest model: ties keep the earlier one.
PENALTIES = (np.inf, 1000.0, 100.0, 10.0, 1.0, 0.1, 0.01, 0.001)


def loo_errors(x: np.ndarray, y: np.ndarray, penalties, svd=None) -> np.ndarray:
    r"""Leave-one-out squared errors of ridge regression with an unpenalised intercept.

    Parameters
    ----------
    x : ndarray, shape (..., N, P)
        Centred regressors (one problem, or several along leading axes: several
        scenes' demonstrations).
    y : ndarray, shape (..., N, K)
        Centred targets.
    penalties : array_like, shape (L,)
        Ridge penalties ``lambda`` (``inf``: the mean).
    svd : tuple of ndarray, optional
        ``(U, s)`` of ``np.linalg.svd(x, full_matrices=False)``, if already computed.

    Returns
    -------
    ndarray, shape (..., L, N)
        :math:`\|r_j / (1 - h_{jj})\|^2` with residuals ``r`` and the hat matrix
        ``H = 11^T / N + X (X^T X + lambda I)^{-1} X^T`` -- exactly the error of
        refitting without demonstration ``j`` (a row's sum is the PRESS statistic).
        All penalties come from one singular value decomposition ``X = U S V^T``:
        ``X (X^T X + lambda I)^{-1} X^T = U diag(s^2 / (s^2 + lambda)) U^T``.
    """
    y = np.asarray(y, dtype=float)
    n = y.shape[-2]
    u, s = svd if svd is not None else np.linalg.svd(x, full_matrices=False)[:2]
    shrink = _shrinkage(s, np.asarray(penalties, dtype=float))  # (..., L, r)
    ut = np.swapaxes(u, -1, -2)
    fitted = np.einsum("...ir,...lr,...rk->...lik", u, shrink, ut @ y)
    hat = 1.0 / n + shrink @ (ut**2)  # (..., L, N)
    leverage = np.clip(1.0 - hat, 1e-12, None)
    return (((y[..., None, :, :] - fitted) / leverage[..., None]) ** 2).sum(axis=-1)


def _shrinkage(s: np.ndarray, penalties: np.ndarray) -> np.ndarray:
    """``s^2 / (s^2 + lambda)`` ``(..., L, r)`` of singular values ``(..., r)``: 0 for
    ``lambda = inf``."""
    s = s[..., None, :]
    with np.errstate(invalid="ignore", divide="ignore"):
        out = s**2 / (s**2 + penalties[:, None])
    return np.where(np.isinf(penalties)[:, None], 0.0, out)


def choose_penalty(x: np.ndarray, y: np.ndarray, penalties=PENALTIES, svd=None):
    """The penalty by leave-one-out with the one-standard-error rule.

    The simplest model (the earliest of ``penalties``, in units of ``N``) whose
    leave-one-out error is within one standard error of the smallest: a dependence
    is used only where it predicts held-out demonstrations clearly better than the
    mean.  Shapes and ``svd`` as :func:`loo_errors`; a float for one problem
    (``y`` ``(N, K)``), an array ``(...)`` for several.
    """
    penalties = np.asarray(penalties, dtype=float)
    n = np.shape(y)[-2]
    errors = np.ascontiguousarray(loo_errors(x, y, penalties * n, svd))  # (..., L, N)
    press = errors.sum(axis=-1)
    best = np.argmin(press, axis=-1)
    at_best = np.take_along_axis(errors, best[..., None, None], axis=-2)[..., 0, :]
    standard_error = np.sqrt(n) * at_best.std(axis=-1, ddof=1)
    smallest = np.take_along_axis(press, best[..., None], axis=-1)
    within = press <= smallest + standard_error[..., None]
    chosen = penalties[np.argmax(within, axis=-1)]
    return float(chosen) if np.ndim(chosen) == 0 else chosen


def regress_goals(
    start: np.ndarray,
    goals: np.ndarray,
    query: np.ndarray,
    angle: np.ndarray | None = None,
    penalties=PENALTIES,
) -> tuple[np.ndarray, np.ndarray]:
    """The goal at a new start, regressed on the demonstrations' starts, for ``S`` scenes
    at once, each with its own demonstrations (a scene is a batch of one).

    Parameters
    ----------
    start : ndarray, shape (S, N, P)
        Start features of each scene's ``N`` demonstrations.
    goals : ndarray, shape (S, N, K)
        Their goals mapped into each scene (positions).
    query : ndarray, shape (S, P)
        Each scene's start features (clamped to the demonstrated range).
    angle : ndarray of bool, shape (P,), optional
        Angle features (radians): they are taken on the circle, as differences
        from the demonstrations' circular mean, so that a cluster across ``±pi``
        stays one cluster and the query is clamped to it.
    penalties : sequence of float
        Candidates for ``lambda`` in units of ``N``, decreasing from the simplest
        model (``inf`` first: the mean); see :data:`PENALTIES`.

    Returns
    -------
    goal : ndarray, shape (S, K)
    penalty : ndarray, shape (S,)
        The chosen ``lambda / N`` (``inf`` when the mean is kept).

    Raises
    ------
    ValueError
        For goals that are not a finite ``(S, N, K)`` array, starts or queries of the
        wrong shape, or penalties that are not positive and decreasing.
    """
    start = np.array(start, dtype=float)
    goals = np.asarray(goals, dtype=float)
    query = np.array(query, dtype=float)
    _check(start, goals, query, penalties)
    n = goals.shape[1]
    mean = goals.mean(axis=1)
    penalty = np.full(len(goals), np.inf)
    if n < 3:
        return mean, penalty
    if angle is not None and np.any(angle):
        angle = np.asarray(angle, dtype=bool)
        centre = circular_mean(start[..., angle])
        start[..., angle] = wrap_angle(start[..., angle] - centre[..., None, :])
        query[..., angle] = wrap_angle(query[..., angle] - centre)
    scale = start.std(axis=1)
    varying = np.isfinite(scale) & (scale > 1e-12)
    out = mean.copy()
    patterns: dict[bytes, list[int]] = {}  # scenes with the same varying features go together
    for i, row in enumerate(varying):
        if row.any():
            patterns.setdefault(row.tobytes(), []).append(i)
    for scenes in patterns.values():
        g = np.array(scenes)
        v = varying[g[0]]
        centre = start[g][:, :, v].mean(axis=1)
        x = (start[g][:, :, v] - centre[:, None]) / scale[g][:, None, v]
        q = (query[g][:, v] - centre) / scale[g][:, v]
        q = np.clip(q, x.min(axis=1), x.max(axis=1))
        y = goals[g] - mean[g][:, None]
        u, s, vt = np.linalg.svd(x, full_matrices=False)
        penalty[g] = choose_penalty(x, y, penalties, svd=(u, s))
        for a, i in enumerate(scenes):
            if np.isfinite(penalty[i]):
                inverse = s[a] / (s[a] ** 2 + penalty[i] * n)
                # (X^T X + lambda I)^-1 X^T Y
                coef = vt[a].T @ (inverse[:, None] * (u[a].T @ y[a]))
                # q[a] copied: a BLAS product's rounding depends on where its operand lies
                out[i] = mean[i] + q[a].copy() @ coef
    return out, penalty


def circular_mean(angles: np.ndarray) -> np.ndarray:
    """Circular mean ``(..., P)`` of angles ``(..., N, P)`` (radians), NaN ignored."""
    return np.arctan2(np.nanmean(np.sin(angles), axis=-2), np.nanmean(np.cos(angles), axis=-2))


def _check(start: np.ndarray, goals: np.ndarray, query: np.ndarray, penalties) -> None:
    if goals.ndim != 3 or goals.shape[1] == 0 or not np.isfinite(goals).all():
        raise ValueError(f"goals must be a finite (S, N, K) array, got shape {goals.shape}")
    if start.shape[:2] != goals.shape[:2] or start.ndim != 3 or query.shape != start[:, 0].shape:
        raise ValueError(
            f"start must be (S, N, P) with (S, N) = {goals.shape[:2]} and query (S, P), "
            f"got {start.shape} and {query.shape}"
        )
    p = np.asarray(penalties, dtype=float)
    if p.ndim != 1 or len(p) == 0 or not (p > 0).all() or not (np.diff(p) < 0).all():
        raise ValueError(f"penalties must be positive and decreasing, got {tuple(penalties)}")
