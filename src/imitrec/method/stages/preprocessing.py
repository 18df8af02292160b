"""Stage 1, preprocessing: what the demonstrations are made into before any candidate.

The held objects are detected (:mod:`~imitrec.method.held`); with ``property_roles``
roles may be bound by rules over the declared properties
(:mod:`~imitrec.method.property_roles`); the demonstrated grasps are collected (to
check a new scene's, and with ``grasp_prior`` to fuse it); with ``denoise`` the poses
are denoised (:mod:`~imitrec.method.denoising`); round objects are found and their
frames re-framed (:mod:`~imitrec.method.round_objects`; with ``round_objects`` found
from the data, else only those declared so).
"""

from __future__ import annotations

from contextlib import AbstractContextManager
from dataclasses import dataclass, replace

import numpy as np

from ...errors import InputError, place
from ...scene import DemonstrationSet, Scene, scene_poses
from ..denoising import denoise as denoised
from ..grasps import demonstrated_grasps
from ..grasps import grasp_prior as estimate_grasp_prior
from ..held import HeldDetection
from ..property_roles import held_rule, learn_rules, resolve, with_rule_entities
from ..round_objects import RoundObjects, round_objects, scene_unoriented_problem
from ..sharing import SharedResults
from ..templates import Candidate


@dataclass(frozen=True)
class Roles:
    """Roles bound by rules over the declared properties (``property_roles``; empty else).

    Attributes
    ----------
    rules : dict of str to Rule
        Rule entity -> the rule (its name is the entity's).
    objects : dict of str to list of str
        Rule entity -> the object it picked in every demonstration.
    held_objects : set of str
        The objects some demonstration holds.
    aliases : dict of str to Rule
        An object every demonstration used -> the simplest rule that picked it, which
        stands in for it in a scene that lacks it.
    """

    rules: dict
    objects: dict
    held_objects: set
    aliases: dict

    def resolve(self, scene: Scene, held: dict, declared: dict) -> dict[str, str | None]:
        """Rule entity -> the object of ``scene`` it takes (None: it picks none or several).

        Held rules first; the free roles' rules never take a held object.  An object
        the demonstrations always used that is absent from ``scene`` is looked for by
        its alias.  ``held``: end effector -> its held entity; ``declared``: the
        demonstrations' entities.
        """
        if not self.rules and not self.aliases:
            return {}
        entities = declared | dict(scene.entities)
        held_rules = {h for h in held.values() if h in self.rules}
        out: dict[str, str | None] = {}
        for name in held_rules:
            out[name] = resolve(self.rules[name], scene.poses, entities)
        taken = {h for h in held.values() if h is not None and h not in self.rules}
        taken |= {v for v in out.values() if v is not None}
        for name, rule in self.rules.items():
            if name not in out:
                out[name] = resolve(rule, scene.poses, entities, taken)
        for name, rule in self.aliases.items():
            if name not in scene.poses:
                found = resolve(rule, scene.poses, entities, taken)
                if found is not None:
                    out[name] = found
        return out

    def binds_by_rule(self, candidate: Candidate) -> bool:
        """Whether a role of ``candidate`` may take an object by a rule (or an alias)."""
        return any(n in self.rules or n in self.aliases for n in candidate.binding.values())

    def binding_in_scene(self, candidate: Candidate, resolved: dict) -> tuple[dict, dict]:
        """The candidate's roles -> the scene's objects, and the roles bound by rule -> rule
        (``resolved``: :meth:`resolve` of the scene; empty: roles bound by name only)."""
        binding, rules = {}, {}
        for role, name in candidate.binding.items():
            if role == "robot":
                continue
            if name in self.rules:
                rules[role] = name
                name = resolved.get(name) or name
            elif name in self.aliases and resolved.get(name) is not None:
                rules[role] = self.aliases[name].name
                name = resolved[name]
            binding[role] = name
        return binding, rules


NO_ROLES = Roles({}, {}, set(), {})


@dataclass(frozen=True)
class Prepared:
    """The result of preprocessing.

    Attributes
    ----------
    demonstrations : DemonstrationSet
        The demonstrations as the later stages see them (rule entities added,
        denoised, round objects re-framed).
    held : dict of str to str or None
        End effector -> the object (or rule entity) it holds throughout.
    declared : dict of str to Entity
        The entities the file declares (before rule entities).
    roles : Roles
    grasps : list of DemonstratedGrasp
        The grasps a new scene's held object must match (none with openings).
    grasp_priors : dict of str to GraspPrior
        End effector -> its demonstrated grasp (``grasp_prior``).
    round : RoundObjects
    entity_names : list of str
        The entities in fit order (the rule entities included).
    entity_index : dict of str to int
    """

    demonstrations: DemonstrationSet
    held: dict
    declared: dict
    roles: Roles
    grasps: list
    grasp_priors: dict
    round: RoundObjects
    entity_names: list
    entity_index: dict

    def resolve_rules(self, scene: Scene) -> dict[str, str | None]:
        """:meth:`Roles.resolve` in ``scene``."""
        return self.roles.resolve(scene, self.held, self.declared)

    def validated_poses(self, scene: Scene) -> np.ndarray:
        """The scene's own poses ``(E, 7)`` in fit order, validated (before re-framing)."""
        poses = scene_poses(self.demonstrations, scene)
        if scene.unoriented:
            name = scene_unoriented_problem(scene, self.round, self.demonstrations)
            if name is not None:
                where = place(scene.where, "poses", name)
                raise InputError(
                    scene.source,
                    where,
                    f"no orientation, but the demonstrations give {name!r} one that matters"
                    " (give it one, or declare it round)",
                )
        return poses


