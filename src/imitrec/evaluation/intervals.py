"""How far a success rate measured on ``n`` trials can be from the true rate.

The report's rates are shares of trials; each is given with the exact binomial
(Clopper-Pearson) 95 % interval its number of trials allows.  :func:`interval` is the
interval of one rate, :func:`widest` the widest half-width any rate on ``n`` trials can
have (at 50 %), :func:`all_succeeded` how low the true rate can be when every trial
succeeded -- the two numbers the report states for each section's trial count
(:func:`precision`).
"""

from __future__ import annotations

CONFIDENCE = 0.95


def interval(successes: int, trials: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """The exact (Clopper-Pearson) interval of a rate of ``successes`` out of ``trials``.

    Parameters
    ----------
    successes, trials : int
        ``0 <= successes <= trials``, ``trials >= 1``.
    confidence : float
        The interval's coverage.

    Returns
    -------
    (low, high) : tuple of float
        In ``[0, 1]``: the ``(1 - confidence) / 2`` quantile of
        ``Beta(k, n - k + 1)`` and the ``(1 + confidence) / 2`` quantile of
        ``Beta(k + 1, n - k)`` (0 and 1 at the ends).
    """
    from scipy.special import betaincinv

    tail = (1 - confidence) / 2
    k, n = successes, trials
    low = 0.0 if k == 0 else float(betaincinv(k, n - k + 1, tail))
    high = 1.0 if k == n else float(betaincinv(k + 1, n - k, 1 - tail))
    return low, high


def widest(trials: int, confidence: float = CONFIDENCE) -> float:
    """The largest half-width of :func:`interval` over every rate on ``trials`` trials
    (the rate nearest 50 %)."""
    low, high = interval(trials // 2, trials, confidence)
    return (high - low) / 2


def all_succeeded(trials: int, confidence: float = CONFIDENCE) -> float:
    """The low end of :func:`interval` when all ``trials`` succeeded."""
    return interval(trials, trials, confidence)[0]


def precision(trials: int) -> str:
    """``"N trials: within ±A points, and N/N means at least L %"`` for the report."""
    plural = "s" * (trials != 1)
    return (
        f"{trials} trial{plural}: within ±{100 * widest(trials):.0f} points, and "
        f"{trials}/{trials} means at least {100 * all_succeeded(trials):.1f} %"
    )
