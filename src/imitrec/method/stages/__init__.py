"""The paper's method as a pipeline of named stages, built once by ``fit``.

Each stage is a frozen dataclass of its own settings -- the hyper-parameters it reads,
read nowhere else (:data:`~imitrec.method.parameters.PARAMETERS` names the stage of
each) -- whose ``fit`` returns a typed result, itself frozen:

1. :class:`~.preprocessing.Preprocessing` -> :class:`~.preprocessing.Prepared`: held
   objects, property roles, demonstrated grasps, denoising, round objects;
2. :class:`~.candidates.CandidateSpace` -> :class:`~.candidates.CandidateSet`: templates
   instantiated, the filters, the experts' recommendation (Eq. 9), ``Theta``;
3. :class:`~.feature_model.FeatureModel` -> :class:`~.feature_model.Features`: Eq. (5)
   at every start and end, the bins of Eq. (6), fixed or scaled;
4. :class:`~.entropy.EntropyModel` -> :class:`~.entropy.Entropies`: Eq. (6-7) for a new
   start (pseudo-count, fair support);
5. :class:`~.selection.Selection`: a batch of scenes scored, Eq. (8-10), into a
   :class:`~.selection.ScoredBatch`, and the choice, Eq. (11) (the oracle's
   :class:`~.selection.ForcedSelection`: the true candidate);
6. :class:`~.nearest.NearestDemonstration` -> :class:`~.nearest.Nearest`: Eq. (12)'s
   distance, with context;
7. :class:`~.goal.GoalEstimator` -> :class:`~.goal.Goals`: the goal mapped from the
   nearest demonstration, or the agreeing ones' mean, or their regression;
8. :class:`~.trajectory.TrajectoryModel` -> :class:`~.trajectory.Trajectories`: the
   nearest demonstration's track mapped, warped and smoothed.

:class:`Stages` holds the eight; :class:`~imitrec.method.fitted.FittedModel` their
results (the estimator's public read, ``fitted_``).
"""

from __future__ import annotations

from dataclasses import dataclass

from .candidates import CandidateSpace
from .entropy import EntropyModel
from .feature_model import FeatureModel
from .goal import GoalEstimator
from .nearest import NearestDemonstration
from .preprocessing import Preprocessing
from .selection import Selection
from .trajectory import TrajectoryModel


@dataclass(frozen=True)
class Stages:
    """The stages of one estimator, in the order ``fit`` runs them."""

    preprocessing: Preprocessing
    candidates: CandidateSpace
    features: FeatureModel
    entropy: EntropyModel
    selection: Selection
    nearest: NearestDemonstration
    goal: GoalEstimator
    trajectory: TrajectoryModel


__all__ = ["Stages"]