@dataclass(frozen=True)
class Preprocessing:
    """Stage 1's settings (the options ``held_detection``, ``property_roles``,
    ``grasp_prior``, ``denoise``, ``round_objects``, ``nudges``)."""

    held_detection: HeldDetection
    property_roles: bool
    grasp_prior: bool
    denoise: bool
    round_objects: bool
    nudges: bool = False

    def fit(self, demonstrations: DemonstrationSet) -> Prepared:
        """Preprocess ``demonstrations`` (at least 2); within :func:`shared_preprocessing`,
        a set preprocessed before with the same settings gets its result again."""
        if not SHARED.active:
            return self._fit(demonstrations)
        prepared = SHARED.get(demonstrations, self)
        if prepared is None:
            prepared = self._fit(demonstrations)
            SHARED.keep(demonstrations, self, prepared)
        return _copy(prepared)

    def _fit(self, demonstrations: DemonstrationSet) -> Prepared:
        demos = demonstrations
        detection = self.held_detection
        movable = detection.movable(demos)
        rigidity = {  # every object's rigidity in every end effector's frame, computed once
            name: detection.rigidity(demos, name, movable)
            for name, e in demos.entities.items()
            if e.kind == "end_effector"
        }
        held = detection.detect(demos, rigidity)
        declared = dict(demos.entities)
        roles = NO_ROLES
        if self.property_roles:
            demos, roles = bind_by_properties(demos, detection, rigidity, held)
        names = demos.entity_names
        # the held objects' samples in their grippers' frames, as the rigidity collected them
        collected = {
            gripper: found
            for gripper, obj in held.items()
            if obj is not None
            and demos is demonstrations
            and (found := rigidity[gripper].grasps(obj)) is not None
        }
        grasps = (
            [] if demos.has_openings else demonstrated_grasps(demos, held, detection, collected)
        )
        priors = {}
        if self.grasp_prior:
            for gripper, obj in held.items():
                if obj is not None:
                    priors[gripper] = estimate_grasp_prior(
                        demos, gripper, obj, collected.get(gripper)
                    )
        if self.denoise:
            demos = denoised(demos, held, detection, collected, nudges=self.nudges)
        found = round_objects(demos, held, detect=self.round_objects)
        index = {n: i for i, n in enumerate(names)}
        demos = found.demonstrations(demos)
        return Prepared(demos, held, declared, roles, grasps, priors, found, names, index)


#: The results :func:`shared_preprocessing` keeps: the ablation's variants of a subset
#: preprocess it in six ways, and make seven candidate spaces, eight feature models and
#: eight contexts of the nearest demonstration from them.
SHARED_RESULTS = 32
#: The preprocessing results kept within :func:`shared_preprocessing`.
SHARED = SharedResults(SHARED_RESULTS)


def shared_preprocessing() -> AbstractContextManager[None]:
    """Within the block (a context manager), estimators fitted one after another on the
    same set (the same object; the evaluation fits every method and every ablation
    variant on one subset, without changing it) preprocess it once for each setting of
    :class:`Preprocessing`: the held objects, grasps, denoising and round objects, most
    of a ``robust`` fit.  Each fit gets its own copies of the result's mappings and
    lists."""
    return SHARED.block()


def _copy(prepared: Prepared) -> Prepared:
    """``prepared`` with its own mappings and lists (their values shared: never changed)."""
    return replace(
        prepared,
        held=dict(prepared.held),
        declared=dict(prepared.declared),
        grasps=list(prepared.grasps),
        grasp_priors=dict(prepared.grasp_priors),
        entity_names=list(prepared.entity_names),
        entity_index=dict(prepared.entity_index),
    )


def bind_by_properties(
    demos: DemonstrationSet, detection: HeldDetection, rigidity: dict, held: dict
) -> tuple[DemonstrationSet, Roles]:
    """``demos`` with a rule entity for every rule learnt (``property_roles``), and the
    roles; ``rigidity``: end effector -> :meth:`~imitrec.method.held.HeldDetection.rigidity`.
    ``held`` (end effector -> held object) is updated: a held rule replaces the object."""
    rules, aliases, held_objects = [], {}, set()
    for gripper, entity in demos.entities.items():
        if entity.kind != "end_effector":
            continue
        each = detection.held_in_each(demos, gripper, rigidity[gripper])
        others = {h for g, h in held.items() if g != gripper and h is not None}
        rule = held_rule(demos, each, others)
        if rule is not None and all(rule.name != r.name for r, _ in rules):
            rules.append((rule, each))
            held[gripper] = rule.name
            held_objects |= set(each)
        elif held[gripper] is not None:
            held_objects.add(held[gripper])
    for rule, chosen in learn_rules(demos, held_objects, {r.name for r, _ in rules}):
        if len(set(chosen)) > 1:
            rules.append((rule, chosen))
        else:  # the same object every time: the rule describes it, standing in when absent
            aliases.setdefault(chosen[0], rule)
    roles = Roles(
        rules={rule.name: rule for rule, _ in rules},
        objects={rule.name: chosen for rule, chosen in rules},
        held_objects=held_objects,
        aliases=aliases,
    )
    return with_rule_entities(demos, rules), roles
