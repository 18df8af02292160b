"""Experts, relevance functions and the rating matrix, Eq. (9).

An expert is a set of relevance functions ``b(T, D) -> bool`` written offline,
without knowing the action.  Since features are instantiated on entities, a
relevance function here sees the *candidate* (template and binding) and ``D``.
The rating matrix ``E`` has a row per candidate and a column per expert;
``E[c, e]`` is 1 iff one of expert ``e``'s rules applies to ``c``'s template and all
of its conditions hold.  ``Theta`` is every candidate whose row holds a 1.

Declarative form (YAML or JSON; ``--experts FILE`` adds to the defaults):

.. code-block:: yaml

    experts:
      - name: moved-object
        description: the paper's example rule
        rules:
          - templates: [gripper_and_held_relative_to_X, held_relative_to_X]
            when: [held_object, {features_change: {sigma_length: 0.03}}]
          - templates: "*"
            when: ["mypackage.rules:my_relevance"]   # a Python function

Conditions: ``held_object``, ``no_held_object``, ``features_change`` (options
``sigma_length`` metres, default 0.03; ``sigma_angle`` degrees, default 15),
``gripper_moves`` (option ``sigma_length``, default 0.05) and ``"module:function"``,
a Python callable ``f(candidate, context) -> bool`` (see :class:`ExpertContext`).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import resources

import numpy as np

from ..poses import pose_is_missing, wrap_angle
from ..scene import DemonstrationSet
from .features import ANGLE, FeatureTable
from .templates import Candidate


@dataclass
class ExpertContext:
    """What a relevance function may look at: the demonstrations ``D`` and what ``fit`` found.

    Attributes
    ----------
    demonstrations : DemonstrationSet
    held : dict of str to str or None
        End effector -> held object.
    """

    demonstrations: DemonstrationSet
    held: dict[str, str | None]
    _cache: dict = field(default_factory=dict, repr=False)

    def start_end(self, candidate: Candidate) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The candidate's feature values at every demonstration's start and end.

        Returns
        -------
        start, end : ndarray, shape (D, L)
        kinds : ndarray of str, shape (L,)
        """
        key = candidate.features
        if key not in self._cache:
            if not all(f in self._cache.get("columns", ({},))[0] for f in key):
                self.prepare([candidate])
            column, start, end, kinds = self._cache["columns"]
            cols = [column[f] for f in key]
            self._cache[key] = (start[:, cols], end[:, cols], kinds[cols])
        return self._cache[key]

    def prepare(self, candidates: list[Candidate]) -> None:
        """Evaluate every feature of ``candidates`` in one go; :meth:`start_end` slices them."""
        demos = self.demonstrations
        features = sorted({f for c in candidates for f in c.features})
        properties = {n: dict(e.properties) for n, e in demos.entities.items()}
        table = FeatureTable(features, demos.entity_names, properties)
        start = table.values(demos.stacked(0))
        end = table.values(demos.stacked(-1))
        column = {f: i for i, f in enumerate(features)}
        self._cache["columns"] = (column, start, end, table.kind_array)


Condition = Callable[[Candidate, ExpertContext], bool]


def held_object(candidate: Candidate, context: ExpertContext) -> bool:
    """The candidate's gripper moved an object (it holds one throughout)."""
    return context.held.get(candidate.binding["gripper"]) is not None


def no_held_object(candidate: Candidate, context: ExpertContext) -> bool:
    """The candidate's gripper moved no object."""
    return not held_object(candidate, context)


def features_change(sigma_length: float = 0.03, sigma_angle: float = 15.0) -> Condition:
    """Some feature of the candidate changes by more than sigma between start and end
    in some demonstration (angles on the circle; properties never change)."""
    _check_sigma("sigma_length", sigma_length)
    _check_sigma("sigma_angle", sigma_angle)

    def condition(candidate: Candidate, context: ExpertContext) -> bool:
        start, end, kinds = context.start_end(candidate)
        change = end - start
        angle = kinds == ANGLE
        change[:, angle] = wrap_angle(change[:, angle])
        sigma = np.where(angle, np.radians(sigma_angle), sigma_length)
        return bool(np.any(np.abs(np.nan_to_num(change)) > sigma))

    condition.__name__ = f"features_change(sigma_length={sigma_length}, sigma_angle={sigma_angle})"
    return condition


def gripper_moves(sigma_length: float = 0.05) -> Condition:
    """The candidate's gripper travels more than sigma (start to end) in some demonstration."""
    _check_sigma("sigma_length", sigma_length)

    def condition(candidate: Candidate, context: ExpertContext) -> bool:
        gripper = candidate.binding["gripper"]
        for demo in context.demonstrations.demonstrations:
            track = demo.poses[gripper]
            seen = track[~pose_is_missing(track)]
            if len(seen) >= 2 and np.linalg.norm(seen[-1, :3] - seen[0, :3]) > sigma_length:
                return True
        return False

    condition.__name__ = f"gripper_moves(sigma_length={sigma_length})"
    return condition


