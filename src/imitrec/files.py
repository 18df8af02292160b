"""Reading and writing the file formats of SPEC section 3, with validation.

Every reader raises :class:`~imitrec.errors.InputError` naming the file, the place
in it and the problem (``demos.json: demonstrations[3].samples[0].poses.cup.orientation:
zero quaternion``).  Every writer writes to a temporary file beside the target and
renames it, so a failure never leaves a partial file behind.

JSON is the format; YAML is accepted wherever JSON is (by the ``.yaml``/``.yml``
ending).  Scenes may also come as JSON Lines (``.jsonl``/``.ndjson``, or standard
input), one scene per line.
"""

from __future__ import annotations

import json
import math
import os
import re
import sys
import tempfile
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import orjson
from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
)

from .errors import InputError, place, printable, string_problem
from .scene import Demonstration, DemonstrationSet, Entity, Scene

DEMONSTRATIONS_FORMAT = "imitrec/demonstrations@1"
SCENE_FORMAT = "imitrec/scene@1"
DECISION_FORMAT = "imitrec/decision@1"

#: The largest magnitude of a position, an opening or a numeric property (the file's length
#: unit): far beyond any workspace, small enough that squares, differences and bin indices
#: of such numbers never overflow.
MAX_MAGNITUDE = 1e9
#: The largest magnitude of a time, in seconds (ROS epoch times are about 1.8e9).
MAX_TIME = 1e12
#: A quaternion is normalised if its norm is within this of 1 (what writing every component
#: to three decimals or more gives); any other norm is an error, not a rotation to guess.
UNIT_TOLERANCE = 1e-3

# strict: a number, never a string or a boolean that looks like one
Finite = Annotated[
    float, Field(allow_inf_nan=False, strict=True, ge=-MAX_MAGNITUDE, le=MAX_MAGNITUDE)
]
#: A quaternion component: any finite number (its norm is checked, without overflow).
Component = Annotated[float, Field(allow_inf_nan=False, strict=True)]
Time = Annotated[float, Field(allow_inf_nan=False, strict=True, ge=-MAX_TIME, le=MAX_TIME)]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=False)


class PoseModel(_Model):
    """``{"position": [x, y, z], "orientation": [qx, qy, qz, qw]}``; metres, scalar last.

    The orientation may be omitted where it means nothing (a point, a round bowl):
    the pose is then held with the identity rotation (the robot's axes), and an
    entity given so must be given so everywhere in its file (see
    :attr:`~imitrec.scene.Entity.oriented`).
    """

    position: Annotated[list[Finite], Field(min_length=3, max_length=3)]
    orientation: Annotated[list[Component], Field(min_length=4, max_length=4)] | None = None

    @field_validator("orientation")
    @classmethod
    def _unit_quaternion(cls, q: list[float] | None) -> list[float] | None:
        if q is None:
            raise ValueError("orientation must be 4 numbers (or omit the key)")
        return unit_quaternion(q)

    @property
    def oriented(self) -> bool:
        return self.orientation is not None

    def array(self) -> np.ndarray:
        return np.array([*self.position, *(self.orientation or (0.0, 0.0, 0.0, 1.0))])


def unit_quaternion(q: list[float]) -> list[float]:
    """``q`` divided by its norm; ``ValueError`` unless the norm is 1 within
    :data:`UNIT_TOLERANCE` (the norm is computed without overflow: ``math.hypot``)."""
    if set(map(type, q)) - {float} and not all(
        isinstance(c, int | float) and not isinstance(c, bool) for c in q
    ):
        raise ValueError("expected four numbers")
    norm = math.hypot(*q)
    if not math.isfinite(norm):  # hypot is finite exactly when every component is
        raise ValueError("not a finite number (NaN or infinity)")
    if norm < 1e-9:
        raise ValueError("zero quaternion")
    if abs(norm - 1.0) > UNIT_TOLERANCE:
        raise ValueError(
            f"not a unit quaternion (norm {norm:.6g}; only norms within {UNIT_TOLERANCE:g} "
            "of 1 are normalised)"
        )
    return [c / norm for c in q]


def _check_name(name: str) -> str:
    problem = string_problem(name)
    if problem:
        raise ValueError(f"name {printable(name)} {problem}")
    return name


#: A name (of an entity, a demonstration, a frame, an action): no control characters.
Name = Annotated[str, AfterValidator(_check_name)]


class EntityModel(_Model):
    kind: Literal["end_effector", "object"]
    properties: dict[str, Name | bool | Finite | list[Finite]] = Field(default_factory=dict)


NonNegative = Annotated[float, Field(allow_inf_nan=False, strict=True, ge=0, le=MAX_MAGNITUDE)]


class SampleModel(_Model):
    time: Time
    poses: dict[str, PoseModel] = Field(default_factory=dict)
    opening: dict[str, NonNegative] = Field(default_factory=dict)


