"""What planning a whole task returns: the steps' decisions, and the document of the whole.

The document is an ``imitrec/decision@1`` whose fields describe the whole task
and which adds ``"steps"``, one decision document per step with ``"step"`` (its
number, from 1), ``"held"`` and ``"grip"``:

* ``template`` -- the steps' templates in order, joined by ``" > "``;
* ``binding`` -- the roles bound to the same entity in every step that has them;
* ``score`` -- the sum of the steps' scores (each ``beta`` of Eq. 10);
* ``demonstration`` -- the demonstrations reproduced, in order of first use,
  joined by ``", "``;
* ``goal`` -- the last step's goal;
* ``trajectory`` -- the steps' trajectories one after the other, the times running
  on (a step's first sample, its predecessor's last, is not repeated);
* ``candidates`` -- empty: each step lists its own.
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from ..encoding import dumps_json, samples_json, trajectory_samples
from ..files import DECISION_FORMAT, pose_to_dict
from ..method.decision import Decision, document_fields
from ..scene import Scene

Grip = Literal["close", "open"]


@dataclass
class Step:
    """One step of a plan: a point-to-point decision, what is held, what the gripper does.

    Attributes
    ----------
    number : int
        1-based position of the step in the task.
    decision : Decision
        The step's decision, as a single action's.
    held : str or None
        The object held during the step (carrying), None when reaching.
    grip : {"close", "open"} or None
        What the gripper does at the step's end (None after the last step).
    scene : Scene
        The scene the step starts from: the one given for the first step planned,
        a predicted one for the later steps.
    """

    number: int
    decision: Decision
    held: str | None
    grip: Grip | None
    scene: Scene

    def to_dict(
        self, fields: Collection[str] | None = None, *, encoded: bool = False
    ) -> dict[str, Any]:
        """The step's decision document (or its ``fields``, as
        :meth:`~imitrec.method.decision.Decision.to_dict`) with ``"step"``, ``"held"``
        and ``"grip"``."""
        return {
            "step": self.number,
            **self.decision.to_dict(fields, encoded=encoded),
            "held": self.held,
            "grip": self.grip,
        }


@dataclass
class Plan:
    """The plan of a whole task: its steps from the first one planned to the last.

    Attributes
    ----------
    method : str
    steps : list of Step
    """

    method: str
    steps: list[Step] = field(default_factory=list)

    @property
    def goal(self) -> dict[str, np.ndarray]:
        """The last step's goal (entity -> pose ``(7,)``)."""
        return self.steps[-1].decision.goal

    @property
    def decisions(self) -> list[Decision]:
        return [step.decision for step in self.steps]

    @property
    def template(self) -> str:
        return " > ".join(d.template for d in self.decisions)

    @property
    def binding(self) -> dict[str, str]:
        """The roles bound to the same entity in every step that binds them."""
        seen: dict[str, set[str]] = {}
        for decision in self.decisions:
            for role, name in decision.binding.items():
                seen.setdefault(role, set()).add(name)
        return {role: next(iter(names)) for role, names in seen.items() if len(names) == 1}

    @property
    def score(self) -> float:
        return float(sum(d.score for d in self.decisions))

    @property
    def demonstration(self) -> str:
        return ", ".join(dict.fromkeys(d.demonstration for d in self.decisions))

    def trajectory(self) -> list[dict[str, Any]]:
        """The whole trajectory as the document's samples ``{"time", "poses"}``.

        The steps' samples one after the other, times running on; each sample holds
        the entities its step moves.
        """
        pieces = self._pieces()
        return [sample for times, tracks in pieces for sample in trajectory_samples(times, tracks)]

    def _encoded_trajectory(self) -> Any:
        """:meth:`trajectory` for :func:`~imitrec.encoding.dumps_line`: the JSON text of
        each step's samples (:func:`~imitrec.encoding.samples_json`) joined, as an
        ``orjson.Fragment`` (the samples themselves where a step's cannot be written so)."""
        import orjson

        texts = [samples_json(times, tracks) for times, tracks in self._pieces()]
        if any(text is None for text in texts):
            return self.trajectory()
        return orjson.Fragment(b"[" + b",".join(text[1:-1] for text in texts) + b"]")

    def _pieces(self) -> list[tuple[np.ndarray, dict[str, np.ndarray]]]:
        """Each step's times ``(T_s,)`` running on from the step before and tracks
        ``(T_s, 7)``, without the first sample of every step but the first (its
        predecessor's last)."""
        out = []
        offset = 0.0
        for s, decision in enumerate(self.decisions):
            times = offset + np.asarray(decision.times, dtype=float)
            first = 0 if s == 0 else 1
            if len(times) > first:
                tracks = {
                    name: np.asarray(track, dtype=float)[first : len(times)]
                    for name, track in decision.trajectory.items()
                }
                out.append((times[first:], tracks))
            if len(times):
                offset = float(times[-1])
        return out

    def to_dict(
        self, fields: Collection[str] | None = None, *, encoded: bool = False
    ) -> dict[str, Any]:
        """The ``imitrec/decision@1`` document of the whole task, with ``"steps"``.

        Parameters
        ----------
        fields : collection of str, optional
            As for :meth:`~imitrec.method.decision.Decision.to_dict`: only these
            fields of the whole task's document and of every step's (which keeps
            ``"step"``, ``"held"`` and ``"grip"``); ``"steps"`` is always there.
        encoded : bool
            As for :meth:`~imitrec.method.decision.Decision.to_dict`: every trajectory
            as its JSON text, for :func:`~imitrec.encoding.dumps_line`.
        """
        out = document_fields(
            [
                ("format", lambda: DECISION_FORMAT),
                ("method", lambda: self.method),
                ("template", lambda: self.template),
                ("binding", lambda: self.binding),
                ("score", lambda: self.score),
                ("demonstration", lambda: self.demonstration),
                ("goal", lambda: {name: pose_to_dict(pose) for name, pose in self.goal.items()}),
                ("trajectory", self._encoded_trajectory if encoded else self.trajectory),
                ("candidates", list),
            ],
            fields,
        )
        out["steps"] = [step.to_dict(fields, encoded=encoded) for step in self.steps]
        return out

    def to_json(self, fields: Collection[str] | None = None) -> bytes:
        """The document as one line of JSON in UTF-8 (no line break), the text of
        ``dumps_line(self.to_dict(fields))``,
        the trajectories written from their arrays."""
        return dumps_json(self.to_dict(fields, encoded=True))
