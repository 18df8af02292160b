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
import sys
import tempfile
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from .errors import InputError
from .scene import Demonstration, DemonstrationSet, Entity, Scene

DEMONSTRATIONS_FORMAT = "imitrec/demonstrations@1"
SCENE_FORMAT = "imitrec/scene@1"
DECISION_FORMAT = "imitrec/decision@1"

# strict: a number, never a string or a boolean that looks like one
Finite = Annotated[float, Field(allow_inf_nan=False, strict=True)]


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
    orientation: Annotated[list[Finite], Field(min_length=4, max_length=4)] | None = None

    @field_validator("orientation")
    @classmethod
    def _unit_quaternion(cls, q: list[float] | None) -> list[float] | None:
        if q is None:
            raise ValueError("orientation must be 4 numbers (or omit the key)")
        norm = math.sqrt(sum(c * c for c in q))
        if norm < 1e-9:
            raise ValueError("zero quaternion")
        return [c / norm for c in q]

    @property
    def oriented(self) -> bool:
        return self.orientation is not None

    def array(self) -> np.ndarray:
        return np.array([*self.position, *(self.orientation or (0.0, 0.0, 0.0, 1.0))])


class EntityModel(_Model):
    kind: Literal["end_effector", "object"]
    properties: dict[str, str | bool | Finite | list[Finite]] = Field(default_factory=dict)


NonNegative = Annotated[float, Field(allow_inf_nan=False, strict=True, ge=0)]


class SampleModel(_Model):
    time: Finite
    poses: dict[str, PoseModel] = Field(default_factory=dict)
    opening: dict[str, NonNegative] = Field(default_factory=dict)


class DemonstrationModel(_Model):
    name: str = Field(min_length=1)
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
    action: str = ""
    frame: str = Field(min_length=1)
    entities: dict[str, EntityModel]
    demonstrations: list[DemonstrationModel] = Field(min_length=1)


class SceneModel(_Model):
    format: Literal["imitrec/scene@1"]
    frame: str = Field(min_length=1)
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
        raise InputError(source, ".".join(p for p in (prefix, where) if p), what) from None


def _parse_text(text: str, source: str, yaml_ok: bool) -> Any:
    if yaml_ok:
        import yaml

        try:
            return yaml.safe_load(text)
        except yaml.YAMLError as error:
            mark = getattr(error, "problem_mark", None)
            where = f"line {mark.line + 1} column {mark.column + 1}" if mark else ""
            raise InputError(
                source, where, f"broken YAML ({getattr(error, 'problem', error)})"
            ) from None
    try:
        return json.loads(text, parse_constant=_reject_constant)
    except json.JSONDecodeError as error:
        raise InputError(
            source, f"line {error.lineno} column {error.colno}", f"broken JSON ({error.msg})"
        ) from None
    except ValueError as error:
        raise InputError(source, "", str(error)) from None


def _reject_constant(name: str) -> float:
    # NaN and Infinity (not JSON, but Python writes them) are read as floats, so that
    # validation rejects them at their place: ``poses.cup.position[0]: ... finite number``.
    return float(name)


def read_document(path: str | Path) -> Any:
    """The parsed content of a JSON or YAML file; :class:`InputError` if unreadable."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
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
            raise InputError(source, f"{prefix}.{name}", "entity has the name of the frame")
        properties = dict(model.properties)
        for key, value in properties.items():
            where = f"{prefix}.{name}.properties.{key}"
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
    if len(demos) < 2:
        raise InputError(source, "demonstrations", f"too few demonstrations ({len(demos)}; need 2)")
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
    entities = _entities(model.entities, model.frame, source, "entities")
    poses = {name: pose.array() for name, pose in model.poses.items()}
    unoriented = frozenset(name for name, pose in model.poses.items() if not pose.oriented)
    for name in unoriented & set(entities):
        entities[name] = replace(entities[name], oriented=False)
    return Scene(
        model.frame, poses, entities, source, prefix, dict(model.opening), unoriented=unoriented
    )


def load_demonstrations(path: str | Path) -> DemonstrationSet:
    """Read and validate a demonstrations file (JSON or YAML)."""
    return demonstrations_from_dict(read_document(path), str(path))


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
            lines = Path(path).read_text(encoding="utf-8").splitlines()
        except FileNotFoundError:
            raise InputError(source, "", "no such file") from None
        except (OSError, UnicodeDecodeError) as error:
            raise InputError(source, "", f"cannot read ({error})") from None
    numbered = ((n, line) for n, line in enumerate(lines, start=1) if line.strip())
    return source, numbered


def scene_from_line(line: str, source: str, number: int) -> Scene:
    """The scene on line ``number`` of the JSON Lines file ``source``."""
    try:
        data = json.loads(line, parse_constant=_reject_constant)
    except json.JSONDecodeError as error:
        raise InputError(
            source, f"line {number} column {error.colno}", f"broken JSON ({error.msg})"
        ) from None
    except ValueError as error:
        raise InputError(source, f"line {number}", str(error)) from None
    return scene_from_dict(data, source, prefix=f"line {number}")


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


@contextmanager
def atomic_output(path: str | Path, suffix: str = ".tmp") -> Iterator[Path]:
    """A temporary path beside ``path`` to write to; renamed to ``path`` on success.

    On any failure the temporary file is removed, so ``path`` is either the complete
    new file or untouched.  The file gets the permissions the umask allows.
    :class:`InputError` if ``path`` cannot be written (no such directory, no permission,
    a directory).
    """
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise InputError(str(path), "", "is a directory, not a file")
    try:
        fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=directory)
    except OSError as error:
        raise InputError(str(path), "", f"cannot write ({error.strerror})") from None
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and a rename (:func:`atomic_output`)."""
    with atomic_output(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def save_figure(figure, path: str | Path, format: str = "png", **savefig) -> None:
    """``figure.savefig(path, **savefig)`` in ``format`` (PNG unless told), atomically
    (:func:`atomic_output`)."""
    with atomic_output(path, suffix=f".{format}") as tmp:
        figure.savefig(tmp, format=format, **savefig)


def dumps(document: Any) -> str:
    return json.dumps(document, indent=1, allow_nan=False)


def save_demonstrations(demos: DemonstrationSet, path: str | Path) -> None:
    """Write a demonstrations file (one sample per line), atomically."""
    write_atomic(path, demonstrations_text(demonstrations_to_dict(demos)))


def save_scenes(scenes: Iterable[Scene], path: str | Path) -> None:
    """Scenes as JSON Lines (one compact document per line)."""
    lines = [json.dumps(scene_to_dict(s), allow_nan=False) for s in scenes]
    write_atomic(path, "\n".join(lines) + "\n")
