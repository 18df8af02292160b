"""imitrec: infer what to imitate in manipulation actions.

An implementation of Abdo, Spinello, Burgard and Stachniss, "Inferring What to
Imitate in Manipulation Actions by Using a Recommender System" (ICRA 2014)::

    from imitrec import WhatToImitate, load_demonstrations, load_scene

    demos = load_demonstrations("examples/place_cup_on_coaster.json")
    decision = WhatToImitate(alpha=0.5).fit(demos).reproduce(load_scene("examples/scene.json"))
    decision.template, decision.binding, decision.goal["gripper"]

Poses are ``(..., 7)`` arrays ``[x, y, z, qx, qy, qz, qw]`` (metres, scalar-last
quaternion) unless a function says otherwise.
"""

from importlib import import_module

# Public names and the modules they live in; imported on first use (PEP 562) so
# that the command line starts fast.
_EXPORTS = {
    "CandidateScore": "method.decision",
    "Decision": "method.decision",
    "FeatureScore": "method.decision",
    "InputError": "errors",
    "iter_scenes": "files",
    "load_demonstrations": "files",
    "load_scene": "files",
    "save_demonstrations": "files",
    "save_scenes": "files",
    "Library": "method.library",
    "WhatToImitate": "method.what_to_imitate",
    "make_method": "methods",
    "method_names": "methods",
    "Demonstration": "scene",
    "DemonstrationSet": "scene",
    "Entity": "scene",
    "Scene": "scene",
}
__all__ = sorted(_EXPORTS)
__version__ = "0.1.0"


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(import_module(f".{_EXPORTS[name]}", __name__), name)
    raise AttributeError(f"module 'imitrec' has no attribute {name!r}")


def __dir__():
    return sorted(list(globals()) + __all__)