class DemonstrationModel(_Model):
    name: Name = Field(min_length=1)
    static: dict[str, PoseModel] = Field(default_factory=dict)
    samples: list[SampleModel] = Field(min_length=2)

    @field_validator("samples")
    @classmethod
    def _increasing(cls, samples: list[SampleModel]) -> list[SampleModel]:
        for a, b in zip(samples, samples[1:], strict=False):
            if not b.time > a.time:
                raise ValueError(f"times must increase (found {a.time} then {b.time})")
        return samples


class DemonstrationsModel(_Model):
    format: Literal["imitrec/demonstrations@1"]
    action: Name = ""
    frame: Name = Field(min_length=1)
    entities: dict[str, EntityModel]
    demonstrations: list[DemonstrationModel] = Field(min_length=1)


class SceneModel(_Model):
    format: Literal["imitrec/scene@1"]
    frame: Name = Field(min_length=1)
    entities: dict[str, EntityModel] = Field(default_factory=dict)
    poses: dict[str, PoseModel]
    opening: dict[str, NonNegative] = Field(default_factory=dict)


# --------------------------------------------------------------------------- parsing


def _where(loc: Iterable[Any]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def _validate(model: type[_Model], data: Any, source: str, prefix: str = ""):
    try:
        return model.model_validate(data)
    except ValidationError as error:
        first = error.errors()[0]
        what = first["msg"].removeprefix("Value error, ")
        if first["type"] == "missing":
            what = "missing field"
        elif first["type"] == "extra_forbidden":
            what = "unknown field"
        elif first["type"] == "literal_error" and first["loc"] and first["loc"][-1] == "format":
            what = f"not an imitrec file of this kind ({what})"
        where = _where(first["loc"])
        raise InputError(source, place(prefix, where), what) from None


#: Documents nest at most this deep (a demonstrations file nests 8 levels).
MAX_DEPTH = 64
#: Documents hold at most this many values, counting each YAML alias as often as it is used.
MAX_VALUES = 20_000_000


def _surrogate(text: str) -> str:
    for char in text:
        if 0xD800 <= ord(char) < 0xE000:
            return f"holds a lone surrogate (U+{ord(char):04X}), not text"
    return ""


def check_tree(data: Any, source: str, prefix: str = "") -> None:
    """Reject what no reader can handle in a parsed document, wherever it is.

    Nesting deeper than :data:`MAX_DEPTH`, more than :data:`MAX_VALUES` values (YAML
    aliases counted at every use: an alias bomb stops here, before anything expands it),
    a recursive YAML alias, a lone surrogate in any string and a control character in
    any key (keys name entities).  :class:`InputError` naming the place.
    """
    sizes: dict[int, tuple[int, int]] = {}  # id -> (values, height); (-1, 0) while open
    path: list[Any] = []

    def fail(what: str) -> None:
        where = _where(printable(p) if isinstance(p, str) else p for p in path)
        raise InputError(source, place(prefix, where), what)

    def visit(node: Any, depth: int) -> tuple[int, int]:
        if isinstance(node, str):
            problem = _surrogate(node)
            if problem:
                fail(f"a string {problem}")
            return 1, 0
        if isinstance(node, dict):
            items = node.items()
        elif isinstance(node, list | tuple):
            items = enumerate(node)
        else:
            return 1, 0
        key = id(node)
        if key in sizes:
            values, height = sizes[key]
            if values < 0:
                fail("a YAML alias refers to itself")
            if depth + height > MAX_DEPTH:
                fail(f"nested deeper than {MAX_DEPTH} levels")
            return values, height
        if depth > MAX_DEPTH:
            fail(f"nested deeper than {MAX_DEPTH} levels")
        sizes[key] = (-1, 0)
        values, height = 1, 1
        for name, child in items:
            if isinstance(name, str):
                problem = string_problem(name)
                if problem:
                    path.append(name)
                    fail(f"the key {printable(name)} {problem}")
            path.append(name)
            count, below = visit(child, depth + 1)
            path.pop()
            values += count
            height = max(height, below + 1)
            if values > MAX_VALUES:
                fail(f"more than {MAX_VALUES:,} values (YAML aliases counted at every use)")
        sizes[key] = (values, height)
        return values, height

    visit(data, 1)


def _reject_constant(name: str) -> float:
    # NaN and Infinity (not JSON, but Python writes them) are read as floats, so that
    # validation rejects them at their place: ``poses.cup.position[0]: ... finite number``.
    return float(name)


def parse_json(text: str, source: str, line: int | None = None) -> Any:
    """A JSON document (``line``: its line in a JSON Lines file), checked by
    :func:`check_tree`; :class:`InputError` if broken.

    Plain text (:func:`_plainly_safe`: every scene line :mod:`imitrec` writes) is read
    by orjson, ten to twenty times faster than :mod:`json`, to the same document (the
    same values, every number the same double, the last of duplicate keys kept where
    the first stood).  What orjson refuses (``NaN``, a broken line) is read by
    :mod:`json`, whose message names the place of the problem, as always; so is text
    with an integer of 19 digits or more, which orjson reads as a float beyond
    ``[-2**63, 2**64)``.
    """
    at = "" if line is None else f"line {line}"
    plain = _plainly_safe(text)
    if plain and not _long_integer(text):
        try:  # the usual scene line; anything orjson refuses is read again below
            data = orjson.loads(text)
        except orjson.JSONDecodeError:
            pass
        else:
            if _key_count(text) == _key_count(orjson.dumps(data).decode()):
                return data
            # orjson kept the last of two keys: read again below, to name the key
    try:
        data = json.loads(text, parse_constant=_reject_constant, object_pairs_hook=_unique_keys)
    except DuplicateKey as error:
        what = f"the key {printable(error.key)} is given twice in one object (which one holds?)"
        raise InputError(source, at, what) from None
    except json.JSONDecodeError as error:
        place = (
            f"line {error.lineno} column {error.colno}"
            if line is None
            else (f"{at} column {error.colno}")
        )
        raise InputError(source, place, f"broken JSON ({error.msg})") from None
    except RecursionError:
        raise InputError(source, at, f"nested deeper than {MAX_DEPTH} levels") from None
    except ValueError as error:  # e.g. an integer of more than 4,300 digits
        raise InputError(source, at, " ".join(str(error).split())[:200]) from None
    if not plain:
        check_tree(data, source, at)
    return data


class DuplicateKey(ValueError):
    """A key given twice in one JSON object or YAML mapping."""

    def __init__(self, key):
        super().__init__(str(key))
        self.key = str(key)


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict:
    """A JSON object's dict; :class:`DuplicateKey` if a key is given twice (:mod:`json`
    would keep the last silently)."""
    out = dict(pairs)
    if len(out) != len(pairs):
        seen = set()
        for key, _ in pairs:
            if key in seen:
                raise DuplicateKey(key)
            seen.add(key)
    return out


#: The end of a key in JSON text: a quote not escaped (an even run of backslashes before
#: it), then a colon.  Inside a string an unescaped quote cannot stand, so every match
#: ends a key.
_KEY_END = re.compile(r'(?<!\\)(?:\\\\)*"\s*:')


#: :data:`_KEY_END` in text without a backslash (the same matches, found ten times faster).
_PLAIN_KEY_END = re.compile(r'"\s*:')


def _key_count(text: str) -> int:
    """How many keys JSON ``text`` writes (every object's, duplicates counted)."""
    return len((_KEY_END if "\\" in text else _PLAIN_KEY_END).findall(text))


def _long_integer(text: str) -> bool:
    """Whether the ASCII ``text`` holds a number with 19 digits or more before its point
    (an integer orjson may read as a float, beyond ``[-2**63, 2**64)``; :mod:`json` reads
    an ``int``).  A digit is ``d``, a point or an exponent's ``e`` is ``f``, the rest a
    space: such a number is a space and 19 ``d`` (a fraction's digits follow an ``f``)."""
    return _LONG in (b" " + text.encode("ascii")).translate(_NUMBER_MARKS)


_NUMBER_MARKS = bytes(
    ord("d") if chr(c).isdigit() else ord("f") if chr(c) in ".eE" else ord(" ") for c in range(256)
)
_LONG = b" " + b"d" * 19


def _plainly_safe(text: str) -> bool:
    """Whether the JSON ``text`` (parsed without error) passes :func:`check_tree` for sure.

    A JSON document has no aliases; ASCII text without ``\\u`` escapes and without DEL
    holds no lone surrogate and no control character a key could carry (the parser
    refuses raw ones below U+0020); with at most :data:`MAX_DEPTH` brackets it is
    nested no deeper, and with at most :data:`MAX_VALUES` characters it holds no more
    values.  The usual scene line passes here, in a few string scans; any other
    document gets the whole walk.  More brackets than :data:`MAX_DEPTH` (a scene of 21
    objects has 68) are counted level by level (:func:`_nested_within`).
    """
    return (
        len(text) <= MAX_VALUES
        and text.isascii()
        and "\\u" not in text
        and "\x7f" not in text
        and (text.count("[") + text.count("{") <= MAX_DEPTH or _nested_within(text, MAX_DEPTH))
    )


#: A string of JSON text without a backslash: its quotes and what is between them.
_PLAIN_STRING = re.compile(r'"[^"]*"')
#: An innermost pair of brackets (nothing between them once the rest is deleted).
_INNERMOST = re.compile(r"\[\]|\{\}")
#: Every ASCII character but the four brackets, to delete.
_NOT_BRACKETS = str.maketrans("", "", "".join(chr(c) for c in range(128) if chr(c) not in "[]{}"))


def _nested_within(text: str, levels: int) -> bool:
    """Whether the JSON ``text`` (ASCII, no backslash) nests at most ``levels`` arrays and
    objects deep: its brackets, out of its strings, lose their innermost pairs once a
    level.  False (the whole walk decides) for text with a backslash."""
    if "\\" in text:
        return False
    brackets = _PLAIN_STRING.sub("", text).translate(_NOT_BRACKETS)
    for _ in range(levels):
        inner = _INNERMOST.sub("", brackets)  # one level: the pairs present before it
        if inner == brackets:
            break
        brackets = inner
    return not brackets


def _parse_text(text: str, source: str, yaml_ok: bool) -> Any:
    if not yaml_ok:
        return parse_json(text, source)
    import yaml

    try:
        data = yaml.load(text, Loader=_unique_key_loader())  # noqa: S506 - a SafeLoader
    except DuplicateKey as error:
        what = f"the key {printable(error.key)} is given twice in one mapping (which one holds?)"
        raise InputError(source, getattr(error, "where", ""), what) from None
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f"line {mark.line + 1} column {mark.column + 1}" if mark else ""
        problem = " ".join(str(getattr(error, "problem", None) or error).split())[:200]
        raise InputError(source, where, f"broken YAML ({problem})") from None
    except RecursionError:
        raise InputError(source, "", f"nested deeper than {MAX_DEPTH} levels") from None
    except (ValueError, TypeError, OverflowError) as error:  # a bad date, a huge integer
        problem = " ".join(str(error).split())[:200]
        raise InputError(source, "", f"broken YAML ({problem})") from None
    check_tree(data, source)
    return data


def read_bounded_text(path: Path, limit_name: str = "DOCUMENT_BYTES") -> str:
    """The UTF-8 text of ``path``, its size checked before it is read: at most
    ``DOCUMENT_BYTES`` (:mod:`imitrec.limits`), else :class:`InputError`.  A FIFO or a
    device is read up to the limit.  ``OSError`` and ``UnicodeDecodeError`` as
    :meth:`pathlib.Path.read_text` raises them."""
    from .limits import how_to_raise, limit

    most = limit(limit_name)
    with open(path, "rb") as file:
        size = os.fstat(file.fileno()).st_size
        if size > most:
            raise InputError(str(path), "", f"{size:,} bytes, beyond {how_to_raise(limit_name)}")
        data = file.read(most + 1)
    if len(data) > most:
        beyond = how_to_raise(limit_name)
        raise InputError(str(path), "", f"more than {most:,} bytes, {beyond}")
    return data.decode("utf-8")


_LOADER = None


def _unique_key_loader():
    """PyYAML's safe loader refusing a key given twice in one mapping (:class:`DuplicateKey`,
    its ``where`` the line); the safe loader keeps the last silently."""
    global _LOADER
    if _LOADER is None:
        import yaml

        class UniqueKeyLoader(yaml.SafeLoader):
            def construct_mapping(self, node, deep=False):
                if isinstance(node, yaml.MappingNode):
                    seen = set()
                    for key_node, _ in node.value:  # the mapping's own keys: a merged
                        if key_node.tag == "tag:yaml.org,2002:merge":  # one is overridden
                            continue
                        key = self.construct_object(key_node, deep=deep)
                        try:
                            duplicate = key in seen
                            seen.add(key)
                        except TypeError:  # an unhashable key: the safe loader refuses it
                            continue
                        if duplicate:
                            error = DuplicateKey(key)
                            error.where = f"line {key_node.start_mark.line + 1}"
                            raise error
                return super().construct_mapping(node, deep=deep)

        _LOADER = UniqueKeyLoader
    return _LOADER


def read_document(path: str | Path) -> Any:
    """The parsed content of a JSON or YAML file; :class:`InputError` if unreadable."""
    path = Path(path)
    try:
        text = read_bounded_text(path)
    except FileNotFoundError:
        raise InputError(str(path), "", "no such file") from None
    except IsADirectoryError:
        raise InputError(str(path), "", "is a directory, not a file") from None
    except (OSError, UnicodeDecodeError) as error:
        raise InputError(str(path), "", f"cannot read ({error})") from None
    return _parse_text(text, str(path), path.suffix.lower() in (".yaml", ".yml"))


def _entities(models: dict[str, EntityModel], frame: str, source: str, prefix: str):
    entities = {}
    for name, model in models.items():
        if name == frame:
            raise InputError(source, place(prefix, name), "entity has the name of the frame")
        properties = dict(model.properties)
        for key, value in properties.items():
            where = place(prefix, name, "properties", key)
            if key == SIZE:
                properties[key] = _size(value, source, where)
            elif isinstance(value, list):
                raise InputError(source, where, "a list is allowed only for 'size'")
        entities[name] = Entity(name, model.kind, properties)
    return entities


#: The property that gives an object's extent (what ``imitrec show`` draws).
SIZE = "size"


def _size(value, source: str, where: str) -> float | tuple[float, float, float]:
    """``size``: a positive number (the extent along every axis) or ``[x, y, z]`` > 0."""
    numbers = value if isinstance(value, list) else [value]
    if (
        len(numbers) not in (1, 3)
        or isinstance(value, list)
        and len(numbers) != 3
        or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in numbers)
        or not all(v > 0 for v in numbers)
    ):
        raise InputError(
            source,
            where,
            f"must be a positive number or [x, y, z] of positive numbers, got {value!r}",
        )
    return tuple(float(v) for v in numbers) if isinstance(value, list) else float(value)


