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
* the map's ``topic`` entities -- ``geometry_msgs/msg/PoseStamped``.

Every pose is brought into the map's reference ``frame`` through the tf tree at
the message's own time (its header stamp; the record time if the stamp is
zero).  Then every entity is resampled on a regular grid of ``rate`` Hz:

* the grid starts at the first instant at which every entity is known and ends
  at the last such instant (no extrapolation, ever);
* an entity is known between two consecutive sightings at most ``max_gap``
  seconds apart (the gap is *bridged*: interpolated, with a warning if it is
  noticeably longer than the entity's usual rhythm); inside a longer gap it is
  unknown and its samples are NaN (left out of the file), with a warning.

Times in the output are seconds from the start of each demonstration; times in
messages, warnings and ranges files are seconds from the start of the bag (the
record time of its first message).

Bad recordings raise :class:`~imitrec.errors.InputError` naming the bag.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from ..errors import InputError
from ..scene import Demonstration, DemonstrationSet
from .mapping import EntitySource, RecordingMap, TimeRange, frame_name
from .tf_tree import TfChain, TfTree
from .tracks import Gap, Intervals, PoseTrack, clip, intersect, with_offset

TF_TYPES = ("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage")
MARKERS_TYPE = "ar_track_alvar_msgs/msg/AlvarMarkers"
POSE_TYPE = "geometry_msgs/msg/PoseStamped"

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

Warn = Callable[[str], None]
Progress = Callable[[str, int, int], None]


@dataclass
class BagOptions:
    """How ``import-bag`` reads and cuts recordings (the command's options).

    Attributes
    ----------
    rate : float
        Resampling rate, Hz.
    max_gap : float
        Longest stretch (s) without a sighting that is bridged by interpolation.
    tf_topic, tf_static_topic, marker_topic : str
        Topic names.
    split : {"none", "standstill", "ranges"}
        One demonstration per bag, one per motion between gripper standstills,
        or one per entry of :attr:`ranges`.
    standstill_speed : float
        Below this end-effector speed (m/s) the gripper stands still.
    standstill_duration : float
        A standstill lasts at least this long (s).
    min_motion_duration : float
        Shorter motions between two standstills are dropped (s).
    ranges : list of TimeRange
        For ``split="ranges"``; times relative to the bag's start.
    ranges_source : str
        The ranges file, for messages.
    """

    rate: float = 10.0
    max_gap: float = 1.0
    tf_topic: str = "/tf"
    tf_static_topic: str = "/tf_static"
    marker_topic: str = "/ar_pose_marker"
    split: Literal["none", "standstill", "ranges"] = "none"
    standstill_speed: float = 0.01
    standstill_duration: float = 1.0
    min_motion_duration: float = 0.5
    ranges: list[TimeRange] = field(default_factory=list)
    ranges_source: str = "<ranges>"


# --------------------------------------------------------------------------- tracks


@dataclass
class EntityTrack:
    """Where one entity was over a recording, in the reference frame.

    ``source`` is a :class:`~.tracks.PoseTrack` of sightings already expressed in
    the reference frame, or the :class:`~.tf_tree.TfChain` to the entity's tf
    frame; ``offset`` (``(7,)`` or None) is composed on the right.
    """

    name: str
    label: str
    source: PoseTrack | TfChain
    offset: np.ndarray | None = None

    def at(self, times: np.ndarray, max_gap: float) -> np.ndarray:
        """Poses ``(N, 7)`` at ``times`` ``(N,)``, NaN where unknown."""
        return with_offset(self.source.at(times, max_gap), self.offset)

    def intervals(self, max_gap: float) -> Intervals:
        return self.source.intervals(max_gap)

    def gaps(self, longer_than: float) -> list[Gap]:
        if isinstance(self.source, PoseTrack):
            return self.source.gaps(max(longer_than, 2 * self.source.typical_interval()))
        return self.source.gaps(longer_than)


@dataclass
class Recording:
    """What one bag says about the entities of a map.

    Attributes
    ----------
    source : str
        The bag as the user named it (for messages).
    name : str
        The bag's name: the file stem, or the ROS 2 bag directory's name.
    duration : float
        Seconds from the first to the last message.
    tracks : dict of str to EntityTrack
        In map order.
    """

    source: str
    name: str
    duration: float
    tracks: dict[str, EntityTrack]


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

    A pose is unusable if a number is not finite or its quaternion is (nearly) zero.
    """
    poses = np.asarray(poses, dtype=float).reshape(-1, 7)
    with np.errstate(invalid="ignore"):
        norm = np.linalg.norm(poses[:, 3:], axis=1)
        valid = np.isfinite(poses).all(axis=1) & (norm > 1e-6)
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
    fallback = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    try:
        reader = AnyReader([bag_path], default_typestore=fallback)
        reader.open()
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


def _collect(reader, fallback, source, mapping, options, progress):
    """Read the messages of the topics the map needs; (collected, start_ns, end_ns)."""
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
    wanted = {**{t: TF_TYPES for t in tf_topics}, **{t: (MARKERS_TYPE,) for t in markers}}
    wanted.update({t: (POSE_TYPE,) for t in poses})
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
            if topic in tf_topics:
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
    tree = TfTree(static, dynamic)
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
    return Recording(source, name, duration, tracks)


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


# --------------------------------------------------------------------------- cutting


def sample_grid(start: float, end: float, rate: float) -> np.ndarray:
    """Times ``(T,)`` from ``start`` every ``1/rate`` s, ending exactly at ``end``.

    The last step is shorter than ``1/rate`` when ``end - start`` is not a whole
    number of periods.
    """
    steps = int(math.floor((end - start) * rate + 1e-9))
    grid = start + np.arange(steps + 1) / rate
    if end - grid[-1] > 1e-6:
        grid = np.append(grid, end)
    return grid


def _known(recording: Recording, options: BagOptions) -> Intervals:
    """When every entity of ``recording`` is known."""
    known: Intervals = [(-np.inf, np.inf)]
    for track in recording.tracks.values():
        known = intersect(known, track.intervals(options.max_gap))
    if not known:
        spans = []
        for name, track in recording.tracks.items():
            iv = track.intervals(options.max_gap)
            spans.append(f"{name} {_span_text(iv)}")
        raise InputError(
            recording.source,
            "",
            "the entities are never all seen at the same time (" + "; ".join(spans) + ")",
        )
    return known


def _span_text(intervals: Intervals) -> str:
    if not intervals:
        return "never"
    lo, hi = intervals[0][0], intervals[-1][1]
    if math.isinf(lo) and math.isinf(hi):
        return "always"
    return f"{lo:.2f} s to {hi:.2f} s"


@dataclass
class _Window:
    name: str
    start: float
    end: float


def demonstrations_from_recording(
    recording: Recording,
    mapping: RecordingMap,
    options: BagOptions,
    warn: Warn | None = None,
    prefix_range_names: bool = False,
) -> list[Demonstration]:
    """Cut a recording into demonstrations as ``options.split`` says.

    Parameters
    ----------
    prefix_range_names : bool
        With ``split="ranges"``, name a demonstration ``<bag>-<name>`` unless its
        range names its bag (set when several bags are imported).
    """
    known = _known(recording, options)
    first, last = known[0][0], known[-1][1]
    windows: list[_Window]
    if options.split == "standstill":
        return _standstill(recording, mapping, options, known, warn)
    if options.split == "ranges":
        windows = []
        for index, span in enumerate(options.ranges):
            if span.bag is not None and span.bag not in (
                recording.name,
                Path(recording.source).name,
            ):
                continue
            inside = clip(known, span.start, span.end)
            if not inside or inside[-1][1] - inside[0][0] <= 1e-6:
                raise InputError(
                    options.ranges_source,
                    f"[{index}]",
                    f"range {span.name!r} ({span.start:g} s to {span.end:g} s): no stretch in "
                    f"which every entity is seen in {recording.source} (all seen "
                    f"{_span_text(known)})",
                )
            name = span.name
            if prefix_range_names and span.bag is None:
                name = f"{recording.name}-{span.name}"
            lo, hi = inside[0][0], inside[-1][1]
            if warn and (lo > span.start + 1 / options.rate or hi < span.end - 1 / options.rate):
                warn(
                    f"{recording.source}: range {span.name!r} ({span.start:g} s to {span.end:g} s) "
                    f"shortened to {lo:.2f} s to {hi:.2f} s, where every entity is seen"
                )
            windows.append(_Window(name, lo, hi))
        if not windows:
            raise InputError(
                recording.source, "", f"no range of {options.ranges_source} is for this bag"
            )
    else:
        if last - first <= 1e-6:
            raise InputError(
                recording.source, "", f"every entity is seen together only at {first:.2f} s"
            )
        windows = [_Window(recording.name, first, last)]
    out = []
    for window in windows:
        grid = sample_grid(window.start, window.end, options.rate)
        poses = {n: t.at(grid, options.max_gap) for n, t in recording.tracks.items()}
        _report_gaps(recording, window, options, warn)
        out.append(Demonstration(window.name, grid - grid[0], poses))
    return out


def _report_gaps(recording: Recording, window: _Window, options: BagOptions, warn) -> None:
    """Warn about bridged and unbridged gaps of every entity inside ``window``."""
    if warn is None:
        return
    notice = 2.0 / options.rate
    for name, track in recording.tracks.items():
        gaps = [
            g
            for g in track.gaps(notice)
            if g.end > window.start + 1e-9 and g.start < window.end - 1e-9
        ]
        bridged = [g for g in gaps if g.length <= options.max_gap + 1e-9]
        missing = [g for g in gaps if g.length > options.max_gap + 1e-9]
        where = f"{recording.source}: demonstration {window.name}: {name} ({track.label})"
        if bridged:
            longest = max(bridged, key=lambda g: g.length)
            count = f"{len(bridged)} gap" + ("s" if len(bridged) > 1 else "")
            warn(
                f"{where}: bridged {count} by interpolation, the longest {longest.length:.2f} s "
                f"(from {longest.start:.2f} s to {longest.end:.2f} s)"
            )
        for gap in missing:
            warn(
                f"{where}: not seen for {gap.length:.2f} s (from {gap.start:.2f} s to "
                f"{gap.end:.2f} s), more than --max-gap {options.max_gap:g} s: its poses "
                "are left out there"
            )


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """``(first, last)`` index of every run of True in ``mask`` ``(T,)``."""
    padded = np.concatenate([[False], mask, [False]])
    edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
    return [(int(a), int(b) - 1) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def _standstill(recording, mapping, options, known, warn) -> list[Demonstration]:
    """One demonstration per motion of the end effector(s) between two standstills.

    The recording's start and end count as standstills.  A demonstration runs
    from the last still sample before a motion to the first still sample after
    it, trimmed to the samples at which every entity is known.
    """
    first, last = known[0][0], known[-1][1]
    grid = sample_grid(first, last, options.rate)
    poses = {n: t.at(grid, options.max_gap) for n, t in recording.tracks.items()}
    effectors = [n for n, e in mapping.entities.items() if e.kind == "end_effector"]
    speed = np.zeros(len(grid))
    for name in effectors:
        if len(grid) < 2:
            break
        velocity = np.gradient(poses[name][:, :3], grid, axis=0)
        speed = np.fmax(speed, np.linalg.norm(velocity, axis=1))
        speed[np.isnan(poses[name]).any(axis=1)] = np.inf
    still = speed < options.standstill_speed
    pauses = [
        (a, b) for a, b in _runs(still) if grid[b] - grid[a] >= options.standstill_duration - 1e-9
    ]
    end = len(grid) - 1
    marks = [(0, 0)] if not pauses or pauses[0][0] > 0 else []
    marks += pauses
    if not pauses or pauses[-1][1] < end:
        marks.append((end, end))
    cuts = [
        (end_of_pause, start_of_next)
        for (_, end_of_pause), (start_of_next, _) in zip(marks, marks[1:], strict=False)
        if start_of_next > end_of_pause
    ]
    all_known = np.all([~np.isnan(p).any(axis=1) for p in poses.values()], axis=0)
    out = []
    for a, b in cuts:
        inside = np.flatnonzero(all_known[a : b + 1]) + a
        if len(inside) < 2:
            continue
        a, b = int(inside[0]), int(inside[-1])
        if grid[b] - grid[a] < options.min_motion_duration - 1e-9:
            if warn:
                warn(
                    f"{recording.source}: a motion of {grid[b] - grid[a]:.2f} s at "
                    f"{grid[a]:.2f} s is shorter than {options.min_motion_duration:g} s: dropped"
                )
            continue
        name = f"{recording.name}-{len(out) + 1:02d}"
        _report_gaps(recording, _Window(name, grid[a], grid[b]), options, warn)
        out.append(
            Demonstration(
                name, grid[a : b + 1] - grid[a], {n: p[a : b + 1] for n, p in poses.items()}
            )
        )
    if not out:
        top = float(np.max(speed[np.isfinite(speed)], initial=0.0))
        raise InputError(
            recording.source,
            "",
            f"no motion between standstills (the end effector's top speed is {top:.3f} m/s, "
            f"--standstill-speed {options.standstill_speed:g} m/s)",
        )
    return out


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
        At least two demonstrations, uniquely named.

    Raises
    ------
    InputError
        Naming the bag (or ranges file) and the problem.
    """
    options = options or BagOptions()
    if not paths:
        raise InputError("import-bag", "", "no bag given")
    demos: list[Demonstration] = []
    origin: dict[str, str] = {}
    for path in paths:
        recording = read_recording(path, mapping, options, progress=progress, warn=warn)
        for demo in demonstrations_from_recording(
            recording, mapping, options, warn, prefix_range_names=len(paths) > 1
        ):
            if demo.name in origin:
                raise InputError(
                    str(path),
                    "",
                    f"a second demonstration named {demo.name!r} (the first is from "
                    f"{origin[demo.name]}); rename one of the bags",
                )
            origin[demo.name] = str(path)
            demos.append(demo)
    if len(demos) < 2:
        source = str(paths[0]) if len(paths) == 1 else ", ".join(map(str, paths))
        raise InputError(
            source,
            "",
            f"only {len(demos)} demonstration; a demonstrations file needs at least 2 "
            "(give more bags, or cut the recording with --split)",
        )
    return DemonstrationSet(
        action if action is not None else mapping.action,
        mapping.frame,
        mapping.entity_objects(),
        demos,
    )
