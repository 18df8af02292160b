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
is its number of feature dimensions (Eq. 10).  ``fit`` builds, filters and rates the
candidates as index arrays (:class:`CandidateArrays`: every binding an array of entity
indices, every candidate an array of feature ids of one
:class:`~imitrec.method.features.FeatureIndex`), thousands at a time; a
:class:`Candidate` object is made once per candidate, at the end.
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass, field
from functools import cached_property
from importlib import resources

import numpy as np

from .features import POSE_FUNCTIONS, Feature, FeatureIndex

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

    @cached_property
    def roles(self) -> tuple[str, ...]:
        """Every role the template uses, in order of first appearance.

        ``gripper`` is always a role: the reproduction moves it.  (Computed once: a
        template is immutable.)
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

    @cached_property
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
    row: int = field(default=-1, hash=False, compare=False, repr=False)
    """Its row in the :class:`CandidateArrays` it was made from (-1: made by hand)."""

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
    from ..errors import printable, string_problem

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
    """Every candidate of ``template``: :func:`instantiate_all` of one template."""
    return instantiate_all([template], end_effectors, objects, held, robot_frame).candidates()


def instantiate_all(
    templates: list[Template],
    end_effectors: list[str],
    objects: list[str],
    held: dict[str, str | None],
    robot_frame: str,
) -> CandidateArrays:
    """Every candidate of every template: its roles bound in every admissible way.

    Templates in order; a template's bindings go end effector by end effector, the
    free roles taking the ``itertools.permutations`` of the objects (the held one
    left out).  Of bindings giving the same feature set and frames (``X,Y`` and
    ``Y,X`` of a symmetric template), only the first is a candidate.

    Parameters
    ----------
    end_effectors, objects : list of str
        Entity names, in declaration order (which fixes the candidates' order).
    held : dict
        End effector -> held object or ``None`` (:meth:`HeldDetection.detect`).
    robot_frame : str
        The name bound to the ``robot`` role.
    """
    held_objects = [h for h in held.values() if h is not None]
    names = list(dict.fromkeys([*end_effectors, *objects, *held_objects, robot_frame]))
    functions = [spec.function for t in templates for spec in t.features]
    index = FeatureIndex(names, functions)
    blocks = [
        _instantiate_one(t, k, end_effectors, objects, held, robot_frame, index)
        for k, t in enumerate(templates)
    ]
    return CandidateArrays.concatenate(index, tuple(templates), blocks)


def _instantiate_one(template, k, end_effectors, objects, held, robot_frame, index):
    """``(template, roles, features, frames)`` arrays of template ``k``'s candidates."""
    entity = index.entity
    roles, free = template.roles, template.free_roles
    bindings = []
    for gripper in end_effectors:
        held_object = held.get(gripper)
        if template.uses_held and held_object is None:
            continue
        pool = np.array([entity[o] for o in objects if o != held_object], dtype=int)
        chosen = list(itertools.permutations(range(len(pool)), len(free)))
        chosen = np.array(chosen, dtype=int).reshape(len(chosen), len(free))
        fixed = {"gripper": gripper, "robot": robot_frame, "held": held_object}
        columns = [
            pool[chosen[:, free.index(role)]]
            if role in free
            else np.full(len(chosen), entity[fixed[role]])
            for role in roles
        ]
        bindings.append(np.stack(columns, axis=1).reshape(len(chosen), len(roles)))
    bound = np.concatenate(bindings) if bindings else np.zeros((0, len(roles)), dtype=int)
    specs = template.features
    function = np.array([index.function[spec.function] for spec in specs])
    role = np.array([roles.index(spec.role) for spec in specs])
    reference = np.array([-1 if s.reference is None else roles.index(s.reference) for s in specs])
    features = index.ids(function, bound[:, role], np.where(reference < 0, -1, bound[:, reference]))
    frames = bound[:, [roles.index(r) for r in template.frames]]
    # one candidate per feature set and frame set: the first binding giving them
    seen, rows = set(), []
    for row, key in enumerate(zip(features.tolist(), frames.tolist(), strict=True)):
        key = (frozenset(key[0]), frozenset(key[1]))
        if key not in seen:
            seen.add(key)
            rows.append(row)
    return np.full(len(rows), k), bound[rows], features[rows], frames[rows]


@dataclass
class CandidateArrays:
    """Candidates as index arrays: row ``c`` is candidate ``c``.

    Attributes
    ----------
    index : FeatureIndex
        The entities (the indices below) and the feature ids.
    templates : tuple of Template
    template : ndarray of int, shape (N,)
        Each candidate's template (into ``templates``).
    roles : ndarray of int, shape (N, R)
        The entity bound to each role of its template (:attr:`Template.roles` order;
        the first is the gripper), -1 beyond its template's roles.
    features : ndarray of int, shape (N, W)
        Its feature ids in order, the first :attr:`dimensions` of the row (-1 beyond).
    present : ndarray of bool, shape (N, W)
        True for the first ``dimensions`` entries of each row.
    frames : ndarray of int, shape (N, K)
        The entities of its frames in order, -1 beyond.
    """

    index: FeatureIndex
    templates: tuple[Template, ...]
    template: np.ndarray
    roles: np.ndarray
    features: np.ndarray
    present: np.ndarray
    frames: np.ndarray

    @classmethod
    def concatenate(cls, index, templates, blocks) -> CandidateArrays:
        """From ``(template, roles, features, frames)`` blocks of any widths."""
        rows = sum(len(b[0]) for b in blocks)
        widths = [max((b[i].shape[1] for b in blocks), default=0) for i in (1, 2, 3)]
        out = [np.full((rows, w), -1, dtype=int) for w in widths]
        present = np.zeros((rows, widths[1]), dtype=bool)
        template = np.zeros(rows, dtype=int)
        first = 0
        for block in blocks:
            last = first + len(block[0])
            template[first:last] = block[0]
            for target, values in zip(out, block[1:], strict=True):
                target[first:last, : values.shape[1]] = values
            present[first:last, : block[2].shape[1]] = True
            first = last
        return cls(index, templates, template, out[0], out[1], present, out[2])

    def __len__(self) -> int:
        return len(self.template)

    @property
    def gripper(self) -> np.ndarray:
        """The entity of every candidate's ``gripper`` role ``(N,)``."""
        return self.roles[:, 0]

    @property
    def dimensions(self) -> np.ndarray:
        """``L`` of every candidate ``(N,)``."""
        return self.present.sum(axis=1)

    def bound(self) -> np.ndarray:
        """``(N, E)`` bool: the entities bound to each candidate's roles
        (:attr:`Candidate.entities`), over ``index.entity_names``."""
        return self._marks(self.roles)

    def framed(self) -> np.ndarray:
        """``(N, E)`` bool: the entities of each candidate's frames."""
        return self._marks(self.frames)

    def _marks(self, entities: np.ndarray) -> np.ndarray:
        out = np.zeros((len(self), len(self.index.entity_names)), dtype=bool)
        rows, columns = np.nonzero(entities >= 0)
        out[rows, entities[rows, columns]] = True
        return out

    def take(self, rows) -> CandidateArrays:
        """The candidates at ``rows`` (indices or a boolean mask), in that order."""
        return CandidateArrays(
            self.index,
            self.templates,
            self.template[rows],
            self.roles[rows],
            self.features[rows],
            self.present[rows],
            self.frames[rows],
        )

    def with_features(self, features: np.ndarray, present: np.ndarray) -> CandidateArrays:
        """The candidates with the ``present`` entries of ``features`` ``(N, W')`` as
        their features (in column order); those left without a feature are dropped."""
        order = np.argsort(~present, axis=1, kind="stable")
        present = np.take_along_axis(present, order, axis=1)
        features = np.where(present, np.take_along_axis(features, order, axis=1), -1)
        width = int(present.sum(axis=1).max(initial=0))
        out = CandidateArrays(
            self.index,
            self.templates,
            self.template,
            self.roles,
            features[:, :width],
            present[:, :width],
            self.frames,
        )
        return out.take(out.present.any(axis=1))

    def dropping(self, functions, entities) -> np.ndarray:
        """Where the candidates' features ``(N, W)`` are one of ``functions`` of one of
        ``entities`` (names; those not among the entities are ignored)."""
        index = self.index
        function, entity, _ = index.parts(self.features)
        chosen_functions = [index.function[f] for f in functions if f in index.function]
        chosen = [index.entity[e] for e in entities if e in index.entity]
        return self.present & np.isin(function, chosen_functions) & np.isin(entity, chosen)

    def feature_ids(self) -> np.ndarray:
        """Every feature id of the candidates once, in the order of their features."""
        return self.index.in_order(np.unique(self.features[self.present]))

    def candidates(self) -> list[Candidate]:
        """The :class:`Candidate` objects, in order (``row`` set)."""
        names = np.array([*self.index.entity_names, None], dtype=object)  # -1: none
        features = self.index.features(self.features[self.present])
        ends = np.cumsum(self.dimensions).tolist()
        out = []
        for k, template in enumerate(self.templates):
            rows = np.flatnonzero(self.template == k)
            if not len(rows):
                continue
            roles, frames = template.roles, len(template.frames)
            bound = names[self.roles[rows, : len(roles)]].tolist()
            framed = names[self.frames[rows, :frames]].tolist()
            for c, binding, frame in zip(rows.tolist(), bound, framed, strict=True):
                first = ends[c - 1] if c else 0
                out.append(
                    Candidate(
                        template,
                        dict(zip(roles, binding, strict=True)),
                        tuple(features[first : ends[c]]),
                        tuple(frame),
                        c,
                    )
                )
        out.sort(key=lambda candidate: candidate.row)
        return out