def demonstrations_from_dict(data: Any, source: str = "<demonstrations>") -> DemonstrationSet:
    """Validate a parsed ``imitrec/demonstrations@1`` document."""
    model = _validate(DemonstrationsModel, data, source)
    entities = _entities(model.entities, model.frame, source, "entities")
    if not any(e.kind == "end_effector" for e in entities.values()):
        raise InputError(source, "entities", "no entity of kind end_effector")
    names = set()
    demos = []
    orientation = _OrientationCheck(source)
    for d, demo in enumerate(model.demonstrations):
        if demo.name in names:
            raise InputError(source, f"demonstrations[{d}].name", f"duplicate name {demo.name!r}")
        names.add(demo.name)
        tracks = {name: np.full((len(demo.samples), 7), np.nan) for name in entities}
        for name, pose in demo.static.items():
            if name not in tracks:
                where = f"demonstrations[{d}].static.{name}"
                raise InputError(source, where, f"unknown entity {name!r}")
            tracks[name][:] = pose.array()
            orientation.see(name, pose, f"demonstrations[{d}].static.{name}")
        openings: dict[str, np.ndarray] = {}
        for s, sample in enumerate(demo.samples):
            for name, pose in sample.poses.items():
                if name not in tracks:
                    where = f"demonstrations[{d}].samples[{s}].poses.{name}"
                    raise InputError(source, where, f"unknown entity {name!r}")
                if name in demo.static:
                    where = f"demonstrations[{d}].samples[{s}].poses.{name}"
                    raise InputError(source, where, f"{name!r} is static in this demonstration")
                tracks[name][s] = pose.array()
                orientation.see(name, pose, f"demonstrations[{d}].samples[{s}].poses.{name}")
            for name, value in sample.opening.items():
                where = f"demonstrations[{d}].samples[{s}].opening.{name}"
                _check_end_effector(entities, name, source, where)
                openings.setdefault(name, np.full(len(demo.samples), np.nan))[s] = value
        times = np.array([sample.time for sample in demo.samples])
        demos.append(Demonstration(demo.name, times, tracks, openings))
    if not demos:
        raise InputError(source, "demonstrations", "no demonstration")
    for name in orientation.omitted:
        entities[name] = replace(entities[name], oriented=False)
    return DemonstrationSet(model.action, model.frame, entities, demos, source)


