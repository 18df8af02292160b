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

import copy

from ..errors import InputError, place
from ..method.decision import Decision
from ..method.robust import RobustWhatToImitate
from ..method.what_to_imitate import BATCH_ELEMENTS
from ..scene import DemonstrationSet, Scene


class Oracle(RobustWhatToImitate):
    """``robust`` with the choice among ``Theta`` forced to one given candidate.

    Parameters
    ----------
    template : str
        The true template's name.
    binding : dict of str to str
        Its true binding (the ``robot`` role, if given, is ignored).
    **params
        Options of :class:`~imitrec.method.robust.RobustWhatToImitate`.
    """

    name = "oracle"

    def __init__(self, template: str, binding: dict[str, str], **params):
        super().__init__(**params)
        self.template = template
        self.binding = binding

    def fit(self, demonstrations: DemonstrationSet) -> Oracle:
        super().fit(demonstrations)
        if self._add_true_candidate(demonstrations.source):
            self._fit_features()
        return self

    @classmethod
    def from_fitted(
        cls, robust: RobustWhatToImitate, template: str, binding: dict[str, str]
    ) -> Oracle:
        """The oracle of the demonstrations ``robust`` was fitted on, without fitting again.

        The same as ``Oracle(template, binding, **params).fit(demonstrations)`` for
        ``robust = RobustWhatToImitate(**params).fit(demonstrations)``: everything
        ``fit`` learns before the features (held objects, denoising, roles, ``Theta``
        and the experts' ratings) is ``robust``'s, shared, not copied; the features
        and the context (which holds the true candidate's frames here) are fitted
        anew.  ``robust`` is not changed.
        """
        oracle = copy.copy(robust)
        oracle.__class__ = cls
        oracle.template, oracle.binding = template, binding
        oracle._add_true_candidate(robust.demonstrations_.source)
        oracle._fit_features()
        return oracle

    def _add_true_candidate(self, source: str) -> bool:
        """Find the true candidate in ``Theta`` (``true_candidate_``), adding it to the
        recommended ones if no expert recommends it; True if it was added."""
        wanted = {k: v for k, v in self.binding.items() if k != "robot"}
        aliases = getattr(self, "aliases_", {})
        for candidate in self.all_candidates_:
            bound = {k: v for k, v in candidate.binding.items() if k != "robot"}
            # an object bound by a rule of its properties (``X`` = "color=red") is named by
            # the rule, as the scenario names the true binding
            ruled = {k: aliases[v].name if v in aliases else v for k, v in bound.items()}
            if candidate.template.name == self.template and wanted in (bound, ruled):
                break
        else:
            raise InputError(
                source, "", f"the oracle's candidate {self.template}{wanted} does not exist"
            )
        added = candidate not in self.candidates_
        if added:  # no expert recommends it: add it
            self.candidates_ = [*self.candidates_, candidate]
            self.candidate_experts_ = [*self.candidate_experts_, ["oracle"]]
        self.true_candidate_ = self.candidates_.index(candidate)
        return added

    def _context_exclusions(self, candidates):
        """Only the entities that are not frames (the gripper, the held object): the
        frames' arrangement relative to each other is context too."""
        return candidates.bound() & ~candidates.framed()

    def reproduce(self, scene: Scene) -> Decision:
        """The true candidate's decision (``robust``'s reproduction) for ``scene``."""
        scored = self.score(scene)
        if self.true_candidate_ not in set(int(c) for c in scored["ranking"]):
            raise self._cannot_explain(scene)
        return self.reproduce_candidate(scene, scored, self.true_candidate_)

    def _cannot_explain(self, scene: Scene) -> InputError:
        return InputError(
            scene.source,
            place(scene.where, "poses"),
            f"the oracle's candidate {self.template} cannot explain this scene",
        )

    def _reproduce_each(self, scenes: list[Scene]) -> list:
        """:meth:`reproduce` of every scene, in chunks scored at once (``score_many``)
        and the true candidate reproduced for the whole chunk (``_reproduce_group``):
        the same decisions and errors as scene by scene."""
        size = max(1, BATCH_ELEMENTS // max(1, self.start_values_.size))
        c = self.true_candidate_
        out: list = []
        for start in range(0, len(scenes), size):
            chunk = scenes[start : start + size]
            batch, rows = self.score_many(chunk)
            results: list = list(rows)
            members = []
            for i, row in enumerate(rows):
                if isinstance(row, InputError):
                    continue
                if batch["valid"][row, c]:
                    members.append(i)
                else:
                    results[i] = self._cannot_explain(chunk[i])
            if members:
                decided = self._reproduce_group(
                    c, [chunk[i] for i in members], batch, [rows[i] for i in members]
                )
                for i, decision in zip(members, decided, strict=True):
                    results[i] = decision
            out += results
        return out
