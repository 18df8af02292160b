"""The map file of ``imitrec import-hdf5``: which key or MuJoCo body of a file is which entity.

A map names the reference frame and, per entity, where its pose is::

    frame: world                         # the frame the file's poses are in
    action: lift_cube                    # optional
    quaternion: xyzw                     # order of every quaternion key (or per entity)
    entities:
      gripper:
        kind: end_effector
        position: robot0_eef_pos         # data/demo_N/obs/robot0_eef_pos, (T, 3)
        orientation: robot0_eef_quat     # (T, 4)
        opening: {key: robot0_gripper_qpos, weights: [1, -1]}
      cube:
        kind: object
        position: object[0:3]            # columns 0, 1, 2 of obs/object
        orientation: object[3:7]
        properties: {category: cube}

Sources of a pose (exactly one per entity):

* ``position`` (and ``orientation``): keys of every demonstration, ``(T, 3)`` and
  ``(T, 4)``, or slices ``key[a:b]`` of a flat key's columns.  A key without a
  ``/`` is under the demonstration's ``obs/``; one with a ``/`` is relative to the
  demonstration's group (``next_obs/robot0_eef_pos``).  ``quaternion`` says the
  order, ``xyzw`` (robosuite's observations) or ``wxyz`` (MuJoCo's states); it has
  no default, a wrong order would pass silently.  Without ``orientation`` the
  entity's axes are the frame's.
* ``matrix``: a key of homogeneous ``(T, 4, 4)`` poses (MimicGen's
  ``datagen_info/object_poses/...``).
* ``body`` or ``site``: a body or site of the demonstration's MuJoCo model, posed
  by forward kinematics from the recorded ``states`` (robosuite recordings, see
  :mod:`.robosuite`).

An optional ``offset`` is the entity's pose in the tracked frame.  ``frame`` may
also be ``{name: base, body: robot0_base}`` (or any pose source): every pose is then
expressed in that moving frame.

``opening`` (end effectors only) is the distance between the fingers:
``sum(weights * columns) * scale`` of a key (``key``), of the positions of MuJoCo
joints (``joints``, slide or hinge), or the distance between two bodies or sites
(``between``).  ``weights`` default to ``[1]`` for one column and ``[1, -1]`` for two
(robosuite's two-finger grippers: left finger minus right).

The file is JSON or YAML (by the ending), validated with pydantic before any data
is opened; problems raise :class:`~imitrec.errors.InputError` naming the map and
the place.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from ..errors import InputError
from ..files import PoseModel, _validate, read_document
from ..scene import Entity

Finite = Annotated[float, Field(allow_inf_nan=False)]
QuaternionOrder = Literal["xyzw", "wxyz"]

_KEY = re.compile(r"^(?P<path>[^\[\]\s]+?)(?:\[(?P<a>\d+)(?::(?P<b>\d+))?\])?$")


@dataclass(frozen=True)
class KeyRef:
    """A dataset of every demonstration, and optionally a range of its columns.

    Attributes
    ----------
    path : str
        Relative to the demonstration's group (``obs/robot0_eef_pos``).
    columns : tuple of (int, int) or None
        ``(a, b)``: columns ``a`` to ``b - 1`` of the last axis; None: all.
    text : str
        As the map wrote it, for messages.
    """

    path: str
    columns: tuple[int, int] | None
    text: str

    @property
    def width(self) -> int | None:
        return None if self.columns is None else self.columns[1] - self.columns[0]


def parse_key(text: str) -> KeyRef:
    """``robot0_eef_pos``, ``object[3:7]`` or ``robot0_gripper_qpos[0]`` as a :class:`KeyRef`.

    Raises
    ------
    ValueError
        For an empty or malformed key, or an empty range.
    """
    match = _KEY.match(text.strip())
    if not match or match["path"].startswith("/") or match["path"].endswith("/"):
        raise ValueError(f"not a key ({text!r}; write e.g. robot0_eef_pos or object[3:7])")
    path = match["path"]
    if "/" not in path:
        path = f"obs/{path}"
    columns = None
    if match["a"] is not None:
        a = int(match["a"])
        b = a + 1 if match["b"] is None else int(match["b"])
        if b <= a:
            raise ValueError(f"empty range of columns in {text!r}")
        columns = (a, b)
    return KeyRef(path, columns, text.strip())


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid")


def _key(value: str | None, width: int | None = None) -> str | None:
    if value is None:
        return None
    ref = parse_key(value)
    if width is not None and ref.width is not None and ref.width != width:
        raise ValueError(f"takes {width} columns; {ref.text} gives {ref.width}")
    return value


class PoseSource(_Model):
    """Where a pose is: keys, a matrix key, or a MuJoCo body or site (one of them)."""

    position: str | None = None
    orientation: str | None = None
    quaternion: QuaternionOrder | None = None
    matrix: str | None = None
    body: str | None = Field(default=None, min_length=1)
    site: str | None = Field(default=None, min_length=1)
    offset: PoseModel | None = None

    @field_validator("position")
    @classmethod
    def _position(cls, value):
        return _key(value, 3)

    @field_validator("orientation")
    @classmethod
    def _orientation(cls, value):
        return _key(value, 4)

    @field_validator("matrix")
    @classmethod
    def _matrix(cls, value):
        if value is not None and parse_key(value).columns is not None:
            raise ValueError("a matrix key is (T, 4, 4) or (T, 16): give it without columns")
        return value

    @model_validator(mode="after")
    def _one_source(self):
        given = [
            name
            for name in ("position", "matrix", "body", "site")
            if getattr(self, name) is not None
        ]
        if not given:
            if self.orientation is not None:
                raise ValueError("orientation without position")
            raise ValueError("no source: give position (and orientation), matrix, body or site")
        if len(given) > 1:
            raise ValueError(f"give one source, not {' and '.join(given)}")
        if self.orientation is not None and given != ["position"]:
            raise ValueError("orientation goes with position")
        if self.quaternion is not None and self.orientation is None:
            raise ValueError("quaternion (the order) goes with an orientation key")
        return self

    @property
    def source_kind(self) -> Literal["keys", "matrix", "body", "site"]:
        if self.position is not None:
            return "keys"
        if self.matrix is not None:
            return "matrix"
        return "body" if self.body is not None else "site"

    def keys(self) -> list[KeyRef]:
        """The dataset keys this source reads."""
        names = (self.position, self.orientation, self.matrix)
        return [parse_key(k) for k in names if k is not None]

    def label(self) -> str:
        """How messages name the source (``obs/robot0_eef_pos``, ``body cube_main``)."""
        kind = self.source_kind
        if kind == "keys":
            return " and ".join(k.text for k in self.keys())
        if kind == "matrix":
            return self.matrix
        return f"{kind} {getattr(self, kind)}"

    def offset_pose(self) -> np.ndarray | None:
        """The ``(7,)`` offset pose, or None."""
        return None if self.offset is None else self.offset.array()


class OpeningSource(_Model):
    """An end effector's opening: ``sum(weights * values) * scale`` or a distance."""

    key: str | None = None
    joints: Annotated[list[Annotated[str, Field(min_length=1)]], Field(min_length=1)] | None = None
    between: (
        Annotated[list[Annotated[str, Field(min_length=1)]], Field(min_length=2, max_length=2)]
        | None
    ) = None
    weights: Annotated[list[Finite], Field(min_length=1)] | None = None
    scale: Finite = 1.0

    @field_validator("key")
    @classmethod
    def _a_key(cls, value):
        return _key(value)

    @model_validator(mode="after")
    def _one_source(self):
        given = [n for n in ("key", "joints", "between") if getattr(self, n) is not None]
        if len(given) != 1:
            raise ValueError(
                "give one of key, joints (MuJoCo joints) or between (two bodies or sites)"
                if not given
                else f"give one source, not {' and '.join(given)}"
            )
        if self.between is not None and self.weights is not None:
            raise ValueError("weights go with key or joints, not between")
        if self.joints is not None and self.weights is not None:
            if len(self.weights) != len(self.joints):
                raise ValueError(
                    f"{len(self.weights)} weights for {len(self.joints)} joints: give one each"
                )
        return self

    def weights_for(self, count: int) -> np.ndarray | None:
        """The weights ``(count,)`` of ``count`` values (the defaults), or None if none fit."""
        if self.weights is not None:
            return np.array(self.weights) if len(self.weights) == count else None
        if count == 1:
            return np.array([1.0])
        if count == 2:
            return np.array([1.0, -1.0])
        return None

    def label(self) -> str:
        if self.key is not None:
            return self.key
        if self.joints is not None:
            return "joints " + ", ".join(self.joints)
        return "distance between " + " and ".join(self.between)