class _OrientationCheck:
    """An entity's orientation is given in every pose of a file or in none."""

    def __init__(self, source: str):
        self.source = source
        self.first: dict[str, tuple[bool, str]] = {}

    def see(self, name: str, pose: PoseModel, where: str) -> None:
        given, first = self.first.setdefault(name, (pose.oriented, where))
        if given != pose.oriented:
            problem = (
                f"no orientation, but {first} gives one"
                if given
                else f"an orientation, but {first} gives none"
            )
            raise InputError(
                self.source,
                where,
                problem + f" (give {name!r} an orientation everywhere or nowhere)",
            )

    @property
    def omitted(self) -> list[str]:
        return [name for name, (given, _) in self.first.items() if not given]


def _check_end_effector(entities: dict[str, Entity], name: str, source: str, where: str) -> None:
    entity = entities.get(name)
    if entity is None:
        raise InputError(source, where, f"unknown entity {name!r}")
    if entity.kind != "end_effector":
        raise InputError(source, where, f"{name!r} is an {entity.kind}, not an end_effector")


def scene_from_dict(data: Any, source: str = "<scene>", prefix: str = "") -> Scene:
    """Validate a parsed ``imitrec/scene@1`` document.

    An ``opening`` naming an entity the scene does not declare is checked against the
    demonstrations later (:func:`~imitrec.scene.scene_poses`).
    """
    model = _validate(SceneModel, data, source, prefix)
    entities = _entities(model.entities, model.frame, source, place(prefix, "entities"))
    poses = {name: pose.array() for name, pose in model.poses.items()}
    unoriented = frozenset(name for name, pose in model.poses.items() if not pose.oriented)
    for name in unoriented & set(entities):
        entities[name] = replace(entities[name], oriented=False)
    return Scene(
        model.frame, poses, entities, source, prefix, dict(model.opening), unoriented=unoriented
    )


