"""Every method, registered by name in one table (``--method NAME``).

A method is an estimator with ``fit(demonstrations) -> self`` and
``reproduce(scene) -> Decision``, constructed from keyword hyper-parameters.  The
table names the class of each one by its module; a method's module is imported when
the method is first made, and no method imports this module (no cycle).  The oracle
is not here: it must be told the true candidate, so the evaluation makes it
(:func:`~imitrec.evaluation.trials.make_estimator`).
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

from .estimator import unknown_names

#: name -> (module, class, one line for the help); ``paper`` and ``robust`` are one
#: estimator with two presets (:data:`~imitrec.method.parameters.PRESETS`).
REGISTRY: dict[str, tuple[str, str, str]] = {
    "paper": (
        "imitrec.method.what_to_imitate",
        "WhatToImitate",
        "the paper's method, faithful (Abdo et al., ICRA 2014)",
    ),
    "all-features": (
        "imitrec.baselines.all_features",
        "AllFeatures",
        "baseline after Abdo et al. 2013: every feature, no selection",
    ),
    "nearest": (
        "imitrec.baselines.nearest",
        "NearestDemonstration",
        "baseline: the nearest demonstration replayed in the robot frame",
    ),
    "tpgmm": (
        "imitrec.baselines.tpgmm",
        "TaskParameterizedGaussian",
        "baseline after Calinon 2016: product of per-frame Gaussians of the goal",
    ),
    "robust": (
        "imitrec.method.robust",
        "RobustWhatToImitate",
        "the project's improved method: smoothed, scaled, in context, regressed",
    ),
}

#: name -> its line of help.
DESCRIPTIONS: dict[str, str] = {name: entry[2] for name, entry in REGISTRY.items()}


def method_names() -> list[str]:
    """Every registered method's name, in the table's order."""
    return list(REGISTRY)


def method_class(name: str) -> type:
    """The estimator class of the method ``name``; ``KeyError`` naming the known ones."""
    if name not in REGISTRY:
        raise KeyError(f"unknown method {name!r} (known: {', '.join(REGISTRY)})")
    module, cls, _ = REGISTRY[name]
    return getattr(import_module(module), cls)


def method_params(name: str) -> dict[str, Any]:
    """The hyper-parameters of the method ``name`` and their defaults, from its signature."""
    return method_class(name)._param_defaults()


def make_method(name: str, **params):
    """A fresh, unfitted estimator of the method ``name``.

    A parameter given as None is not given (the method's default stands): the command
    line passes every shared option so.  The declared ranges
    (:data:`~imitrec.method.parameters.PARAMETERS`) are checked here, as the command
    line checks them, and again by the estimator's ``fit`` (for values set later).

    Raises
    ------
    KeyError
        For a name that is not registered (the message lists the known ones).
    TypeError
        For a parameter the method does not have (the message lists the ones it has).
    InputError
        For a value outside its declared range (``alpha: must be at least 0 and at most
        1000, got -1``).
    """
    cls = method_class(name)
    problem = unknown_names(params, cls._param_defaults(), cls.__name__)
    if problem:
        raise TypeError(problem)
    from .method.parameters import check  # light, but the registry imports no method module

    given = {k: v for k, v in params.items() if v is not None}
    check(given)
    return cls(**given)


def params_for(name: str, params: dict[str, Any]) -> dict[str, Any]:
    """Those of ``params`` that the method ``name`` has: the command line gives its shared
    options (``--alpha``...) to every method it runs, and warns of the ones a method
    does not use (:func:`~imitrec.commands.unused_options`)."""
    known = method_params(name)
    return {k: v for k, v in params.items() if k in known}
