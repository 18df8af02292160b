"""The estimator protocol shared by every registered method, in the scikit-learn manner.

Hyper-parameters are the keyword arguments of ``__init__``, stored under the same
names; :class:`Estimator` derives ``get_params``, ``set_params`` and a readable
``repr`` (only the hyper-parameters that differ from their defaults) from that
signature, so a method gets them by inheriting and declaring nothing.
"""

from __future__ import annotations

import inspect
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Literal

from .errors import InputError

if TYPE_CHECKING:
    from .method.decision import Decision
    from .scene import Scene

#: What ``reproduce_many`` does with a scene it cannot decide: raise the first
#: scene's error, or return each error in that scene's place.
ErrorHandling = Literal["raise", "return"]


class Estimator:
    """Base of every method: ``get_params``, ``set_params`` and ``repr`` from ``__init__``.

    A subclass's ``__init__`` takes its hyper-parameters as keyword arguments and
    stores each one unchanged under its own name (``self.alpha = alpha``); learned
    attributes end in ``_`` and are set by ``fit``.  An ``__init__`` that forwards
    ``**params`` to its parent's also exposes the parent's hyper-parameters.  A class
    whose ``__signature__`` is set (made from a table of declared hyper-parameters)
    is read by that signature instead of its ``__init__``'s.
    """

    @classmethod
    def _param_defaults(cls) -> dict[str, Any]:
        """Hyper-parameter name -> default (``inspect.Parameter.empty`` if required)."""
        defaults: dict[str, Any] = {}
        for klass in cls.__mro__:
            # a class's own signature: its ``__signature__`` (one made from a declaration,
            # as WhatToImitate's presets are) or its ``__init__``'s
            signature = klass.__dict__.get("__signature__")
            init = klass.__dict__.get("__init__")
            if (signature is None and init is None) or klass is object:
                continue
            forwards = False
            if signature is None:
                signature = inspect.signature(init)
            for p in signature.parameters.values():
                if p.name == "self" or p.kind is p.VAR_POSITIONAL:
                    continue
                if p.kind is p.VAR_KEYWORD:
                    forwards = True
                    continue
                defaults.setdefault(p.name, p.default)
            if not forwards:
                break
        return defaults

    def get_params(self, deep: bool = False) -> dict[str, Any]:
        """The hyper-parameters, by name, as ``__init__`` received them.

        Parameters
        ----------
        deep : bool
            Accepted for scikit-learn compatibility; hyper-parameters here are not
            estimators, so it changes nothing.

        Returns
        -------
        dict of str to object
        """
        return {name: getattr(self, name) for name in self._param_defaults()}

    def set_params(self, **params: Any):
        """Set hyper-parameters by name and return the estimator (unfitted state is the caller's).

        Raises
        ------
        ValueError
            For a name that is not a hyper-parameter of this method.
        """
        known = self._param_defaults()
        problem = unknown_names(params, known, type(self).__name__)
        if problem:
            raise ValueError(problem)
        for name, value in params.items():
            setattr(self, name, value)
        return self

    def reproduce_many(
        self, scenes: Sequence[Scene], *, errors: ErrorHandling = "raise"
    ) -> list[Decision]:
        """The decisions for many scenes, in order: ``[reproduce(s) for s in scenes]``.

        Methods with a vectorised path (``paper``, ``robust``) decide the batch at
        once and give the same decisions as :meth:`reproduce` scene by scene; the
        others (the baselines) loop over :meth:`reproduce`.

        Parameters
        ----------
        scenes : sequence of Scene
            The new start states, each as :meth:`reproduce` takes it.
        errors : {"raise", "return"}
            ``"raise"``: a scene that cannot be decided raises its error (below).
            ``"return"``: its :class:`~imitrec.errors.InputError` takes its place in
            the list, and every other scene is decided.

        Returns
        -------
        list of Decision
            One per scene, in the order of ``scenes`` (with ``errors="return"``, an
            ``InputError`` where a scene could not be decided).

        Raises
        ------
        InputError
            With ``errors="raise"``, for the first scene (the smallest index) that
            :meth:`reproduce` would refuse: the same message as ``reproduce`` raises
            for it, and ``error.index`` its 0-based position in ``scenes``.  Every
            scene before it can be decided; a caller that wants their decisions
            decides ``scenes[:error.index]`` again.
        """
        return batch_results(self._reproduce_each(list(scenes)), errors)

    def _reproduce_each(self, scenes: list[Scene]) -> list[Decision | InputError]:
        """Every scene's decision or :class:`InputError`; the plain loop over ``reproduce``
        (methods with a vectorised path override it)."""
        out: list = []
        for scene in scenes:
            try:
                out.append(self.reproduce(scene))  # type: ignore[attr-defined]
            except InputError as error:
                out.append(error)
        return out

    def __repr__(self) -> str:
        changed = []
        for name, default in self._param_defaults().items():
            value = getattr(self, name)
            if default is inspect.Parameter.empty or not _same(value, default):
                changed.append(f"{name}={value!r}")
        return f"{type(self).__name__}({', '.join(changed)})"


def unknown_names(given, known, owner: str) -> str:
    """The message for the names of ``given`` not in ``known`` (``""``: none), listing the
    known ones: ``"Owner has no parameter 'alpah' (its parameters: alpha, ...)"``."""
    unknown = [name for name in given if name not in known]
    if not unknown:
        return ""
    word = "parameter" if len(unknown) == 1 else "parameters"
    return (
        f"{owner} has no {word} {', '.join(map(repr, unknown))} "
        f"(its parameters: {', '.join(known) or 'none'})"
    )


def _same(value: Any, default: Any) -> bool:
    try:
        return bool(value is default or (type(value) is type(default) and value == default))
    except (TypeError, ValueError):  # arrays and other values without a plain ==
        return False


def batch_results(results: list, errors: ErrorHandling = "raise") -> list:
    """``results`` of a batch (each a result or an :class:`InputError`) as
    ``reproduce_many`` returns them: every error's ``index`` set to its position;
    with ``errors="raise"`` the first error raised instead.

    Raises
    ------
    ValueError
        For ``errors`` other than ``"raise"`` or ``"return"``.
    """
    if errors not in ("raise", "return"):
        raise ValueError(f"errors must be 'raise' or 'return', got {errors!r}")
    for i, result in enumerate(results):
        if isinstance(result, InputError):
            result.index = i
            if errors == "raise":
                raise result
    return results