def load_demonstrations(path: str | Path, check=None) -> DemonstrationSet:
    """Read and validate a demonstrations file (JSON or YAML).

    ``check(document, source)``, if given, sees the parsed document before it is
    validated (a refusal by its size comes then at once:
    :func:`~imitrec.limits.check_document_size`)."""
    document = read_document(path)
    if check is not None:
        check(document, str(path))
    return demonstrations_from_dict(document, str(path))


def load_scene(path: str | Path) -> Scene:
    """Read and validate one scene file (JSON or YAML)."""
    return scene_from_dict(read_document(path), str(path))


def is_scene_stream(path: str | Path) -> bool:
    """True if ``path`` holds JSON Lines of scenes (``-`` is standard input)."""
    return str(path) == "-" or Path(path).suffix.lower() in (".jsonl", ".ndjson")


def iter_scenes(path: str | Path) -> Iterator[Scene]:
    """Scenes from a scene file, a JSON Lines file, or ``-`` (standard input, lazily).

    Blank lines are skipped; a bad line raises :class:`InputError` naming its number.
    """
    if not is_scene_stream(path):
        yield load_scene(path)
        return
    source, lines = scene_lines(path)
    for number, line in lines:
        yield scene_from_line(line, source, number)


def scene_lines(path: str | Path) -> tuple[str, Iterable[tuple[int, str]]]:
    """The source name of a JSON Lines file (or ``-``) and its non-blank lines, numbered from 1.

    Standard input is read lazily, a file at once.
    """
    source = "<stdin>" if str(path) == "-" else str(path)
    if str(path) == "-":
        lines: Iterable[str] = sys.stdin
    else:
        try:
            lines = read_bounded_text(Path(path)).splitlines()
        except FileNotFoundError:
            raise InputError(source, "", "no such file") from None
        except (OSError, UnicodeDecodeError) as error:
            raise InputError(source, "", f"cannot read ({error})") from None
    numbered = ((n, line) for n, line in enumerate(lines, start=1) if line.strip())
    return source, numbered