def _check_sigma(name: str, value) -> None:
    if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    if value < 0:
        raise ValueError(f"{name} must not be negative, got {value!r}")


CONDITIONS: dict[str, Callable[..., Condition]] = {
    "features_change": features_change,
    "gripper_moves": gripper_moves,
}
PLAIN_CONDITIONS: dict[str, Condition] = {
    "held_object": held_object,
    "no_held_object": no_held_object,
}


def condition_from_spec(spec) -> Condition:
    """A condition from its declarative form.

    A name, ``{name: {options}}`` or ``"module:function"``.
    """
    if isinstance(spec, str):
        if spec in PLAIN_CONDITIONS:
            return PLAIN_CONDITIONS[spec]
        if spec in CONDITIONS:
            return CONDITIONS[spec]()
        if ":" in spec:
            module, _, name = spec.partition(":")
            try:
                function = getattr(importlib.import_module(module), name)
            except (ImportError, AttributeError) as error:
                raise ValueError(f"cannot import relevance function {spec!r} ({error})") from None
            if not callable(function):
                raise ValueError(f"{spec!r} is not callable")
            return function
        known = ", ".join([*PLAIN_CONDITIONS, *CONDITIONS])
        raise ValueError(f"unknown condition {spec!r} (known: {known}, or module:function)")
    if isinstance(spec, dict) and len(spec) == 1:
        ((name, options),) = spec.items()
        if name not in CONDITIONS:
            raise ValueError(f"condition {name!r} takes no options")
        try:
            return CONDITIONS[name](**(options or {}))
        except TypeError as error:
            raise ValueError(f"condition {name!r}: {error}") from None
    raise ValueError(f"cannot read condition {spec!r}")


@dataclass(frozen=True)
class Rule:
    """A relevance function: applies to some templates (``None``: all).

    True iff all its conditions hold.
    """

    templates: tuple[str, ...] | None
    conditions: tuple[Condition, ...]

    def applies(self, candidate: Candidate) -> bool:
        return self.templates is None or candidate.template.name in self.templates

    def __call__(self, candidate: Candidate, context: ExpertContext) -> bool:
        return self.applies(candidate) and all(c(candidate, context) for c in self.conditions)


@dataclass(frozen=True)
class Expert:
    """An expert: a named set of relevance functions; it recommends a candidate if any holds."""

    name: str
    rules: tuple[Rule, ...]
    description: str = ""

    def recommends(self, candidate: Candidate, context: ExpertContext) -> bool:
        return any(rule(candidate, context) for rule in self.rules)


def expert_from_dict(data: dict) -> Expert:
    rules = []
    listed = data.get("rules") or []
    if not isinstance(listed, list):
        raise ValueError("rules: expected a list of rules")
    for r, rule in enumerate(listed):
        if not isinstance(rule, dict):
            raise ValueError(f"rules[{r}]: expected a mapping with 'templates' and 'when'")
        templates = rule.get("templates", "*")
        if templates != "*" and not (
            isinstance(templates, list) and all(isinstance(t, str) for t in templates)
        ):
            raise ValueError(f'rules[{r}].templates: expected "*" or a list of template names')
        templates = None if templates == "*" else tuple(templates)
        when = rule.get("when") or []
        if not isinstance(when, list):
            raise ValueError(f"rules[{r}].when: expected a list of conditions")
        conditions = tuple(condition_from_spec(s) for s in when)
        rules.append(Rule(templates, conditions))
    if not rules:
        raise ValueError(f"expert {data.get('name')!r} has no rules")
    return Expert(data["name"], tuple(rules), data.get("description", ""))


def default_experts() -> list[Expert]:
    """The expert library shipped with the package (``imitrec/data/experts.yaml``)."""
    import yaml

    text = resources.files("imitrec").joinpath("data/experts.yaml").read_text(encoding="utf-8")
    return [expert_from_dict(item) for item in yaml.safe_load(text)["experts"]]


def rating_matrix(
    candidates: list[Candidate], experts: list[Expert], context: ExpertContext
) -> np.ndarray:
    """The binary rating matrix ``E`` of Eq. (9), shape ``(candidates, experts)``."""
    out = np.zeros((len(candidates), len(experts)), dtype=bool)
    context.prepare(candidates)
    for c, candidate in enumerate(candidates):
        for e, expert in enumerate(experts):
            out[c, e] = expert.recommends(candidate, context)
    return out
