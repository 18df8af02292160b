"""Demonstrations from ROS 1 and ROS 2 recordings, read with the ``rosbags`` package.

No ROS installation is needed.  Formats: ROS 1 ``.bag`` files and ROS 2 bags (a
directory with ``metadata.yaml`` and ``.db3`` -- sqlite3 -- or ``.mcap`` files).

What is read (topic names are options, see :class:`BagOptions`):

* ``/tf`` and ``/tf_static`` -- ``tf2_msgs/msg/TFMessage`` or ROS 1's older
  ``tf/tfMessage``: the tf tree, static edges holding at all times, moving edges
  interpolated between their samples (:mod:`.tf_tree`);
* ``/ar_pose_marker`` -- ``ar_track_alvar_msgs/msg/AlvarMarkers``: the markers of
  the map's ``marker`` entities (the type is registered from its ``.msg`` text
  when a bag does not carry its definition);
* the map's ``topic`` entities -- ``geometry_msgs/msg/PoseStamped``;
* the map's ``opening`` joints -- ``sensor_msgs/msg/JointState`` (default topic
  ``/joint_states``): the opening of an end effector, its joint's position times
  the map's ``scale``, resampled like the poses.

Every pose is brought into the map's reference ``frame`` through the tf tree at
the message's own time (its header stamp; the record time if the stamp is
zero).  Then every entity is resampled on a regular grid of ``rate`` Hz:

* the grid starts at the first instant at which every entity is known and ends
  at the last such instant (no extrapolation, ever);
* an entity is known between two consecutive sightings at most ``max_gap``
  seconds apart (the gap is *bridged*: interpolated, with a warning if it is
  noticeably longer than the entity's usual rhythm); inside a longer gap it is
  unknown and its samples are NaN (left out of the file), with a warning.

(The resampling and ``--split`` are :mod:`.cutting`'s, shared with ``import-hdf5``.)

Times in the output are seconds from the start of each demonstration; times in
messages, warnings and ranges files are seconds from the start of the bag (the
record time of its first message).

Bad recordings raise :class:`~imitrec.errors.InputError` naming the bag.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..scene import DemonstrationSet
from .cutting import CutOptions, EntityTrack, Progress, Recording, UniqueNames, Warn
from .cutting import demonstrations_from_recording as demonstrations_from_recording
from .mapping import EntitySource, RecordingMap, frame_name
from .tf_tree import TfChain, TfTree
from .tracks import PoseTrack, ValueTrack

TF_TYPES = ("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage")
MARKERS_TYPE = "ar_track_alvar_msgs/msg/AlvarMarkers"
POSE_TYPE = "geometry_msgs/msg/PoseStamped"
JOINTS_TYPE = "sensor_msgs/msg/JointState"

#: ``.msg`` text of the message types imitrec reads that ROS distributions' type
#: stores may lack; used only when a bag carries no definition of its own.
MSG_DEFINITIONS = {
    "tf2_msgs/msg/TFMessage": "geometry_msgs/TransformStamped[] transforms\n",
    "tf/msg/tfMessage": "geometry_msgs/TransformStamped[] transforms\n",
    "ar_track_alvar_msgs/msg/AlvarMarker": (
        "Header header\nuint32 id\nuint32 confidence\ngeometry_msgs/PoseStamped pose\n"
    ),
    "ar_track_alvar_msgs/msg/AlvarMarkers": "Header header\nAlvarMarker[] markers\n",
}


@dataclass
class BagOptions(CutOptions):
    """How ``import-bag`` reads and cuts recordings (the command's options).

    The cutting options (rate, gaps, ``--split``) are :class:`~.cutting.CutOptions`'.

    Attributes
    ----------
    tf_topic, tf_static_topic, marker_topic : str
        Topic names.
    """

    tf_topic: str = "/tf"
    tf_static_topic: str = "/tf_static"
    marker_topic: str = "/ar_pose_marker"


# --------------------------------------------------------------------------- reading


def resolve_bag(path: Path) -> tuple[Path, str]:
    """The path to open and the bag's name.

    A ``.bag`` file is a ROS 1 bag; a directory with ``metadata.yaml`` is a ROS 2
    bag (so is one of its ``.db3``/``.mcap`` files or its ``metadata.yaml``).
    """
    source = str(path)
    if not path.exists():
        raise InputError(source, "", "no such file or directory")
    if path.is_dir():
        if (path / "metadata.yaml").is_file():
            return path, path.resolve().name
        raise InputError(source, "", "not a ROS 2 bag (a directory without metadata.yaml)")
    if path.suffix == ".bag":
        return path, path.stem
    if path.suffix in (".db3", ".mcap", ".yaml") and (path.parent / "metadata.yaml").is_file():
        return path.parent, path.parent.resolve().name
    if path.suffix == ".mcap":
        raise InputError(
            source, "", "an .mcap file without the metadata.yaml of its ROS 2 bag directory"
        )
    raise InputError(source, "", "not a ROS bag (give a ROS 1 .bag file or a ROS 2 bag directory)")


def check_ros2_bag(path: Path, source: str) -> None:
    """What rosbags would read of a ROS 2 bag without bounds, checked first.

    Its ``metadata.yaml`` is read as imitrec reads YAML (at most ``BAG_METADATA_BYTES``,
    values, nesting and aliases counted, keys given twice refused) before rosbags
    parses it; a ``.db3`` database may hold no view (a view may be a query that never
    ends where rosbags expects a table).
    """
    import sqlite3

    from ..files import _parse_text, read_bounded_text

    metadata = path / "metadata.yaml"
    where = str(metadata)
    try:
        text = read_bounded_text(metadata, "BAG_METADATA_BYTES")
    except (OSError, UnicodeDecodeError) as error:
        raise InputError(where, "", f"cannot read ({_reason(error)})") from None
    _parse_text(text, where, True)
    for database in sorted(path.glob("*.db3")):
        try:
            with sqlite3.connect(f"file:{database}?mode=ro", uri=True) as connection:
                views = connection.execute(
                    "SELECT name FROM sqlite_master WHERE type = 'view'"
                ).fetchall()
        except sqlite3.Error as error:
            what = f"cannot read the bag ({database.name}: {_reason(error)})"
            raise InputError(source, "", what) from None
        if views:
            raise InputError(
                source,
                database.name,
                f"holds a view ({views[0][0]!r}): a ROS 2 bag's tables are tables",
            )


def bound_chunks(reader, source: str) -> None:
    """Make every ROS 1 chunk decompress to at most ``BAG_CHUNK_BYTES`` (and to the size
    its header declares): a few kilobytes of bz2 may inflate to gigabytes."""
    import bz2

    from ..limits import how_to_raise, limit

    try:
        import lz4.frame as lz4_frame
    except ImportError:  # pragma: no cover - rosbags needs it
        lz4_frame = None
    most = limit("BAG_CHUNK_BYTES")

    def bounded(make):
        def decompress(data: bytes) -> bytes:
            decompressor = make()
            out = decompressor.decompress(data, max_length=most + 1)
            if len(out) > most or not decompressor.eof:
                raise InputError(
                    source,
                    "",
                    f"a chunk decompresses to more than {most:,} bytes, beyond "
                    f"{how_to_raise('BAG_CHUNK_BYTES')}",
                )
            return out

        return decompress

    makers = {bz2.decompress: bz2.BZ2Decompressor}
    if lz4_frame is not None:
        makers[lz4_frame.decompress] = lz4_frame.LZ4FrameDecompressor
    for one in getattr(reader, "readers", []):
        chunks = getattr(one, "chunks", None)
        if not isinstance(chunks, dict):
            continue
        for position, chunk in chunks.items():
            make = makers.get(chunk.decompressor)
            if make is not None:
                chunks[position] = chunk._replace(decompressor=bounded(make))


def _reason(error: BaseException) -> str:
    """A one-line description of a reader's exception."""
    text = " ".join(str(error).split()) or type(error).__name__
    return text if len(text) <= 200 else text[:197] + "..."


def _type_references(fields) -> list[str]:
    """Names of the message types used by the fields of a parsed definition."""
    from rosbags.interfaces import Nodetype

    out = []

    def walk(desc):
        kind, detail = desc
        if kind == Nodetype.NAME:
            out.append(detail)
        elif kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            walk(detail[0])

    for _name, desc in fields:
        walk(desc)
    return out


def _ensure_type(store, fallback, name: str, source: str) -> None:
    """Register ``name`` (and what it uses) in ``store`` if the bag did not define it.

    Definitions come from ``fallback`` (the type store of a ROS distribution) or
    from :data:`MSG_DEFINITIONS`.
    """
    from rosbags.typesys import get_types_from_msg

    if name in store.fielddefs:
        return
    if name in fallback.fielddefs:
        types = {name: fallback.fielddefs[name]}
    elif name in MSG_DEFINITIONS:
        types = get_types_from_msg(MSG_DEFINITIONS[name], name)
    else:
        raise InputError(source, "", f"message type {name} is not defined in the bag")
    for used in _type_references(types[name][1]):
        _ensure_type(store, fallback, used, source)
    store.register(types)


def _ns(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _first_stamp(record_ns: int, *headers) -> int:
    """The first non-zero header stamp, else the record time."""
    for header in headers:
        if header is not None and (ns := _ns(header.stamp)) != 0:
            return ns
    return record_ns


def _pose_of(position, orientation) -> tuple[float, ...]:
    """The 7 numbers of a pose from message fields, unchecked (see :func:`_valid_poses`)."""
    return (
        position.x,
        position.y,
        position.z,
        orientation.x,
        orientation.y,
        orientation.z,
        orientation.w,
    )


def _valid_poses(poses) -> tuple[np.ndarray, np.ndarray]:
    """``(mask (K,), poses (K, 7))``: which raw poses are usable, quaternions normalised.

    A pose is unusable if a number is not finite, a coordinate exceeds
    :data:`~imitrec.files.MAX_MAGNITUDE` or its quaternion's norm is not within
    :data:`~imitrec.files.UNIT_TOLERANCE` of 1 (norms computed without overflow).
    """
    from ..files import MAX_MAGNITUDE, UNIT_TOLERANCE

    poses = np.asarray(poses, dtype=float).reshape(-1, 7)
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        quat = poses[:, 3:]
        scale = np.max(np.abs(quat), axis=1)
        norm = scale * np.linalg.norm(quat / np.where(scale > 0, scale, 1.0)[:, None], axis=1)
        valid = (
            np.isfinite(poses).all(axis=1)
            & (np.abs(poses[:, :3]) <= MAX_MAGNITUDE).all(axis=1)
            & (np.abs(norm - 1.0) <= UNIT_TOLERANCE)
        )
    out = poses[valid]
    out[:, 3:] /= norm[valid, None]
    return valid, out


def _topic_list(topics) -> str:
    names = sorted(topics)
    shown = ", ".join(names[:8]) + (", ..." if len(names) > 8 else "")
    return shown or "none"


@dataclass
class _Collected:
    """Raw sightings of one bag, times in ns since the bag's start."""

    static: dict[tuple[str, str], list[float]] = field(default_factory=dict)
    dynamic: dict[tuple[str, str], tuple[list[int], list[list[float]]]] = field(
        default_factory=dict
    )
    sightings: dict[str, dict[str, tuple[list[int], list[list[float]]]]] = field(
        default_factory=dict
    )
    marker_ids: dict[str, set[int]] = field(default_factory=dict)
    messages: dict[str, int] = field(default_factory=dict)
    frames: dict[tuple[str, str], tuple[str, str] | None] = field(default_factory=dict)
    joints: dict[str, tuple[list[int], list[float]]] = field(default_factory=dict)
    joint_names: dict[str, set[str]] = field(default_factory=dict)

    def sight(self, entity: str, frame: str, time: int, pose: tuple[float, ...]) -> None:
        times, poses = self.sightings.setdefault(entity, {}).setdefault(frame, ([], []))
        times.append(time)
        poses.append(pose)


def read_recording(
    path: str | Path,
    mapping: RecordingMap,
    options: BagOptions,
    progress: Progress | None = None,
    warn: Warn | None = None,
) -> Recording:
    """Read one bag: the track of every entity of ``mapping`` in its reference frame.

    Parameters
    ----------
    path : str or Path
        A ROS 1 ``.bag`` file or a ROS 2 bag directory.
    mapping : RecordingMap
    options : BagOptions
    progress : callable, optional
        ``progress(source, done, total)`` as messages are read.
    warn : callable, optional
        Receives one line per problem that does not stop the import.

    Raises
    ------
    InputError
        Unreadable bag, missing topic, marker never seen, no tf path, ...
    """
    source = str(path)
    bag_path, name = resolve_bag(Path(path))
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore
    except ImportError:  # pragma: no cover - the bags extra is missing
        raise InputError(
            source, "", "reading bags needs the rosbags package (pip install 'imitrec[bags]')"
        ) from None
    ros1 = bag_path.suffix == ".bag" and bag_path.is_file()
    if not ros1:
        check_ros2_bag(bag_path, source)
    fallback = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    try:
        reader = AnyReader([bag_path], default_typestore=fallback)
        reader.open()
        bound_chunks(reader, source)
    except InputError:
        raise
    except Exception as error:
        raise InputError(source, "", f"cannot read the bag ({_reason(error)})") from None
    try:
        collected, start_ns, end_ns = _collect(reader, fallback, source, mapping, options, progress)
    finally:
        try:
            reader.close()
        except Exception:  # noqa: BLE001 - closing a broken bag may fail too
            pass
    return _recording(source, name, collected, start_ns, end_ns, mapping, options, warn)


def _select(reader, source, mapping, options):
    """The connections the map needs, checked (their topics present, of the right type),
    and per kind of topic what it gives: ``(selected, tf_topics, markers, poses, joints)``
    -- tf topic -> static, marker topic -> id -> entity, pose topic -> entities, joint
    topic -> joint -> end effector."""
    topics: dict[str, list] = {}
    for connection in reader.connections:
        topics.setdefault(connection.topic, []).append(connection)
    tf_topics = {options.tf_topic: False, options.tf_static_topic: True}
    markers: dict[str, dict[int, str]] = {}
    poses: dict[str, list[str]] = {}
    for name, entity in mapping.entities.items():
        kind = entity.source_kind
        where = f"entity {name}"
        if kind == "tf":
            if not any(t in topics for t in tf_topics):
                raise InputError(
                    source,
                    where,
                    f"no tf data: the bag has no topic {options.tf_topic} or "
                    f"{options.tf_static_topic} (topics: {_topic_list(topics)})",
                )
            continue
        topic = entity.topic if entity.topic is not None else options.marker_topic
        if topic not in topics:
            raise InputError(
                source, where, f"no topic {topic} in the bag (topics: {_topic_list(topics)})"
            )
        if kind == "marker":
            markers.setdefault(topic, {})[entity.marker] = name
        else:
            poses.setdefault(topic, []).append(name)
    joints: dict[str, dict[str, str]] = {}  # topic -> joint -> end effector
    for name, entity in mapping.entities.items():
        if entity.opening is None:
            continue
        topic = entity.opening.topic
        if topic not in topics:
            raise InputError(
                source,
                f"entity {name}",
                f"no topic {topic} in the bag for the opening (topics: {_topic_list(topics)})",
            )
        joints.setdefault(topic, {})[entity.opening.joint] = name
    wanted = {**{t: TF_TYPES for t in tf_topics}, **{t: (MARKERS_TYPE,) for t in markers}}
    wanted.update({t: (POSE_TYPE,) for t in poses})
    wanted.update({t: (JOINTS_TYPE,) for t in joints})
    selected = []
    for topic, types in wanted.items():
        for connection in topics.get(topic, []):
            if connection.msgtype not in types:
                raise InputError(
                    source,
                    f"topic {topic}",
                    f"has type {connection.msgtype}, not {' or '.join(types)}",
                )
            selected.append(connection)
    return selected, tf_topics, markers, poses, joints


def _collect(reader, fallback, source, mapping, options, progress):
    """Read the messages of the topics the map needs; (collected, start_ns, end_ns)."""
    selected, tf_topics, markers, poses, joints = _select(reader, source, mapping, options)
    collected = _Collected()
    try:
        start_ns = reader.start_time
        end_ns = reader.end_time
        for msgtype in {c.msgtype for c in selected}:
            _ensure_type(reader.typestore, fallback, msgtype, source)
        total = sum(max(c.msgcount, 0) for c in selected)
        done = 0
        if progress:
            progress(source, 0, total)
        for connection, record_ns, raw in reader.messages(connections=selected):
            message = reader.deserialize(raw, connection.msgtype)
            topic = connection.topic
            collected.messages[topic] = collected.messages.get(topic, 0) + 1
            if topic in joints:
                stamp = _first_stamp(record_ns, message.header) - start_ns
                names = list(message.name)
                collected.joint_names.setdefault(topic, set()).update(names)
                for joint, entity in joints[topic].items():
                    if joint in names and names.index(joint) < len(message.position):
                        times, values = collected.joints.setdefault(entity, ([], []))
                        times.append(stamp)
                        values.append(float(message.position[names.index(joint)]))
            elif topic in tf_topics:
                _read_tf(message, tf_topics[topic], record_ns - start_ns, start_ns, collected)
            elif topic in markers:
                ids = collected.marker_ids.setdefault(topic, set())
                for marker in message.markers:
                    ids.add(int(marker.id))
                    entity = markers[topic].get(int(marker.id))
                    if entity is None:
                        continue
                    frame = (
                        marker.header.frame_id
                        or marker.pose.header.frame_id
                        or message.header.frame_id
                    )
                    stamp = _first_stamp(
                        record_ns, marker.header, marker.pose.header, message.header
                    )
                    pose = marker.pose.pose
                    collected.sight(
                        entity,
                        frame_name(frame),
                        stamp - start_ns,
                        _pose_of(pose.position, pose.orientation),
                    )
            else:
                stamp = _first_stamp(record_ns, message.header) - start_ns
                pose = _pose_of(message.pose.position, message.pose.orientation)
                for entity in poses[topic]:
                    collected.sight(entity, frame_name(message.header.frame_id), stamp, pose)
            done += 1
            if progress and done % 500 == 0:
                progress(source, done, total)
        if progress:
            progress(source, done, max(total, done))
    except InputError:
        raise
    except Exception as error:
        raise InputError(source, "", f"cannot read the bag ({_reason(error)})") from None
    return collected, start_ns, end_ns


def _read_tf(message, static: bool, record: int, start_ns: int, collected: _Collected) -> None:
    frames = collected.frames
    for transform in message.transforms:
        header = transform.header
        raw = (header.frame_id, transform.child_frame_id)
        edge = frames.get(raw, False)
        if edge is False:
            parent, child = frame_name(raw[0]), frame_name(raw[1])
            edge = frames[raw] = (parent, child) if parent and child and parent != child else None
        if edge is None:
            continue
        pose = _pose_of(transform.transform.translation, transform.transform.rotation)
        if static:
            collected.static[edge] = pose
        else:
            stamp = header.stamp.sec * 1_000_000_000 + header.stamp.nanosec
            times, poses = collected.dynamic.setdefault(edge, ([], []))
            times.append(stamp - start_ns if stamp else record)
            poses.append(pose)


def _no_path(source, where, tree: TfTree, frame: str, target: str, options) -> InputError:
    hint = ""
    if not tree.frames:
        hint = f" (the bag has no transforms on {options.tf_topic} or {options.tf_static_topic})"
    elif frame not in tree.frames:
        hint = f" ({frame} never appears on {options.tf_topic} or {options.tf_static_topic})"
    elif target not in tree.frames:
        hint = f" ({target} is not in the tf tree)"
    return InputError(source, where, f"no tf path from {frame} to {target}{hint}")


def _recording(source, name, collected, start_ns, end_ns, mapping, options, warn) -> Recording:
    """Turn the raw sightings of one bag into entity tracks in the reference frame."""
    seconds = 1e-9
    dynamic = {}
    for edge, (times, poses) in collected.dynamic.items():
        valid, poses = _valid_poses(poses)
        if valid.any():
            dynamic[edge] = PoseTrack(np.array(times, dtype=np.int64)[valid] * seconds, poses)
    static = {}
    for edge, pose in collected.static.items():
        valid, pose = _valid_poses(pose)
        if valid.all():
            static[edge] = pose[0]
    tree = TfTree(static, dynamic, source)
    target = mapping.frame
    tracks: dict[str, EntityTrack] = {}
    for entity_name, entity in mapping.entities.items():
        where = f"entity {entity_name}"
        offset = entity.offset_pose()
        if entity.source_kind == "tf":
            frame = frame_name(entity.tf)
            chain = tree.chain(target, frame)
            if chain is None:
                raise _no_path(source, where, tree, frame, target, options)
            if not chain.intervals(options.max_gap):
                raise InputError(
                    source, where, f"the moving transforms from {frame} to {target} never overlap"
                )
            tracks[entity_name] = EntityTrack(entity_name, f"tf frame {frame}", chain, offset)
            continue
        label = _label(entity, options)
        by_frame = collected.sightings.get(entity_name, {})
        if not by_frame:
            raise InputError(source, where, _never_seen(entity, collected, options))
        all_times, all_poses, bad = [], [], 0
        for frame, (times_ns, raw) in by_frame.items():
            valid, poses = _valid_poses(raw)
            bad += int((~valid).sum())
            if not valid.any():
                continue
            times = np.array(times_ns, dtype=np.int64)[valid] * seconds
            chain = tree.chain(target, frame)
            if chain is None:
                raise _no_path(source, where, tree, frame, target, options)
            in_target = _compose_chain(chain, times, poses, options.max_gap)
            known = ~np.isnan(in_target).any(axis=1)
            if not known.any():
                raise InputError(
                    source,
                    where,
                    f"none of the {len(times)} sightings of {label} (in {frame}) falls where "
                    f"the tf from {frame} to {target} is known ({chain.describe_span()})",
                )
            if not known.all() and warn:
                warn(
                    f"{source}: {where}: {int((~known).sum())} of {len(times)} sightings "
                    f"of {label} dropped: no tf from {frame} to {target} at their times"
                )
            all_times.append(times[known])
            all_poses.append(in_target[known])
        if not all_times:
            raise InputError(
                source, where, f"no sighting of {label} has a valid pose (not finite or zero)"
            )
        if bad and warn:
            warn(
                f"{source}: {where}: {bad} sightings of {label} dropped: "
                "not finite or a zero quaternion"
            )
        track = PoseTrack(np.concatenate(all_times), np.concatenate(all_poses))
        tracks[entity_name] = EntityTrack(entity_name, label, track, offset)
    duration = max(end_ns - start_ns, 0) * seconds
    openings = _openings(source, collected, mapping)
    return Recording(source, name, duration, tracks, openings)


def _openings(source: str, collected: _Collected, mapping: RecordingMap) -> dict[str, ValueTrack]:
    """The opening track of every end effector whose map names a joint (scaled, >= 0)."""
    out = {}
    for name, entity in mapping.entities.items():
        spec = entity.opening
        if spec is None:
            continue
        times, values = collected.joints.get(name, ([], []))
        values = np.asarray(values, dtype=float)
        finite = np.isfinite(values)
        if not finite.any():
            seen = sorted(collected.joint_names.get(spec.topic, set()))
            shown = ", ".join(seen[:12]) + (", ..." if len(seen) > 12 else "")
            what = (
                f"joint {spec.joint} never appears on {spec.topic} (joints seen: {shown or 'none'})"
                if not len(values)
                else f"joint {spec.joint} on {spec.topic} has no finite position"
            )
            raise InputError(source, f"entity {name}.opening", what)
        stamps = np.asarray(times, dtype=np.int64)[finite] * 1e-9
        out[name] = ValueTrack(stamps, np.maximum(spec.scale * values[finite], 0.0))
    return out


def _compose_chain(chain: TfChain, times, poses, max_gap) -> np.ndarray:
    from ..poses import compose

    if not chain.steps:
        return poses
    return compose(chain.at(times, max_gap), poses)


def _label(entity: EntitySource, options: BagOptions) -> str:
    if entity.source_kind == "marker":
        topic = entity.topic or options.marker_topic
        return f"marker {entity.marker}" + (f" on {topic}" if entity.topic else "")
    return f"topic {entity.topic}"


def _never_seen(entity: EntitySource, collected: _Collected, options: BagOptions) -> str:
    if entity.source_kind == "marker":
        topic = entity.topic or options.marker_topic
        ids = sorted(collected.marker_ids.get(topic, set()))
        seen = ", ".join(map(str, ids[:12])) + (", ..." if len(ids) > 12 else "")
        return f"marker {entity.marker} never seen on {topic} (ids seen: {seen or 'none'})"
    return f"no message on {entity.topic}"


# --------------------------------------------------------------------------- all bags


def import_bags(
    paths: Sequence[str | Path],
    mapping: RecordingMap,
    options: BagOptions | None = None,
    *,
    action: str | None = None,
    warn: Warn | None = None,
    progress: Progress | None = None,
) -> DemonstrationSet:
    """Demonstrations from recordings, as ``imitrec import-bag`` makes them.

    Parameters
    ----------
    paths : sequence of str or Path
        ROS 1 ``.bag`` files and/or ROS 2 bag directories.
    mapping : RecordingMap
        Which recorded thing is which entity (see :mod:`.mapping`).
    options : BagOptions, optional
    action : str, optional
        The action's name; default the map's ``action``.
    warn, progress : callable, optional
        See :func:`read_recording`.

    Returns
    -------
    DemonstrationSet
        The demonstrations, uniquely named: one a bag (or a range of
        ``--split``) each.  A file of one is written; fitting needs two, so import
        several bags or put files together with ``imitrec join``.

    Raises
    ------
    InputError
        Naming the bag (or ranges file) and the problem.
    """
    options = options or BagOptions()
    if not paths:
        raise InputError("import-bag", "", "no bag given")
    kept = UniqueNames("bags")
    for path in paths:
        recording = read_recording(path, mapping, options, progress=progress, warn=warn)
        for demo in demonstrations_from_recording(
            recording, mapping, options, warn, prefix_range_names=len(paths) > 1
        ):
            kept.add(demo, str(path))
    demos = kept.demonstrations
    if not demos:
        source = str(paths[0]) if len(paths) == 1 else ", ".join(map(str, paths))
        raise InputError(source, "", "no demonstration in the recording")
    return DemonstrationSet(
        action if action is not None else mapping.action,
        mapping.frame,
        mapping.entity_objects(),
        demos,
        ", ".join(map(str, paths)),
    )