def scene_from_line(line: str, source: str, number: int) -> Scene:
    """The scene on line ``number`` of the JSON Lines file ``source``."""
    # without its line break (standard input keeps it), a column is one of this line's
    document = parse_json(line.rstrip("\r\n"), source, number)
    return scene_from_dict(document, source, prefix=f"line {number}")


# --------------------------------------------------------------------------- writing


def pose_to_dict(pose: np.ndarray, oriented: bool = True) -> dict[str, list[float]]:
    values = np.asarray(pose, dtype=float).tolist()
    if not oriented:
        return {"position": values[:3]}
    return {"position": values[:3], "orientation": values[3:]}


def _entity_to_dict(entity: Entity) -> dict[str, Any]:
    out: dict[str, Any] = {"kind": entity.kind}
    if entity.properties:
        out["properties"] = dict(entity.properties)
    return out


def demonstrations_to_dict(demos: DemonstrationSet) -> dict[str, Any]:
    """The ``imitrec/demonstrations@1`` document of a demonstration set."""
    out = []
    for demo in demos.demonstrations:
        # whole tracks to Python lists once, then one dict per sample
        poses = [
            (
                name,
                track.tolist(),
                (~np.isnan(track).any(axis=1)).tolist(),
                demos.entities[name].oriented,
            )
            for name, track in demo.poses.items()
        ]
        openings = [
            (name, track.tolist(), np.isfinite(track).tolist())
            for name, track in demo.openings.items()
        ]
        samples = []
        for s, time in enumerate(np.asarray(demo.times, dtype=float).tolist()):
            sample: dict[str, Any] = {
                "time": time,
                "poses": {
                    name: (
                        {"position": rows[s][:3], "orientation": rows[s][3:]}
                        if oriented
                        else {"position": rows[s][:3]}
                    )
                    for name, rows, seen, oriented in poses
                    if seen[s]
                },
            }
            opening = {name: values[s] for name, values, known in openings if known[s]}
            if opening:
                sample["opening"] = opening
            samples.append(sample)
        out.append({"name": demo.name, "samples": samples})
    return {
        "format": DEMONSTRATIONS_FORMAT,
        "action": demos.action,
        "frame": demos.frame,
        "entities": {name: _entity_to_dict(e) for name, e in demos.entities.items()},
        "demonstrations": out,
    }


def demonstrations_text(document: dict[str, Any]) -> str:
    """A demonstrations document as JSON text, one sample per line.

    As readable as an indented document and written by :mod:`json`'s C encoder
    (indenting falls back to the pure-Python one, ten times slower on large files).
    """
    encode = json.JSONEncoder(allow_nan=False).encode
    lines = ["{"]
    for key, value in document.items():
        if key != "demonstrations":
            lines.append(f" {encode(key)}: {encode(value)},")
    lines.append(' "demonstrations": [')
    demonstrations = document.get("demonstrations", [])
    for d, demo in enumerate(demonstrations):
        head = encode({k: v for k, v in demo.items() if k != "samples"})
        lines.append(f'  {head[:-1]}, "samples": [')
        samples = [f"   {encode(sample)}" for sample in demo.get("samples", [])]
        lines.append(",\n".join(samples))
        lines.append("  ]}" + ("," if d < len(demonstrations) - 1 else ""))
    lines += [" ]", "}"]
    return "\n".join(lines) + "\n"


