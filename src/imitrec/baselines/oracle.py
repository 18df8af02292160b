"""``oracle``: the true relation, reproduced as well as the project can.

An upper bound on what choosing a template can achieve: the scenario names the
template and binding that truly explain the action, and this method reproduces
that candidate with the best reproduction there is -- ``robust``'s (the nearest
demonstration in context, the goals of every agreeing demonstration combined and
regressed, denoised poses, the grasp prior), with one addition: the context in
which the nearest demonstration is sought holds the arrangement of the true
candidate's own frames too (the fork relative to the plate, for a cup placed
relative to both), which ``robust`` leaves out of a candidate's context.  A
two-sided goal then never copies a demonstration made with the frames the other
way round.

For evaluation only -- a real user has no oracle.
"""

from __future__ import annotations

from dataclasses import replace

from ..errors import InputError
from ..method.robust import RobustWhatToImitate
from ..method.stages import Stages
from ..method.stages.candidates import CandidateSet
from ..method.stages.preprocessing import Prepared
from ..method.stages.selection import ForcedSelection


class Oracle(RobustWhatToImitate):
    """``robust`` with its selection stage forced to one given candidate.

    The stages are ``robust``'s but two: the selection is a
    :class:`~imitrec.method.stages.selection.ForcedSelection` of the true candidate
    (added to ``Theta`` if no expert recommends it), and the nearest demonstration's
    context holds the candidate's own frames too.

    Parameters
    ----------
    template : str
        The true template's name.
    binding : dict of str to str
        Its true binding (the ``robot`` role, if given, is ignored).
    **params
        Options of :class:`~imitrec.method.robust.RobustWhatToImitate`.

    Attributes
    ----------
    true_candidate_ : int
        The true candidate's index in ``Theta``.
    """

    name = "oracle"

    def __init__(self, template: str, binding: dict[str, str], **params):
        super().__init__(**params)
        self.template = template
        self.binding = binding

    def stages(self) -> Stages:
        """``robust``'s stages; the frames are context too (the true candidate is forced
        once ``Theta`` is known, :meth:`_fit_rest`)."""
        stages = super().stages()
        return replace(stages, nearest=replace(stages.nearest, frames_in_context=True))

    @classmethod
    def from_fitted(
        cls, robust: RobustWhatToImitate, template: str, binding: dict[str, str]
    ) -> Oracle:
        """The oracle of the demonstrations ``robust`` was fitted on, without fitting again.

        The same as ``Oracle(template, binding, **params).fit(demonstrations)`` for
        ``robust = RobustWhatToImitate(**params).fit(demonstrations)``: the stages before
        the features (preprocessing, the candidate space) are ``robust``'s results,
        shared, not copied; the later ones are fitted anew.  ``robust`` is not changed.
        """
        oracle = cls(template, binding, **robust.get_params())
        fitted = robust.fitted_
        return oracle._fit_rest(oracle.stages(), fitted.prepared, fitted.candidates)

    def _fit_rest(self, stages: Stages, prepared: Prepared, candidates: CandidateSet):
        candidate = self._true_candidate(prepared, candidates)
        candidates = candidates.with_candidate(candidate, "oracle")
        self.true_candidate_ = candidates.theta.index(candidate)
        chosen = stages.selection
        selection = ForcedSelection(
            chosen.alpha,
            chosen.tilt_reward,
            chosen.contact_ties,
            candidate=self.true_candidate_,
            template=self.template,
        )
        return super()._fit_rest(replace(stages, selection=selection), prepared, candidates)

    def _true_candidate(self, prepared: Prepared, candidates: CandidateSet):
        """The true candidate among every instantiated one."""
        wanted = {k: v for k, v in self.binding.items() if k != "robot"}
        aliases = prepared.roles.aliases
        for candidate in candidates.all:
            bound = {k: v for k, v in candidate.binding.items() if k != "robot"}
            # an object bound by a rule of its properties (``X`` = "color=red") is named by
            # the rule, as the scenario names the true binding
            ruled = {k: aliases[v].name if v in aliases else v for k, v in bound.items()}
            if candidate.template.name == self.template and wanted in (bound, ruled):
                return candidate
        source = prepared.demonstrations.source
        raise InputError(
            source, "", f"the oracle's candidate {self.template}{wanted} does not exist"
        )
