"""Leave-one-out on real demonstrations: how far the reproduced goal lands.

For every demonstration ``k`` of a set, the method is fitted on the others and
asked for a decision from ``k``'s own start state (every entity's pose at its
first sample); the error is the distance from the reproduced end-effector goal
to where the person actually ended (``k``'s last sample).  Nothing is simulated:
this is the check a user can run on their own recordings before trusting a
method on a robot.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InputError
from ..poses import pose_is_missing
from ..scene import DemonstrationSet, Scene
from .trials import subset


@dataclass
class LeaveOneOut:
    """Errors of one method, one per demonstration."""

    method: str
    demonstrations: list[str]
    errors: list[float]
    templates: list[str]

    def within(self, tolerance: float) -> int:
        return int(sum(e <= tolerance for e in self.errors))

    def to_dict(self) -> dict[str, Any]:
        return {
            "method": self.method,
            "trials": [
                {"demonstration": d, "error": e, "template": t}
                for d, e, t in zip(self.demonstrations, self.errors, self.templates, strict=True)
            ],
            "median_error": float(np.median(self.errors)),
        }


def start_scene(demos: DemonstrationSet, k: int) -> Scene:
    """Demonstration ``k``'s start state as a scene."""
    demo = demos.demonstrations[k]
    poses = {
        name: track[0].copy() for name, track in demo.poses.items() if not pose_is_missing(track[0])
    }
    return Scene(demos.frame, poses, {}, demos.source, f"demonstrations[{k}]")


def leave_one_out(demos: DemonstrationSet, method: str, params: dict | None = None) -> LeaveOneOut:
    """Fit on all but one, reproduce from its start, measure the goal's distance to its end."""
    from ..methods import make_method, params_for

    if len(demos.demonstrations) < 3:
        raise InputError(demos.source, "demonstrations", "leave-one-out needs 3 demonstrations")
    gripper = next(n for n, e in demos.entities.items() if e.kind == "end_effector")
    names, errors, templates = [], [], []
    for k, demo in enumerate(demos.demonstrations):
        rest = [i for i in range(len(demos.demonstrations)) if i != k]
        estimator = make_method(method, **params_for(method, params or {})).fit(subset(demos, rest))
        truth = demo.poses[gripper][-1]
        (decision,) = estimator.reproduce_many([start_scene(demos, k)], errors="return")
        if isinstance(decision, InputError):
            error, template = float("inf"), "(none)"
        else:
            error = float(np.linalg.norm(decision.goal[gripper][:3] - truth[:3]))
            template = decision.template
        names.append(demo.name)
        errors.append(error)
        templates.append(template)
    return LeaveOneOut(method, names, errors, templates)
