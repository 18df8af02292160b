"""Templates: named sets of feature functions over roles (section III-B).

A template such as "gripper and held object relative to X" is written

.. code-block:: yaml

    - name: gripper_and_held_relative_to_X
      features: ["rel_{x,y,z,yaw}(gripper|X)", "rel_{x,y,z,yaw}(held|X)"]
      frames: [X]

Feature syntax: ``rel_F(A|B)`` (``F`` one of ``x y z yaw``, or the tilt ``roll``,
``pitch``), ``dist(A|B)``,
``pos_F(A)`` (the same as ``rel_F(A|robot)``), ``prop_KEY(A)`` (a declared
property); ``{a,b}`` expands into several features.  ``frames`` are the roles whose
frames the reproduction is expressed in (``robot`` for the robot frame).

Roles are bound to entities (:func:`instantiate`):

* ``gripper`` -- each end effector in turn;
* ``held`` -- the object the gripper holds throughout the demonstrations
  (:mod:`imitrec.method.held`); a template using it has no candidate when nothing is held;
* ``robot`` -- the robot reference frame;
* any other name (``X``, ``Y``, ...) is a *free role*, bound to every object present
  in the demonstrations (and, at reproduction, in the new scene); free roles take
  distinct objects, never the held one.  Bindings giving the same feature set (``X,Y``
  and ``Y,X`` of a symmetric template) are one candidate.

A (template, binding) pair is a :class:`Candidate`; ``L`` (:attr:`Candidate.dimensions`)
is its number of feature dimensions (Eq. 10).
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass, field
from importlib import resources

from .features import POSE_FUNCTIONS, TILT_FUNCTIONS, Feature

FIXED_ROLES = ("gripper", "held", "robot")
_FEATURE = re.compile(r"^(?:(rel|pos|prop)_([A-Za-z0-9_]+)|(dist))\(([^|()]+)(?:\|([^|()]+))?\)$")
_BRACES = re.compile(r"\{([^{}]*)\}")


@dataclass(frozen=True)
class FeatureSpec:
    """A feature function over roles: ``function(role | reference_role)``."""

    function: str
    role: str
    reference: str | None

    def bind(self, binding: dict[str, str]) -> Feature:
        reference = None if self.reference is None else binding[self.reference]
        return Feature(self.function, binding[self.role], reference)


@dataclass(frozen=True)
class Template:
    """A named set of feature functions over roles, and the frames it reproduces in."""

    name: str
    features: tuple[FeatureSpec, ...]
    frames: tuple[str, ...]
    description: str = ""

    @property
    def roles(self) -> tuple[str, ...]:
        """Every role the template uses, in order of first appearance.

        ``gripper`` is always a role: the reproduction moves it.
        """
        seen: list[str] = ["gripper"]
        for spec in self.features:
            for role in (spec.role, spec.reference):
                if role is not None and role not in seen:
                    seen.append(role)
        for role in self.frames:
            if role not in seen:
                seen.append(role)
        return tuple(seen)

    @property
    def free_roles(self) -> tuple[str, ...]:
        return tuple(r for r in self.roles if r not in FIXED_ROLES)

    @property
    def uses_held(self) -> bool:
        return "held" in self.roles

    @property
    def moves_held(self) -> bool:
        """True if the template constrains the held object itself (``held`` has features)."""
        return any(spec.role == "held" for spec in self.features)


@dataclass(frozen=True)
class Candidate:
    """A template with its roles bound to entities.

    Attributes
    ----------
    template : Template
    binding : dict of str to str
        Role -> entity name (``robot`` is the robot frame's name).
    features : tuple of Feature
        The ``L`` bound feature dimensions.
    frames : tuple of str
        Entity names of the reproduction frames.
    """

    template: Template
    binding: dict[str, str] = field(hash=False, compare=False)
    features: tuple[Feature, ...]
    frames: tuple[str, ...]

    @property
    def dimensions(self) -> int:
        return len(self.features)

    @property
    def entities(self) -> set[str]:
        return set(self.binding.values())

    def label(self) -> str:
        free = ", ".join(f"{r}={self.binding[r]}" for r in self.template.free_roles)
        return f"{self.template.name}({free})" if free else self.template.name


#: At most this many features come out of one written feature (``{a,b}`` groups multiply).
MAX_EXPANSION = 1000


def expand_braces(text: str, limit: int = MAX_EXPANSION) -> list[str]:
    """``"rel_{x,y}(a|b)"`` -> ``["rel_x(a|b)", "rel_y(a|b)"]``.

    ``ValueError`` if more than ``limit`` features would come out (checked as the
    expansion grows, so a pattern of many groups costs no more than ``limit`` strings).
    """
    done: list[str] = []
    pending = [text]
    while pending:
        item = pending.pop()
        match = _BRACES.search(item)
        if match is None:
            done.append(item)
            continue
        options = match.group(1).split(",")
        if len(done) + len(pending) + len(options) > limit:
            raise ValueError(f"feature {text[:60]!r} expands into more than {limit} features")
        head, tail = item[: match.start()], item[match.end() :]
        pending.extend(head + option.strip() + tail for option in reversed(options))
    return done


def parse_feature(text: str) -> FeatureSpec:
    """One feature over roles from its written form; ``ValueError`` if malformed."""
    match = _FEATURE.match(text.replace(" ", ""))
    if match is None:
        raise ValueError(
            f"cannot read feature {text!r} (write rel_x(A|B), pos_yaw(A), dist(A|B) or prop_KEY(A))"
        )
    kind, function, dist, role, reference = match.groups()
    if dist:
        if reference is None:
            raise ValueError(f"feature {text!r}: dist needs two roles, dist(A|B)")
        return FeatureSpec("dist", role, reference)
    if kind == "prop":
        if reference is not None:
            raise ValueError(f"feature {text!r}: a property takes one role")
        return FeatureSpec(f"property:{function}", role, None)
    if function not in POSE_FUNCTIONS or function == "dist":
        raise ValueError(
            f"feature {text!r}: unknown pose function {function!r} (x, y, z, yaw, roll, pitch)"
        )
    if kind == "pos":
        if reference is not None:
            raise ValueError(f"feature {text!r}: pos_ takes one role; use rel_ for two")
        return FeatureSpec(function, role, "robot")
    if reference is None:
        raise ValueError(f"feature {text!r}: rel_ needs two roles, rel_x(A|B)")
    return FeatureSpec(function, role, reference)


def template_from_dict(data: dict) -> Template:
    """A template from its declarative form (see the module docstring).

    ``ValueError`` (or ``KeyError`` for a missing field) if malformed.
    """
    _check_names(data, "name", "description")
    if not isinstance(data["features"], list) or not all(
        isinstance(f, str) for f in data["features"]
    ):
        raise ValueError("features: expected a list of written features")
    frames = data.get("frames") or []
    if not isinstance(frames, list) or not all(isinstance(f, str) and f for f in frames):
        raise ValueError("frames: expected a list of role names")
    specs = []
    for text in data["features"]:
        for expanded in expand_braces(text):
            specs.append(parse_feature(expanded))
    if not specs:
        raise ValueError("a template needs at least one feature")
    frames = tuple(data.get("frames") or ())
    if not frames:
        raise ValueError("a template needs at least one frame to reproduce in")
    return Template(data["name"], tuple(specs), frames, data.get("description", ""))


def _check_names(data: dict, name: str, description: str) -> None:
    """``data[name]`` is a non-empty name; ``data[description]``, if given, a string."""
    from ..files import printable, string_problem

    value = data.get(name)
    if not isinstance(value, str) or not value:
        raise ValueError(f"{name}: expected a non-empty string, got {type(value).__name__}")
    problem = string_problem(value)
    if problem:
        raise ValueError(f"{name}: {printable(value)} {problem}")
    if not isinstance(data.get(description, ""), str):
        raise ValueError(f"{description}: expected a string")


def default_templates() -> list[Template]:
    """The template library shipped with the package (``imitrec/data/templates.yaml``)."""
    import yaml

    text = resources.files("imitrec").joinpath("data/templates.yaml").read_text(encoding="utf-8")
    return [template_from_dict(item) for item in yaml.safe_load(text)["templates"]]


def instantiate(
    template: Template,
    end_effectors: list[str],
    objects: list[str],
    held: dict[str, str | None],
    robot_frame: str,
) -> list[Candidate]:
    """Every candidate of ``template``: its roles bound in every admissible way.

    Parameters
    ----------
    end_effectors, objects : list of str
        Entity names, in declaration order (which fixes the candidates' order).
    held : dict
        End effector -> held object or ``None`` (:meth:`HeldDetection.detect`).
    robot_frame : str
        The name bound to the ``robot`` role.
    """
    out: list[Candidate] = []
    seen: set[frozenset] = set()
    free = template.free_roles
    for gripper in end_effectors:
        held_object = held.get(gripper)
        if template.uses_held and held_object is None:
            continue
        pool = [o for o in objects if o != held_object]
        for chosen in itertools.permutations(pool, len(free)):
            binding = {"gripper": gripper, "robot": robot_frame}
            if template.uses_held:
                binding["held"] = held_object
            binding.update(zip(free, chosen, strict=True))
            features = tuple(spec.bind(binding) for spec in template.features)
            key = frozenset(features) | {("frames", frozenset(binding[r] for r in template.frames))}
            if key in seen:
                continue
            seen.add(key)
            used = {role: binding[role] for role in template.roles}
            frames = tuple(binding[r] for r in template.frames)
            out.append(Candidate(template, used, features, frames))
    return out


def with_tilt(candidates: list[Candidate]) -> list[Candidate]:
    """The candidates with the tilt of every pose they see (the ``tilt`` option).

    Wherever a candidate has ``yaw(A|B)``, it gains ``roll(A|B)`` and ``pitch(A|B)``
    (:data:`~imitrec.method.features.TILT_FUNCTIONS`), so that its features see ``A``'s
    whole orientation in ``B``'s frame: pouring, a tilted placing and an upright carry
    differ there, and not in ``x, y, z, yaw``.
    """
    out = []
    for candidate in candidates:
        features = list(candidate.features)
        for f in candidate.features:
            if f.function == "yaw":
                for function in TILT_FUNCTIONS:
                    tilt = Feature(function, f.entity, f.reference)
                    if tilt not in features:
                        features.append(tilt)
        out.append(
            Candidate(candidate.template, candidate.binding, tuple(features), candidate.frames)
        )
    return out


def in_grasped_frames(candidates: list[Candidate], grasped: dict[str, str]) -> list[Candidate]:
    """The candidates of an action that ends with the gripper closing on an object.

    The fingers close on the object ``grasped[gripper]``: wherever it lies, the
    gripper's goal is its grasp of that object, and a goal expressed in any other
    frame (another object's, the robot's) puts the fingers where the object is not as
    soon as the two have moved apart.  For every end effector in ``grasped``, only its
    candidates whose every frame is the grasped object are kept -- all of them if it
    has none such (the object is then not an entity of the candidates, e.g. a rule
    the action's own roles do not know).  Other end effectors' candidates are kept.

    Parameters
    ----------
    candidates : list of Candidate
    grasped : dict of str to str
        End effector -> the object it closes on at the demonstrations' end
        (:attr:`~imitrec.scene.DemonstrationSet.grasped`).
    """

    def in_frame(candidate: Candidate) -> bool:
        return set(candidate.frames) == {grasped.get(candidate.binding["gripper"])}

    restricted = {c.binding["gripper"] for c in candidates if in_frame(c)}
    return [c for c in candidates if c.binding["gripper"] not in restricted or in_frame(c)]
