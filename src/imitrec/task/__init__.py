"""Whole tasks: demonstrations cut into steps at grasps and releases, one method per step.

The layer above the paper's method (:mod:`imitrec.method`), which it wraps and
never copies:

* :mod:`~imitrec.task.events` -- grasps and releases found in the openings;
* :mod:`~imitrec.task.steps` -- the demonstrations cut into steps (:func:`segment`),
  each a point-to-point action of the paper, reaching or carrying;
* :mod:`~imitrec.task.task` -- :class:`Task`, one fitted method per step;
* :mod:`~imitrec.task.plan` -- :class:`Plan` and :class:`Step`, what planning returns;
* :mod:`~imitrec.task.observed` -- whether an observed scene agrees with the step it starts.

::

    from imitrec.task import Task

    task = Task("robust").fit(demos)         # demos with openings
    plan = task.reproduce(scene)             # every step
    plan = task.reproduce(observed, step=2)  # closing the loop after step 1
    [(s.decision.template, s.held, s.grip) for s in plan.steps]
"""

from .events import Event, EventDetection
from .plan import Plan, Step
from .steps import segment, task_events
from .task import Task, predict_scene

__all__ = [
    "Event",
    "EventDetection",
    "Plan",
    "Step",
    "Task",
    "predict_scene",
    "segment",
    "task_events",
]
