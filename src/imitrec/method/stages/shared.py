"""The stages after preprocessing, shared between fits of one set of demonstrations.

Within :func:`~imitrec.method.stages.preprocessing.shared_preprocessing` (the evaluation
fits every method and every ablation variant on one subset, one after another), fits
that preprocess the set alike also make the same candidate space where its settings are
equal, and from the very same candidates the same feature model and nearest
demonstration's context where theirs are: each is made once, kept with the
preprocessing results (:data:`~imitrec.method.stages.preprocessing.SHARED`), and every
fit gets a copy of its own (its lists; the feature table, whose codes of categories grow
with the scenes a fit decides).  Outside a block every stage is fitted as it is.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

from .candidates import CandidateSet
from .feature_model import Features
from .nearest import Nearest
from .preprocessing import SHARED, Prepared


class Same:
    """An earlier result in the settings of a shared one, compared by identity."""

    __slots__ = ("result",)

    def __init__(self, result: object):
        self.result = result

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Same) and other.result is self.result

    __hash__ = None  # type: ignore[assignment]


def shared_result(demonstrations, settings, make: Callable, copy: Callable) -> tuple:
    """``copy`` of the result kept for ``demonstrations`` (the very set) and equal
    ``settings``, else of ``make()``, which is kept; and the result kept (which no fit
    sees, so that no fit's use of its copy reaches another's).  Outside a block:
    ``make()``, twice."""
    if not SHARED.active:
        made = make()
        return made, made
    kept = SHARED.get(demonstrations, settings)
    if kept is None:
        kept = make()
        SHARED.keep(demonstrations, settings, kept)
    return copy(kept), kept


def candidate_space(stages, demonstrations, prepared: Prepared) -> CandidateSet:
    """Stage 2 of ``stages`` on ``prepared`` (``demonstrations`` preprocessed)."""
    grasped, released = demonstrations.grasped, demonstrations.released
    settings = ("candidates", stages.preprocessing, stages.candidates, grasped, released)
    candidates, _ = shared_result(
        demonstrations,
        settings,
        lambda: stages.candidates.fit(prepared, grasped, released),
        lambda kept: replace(
            kept,
            all=list(kept.all),
            theta=list(kept.theta),
            experts=[list(e) for e in kept.experts],
        ),
    )
    return candidates


def features_and_nearest(
    stages, prepared: Prepared, candidates: CandidateSet
) -> tuple[Features, Nearest]:
    """Stages 3 and 6 of ``stages``, fitted from the very ``candidates`` (the same candidate
    space's result and ``Theta``)."""
    theta = (Same(candidates.arrays), tuple(candidates.theta))
    features, made = shared_result(
        prepared.demonstrations,
        ("features", stages.features, *theta),
        lambda: stages.features.fit(prepared, candidates),
        lambda kept: replace(
            kept, features=list(kept.features), names=list(kept.names), table=kept.table.copy()
        ),
    )
    nearest, _ = shared_result(
        prepared.demonstrations,
        ("nearest", stages.nearest, Same(made), *theta),
        lambda: stages.nearest.fit(prepared, features, candidates),
        lambda kept: replace(kept, names=list(kept.names)),
    )
    return features, nearest
