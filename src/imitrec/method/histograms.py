"""Start/end histograms and their entropy, Eq. (6)-(8).

Each feature ``i`` has a 2-D histogram ``I_i`` over (start bin, end bin) of the
demonstrations (Eq. 6).  Given a new start value ``s*``, the conditional end
distribution ``phi_i | s*`` is the column of ``I_i`` at ``bin(s*)``, normalised; if
that column is empty, the end distribution over all demonstrations is used
instead (the paper's fallback, section III-A).  ``H_i`` is its entropy with the
natural logarithm (Eq. 7) and the model likelihood is ``p = prod_i exp(-H_i)``
(Eq. 8), so ``ln p = -sum_i H_i``.

Quantisation (the paper's floor operator) uses fixed physical bin widths by
feature kind: lengths in bins of :attr:`Quantisation.bin_length` metres, angles in
bins of :attr:`Quantisation.bin_angle` degrees on the circle, one bin per category,
and numbers like lengths.  Bins are *centred* on zero (bin ``k`` holds
``[(k - 1/2) w, (k + 1/2) w)``): relations such as "on top of" put relative
coordinates near zero, and a bin edge there would split one goal over two bins.
The angle bin centred on 0 deg is bin 0 and the bins wrap around the circle.

The histograms are never stored as 2-D arrays: with a handful of demonstrations
they are almost empty, and the column of Eq. (6) is the set of demonstrations
whose start bin equals ``bin(s*)``.  Everything is vectorised over features, and
memory is linear in the demonstrations (end bins as labels, :func:`end_bin_labels`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..poses import wrap_angle
from .features import ANGLE, CATEGORY, LENGTH, NUMBER
from .parameters import DEFAULT_BIN_ANGLE, DEFAULT_BIN_LENGTH  # declared with the others


@dataclass(frozen=True)
class Quantisation:
    """Bin widths of the quantisation operator of Eq. (6).

    Parameters
    ----------
    bin_length : float
        Width of a bin of a length feature, in the unit of the poses (metres).
    bin_angle : float
        Width of a bin of an angle feature, in degrees; bins tile the circle, so the
        width is rounded to the nearest divisor of 360 degrees.
    """

    bin_length: float = DEFAULT_BIN_LENGTH
    bin_angle: float = DEFAULT_BIN_ANGLE
    _widths: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self):
        if not (np.isfinite(self.bin_length) and self.bin_length > 0):
            raise ValueError(f"bin_length must be a positive number, got {self.bin_length}")
        if not (np.isfinite(self.bin_angle) and 0 < self.bin_angle <= 360):
            raise ValueError(f"bin_angle must be in (0, 360] degrees, got {self.bin_angle}")

    @property
    def angle_bins(self) -> int:
        """Number of angle bins on the circle."""
        return max(1, int(round(360.0 / self.bin_angle)))

    def widths(self, kinds: np.ndarray) -> np.ndarray:
        """Bin width per feature ``(F,)`` (radians for angles, 1 for categories)."""
        kinds = np.asarray(kinds)
        key = (kinds.shape, kinds.dtype.str, kinds.tobytes())
        if key not in self._widths:  # the same kinds come at every decision
            self._widths[key] = self._widths_of(kinds)
            self._widths[key].flags.writeable = False
        return self._widths[key]

    def _widths_of(self, kinds: np.ndarray) -> np.ndarray:
        out = np.ones(kinds.shape)
        out[(kinds == LENGTH) | (kinds == NUMBER)] = self.bin_length
        out[kinds == ANGLE] = 2 * np.pi / self.angle_bins
        return out

    def bins(self, values: np.ndarray, kinds: np.ndarray) -> np.ndarray:
        """The floor operator of Eq. (6): bin indices of ``values``.

        Parameters
        ----------
        values : ndarray, shape (..., F)
        kinds : ndarray of str, shape (F,)

        Returns
        -------
        ndarray of float, shape (..., F)
            Integral bin indices, NaN where the value is missing.
        """
        values = np.asarray(values, dtype=float)
        kinds = np.asarray(kinds)
        out = np.floor(values / self.widths(kinds) + 0.5)
        angle = kinds == ANGLE
        if angle.any():
            n = self.angle_bins
            turns = wrap_angle(values[..., angle]) * n / (2 * np.pi)
            out[..., angle] = np.floor(turns + 0.5) % n
        category = kinds == CATEGORY
        out[..., category] = values[..., category]
        return out


def end_bin_labels(end_bins: np.ndarray) -> np.ndarray:
    """Which demonstrations end in the same bin of a feature, as one label per end.

    Parameters
    ----------
    end_bins : ndarray, shape (D, F)
        Bins of the demonstrations' end values (NaN where missing).

    Returns
    -------
    ndarray of int64, shape (D, F)
        ``labels[d, i] == labels[e, i]`` exactly when demonstrations ``d`` and ``e``
        end in the same bin of feature ``i``; labels of different features never
        coincide, and a missing end is a bin of its own.  Every label is below
        ``D F``.  Depends on the demonstrations only, so it is computed once in ``fit``
        (``D F`` numbers: the relation of every pair of demonstrations, ``D^2 F``, is
        never formed).
    """
    end_bins = np.asarray(end_bins, dtype=float)
    d, f = end_bins.shape
    by_feature = np.ascontiguousarray(end_bins.T)  # (F, D)
    order = np.argsort(by_feature, axis=1, kind="stable")  # NaN last
    ordered = np.take_along_axis(by_feature, order, axis=1)
    starts = np.ones((f, d), dtype=bool)
    # a new bin wherever the sorted value changes; NaN != NaN, so each missing end is one
    starts[:, 1:] = ordered[:, 1:] != ordered[:, :-1]
    labels = np.empty((f, d), dtype=np.int64)
    np.put_along_axis(labels, order, np.cumsum(starts, axis=None).reshape(f, d) - 1, axis=1)
    return labels.T.copy()


def conditional_column(start_bins: np.ndarray, end_bins: np.ndarray, query_bins: np.ndarray):
    """The demonstrations in the column of ``I_i`` at ``bin(s*)``, with the fallback.

    Parameters
    ----------
    start_bins, end_bins : ndarray, shape (D, F)
        Bins of the demonstrations' start and end values (NaN where missing).
    query_bins : ndarray, shape (..., F)
        Bins of the new start values ``s*``.

    Returns
    -------
    members : ndarray of bool, shape (..., D, F)
        Which demonstrations make up the conditional end distribution of each
        feature: those whose start bin equals the query's, or -- where there are
        none (an empty column, or ``s*`` outside every bin seen) -- all
        demonstrations with a start and an end value.
    fallback : ndarray of bool, shape (..., F)
        True where the fallback was taken.
    """
    valid = ~np.isnan(start_bins) & ~np.isnan(end_bins)
    query = np.asarray(query_bins)[..., None, :]
    column = valid & (start_bins == query)
    fallback = ~column.any(axis=-2)
    members = np.where(fallback[..., None, :], valid, column)
    return members, fallback


def conditional_entropy(members: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """Entropy ``H_i`` of the conditional end distribution, Eq. (7), natural log.

    With ``n`` member demonstrations and ``c_d`` of them sharing demonstration
    ``d``'s end bin, ``H = -sum_bins P ln P = -sum_{d member} (1/n) ln(c_d / n)``:
    each bin of count ``c`` appears ``c`` times with weight ``1/n``.

    Parameters
    ----------
    members : ndarray of bool, shape (..., D, F)
        From :func:`conditional_column`.
    labels : ndarray of int, shape (D, F)
        From :func:`end_bin_labels`.

    Returns
    -------
    ndarray, shape (..., F)
        NaN for a feature with no member demonstration.
    """
    members = np.asarray(members, dtype=bool)
    n = members.sum(axis=-2)
    weights = members / np.maximum(n, 1)[..., None, :]  # all 0 where there is no member
    return np.where(n > 0, weighted_entropy(weights, labels), np.nan) + 0.0


def weighted_entropy(weights: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """Entropy of an end distribution given as weights on demonstrations.

    Demonstration ``d`` carries probability ``w_d`` on its end bin, so a bin's
    probability is ``P_d = sum_{e in d's bin} w_e`` and
    ``H = -sum_bins P ln P = -sum_d w_d ln P_d`` (Eq. 7).

    Parameters
    ----------
    weights : ndarray, shape (..., D, F)
        Non-negative, summing to 1 over ``D`` for every feature.
    labels : ndarray of int, shape (D, F)
        The end bins, from :func:`end_bin_labels`.

    Returns
    -------
    ndarray, shape (..., F)

    Notes
    -----
    Memory and work are linear in the demonstrations (``... D F``).  Each bin's
    probability is summed over its demonstrations in their order, starting from 0
    (one :func:`numpy.bincount` over every bin of every feature and scene): the
    same sums, to the bit, as the product of the weights with the 0/1 matrix of
    demonstrations ending in the same bin that this replaces.
    """
    weights = np.asarray(weights, dtype=np.float64)
    labels = np.asarray(labels)
    d, f = labels.shape
    bins = int(labels.max(initial=-1)) + 1
    flat = weights.reshape(-1, d, f)
    index = labels + (np.arange(len(flat), dtype=np.int64) * bins)[:, None, None]
    sums = np.bincount(index.ravel(), weights=flat.ravel(), minlength=len(flat) * bins)
    mass = sums[index].reshape(weights.shape)
    with np.errstate(divide="ignore", invalid="ignore"):
        terms = np.where(weights > 0, weights * np.log(mass), 0.0)
    # rounding leaves +-1e-16 where the distribution is a single bin: that is 0
    entropy = -terms.sum(axis=-2)
    return np.where(entropy < 1e-12, 0.0, entropy)


def smoothed_weights(members: np.ndarray, valid: np.ndarray, smoothing: float) -> np.ndarray:
    """The column of Eq. (6) smoothed towards the end distribution of all demonstrations.

    A symmetric Dirichlet-style prior whose mean is the marginal end distribution:
    ``P(e | s*) = (c_column(e) + a P_all(e)) / (n_column + a)`` with pseudo-count
    ``a = smoothing``.  A column holding a single demonstration no longer has zero
    entropy unless every demonstration ends in the same bin.  ``a = 0`` is the
    paper's estimate (with its fallback, which ``members`` already carries).

    Parameters
    ----------
    members : ndarray of bool, shape (..., D, F)
        From :func:`conditional_column`.
    valid : ndarray of bool, shape (D, F)
        Demonstrations with both a start and an end value.
    smoothing : float

    Returns
    -------
    ndarray, shape (..., D, F)
        Weights summing to 1 over ``D`` (0 where a feature has no data).
    """
    members = np.asarray(members, dtype=float)
    valid = np.asarray(valid, dtype=float)
    n = members.sum(axis=-2, keepdims=True)
    n_all = valid.sum(axis=0, keepdims=True)
    prior = valid / np.maximum(n_all, 1.0)  # 0 for a feature with no data
    denominator = n + smoothing * (n_all > 0)
    # (where the denominator is 0 the numerator is 0 too)
    return (members + smoothing * prior) / np.where(denominator > 0, denominator, 1.0)


def unseen_as_outcomes(valid: np.ndarray, labels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every demonstration as evidence: one not seen counts as an outcome of its own.

    The entropy of Eq. (7) estimated from ``n`` demonstrations is at most ``ln n``, so
    a feature of an entity that is missing from some demonstrations (a plate in two
    of five) looks more certain than one seen in all of them, by its support alone.
    This estimator puts every feature on the same ``D`` demonstrations: one in which
    the feature has no end value is taken to end in a bin of its own, unlike every
    other -- the least committal guess about where it would have ended, and the limit
    of a Dirichlet-process prior with a vague base measure, under which an unseen
    outcome almost surely falls in a new bin.  So a missing demonstration weighs
    exactly like one that disagrees with all the others; a feature seen in every
    demonstration is unchanged.  (One seen at its end but not at its start keeps its
    end bin.)

    Parameters
    ----------
    valid : ndarray of bool, shape (D, F)
        Demonstrations with both a start and an end value.
    labels : ndarray of int, shape (D, F)
        From :func:`end_bin_labels`.

    Returns
    -------
    support : ndarray of bool, shape (D, F)
        Every demonstration (the ``valid`` argument of :func:`smoothed_weights`
        and the members of the fallback of :func:`conditional_column`).
    labels : ndarray of int, shape (D, F)
        The end bins, each missing end in a bin of its own (as
        :func:`end_bin_labels` already numbers them).
    """
    valid = np.asarray(valid, dtype=bool)
    return np.ones_like(valid), labels


def log_likelihood(entropies: np.ndarray, axis: int = -1) -> np.ndarray:
    """``ln p = ln prod_i exp(-H_i) = -sum_i H_i``, Eq. (8)."""
    return -np.sum(entropies, axis=axis)