class Hdf5Entity(PoseSource):
    """One entity of the map: its kind, properties, pose source and opening."""

    kind: Literal["end_effector", "object"]
    properties: dict[str, str | bool | Finite] = Field(default_factory=dict)
    opening: OpeningSource | None = None

    @model_validator(mode="after")
    def _opening_of_an_end_effector(self):
        if self.opening is not None and self.kind != "end_effector":
            raise ValueError("only an end_effector has an opening")
        return self


class FrameSource(PoseSource):
    """A moving reference frame: its name and where its pose is."""

    name: str = Field(min_length=1)


class Hdf5Map(_Model):
    """A validated ``import-hdf5`` map (see the module docstring)."""

    frame: str | FrameSource
    action: str = ""
    quaternion: QuaternionOrder | None = None
    entities: dict[str, Hdf5Entity] = Field(min_length=1)

    @property
    def frame_name(self) -> str:
        return self.frame if isinstance(self.frame, str) else self.frame.name

    @property
    def frame_source(self) -> FrameSource | None:
        """The pose source of a moving frame, None for the file's own frame."""
        return None if isinstance(self.frame, str) else self.frame

    def sources(self) -> dict[str, PoseSource]:
        """Every pose source by name: the moving frame (if any) first, then the entities."""
        out: dict[str, PoseSource] = {}
        if self.frame_source is not None:
            out[self.frame_name] = self.frame_source
        out.update(self.entities)
        return out

    def order(self, source: PoseSource) -> QuaternionOrder:
        """The quaternion order of a source's orientation key (validated to exist)."""
        order = source.quaternion or self.quaternion
        if order is None:  # hdf5_map_from_dict refuses such maps
            raise ValueError("no quaternion order")
        return order

    def uses_states(self) -> bool:
        """True if some pose or opening comes from MuJoCo states (a body, site or joint)."""
        for source in self.sources().values():
            if source.source_kind in ("body", "site"):
                return True
        return any(e.opening is not None and e.opening.key is None for e in self.entities.values())

    def entity_objects(self) -> dict[str, Entity]:
        """The :class:`~imitrec.scene.Entity` of every mapped entity, in map order."""
        return {
            name: Entity(name, source.kind, dict(source.properties))
            for name, source in self.entities.items()
        }


