"""A relevance function of one's own, for ``--experts examples/experts/near_the_robot.yaml``.

A condition is any callable ``f(candidate, context) -> bool``; the experts file names it as
``module:function``, the module found beside the experts file (or anywhere on the Python path).
"""

from __future__ import annotations

import numpy as np

#: How far from the robot frame's origin (metres) an object may start.
REACH = 0.8


def only_near_the_robot(candidate, context) -> bool:
    """True if every object the candidate is bound to starts within reach in every demonstration.

    ``candidate.binding`` maps the template's roles (``X``, ``Y``, ``held``, ...) to entity
    names; ``context.demonstrations`` is the demonstration set, its poses ``(T, 7)`` arrays.
    """
    demos = context.demonstrations
    objects = [
        name
        for name in candidate.binding.values()
        if name in demos.entities and demos.entities[name].kind == "object"
    ]
    for demo in demos.demonstrations:
        for name in objects:
            start = demo.poses[name][0, :3]
            if np.isfinite(start).all() and np.linalg.norm(start) > REACH:
                return False
    return True
