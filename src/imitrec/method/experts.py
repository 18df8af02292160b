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
import importlib.util
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from ..poses import pose_is_missing, wrap_angle
from ..scene import DemonstrationSet
from .features import ANGLE, FeatureTable, feature_order
from .templates import Candidate, CandidateArrays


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

    def prepare(self, candidates: CandidateArrays | list[Candidate]) -> None:
        """Evaluate every feature of ``candidates`` in one go; :meth:`start_end` slices them."""
        demos = self.demonstrations
        ids = None
        if isinstance(candidates, CandidateArrays):
            ids = candidates.feature_ids()
            features = candidates.index.features(ids)
        else:
            features = sorted({f for c in candidates for f in c.features}, key=feature_order)
        properties = {n: dict(e.properties) for n, e in demos.entities.items()}
        table = FeatureTable(features, demos.entity_names, properties)
        start = table.values(demos.stacked(0))
        end = table.values(demos.stacked(-1))
        column = {f: i for i, f in enumerate(features)}
        self._cache.clear()  # slices and changes of the columns before
        self._cache["columns"] = (column, start, end, table.kind_array)
        if ids is not None:  # the candidates' features as columns, for changes_many
            by_id = np.argsort(ids)
            found = np.searchsorted(ids[by_id], candidates.features).clip(0, len(ids) - 1)
            self._cache["prepared"] = (candidates, by_id[found])

    def _changed(self, sigma_length: float, sigma_angle: float) -> np.ndarray:
        """Per prepared feature ``(F,)``: whether it changes by more than sigma between
        start and end in some demonstration."""
        _, start, end, kinds = self._cache["columns"]
        key = ("changes", sigma_length, sigma_angle)
        if key not in self._cache:
            change = end - start
            angle = kinds == ANGLE
            change[:, angle] = wrap_angle(change[:, angle])
            sigma = np.where(angle, np.radians(sigma_angle), sigma_length)
            self._cache[key] = np.any(np.abs(np.nan_to_num(change)) > sigma, axis=0)
        return self._cache[key]

    def changes(self, candidate: Candidate, sigma_length: float, sigma_angle: float) -> bool:
        """Whether some feature of the candidate changes by more than sigma between
        start and end in some demonstration (:func:`features_change`).

        Decided per feature once for every feature :meth:`prepare` evaluated (the
        changes of a candidate are those of its features), not per candidate.
        """
        if not all(f in self._cache.get("columns", ({},))[0] for f in candidate.features):
            self.prepare([candidate])
        column = self._cache["columns"][0]
        changed = self._changed(sigma_length, sigma_angle)
        return bool(changed[[column[f] for f in candidate.features]].any())

    def changes_many(
        self, candidates: CandidateArrays, sigma_length: float, sigma_angle: float
    ) -> np.ndarray:
        """:meth:`changes` of every candidate ``(N,)`` (evaluated by :meth:`prepare` for
        these candidates if they were not the last prepared)."""
        prepared = self._cache.get("prepared")
        if prepared is None or prepared[0] is not candidates:
            self.prepare(candidates)
        columns = self._cache["prepared"][1]
        changed = self._changed(sigma_length, sigma_angle)
        return (changed[columns] & candidates.present).any(axis=1)

    def gripper_moves(self, gripper: str, sigma_length: float) -> bool:
        """Whether ``gripper`` travels more than sigma (start to end) in some
        demonstration (:func:`gripper_moves`; one that does not show it: not there)."""
        key = ("moves", gripper, sigma_length)
        if key not in self._cache:
            self._cache[key] = False
            for demo in self.demonstrations.demonstrations:
                track = demo.poses.get(gripper)
                seen = track[~pose_is_missing(track)] if track is not None else ()
                if len(seen) >= 2 and np.linalg.norm(seen[-1, :3] - seen[0, :3]) > sigma_length:
                    self._cache[key] = True
                    break
        return self._cache[key]


Condition = Callable[[Candidate, ExpertContext], bool]


def held_object(candidate: Candidate, context: ExpertContext) -> bool:
    """The candidate's gripper moved an object (it holds one throughout)."""
    return context.held.get(candidate.binding["gripper"]) is not None


def no_held_object(candidate: Candidate, context: ExpertContext) -> bool:
    """The candidate's gripper moved no object."""
    return not held_object(candidate, context)


def _per_gripper(answer: Callable[[str], bool]):
    """The vectorised form of a condition on the gripper alone: ``answer(gripper name)``
    for every candidate ``(N,)``."""

    def many(candidates: CandidateArrays, context: ExpertContext) -> np.ndarray:
        names = candidates.index.entity_names
        grippers = np.unique(candidates.gripper)
        value = np.zeros(len(names), dtype=bool)
        value[grippers] = [answer(names[g], context) for g in grippers.tolist()]
        return value[candidates.gripper]

    return many


held_object.many = _per_gripper(lambda gripper, context: context.held.get(gripper) is not None)
no_held_object.many = _per_gripper(lambda gripper, context: context.held.get(gripper) is None)


