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
