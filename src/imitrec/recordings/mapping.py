"""The map file of ``imitrec import-bag``: which recorded thing is which entity.

A map names the robot reference frame and, per entity, where its pose comes from::

    frame: torso_lift_link
    action: place_mug_on_saucer            # optional
    entities:
      hand:   {kind: end_effector, tf: r_gripper_tool_frame}
      mug:    {kind: object, marker: 4, properties: {category: mug}}
      saucer: {kind: object, topic: /saucer_pose}

An end effector may name where its opening (the distance between its fingers, for
whole tasks) comes from: ``opening: {joint: r_gripper_joint, scale: 1.0}`` reads
that joint's position from ``sensor_msgs/JointState`` messages (on ``topic``,
default ``/joint_states``) times ``scale``.

Exactly one source per entity: ``tf`` (a frame of the tf tree), ``marker`` (an
``ar_track_alvar_msgs/AlvarMarkers`` id, on ``--marker-topic`` unless the entity
also gives ``topic``) or ``topic`` (a ``geometry_msgs/PoseStamped`` topic).  An
optional ``offset`` is the entity's pose in the tracked frame (e.g. the mug's
centre seen from a marker glued on its side).

The ranges file of ``--split FILE`` is a list of ``{name, start, end, bag}``,
seconds relative to the bag's start (``bag`` optional, see :class:`TimeRange`).

Both are JSON or YAML (by the ending) and are validated with pydantic; problems
raise :class:`~imitrec.errors.InputError` naming the file and the place.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from ..errors import InputError
from ..files import MAX_MAGNITUDE, MAX_TIME, Name, PoseModel, _validate, read_document
from ..scene import Entity

Finite = Annotated[float, Field(allow_inf_nan=False, ge=-MAX_MAGNITUDE, le=MAX_MAGNITUDE)]
Seconds = Annotated[float, Field(allow_inf_nan=False, ge=-MAX_TIME, le=MAX_TIME)]


def frame_name(name: str) -> str:
    """A tf frame name without the leading ``/`` of ROS 1's ``tf_prefix`` days."""
    return name.strip().lstrip("/")


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid")


class OpeningSource(_Model):
    """Where an end effector's opening comes from: a joint of ``sensor_msgs/JointState``.

    The opening is ``scale`` times the joint's position (e.g. 2 for one finger of
    two that move symmetrically); negative values (a closed gripper's encoder
    noise) are read as 0.
    """

    joint: str = Field(min_length=1)
    scale: Annotated[float, Field(allow_inf_nan=False, gt=0)] = 1.0
    topic: str = Field(default="/joint_states", min_length=1)


class EntitySource(_Model):
    """One entity of the map: its kind, properties and the source of its pose."""

    kind: Literal["end_effector", "object"]
    properties: dict[str, Name | bool | Finite] = Field(default_factory=dict)
    tf: str | None = Field(default=None, min_length=1)
    marker: Annotated[int, Field(ge=0, lt=2**32)] | None = None
    topic: str | None = Field(default=None, min_length=1)
    offset: PoseModel | None = None
    opening: OpeningSource | None = None

    @field_validator("marker", mode="before")
    @classmethod
    def _integer_marker(cls, value):
        if isinstance(value, bool) or (isinstance(value, float) and not value.is_integer()):
            raise ValueError("a marker id is a whole number")
        return value

    @model_validator(mode="after")
    def _one_source(self) -> EntitySource:
        if self.tf is not None and (self.marker is not None or self.topic is not None):
            raise ValueError("give one source: tf, marker or topic")
        if self.tf is None and self.marker is None and self.topic is None:
            raise ValueError("no source: give tf, marker or topic")
        return self

    @property
    def source_kind(self) -> Literal["tf", "marker", "topic"]:
        if self.tf is not None:
            return "tf"
        return "marker" if self.marker is not None else "topic"

    def offset_pose(self) -> np.ndarray | None:
        """The ``(7,)`` offset pose, or None."""
        return None if self.offset is None else self.offset.array()


class RecordingMap(_Model):
    """A validated map file (see the module docstring)."""

    frame: Name = Field(min_length=1)
    action: Name = ""
    entities: dict[str, EntitySource] = Field(min_length=1)

    @field_validator("frame")
    @classmethod
    def _strip(cls, value: str) -> str:
        value = frame_name(value)
        if not value:
            raise ValueError("empty frame name")
        return value

    def entity_objects(self) -> dict[str, Entity]:
        """The :class:`~imitrec.scene.Entity` of every mapped entity, in map order."""
        return {
            name: Entity(name, source.kind, dict(source.properties))
            for name, source in self.entities.items()
        }


def map_from_dict(data, source: str = "<map>") -> RecordingMap:
    """Validate a parsed map document (extra checks beyond the schema included)."""
    model = _validate(RecordingMap, data, source)
    if not any(e.kind == "end_effector" for e in model.entities.values()):
        raise InputError(source, "entities", "no entity of kind end_effector")
    markers: dict[tuple[str | None, int], str] = {}
    for name, entity in model.entities.items():
        where = f"entities.{name}"
        if not name.strip():
            raise InputError(source, where, "empty entity name")
        if name == model.frame:
            raise InputError(source, where, "entity has the name of the frame")
        if entity.tf is not None and frame_name(entity.tf) == model.frame:
            raise InputError(source, f"{where}.tf", "is the reference frame itself")
        if entity.opening is not None and entity.kind != "end_effector":
            raise InputError(source, f"{where}.opening", "only an end_effector has an opening")
        if entity.marker is not None:
            key = (entity.topic, entity.marker)
            if key in markers:
                raise InputError(
                    source, f"{where}.marker", f"marker {entity.marker} is also {markers[key]!r}"
                )
            markers[key] = name
    return model


def load_map(path: str | Path) -> RecordingMap:
    """Read and validate a map file (JSON, or YAML by its ending)."""
    return map_from_dict(read_document(path), str(path))


class TimeRange(_Model):
    """One demonstration cut out of a recording by ``--split FILE``.

    ``start`` and ``end`` are seconds relative to the start of the bag (the record
    time of its first message, what ``rosbag info`` shows as *start*).  ``bag``,
    if given, restricts the range to the bag of that name (file name or stem).
    """

    name: Name = Field(min_length=1)
    start: Seconds = Field(ge=0)
    end: Seconds
    bag: str | None = Field(default=None, min_length=1)

    @model_validator(mode="after")
    def _ordered(self) -> TimeRange:
        if not self.end > self.start:
            raise ValueError(f"end ({self.end}) must be after start ({self.start})")
        return self


class _Ranges(_Model):
    ranges: Annotated[list[TimeRange], Field(min_length=1)]


def load_ranges(path: str | Path) -> list[TimeRange]:
    """Read and validate a ranges file: a list of ``{name, start, end[, bag]}``.

    A mapping ``{ranges: [...]}`` holding that list is accepted too.
    """
    source = str(path)
    data = read_document(path)
    bare = not isinstance(data, dict)
    try:
        return _validate(_Ranges, {"ranges": data} if bare else data, source).ranges
    except InputError as error:
        if not bare:
            raise
        where = error.where.removeprefix("ranges").lstrip(".")
        raise InputError(source, where, error.what) from None