def features_change(sigma_length: float = 0.03, sigma_angle: float = 15.0) -> Condition:
    """Some feature of the candidate changes by more than sigma between start and end
    in some demonstration (angles on the circle; properties never change)."""
    _check_sigma("sigma_length", sigma_length)
    _check_sigma("sigma_angle", sigma_angle)

    def condition(candidate: Candidate, context: ExpertContext) -> bool:
        return context.changes(candidate, sigma_length, sigma_angle)

    def many(candidates: CandidateArrays, context: ExpertContext) -> np.ndarray:
        return context.changes_many(candidates, sigma_length, sigma_angle)

    condition.many = many
    condition.__name__ = f"features_change(sigma_length={sigma_length}, sigma_angle={sigma_angle})"
    return condition


def gripper_moves(sigma_length: float = 0.05) -> Condition:
    """The candidate's gripper travels more than sigma (start to end) in some demonstration."""
    _check_sigma("sigma_length", sigma_length)

    def condition(candidate: Candidate, context: ExpertContext) -> bool:
        return context.gripper_moves(candidate.binding["gripper"], sigma_length)

    condition.many = _per_gripper(
        lambda gripper, context: context.gripper_moves(gripper, sigma_length)
    )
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


def condition_from_spec(spec, base: Path | None = None, resolve: bool = True) -> Condition | None:
    """A condition from its declarative form.

    A name, ``{name: {options}}``, ``"module:function"`` (an installed module; never one
    found in the current folder by accident) or ``"path/file.py:function"`` (a file,
    relative to ``base``, the folder of the experts file).  With ``resolve`` false the
    spec is only checked and nothing is imported (returns None for Python code).
    """
    if isinstance(spec, str):
        if spec in PLAIN_CONDITIONS:
            return PLAIN_CONDITIONS[spec]
        if spec in CONDITIONS:
            return CONDITIONS[spec]()
        if ":" in spec:
            module, _, name = spec.rpartition(":")
            if not name.isidentifier() or not module:
                raise ValueError(f"cannot read relevance function {spec!r} (module:function)")
            if not module.endswith(".py") and not all(
                part.isidentifier() for part in module.split(".")
            ):
                raise ValueError(f"cannot read relevance function {spec!r} (module:function)")
            if not resolve:
                return None
            return _relevance_function(spec, module, name, base)
        known = ", ".join([*PLAIN_CONDITIONS, *CONDITIONS])
        raise ValueError(f"unknown condition {spec!r} (known: {known}, or module:function)")
    if isinstance(spec, dict) and len(spec) == 1:
        ((name, options),) = spec.items()
        if not isinstance(name, str) or name not in CONDITIONS:
            raise ValueError(f"condition {str(name)[:60]!r} takes no options")
        if options is not None and not (
            isinstance(options, dict) and all(isinstance(k, str) for k in options)
        ):
            raise ValueError(f"condition {name!r}: options must be a mapping")
        try:
            return CONDITIONS[name](**(options or {}))
        except TypeError as error:
            raise ValueError(f"condition {name!r}: {error}") from None
    raise ValueError(f"cannot read condition {_short(spec)}")


def _short(value) -> str:
    """A short description of a value of unknown size (never its whole repr)."""
    if isinstance(value, str):
        return repr(value[:60])
    return f"of type {type(value).__name__}"


def _is_local(entry: str, base: Path | None) -> bool:
    """Whether the ``sys.path`` entry is the current folder or the experts file's folder."""
    if entry in ("", "."):
        return True
    try:
        folder = Path(entry).resolve()
        return folder == Path.cwd().resolve() or (base is not None and folder == base.resolve())
    except (OSError, RuntimeError, ValueError):
        return False


def _relevance_function(spec: str, module: str, name: str, base: Path | None) -> Condition:
    """Import the relevance function of ``spec`` (runs the module's code: on request only)."""
    import inspect
    import sys

    try:
        if module.endswith(".py"):
            path = Path(module) if Path(module).is_absolute() else (base or Path(".")) / module
            if not path.is_file():
                raise ValueError(f"relevance function {spec!r}: no such file {path}")
            loaded = importlib.util.spec_from_file_location(f"imitrec_rules_{path.stem}", path)
            code = importlib.util.module_from_spec(loaded)
            loaded.loader.exec_module(code)
        else:
            saved = list(sys.path)
            # an installed module only: never one that happens to lie in the current
            # folder (``python -m``, ``PYTHONPATH=.``) or beside the experts file
            sys.path[:] = [p for p in sys.path if not _is_local(p, base)]
            try:
                code = importlib.import_module(module)
            finally:
                sys.path[:] = saved
        function = getattr(code, name)
    except ValueError:
        raise
    except Exception as error:  # noqa: BLE001 - importing runs the module: any error
        reason = " ".join(str(error).split())[:160]
        raise ValueError(
            f"cannot import relevance function {spec!r} ({type(error).__name__}: {reason})"
        ) from None
    if not callable(function):
        raise ValueError(f"{spec!r} is not callable")
    try:
        inspect.signature(function).bind(None, None)
    except TypeError:
        raise ValueError(f"{spec!r} must take two arguments (candidate, context)") from None
    except ValueError:  # a builtin without a signature: checked when called
        pass

    def condition(candidate: Candidate, context: ExpertContext) -> bool:
        try:
            answer = function(candidate, context)
        except Exception as error:  # noqa: BLE001 - user code
            reason = " ".join(str(error).split())[:160]
            raise ValueError(f"{spec} raised {type(error).__name__}: {reason}") from None
        if not isinstance(answer, bool | np.bool_):
            raise ValueError(f"{spec} returned {type(answer).__name__}, not True or False")
        return bool(answer)

    condition.__name__ = spec
    return condition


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


