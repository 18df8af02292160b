"""Roles bound by properties: "the object whose color is red" (issue 12).

The paper binds a template's roles to entities by name.  When the demonstrations use
different objects from one to the next (a different red block each time), or a new
scene holds an object never demonstrated (a new red cup, declared in the scene's
``entities``), no name explains them all; a *rule* over the declared properties does.

A :class:`PropertyRule` is a conjunction of ``property == value`` conditions.  A rule
is *learnt* from the demonstrations (:func:`learn_rules`) when in every demonstration
it picks exactly one of the objects present (an object is present when it was seen
at some sample; the objects held are never picked).  Conjunctions of two conditions
are tried only where neither condition alone picks exactly one, so a rule is as
simple as the demonstrations allow.

A learnt rule becomes a *rule entity* (:func:`with_rule_entities`): an extra object
of the demonstrations, named after the rule (``color=red``), whose track in each
demonstration is the track of the object the rule picks there.  Everything
downstream -- features (Eq. 1-5), histograms, experts, model selection (Eq. 10-11),
reproduction (Eq. 12) -- sees an ordinary entity, so bindings by rule compete with
bindings by name on the same scores; on equal scores the binding by name wins (it
comes first in the declaration order, :mod:`imitrec.method.selection`).  In a new
scene the rule entity is the one present object the rule picks (:func:`resolve`),
among the demonstrations' objects and the scene's own declarations; where the rule
picks none or several, the candidates that need it cannot be instantiated.

The held role too may be bound by a rule: when the gripper holds a different object
in different demonstrations (:meth:`~imitrec.method.held.HeldDetection.held_in_each`)
and one rule picks exactly the held object in each of them (:func:`held_rule`).
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np

from ..poses import pose_is_missing
from ..scene import Demonstration, DemonstrationSet, Entity


@dataclass(frozen=True)
class PropertyRule:
    """A conjunction of ``property == value`` conditions, sorted by property name."""

    conditions: tuple[tuple[str, object], ...]

    @property
    def name(self) -> str:
        """The rule entity's name: ``color=red``, ``category=cup&color=red``."""
        return "&".join(f"{key}={value}" for key, value in self.conditions)

    def sentence(self) -> str:
        """``the object whose color is red`` (and ``... and whose category is cup``)."""
        return "the object " + " and ".join(
            f"whose {key} is {value}" for key, value in self.conditions
        )

    def matches(self, properties: Mapping) -> bool:
        return all(
            key in properties and _same(properties[key], value) for key, value in self.conditions
        )


def _same(a, b) -> bool:
    return type(a) is type(b) and a == b


def _present_in(demo: Demonstration, names: list[str]) -> list[str]:
    """The ``names`` seen at some sample of ``demo``, in order."""
    shown = [n for n in names if n in demo.poses]
    if not shown:
        return []
    seen = ~pose_is_missing(np.stack([demo.poses[n] for n in shown]))  # (k, T)
    return [n for n, s in zip(shown, seen.any(axis=1).tolist(), strict=True) if s]


def picks(rule: PropertyRule, present: Iterable[str], properties: Mapping[str, Mapping]) -> list:
    """The objects among ``present`` whose ``properties`` the rule matches, in order."""
    return [n for n in present if rule.matches(properties.get(n, {}))]


def _conditions(objects: Mapping[str, Entity]) -> list[tuple[str, object]]:
    seen: list[tuple[str, object]] = []
    for entity in objects.values():
        for key, value in entity.properties.items():
            if not any(k == key and _same(v, value) for k, v in seen):
                seen.append((key, value))
    return sorted(seen, key=lambda kv: (kv[0], str(kv[1])))


