"""Model selection, Eq. (10)-(11).

For every candidate ``T_i`` of ``Theta`` that the new scene can instantiate:

.. math:: \\beta_i = -2 \\ln p(f^*_{t_s} \\mid \\hat\\Phi_i) - \\alpha L_i \\ln |D|

and the chosen candidate is :math:`\\arg\\min_i \\beta_i`.  The first term is the fit
(Eq. 8 over the candidate's features), the second rewards templates with more
features, weighted by ``alpha``.

Tie-breaking (deterministic, invariant to renaming entities and reordering
demonstrations): scores are compared after rounding to 1e-9; among equal scores the
candidate with more dimensions ``L`` wins, then the template earlier in the library,
then the binding earlier in the entities' declaration order.
"""

from __future__ import annotations

import numpy as np

DEFAULT_ALPHA = 0.5


def model_selection_score(
    log_likelihood: np.ndarray, dimensions: np.ndarray, n_demonstrations: int, alpha: float
) -> np.ndarray:
    """``beta = -2 ln p - alpha L ln|D|``, Eq. (10), for arrays of candidates."""
    return -2.0 * np.asarray(log_likelihood) - alpha * np.asarray(dimensions) * np.log(
        n_demonstrations
    )


def ranking(beta: np.ndarray, dimensions: np.ndarray, order: np.ndarray) -> np.ndarray:
    """Candidate indices best first, Eq. (11) with the documented tie-breaking.

    Parameters
    ----------
    beta : ndarray, shape (..., C)
        Scores (of one scene, or of several along leading axes); NaN (a candidate
        the scene cannot instantiate) ranks last.
    dimensions : ndarray, shape (C,)
    order : ndarray, shape (C,)
        The candidates' position in library-then-declaration order.

    Returns
    -------
    ndarray of int, shape (..., C)
        Every scene's candidates, best first.
    """
    key = np.where(np.isnan(beta), np.inf, np.round(beta, 9))
    shape = key.shape
    return np.lexsort(
        (np.broadcast_to(order, shape), np.broadcast_to(-np.asarray(dimensions), shape), key)
    )


def uninformative_features(
    features, start_values: np.ndarray, end_values: np.ndarray, widths: np.ndarray
) -> np.ndarray:
    """Features that tell no frame from another: Eq. (10)'s ``L`` should not count them.

    A pose feature ``function(entity | reference)`` is uninformative when the same
    ``function`` of the same ``entity`` stays within one bin width, at the start and
    at the end of every demonstration, in *every* reference frame the features
    measure it in (the roll and pitch of an object standing upright, under marker
    noise; the height of a drawing in its plane).  Its entropy is zero in every
    candidate alike, so rewarding it with ``alpha ln|D|`` would reward a template for
    its number of poses alone.  A
    function that varies in one frame is informative in all of them: the frame in
    which it stays constant is then the relation the demonstrations show.

    Parameters
    ----------
    features : sequence of Feature, length F
        The feature table's columns.
    start_values, end_values : ndarray, shape (N, F)
        The features at the demonstrations' starts and ends (NaN: not seen).
    widths : ndarray, shape (F,)
        Every column's bin width (metres or radians): a range under it is one value
        to the quantisation of Eq. (7)-(8).

    Returns
    -------
    ndarray of bool, shape (F,)
        True for the uninformative columns; properties and features no
        demonstration saw are never uninformative.
    """
    values = np.concatenate([start_values, end_values])
    seen = ~np.isnan(values)
    with np.errstate(invalid="ignore"):
        lowest = np.where(seen, values, np.inf).min(axis=0)
        highest = np.where(seen, values, -np.inf).max(axis=0)
    constant = seen.any(axis=0) & (highest - lowest < widths)
    groups: dict[tuple[str, str], list[int]] = {}
    for j, f in enumerate(features):
        if not f.is_property:
            groups.setdefault((f.function, f.entity), []).append(j)
    out = np.zeros(len(features), dtype=bool)
    for columns in groups.values():
        if constant[columns].all():
            out[columns] = True
    return out