def expert_from_dict(data: dict, base: Path | None = None, resolve: bool = True) -> Expert:
    """An expert from its declarative form; ``ValueError`` if malformed.

    ``base``: the folder ``path/file.py:function`` conditions are relative to.  With
    ``resolve`` false nothing is imported (the file is only checked; Python conditions
    are left out of the result).
    """
    from .templates import _check_names

    _check_names(data, "name", "description")
    rules = []
    listed = data.get("rules") or []
    if not isinstance(listed, list):
        raise ValueError("rules: expected a list of rules")
    for r, rule in enumerate(listed):
        if not isinstance(rule, dict):
            raise ValueError(f"rules[{r}]: expected a mapping with 'templates' and 'when'")
        unknown = set(rule) - {"templates", "when"}
        if unknown:
            raise ValueError(f"rules[{r}]: unknown field {_short(sorted(map(str, unknown))[0])}")
        templates = rule.get("templates", "*")
        if templates != "*" and not (
            isinstance(templates, list) and all(isinstance(t, str) for t in templates)
        ):
            raise ValueError(f'rules[{r}].templates: expected "*" or a list of template names')
        templates = None if templates == "*" else tuple(templates)
        when = rule.get("when") or []
        if not isinstance(when, list):
            raise ValueError(f"rules[{r}].when: expected a list of conditions")
        conditions = []
        for c, spec in enumerate(when):
            try:
                condition = condition_from_spec(spec, base, resolve)
            except ValueError as error:
                raise ValueError(f"rules[{r}].when[{c}]: {error}") from None
            if condition is not None:
                conditions.append(condition)
        rules.append(Rule(templates, tuple(conditions)))
    if not rules:
        raise ValueError(f"expert {data.get('name')!r} has no rules")
    return Expert(data["name"], tuple(rules), data.get("description", ""))


def default_experts() -> list[Expert]:
    """The expert library shipped with the package (``imitrec/data/experts.yaml``)."""
    import yaml

    text = resources.files("imitrec").joinpath("data/experts.yaml").read_text(encoding="utf-8")
    return [expert_from_dict(item) for item in yaml.safe_load(text)["experts"]]


def rating_matrix(
    candidates: CandidateArrays, experts: list[Expert], context: ExpertContext
) -> np.ndarray:
    """The binary rating matrix ``E`` of Eq. (9), shape ``(candidates, experts)``.

    The shipped conditions are decided for every candidate at once (their ``many``
    form); a Python relevance function (``module:function``) is called on the
    :class:`Candidate` objects, candidate by candidate, expert by expert, where the
    conditions before it in its rule hold and no rule before it recommended the
    candidate -- as ``Expert.recommends`` would call it.
    """
    context.prepare(candidates)
    names = [t.name for t in candidates.templates]
    values: dict[int, np.ndarray] = {}  # id(condition) -> its answer for every candidate
    for expert in experts:
        for rule in expert.rules:
            applies = np.ones(len(names), dtype=bool)
            if rule.templates is not None:
                applies = np.array([n in rule.templates for n in names], dtype=bool)
            values[id(rule)] = applies[candidates.template]
            for condition in rule.conditions:
                if hasattr(condition, "many") and id(condition) not in values:
                    values[id(condition)] = np.asarray(condition.many(candidates, context))
    python = any(
        not hasattr(c, "many") for e in experts for rule in e.rules for c in rule.conditions
    )
    out = np.zeros((len(candidates), len(experts)), dtype=bool)
    if not python:
        for e, expert in enumerate(experts):
            for rule in expert.rules:
                holds = values[id(rule)].copy()
                for condition in rule.conditions:
                    holds &= values[id(condition)]
                out[:, e] |= holds
        return out
    objects = candidates.candidates()
    for c, candidate in enumerate(objects):
        for e, expert in enumerate(experts):
            out[c, e] = any(
                values[id(rule)][c]
                and all(
                    values[id(condition)][c]
                    if hasattr(condition, "many")
                    else condition(candidate, context)
                    for condition in rule.conditions
                )
                for rule in expert.rules
            )
    return out