def scene_to_dict(scene: Scene) -> dict[str, Any]:
    """The ``imitrec/scene@1`` document of a scene."""
    out: dict[str, Any] = {"format": SCENE_FORMAT, "frame": scene.frame}
    if scene.entities:
        out["entities"] = {name: _entity_to_dict(e) for name, e in scene.entities.items()}
    out["poses"] = {
        name: pose_to_dict(p, name not in scene.unoriented) for name, p in scene.poses.items()
    }
    if scene.openings:
        out["opening"] = {name: float(x) for name, x in scene.openings.items()}
    return out


def _target(path: Path) -> Path:
    """Where writing ``path`` lands: a symlink's final target (the link itself stays)."""
    return Path(os.path.realpath(path)) if path.is_symlink() else path


def check_output(path: str | Path) -> None:
    """:class:`InputError` unless ``path`` can be written (by :func:`atomic_output`).

    Called before any work, so that a bad ``-o`` fails at once and no input is read
    for nothing.  A FIFO, a device or ``/dev/null`` is written through; a regular file
    (or a new one) needs a writable folder, where a probe file is made and removed.
    """
    path = Path(path)
    target = _target(path)
    if target.is_dir():
        raise InputError(str(path), "", "is a directory, not a file")
    if target.exists() and not target.is_file():
        if not os.access(target, os.W_OK):
            raise InputError(str(path), "", "cannot write (permission denied)")
        return
    directory = target.parent if str(target.parent) else Path(".")
    if not directory.is_dir():
        raise InputError(str(path), "", f"cannot write: no directory {directory}")
    try:
        fd, name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".probe", dir=directory)
    except OSError as error:
        raise InputError(str(path), "", f"cannot write ({error.strerror})") from None
    os.close(fd)
    os.unlink(name)


@contextmanager
def atomic_output(path: str | Path, suffix: str = ".tmp") -> Iterator[Path]:
    """A path to write ``path``'s content to: a temporary file beside it, renamed to it on
    success; or, for a FIFO, a device or ``/dev/null``, ``path`` itself (written through).

    On any failure (an error, SIGINT, SIGTERM) the temporary file is removed, so ``path``
    is either the complete new file or untouched.  A symlink stays a symlink: its target
    is replaced.  The file gets the permissions the umask allows.  :class:`InputError` if
    ``path`` cannot be written (no such directory, no permission, a directory, a full disk).
    """
    path = Path(path)
    check_output(path)
    target = _target(path)
    if target.exists() and not target.is_file():  # FIFO, character or block device, socket
        try:
            yield target
        except OSError as error:
            raise InputError(str(path), "", f"cannot write ({error.strerror or error})") from None
        return
    directory = target.parent if str(target.parent) else Path(".")
    try:
        fd, name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=suffix, dir=directory)
    except OSError as error:
        raise InputError(str(path), "", f"cannot write ({error.strerror})") from None
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, target)
    except OSError as error:
        raise InputError(str(path), "", f"cannot write ({error.strerror or error})") from None
    finally:
        if tmp.exists():
            tmp.unlink()