def learn_rules(
    demos: DemonstrationSet, excluded: Iterable[str] = (), reserved: Iterable[str] = ()
) -> list[tuple[PropertyRule, list[str]]]:
    """Every rule that picks exactly one present object in every demonstration.

    Parameters
    ----------
    demos : DemonstrationSet
    excluded : iterable of str
        Objects never picked (the held ones).
    reserved : iterable of str
        Names a rule entity may not take (the entities' own).

    Returns
    -------
    list of (PropertyRule, list of str)
        Each rule with the object it picks in each demonstration, single conditions
        first (in property then value order), then the conjunctions needed.
    """
    excluded, reserved = set(excluded), set(reserved) | set(demos.entities)
    objects = {n: e for n, e in demos.entities.items() if e.kind == "object" and n not in excluded}
    properties = {n: e.properties for n, e in objects.items()}
    present = [_present_in(d, list(objects)) for d in demos.demonstrations]
    conditions = _conditions(objects)

    def picked(rule):
        chosen = [picks(rule, names, properties) for names in present]
        return [c[0] for c in chosen] if all(len(c) == 1 for c in chosen) else None

    out, single_ok = [], set()
    for condition in conditions:
        rule = PropertyRule((condition,))
        chosen = picked(rule)
        if chosen is not None:
            single_ok.add(condition)
            out.append((rule, chosen))
    for a, b in itertools.combinations(conditions, 2):
        if a[0] == b[0] or a in single_ok or b in single_ok:
            continue
        rule = PropertyRule((a, b))
        chosen = picked(rule)
        if chosen is not None:
            out.append((rule, chosen))
    return [(rule, chosen) for rule, chosen in out if rule.name not in reserved]


def held_rule(
    demos: DemonstrationSet, held_in_each: list[str | None], excluded: Iterable[str] = ()
) -> PropertyRule | None:
    """The simplest rule that picks exactly the held object in every demonstration.

    Parameters
    ----------
    held_in_each : list of str or None
        The object the gripper holds in each demonstration (None: nothing, and then
        there is no rule).
    excluded : iterable of str
        Objects the rule may not pick (held by another end effector).
    """
    if any(h is None for h in held_in_each) or len(set(held_in_each)) < 2:
        return None
    for rule, chosen in learn_rules(demos, excluded):
        if chosen == list(held_in_each):
            return rule
    return None


def with_rule_entities(
    demos: DemonstrationSet, rules: list[tuple[PropertyRule, list[str]]]
) -> DemonstrationSet:
    """``demos`` with one rule entity per rule, after the entities of their own.

    A rule entity is an object with the rule's conditions as its properties; in each
    demonstration its track is the track of the object the rule picks there.
    """
    if not rules:
        return demos
    entities = dict(demos.entities)
    for rule, _ in rules:
        entities[rule.name] = Entity(rule.name, "object", dict(rule.conditions))
    out = []
    for d, demo in enumerate(demos.demonstrations):
        poses = dict(demo.poses)
        for rule, chosen in rules:
            poses[rule.name] = demo.poses[chosen[d]]
        out.append(Demonstration(demo.name, demo.times, poses, demo.openings))
    return DemonstrationSet(demos.action, demos.frame, entities, out, demos.source)


def resolve(
    rule: PropertyRule,
    poses: Mapping[str, np.ndarray],
    entities: Mapping[str, Entity],
    excluded: Iterable[str] = (),
) -> str | None:
    """The one object of a scene the rule picks, or None (it picks none or several).

    Parameters
    ----------
    poses : mapping of str to ndarray, shape (7,)
        The scene's poses (an object is present when its pose is given).
    entities : mapping of str to Entity
        The demonstrations' declarations updated with the scene's own.
    excluded : iterable of str
        Objects never picked (held ones, and those other roles took).
    """
    excluded = set(excluded)
    present = [
        n
        for n, e in entities.items()
        if e.kind == "object"
        and n not in excluded
        and n in poses
        and not pose_is_missing(np.asarray(poses[n]))
    ]
    chosen = picks(rule, present, {n: entities[n].properties for n in present})
    return chosen[0] if len(chosen) == 1 else None
