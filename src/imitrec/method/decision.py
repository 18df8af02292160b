"""What reproduction returns: the ``imitrec/decision@1`` document (SPEC section 3)."""

from __future__ import annotations

from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..encoding import dumps_json, encoded_samples, trajectory_samples
from ..files import DECISION_FORMAT, pose_to_dict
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

    def to_dict(self) -> dict[str, Any]:
        return {
            "template": self.template,
            "binding": dict(self.binding),
            "score": float(self.score),
            "log_likelihood": float(self.log_likelihood),
            "dimensions": int(self.dimensions),
            "features": [
                {"name": f.name, "entropy": float(f.entropy), "fallback": bool(f.fallback)}
                for f in self.features
            ],
            "experts": list(self.experts),
        } | ({"rules": dict(self.rules)} if self.rules else {})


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


def document_fields(
    parts: Sequence[tuple[str, Callable[[], Any]]], fields: Collection[str] | None
) -> dict[str, Any]:
    """A document of ``parts`` in their order, only those named in ``fields`` (None: all).

    Each part is ``(name, compute)``; a part left out is never computed, so a compact
    decision does not map its trajectory nor list its candidates.
    """
    keep = (lambda name: True) if fields is None else set(fields).__contains__
    return {name: compute() for name, compute in parts if keep(name)}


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

    def to_dict(
        self, fields: Collection[str] | None = None, *, encoded: bool = False
    ) -> dict[str, Any]:
        """The ``imitrec/decision@1`` document, or only its ``fields`` (compact).

        Parameters
        ----------
        fields : collection of str, optional
            Names of :data:`~imitrec.encoding.DECISION_FIELDS` to keep, in the document's order
            whatever their order here; None keeps all.  A field left out is not
            computed (the trajectory is not mapped, the candidates not listed).
        encoded : bool
            The trajectory as its JSON text (an ``orjson.Fragment`` that
            :func:`~imitrec.encoding.dumps_line` writes as it is, see
            :func:`~imitrec.encoding.samples_json`) instead of its samples: the
            same line of JSON, faster.
        """
        trajectory = self._trajectory_fragment if encoded else self._trajectory_samples
        parts: list[tuple[str, Callable[[], Any]]] = [
            ("format", lambda: DECISION_FORMAT),
            ("method", lambda: self.method),
            ("template", lambda: self.template),
            ("binding", lambda: dict(self.binding)),
        ]
        if self.rules:
            parts.append(("rules", lambda: dict(self.rules)))
        parts += [
            ("score", lambda: float(self.score)),
            ("demonstration", lambda: self.demonstration),
            ("goal", lambda: {name: pose_to_dict(pose) for name, pose in self.goal.items()}),
            ("trajectory", trajectory),
            ("candidates", lambda: [c.to_dict() for c in self.candidates]),
        ]
        return document_fields(parts, fields)

    def to_json(self, fields: Collection[str] | None = None) -> bytes:
        """The document as one line of JSON in UTF-8 (no line break), the text of
        ``dumps_line(self.to_dict(fields))``,
        the trajectory written from its arrays."""
        return dumps_json(self.to_dict(fields, encoded=True))

    def _trajectory_samples(self) -> list[dict[str, Any]]:
        """The trajectory as the document's samples ``{"time", "poses"}``."""
        return trajectory_samples(self.times, self.trajectory)

    def _trajectory_fragment(self) -> Any:
        """The trajectory's samples as JSON text (``orjson.Fragment``), or as the samples
        where :func:`~imitrec.encoding.samples_json` leaves them to :func:`dumps_line`."""
        return encoded_samples(self.times, self.trajectory)
