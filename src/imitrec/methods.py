"""Every method, registered by name in one place (``--method NAME``).

A method is an estimator with ``fit(demonstrations) -> self`` and
``reproduce(scene) -> Decision``, constructed from keyword hyper-parameters; it
ignores the ones it has no use for.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

METHODS: dict[str, Callable[..., Any]] = {}
DESCRIPTIONS: dict[str, str] = {}


def register(name: str, description: str):
    """Class decorator: make a method available as ``--method name``."""

    def decorate(cls):
        METHODS[name] = cls
        DESCRIPTIONS[name] = description
        return cls

    return decorate


def _load() -> None:
    if "paper" in METHODS:
        return
    from .method.what_to_imitate import WhatToImitate

    register("paper", "the paper's method, faithful (Abdo et al., ICRA 2014)")(WhatToImitate)
    from .baselines import all_features, nearest, tpgmm  # noqa: F401  (they register)
    from .method import robust  # noqa: F401  (it registers)


def method_names() -> list[str]:
    _load()
    return list(METHODS)


def make_method(name: str, **params):
    """A fresh, unfitted estimator of the method ``name``; ``KeyError`` if unknown."""
    _load()
    cls = METHODS[name]
    accepted = cls.__init__.__code__.co_varnames
    return cls(**{k: v for k, v in params.items() if k in accepted and v is not None})
