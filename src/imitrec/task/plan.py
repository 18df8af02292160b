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

The document is written with the file formats (:func:`~imitrec.encoding.plan_document`,
:func:`~imitrec.encoding.plan_json`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from ..method.decision import Decision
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

    def pieces(self) -> list[tuple[np.ndarray, dict[str, np.ndarray]]]:
        """The whole trajectory in pieces, one per step: the step's times ``(T_s,)``
        running on from the step before and tracks ``(T_s, 7)`` (the entities the
        step moves), without the first sample of every step but the first (its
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