@contextmanager
def _signals_held() -> Iterator[None]:
    """SIGINT and SIGTERM wait until the block is done (main thread only)."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    held = {signal.SIGINT, signal.SIGTERM}
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


@contextmanager
def atomic_directory(path: str | Path, marker: str) -> Iterator[Path]:
    """A new folder beside ``path`` to fill; on success it is renamed to ``path``.

    An older folder at ``path`` is replaced only if it is empty or holds ``marker`` (a
    file an earlier run wrote, e.g. ``report.md``): a folder of other files is never
    deleted.  The swap runs with SIGINT and SIGTERM held, and the new folder is removed
    on any failure, so ``path`` is always either the old folder or the complete new
    one, with no temporary folder left beside it.  :class:`InputError` if ``path`` is a
    file, a foreign folder, or its parent cannot be written.
    """
    import shutil

    path = Path(path)
    target = _target(path)
    if target.exists() and not target.is_dir():
        raise InputError(str(path), "", "exists and is not a folder")
    if target.is_dir() and any(target.iterdir()) and not (target / marker).is_file():
        raise InputError(
            str(path), "", f"is a folder without {marker}, not an earlier output: give a new folder"
        )
    parent = target.parent if str(target.parent) else Path(".")
    try:
        parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=parent))
    except OSError as error:
        raise InputError(str(path), "", f"cannot write ({error.strerror or error})") from None
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o777 & ~umask)
        yield tmp
        with _signals_held():
            old = None
            if target.exists():
                old = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".old", dir=parent))
                os.rename(target, old / target.name)
            os.rename(tmp, target)
            if old is not None:
                shutil.rmtree(old, ignore_errors=True)
    except OSError as error:
        raise InputError(str(path), "", f"cannot write ({error.strerror or error})") from None
    finally:
        if tmp.exists():
            with _signals_held():
                shutil.rmtree(tmp, ignore_errors=True)


def write_atomic(path: str | Path, text: str | bytes) -> None:
    """Write ``text`` (bytes: as they are; text: in UTF-8) to ``path`` through a temporary
    file and a rename (:func:`atomic_output`)."""
    with atomic_output(path) as tmp:
        if isinstance(text, bytes):
            tmp.write_bytes(text)
        else:
            tmp.write_text(text, encoding="utf-8")


def write_atomic_chunks(path: str | Path, chunks: Iterable[bytes], empty: bytes = b"\n") -> None:
    """Write ``chunks`` to ``path`` as they come, atomically (:func:`atomic_output`).

    A file gets each chunk in its temporary file at once (nothing is held in memory,
    the writing overlaps the work that makes the next chunk); a FIFO or a device gets
    them all at the end, as from :func:`write_atomic`.  Should the chunks end in an
    error, ``path`` is left as it was (and a FIFO gets nothing).  ``empty`` is written
    if the chunks hold nothing.
    """
    path = Path(path)
    target = _target(path)
    if target.exists() and not target.is_file():  # written through: all or nothing
        write_atomic(path, b"".join(chunks) or empty)
        return
    with atomic_output(path) as tmp, open(tmp, "wb") as file:
        wrote = False
        for chunk in chunks:
            file.write(chunk)
            wrote = wrote or bool(chunk)
        if not wrote:
            file.write(empty)


def save_figure(figure, path: str | Path, format: str = "png", **savefig) -> None:
    """``figure.savefig(path, **savefig)`` in ``format`` (PNG unless told), atomically
    (:func:`atomic_output`)."""
    with atomic_output(path, suffix=f".{format}") as tmp:
        figure.savefig(tmp, format=format, **savefig)


def dumps(document: Any) -> str:
    return json.dumps(document, indent=1, allow_nan=False)


def save_demonstrations(demos: DemonstrationSet, path: str | Path) -> None:
    """Write a demonstrations file (one sample per line), atomically.

    What the reader would refuse is refused first (:func:`check_readable`): what
    imitrec writes, it can read."""
    check_readable(demos)
    write_atomic(path, demonstrations_text(demonstrations_to_dict(demos)))


def check_readable(demos: DemonstrationSet) -> None:
    """:class:`InputError` (naming the demonstration set's source) if the reader would
    refuse the file of ``demos``: a position, an opening or a numeric property beyond
    :data:`MAX_MAGNITUDE`, a time beyond :data:`MAX_TIME`, a name with a control
    character or a lone surrogate."""
    source = demos.source or "<demonstrations>"
    names = [("action", demos.action), ("frame", demos.frame)]
    names += [(f"entities.{printable(n)}", n) for n in demos.entities]
    for name, entity in demos.entities.items():
        for key, value in entity.properties.items():
            where = f"entities.{printable(name)}.properties.{printable(key)}"
            names.append((where, key))
            if isinstance(value, str):
                names.append((where, value))
            elif isinstance(value, int | float) and not isinstance(value, bool):
                if not abs(value) <= MAX_MAGNITUDE:
                    raise InputError(source, where, f"{value:g} is beyond +-{MAX_MAGNITUDE:g}")
    names += [(f"demonstration {printable(d.name)}", d.name) for d in demos.demonstrations]
    for where, text in names:
        problem = string_problem(text)
        if problem:
            raise InputError(source, where, f"the name {printable(text)} {problem}")
    for demo in demos.demonstrations:
        where = f"demonstration {printable(demo.name)}"
        times = np.asarray(demo.times, dtype=float)
        if len(times) and not (np.abs(times) <= MAX_TIME).all():
            raise InputError(
                source, where, f"a time beyond +-{MAX_TIME:g} s, the longest a file holds"
            )
        for name, track in [*demo.poses.items(), *demo.openings.items()]:
            values = np.asarray(track, dtype=float)
            values = values[..., :3] if values.ndim == 2 else values
            with np.errstate(invalid="ignore"):
                far = np.abs(values) > MAX_MAGNITUDE  # NaN (unseen) is left out
            if far.any():
                raise InputError(
                    source,
                    f"{where}: {printable(name)}",
                    f"a position or opening beyond +-{MAX_MAGNITUDE:g}, the largest a file "
                    "holds (is the unit right?)",
                )


def save_scenes(scenes: Iterable[Scene], path: str | Path) -> None:
    """Scenes as JSON Lines (one compact document per line)."""
    lines = [json.dumps(scene_to_dict(s), allow_nan=False) for s in scenes]
    write_atomic(path, "\n".join(lines) + "\n")
