"""``oracle``: the paper's reproduction with the true candidate forced.

The upper bound of what choosing a template can achieve: the scenario names the
template and binding that truly explain the action, and this method skips the
recommender and the model selection to reproduce that candidate (Eq. 12 as in the
paper).  For evaluation only -- a real user has no oracle.
"""

from __future__ import annotations

from ..errors import InputError
from ..method.what_to_imitate import WhatToImitate
from ..scene import DemonstrationSet


class Oracle(WhatToImitate):
    """The paper's method with ``Theta`` replaced by one given candidate."""

    name = "oracle"

    def __init__(self, template: str, binding: dict[str, str], **params):
        super().__init__(**params)
        self.template = template
        self.binding = binding

    def fit(self, demonstrations: DemonstrationSet) -> Oracle:
        super().fit(demonstrations)
        wanted = {k: v for k, v in self.binding.items() if k != "robot"}
        for candidate in self.all_candidates_:
            bound = {k: v for k, v in candidate.binding.items() if k != "robot"}
            if candidate.template.name == self.template and bound == wanted:
                self.candidates_ = [candidate]
                self.candidate_experts_ = [["oracle"]]
                self._fit_features()
                return self
        raise InputError(
            demonstrations.source,
            "",
            f"the oracle's candidate {self.template}{wanted} does not exist",
        )
