"""What reproduction returns: the decision for a scene (SPEC section 3).

Its document, ``imitrec/decision@1``, is written with the file formats
(:func:`~imitrec.encoding.decision_document`, :func:`~imitrec.encoding.decision_json`);
this module knows nothing of files.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..poses import continuous_quaternions


@dataclass
class FeatureScore:
    """One feature of a candidate: its name and conditional entropy ``H_i`` (Eq. 7)."""

    name: str
    entropy: float
    fallback: bool = False  # the empty-column fallback was taken (Eq. 8's note)


@dataclass
class CandidateScore:
    """A scored candidate: ``score`` is ``beta`` of Eq. (10), ``log_likelihood`` is Eq. (8)."""

    template: str
    binding: dict[str, str]
    score: float
    log_likelihood: float
    dimensions: int
    features: list[FeatureScore]
    experts: list[str] = field(default_factory=list)
    #: Roles bound by a rule over properties -> the rule (``color=red``); the binding
    #: names the object the rule took in the scene.
    rules: dict[str, str] = field(default_factory=dict)

    def label(self) -> str:
        free = ", ".join(
            f"{k}={v}" + (f" [{self.rules[k]}]" if k in self.rules else "")
            for k, v in self.binding.items()
            if k not in ("gripper", "held")
        )
        return f"{self.template}({free})" if free else self.template


class LazyCandidates(Sequence):
    """The candidate scores of a decision, built on first use.

    Most callers of ``reproduce`` (a robot's loop, the evaluation) look at the choice
    and the goal only; with many objects ``Theta`` holds thousands of candidates.
    ``build`` is called at most once.  Pickles as a plain list.
    """

    def __init__(self, build: Callable[[], list[CandidateScore]]):
        self._build: Callable[[], list[CandidateScore]] | None = build
        self._items: list[CandidateScore] | None = None

    def _list(self) -> list[CandidateScore]:
        if self._items is None:
            self._items = list(self._build())
            self._build = None
        return self._items

    def __getitem__(self, index):
        return self._list()[index]

    def __len__(self) -> int:
        return len(self._list())

    def __eq__(self, other) -> bool:
        return isinstance(other, Sequence) and self._list() == list(other)

    def __repr__(self) -> str:
        return repr(self._list())

    def __reduce__(self):
        return list, (self._list(),)


class LazyTrajectory(Mapping):
    """A decision's trajectory (entity -> poses ``(T, 7)``), mapped and warped on first use.

    The evaluation judges the goal only; the trajectory is built when someone reads
    it.  ``build`` is called at most once.  Every track's quaternions are made
    sign-continuous (:func:`~imitrec.poses.continuous_quaternions`; ``continuous``:
    ``build`` gives them so already).  Pickles as a plain dict.
    """

    def __init__(self, build: Callable[[], dict[str, np.ndarray]], continuous: bool = False):
        self._build: Callable[[], dict[str, np.ndarray]] | None = build
        self._items: dict[str, np.ndarray] | None = None
        self._continuous = continuous

    def _dict(self) -> dict[str, np.ndarray]:
        if self._items is None:
            # q and -q are one rotation: hand out sign-continuous tracks
            built = self._build()
            if not self._continuous:
                built = {k: continuous_quaternions(v) for k, v in built.items()}
            self._items = built
            self._build = None
        return self._items

    def __getitem__(self, name: str) -> np.ndarray:
        return self._dict()[name]

    def __iter__(self):
        return iter(self._dict())

    def __len__(self) -> int:
        return len(self._dict())

    def __repr__(self) -> str:
        return repr(self._dict())

    def __reduce__(self):
        return dict, (self._dict(),)


@dataclass
class Decision:
    """The decision for one scene.

    Attributes
    ----------
    goal : dict of str to ndarray, shape (7,)
        The goal pose of the end effector (and of the held object).
    times : ndarray, shape (T,)
        Seconds from the start of the reproduction.
    trajectory : mapping of str to ndarray, shape (T, 7)
        Per moving entity, its pose along the reproduced trajectory (a dict, or
        :class:`LazyTrajectory` built on first use).
    candidates : sequence of CandidateScore
        Every candidate scored, best first; ``candidates[0]`` is the choice (a
        list, or :class:`LazyCandidates` built on first use).
    goal_sources : list of str
        The demonstrations whose mapped goals make the goal (``[demonstration]``
        in the paper; every agreeing one in ``robust``).  Not in the decision file.
    rules : dict of str to str
        Roles bound by a rule over properties (``robust``) -> the rule
        (``color=red``); ``binding`` names the object it took in the scene.
        In the decision file as ``"rules"`` when not empty.
    goal_penalty : float or None
        ``robust``'s goal regression: the ridge penalty chosen (``lambda / N``),
        ``inf`` when the goals were simply averaged, None when not regressed.
    """

    method: str
    template: str
    binding: dict[str, str]
    score: float
    demonstration: str
    goal: dict[str, np.ndarray]
    times: np.ndarray
    trajectory: Mapping[str, np.ndarray]
    candidates: Sequence[CandidateScore]
    goal_sources: list[str] = field(default_factory=list)
    goal_penalty: float | None = None
    rules: dict[str, str] = field(default_factory=dict)

    @property
    def chosen(self) -> CandidateScore:
        return self.candidates[0]