def hdf5_map_from_dict(data, source: str = "<map>") -> Hdf5Map:
    """Validate a parsed ``import-hdf5`` map (checks beyond the schema included)."""
    model = _validate(Hdf5Map, data, source)
    if isinstance(model.frame, str) and not model.frame.strip():
        raise InputError(source, "frame", "empty frame name")
    if not any(e.kind == "end_effector" for e in model.entities.values()):
        raise InputError(source, "entities", "no entity of kind end_effector")
    where_of = {model.frame_name: "frame"} if model.frame_source is not None else {}
    where_of.update({name: f"entities.{name}" for name in model.entities})
    for name, entity in model.sources().items():
        where = where_of[name]
        if where != "frame":
            if not name.strip():
                raise InputError(source, where, "empty entity name")
            if name == model.frame_name:
                raise InputError(source, where, "entity has the name of the frame")
        if entity.orientation is not None and entity.quaternion is None and not model.quaternion:
            raise InputError(
                source,
                f"{where}.quaternion",
                "missing: give the quaternion order of its orientation key, xyzw (robosuite "
                "observations) or wxyz (MuJoCo), here or once at the top",
            )
    return model


def check_maps_agree(maps: list[Hdf5Map], names: list[str]) -> None:
    """InputError unless every map names the same entities, of the same kinds and
    properties, in a frame of the same name as the first (maps of different robots
    put into one demonstrations file)."""
    first, reference = maps[0], names[0]
    for mapping, name in zip(maps[1:], names[1:], strict=True):
        if mapping.frame_name != first.frame_name:
            raise InputError(
                name,
                "frame",
                f"{mapping.frame_name!r}, but {reference} has {first.frame_name!r}: the "
                "demonstrations of one file share one frame",
            )
        mine, theirs = set(mapping.entities), set(first.entities)
        if mine != theirs:
            extra, missing = sorted(mine - theirs), sorted(theirs - mine)
            what = "; ".join(
                part
                for part in (
                    f"names {', '.join(map(repr, extra))}, which {reference} does not"
                    if extra
                    else "",
                    f"lacks {', '.join(map(repr, missing))} of {reference}" if missing else "",
                )
                if part
            )
            raise InputError(name, "entities", f"{what}: the maps must name the same entities")
        for entity, source in mapping.entities.items():
            other = first.entities[entity]
            for field in ("kind", "properties"):
                if getattr(source, field) != getattr(other, field):
                    raise InputError(
                        name,
                        f"entities.{entity}.{field}",
                        f"{getattr(source, field)!r}, but {reference} gives "
                        f"{getattr(other, field)!r}",
                    )


def load_hdf5_map(path: str | Path) -> Hdf5Map:
    """Read and validate an ``import-hdf5`` map (JSON, or YAML by its ending)."""
    return hdf5_map_from_dict(read_document(path), str(path))
