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


@dataclass(frozen=True)
class CandidateRows:
    """A scene's candidate scores as the arrays they are listed from (:meth:`scores`).

    Attributes
    ----------
    names : sequence of str
        The ``F`` feature names.
    entropy : ndarray, shape (F,)
        Every feature's ``H_i`` in the scene (Eq. 7).
    fallback : ndarray of bool, shape (F,)
        Where the empty-column fallback was taken (Eq. 8's note).
    score, log_likelihood : ndarray, shape (C,)
        Every candidate's ``beta`` (Eq. 10) and log-likelihood (Eq. 8).
    order : ndarray of int, shape (R,)
        The candidates the scene can instantiate, best first.
    parts : sequence of tuple
        Per candidate of ``Theta``: ``(template name, binding or None, dimensions,
        feature columns, experts)``, the binding None where a rule binds a role.
    bind : callable
        ``bind(c)``: candidate ``c``'s binding in the scene and its roles bound by rule.
    """

    names: Sequence[str]
    entropy: np.ndarray
    fallback: np.ndarray
    score: np.ndarray
    log_likelihood: np.ndarray
    order: np.ndarray
    parts: Sequence[tuple]
    bind: Callable[[int], tuple[dict, dict]]

    def binding(self, c: int) -> tuple[dict[str, str], dict[str, str]]:
        """Candidate ``c``'s roles -> the scene's objects, and its roles bound by rule."""
        binding = self.parts[c][1]
        return self.bind(c) if binding is None else (dict(binding), {})

    def scores(self) -> list[CandidateScore]:
        """Every candidate of :attr:`order`, scored, best first."""
        # one FeatureScore per feature, shared by every candidate that has the feature
        features = list(
            map(FeatureScore, self.names, self.entropy.tolist(), self.fallback.tolist())
        )
        beta, log_likelihood = self.score.tolist(), self.log_likelihood.tolist()
        out = []
        for c in self.order.tolist():
            template, _, dimensions, columns, experts = self.parts[c]
            binding, rules = self.binding(c)
            out.append(
                CandidateScore(
                    template=template,
                    binding=binding,
                    rules=rules,
                    score=beta[c],
                    log_likelihood=log_likelihood[c],
                    dimensions=dimensions,
                    features=list(map(features.__getitem__, columns)),
                    experts=experts,
                )
            )
        return out


class LazyCandidates(Sequence):
    """The candidate scores of a decision, built on first use.

    Most callers of ``reproduce`` (a robot's loop, the evaluation) look at the choice
    and the goal only; with many objects ``Theta`` holds thousands of candidates.
    ``build`` (called at most once) gives the list, or the :class:`CandidateRows` it is
    listed from (:meth:`rows`: what the decision's JSON is written from).  Pickles as a
    plain list.
    """

    def __init__(self, build: Callable[[], list[CandidateScore] | CandidateRows]):
        self._build: Callable[[], list[CandidateScore] | CandidateRows] | None = build
        self._rows: CandidateRows | None = None
        self._items: list[CandidateScore] | None = None

    def rows(self) -> CandidateRows | None:
        """The arrays the candidates are listed from; None where ``build`` gave a list."""
        if self._build is not None:
            built = self._build()
            self._build = None
            if isinstance(built, CandidateRows):
                self._rows = built
            else:
                self._items = list(built)
        return self._rows

    def _list(self) -> list[CandidateScore]:
        if self._items is None:
            rows = self.rows()  # a build that gives a list sets it
            if self._items is None and rows is not None:
                self._items = rows.scores()
        return self._items  # type: ignore[return-value]

    def __getitem__(self, index):
        return self._list()[index]

    def __iter__(self):
        return iter(self._list())  # not Sequence's, which calls __getitem__ per item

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
