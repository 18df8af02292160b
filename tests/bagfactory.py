"""Small synthetic robot recordings, written with rosbags' own writers.

A :class:`Scenario` describes what really happened -- where the gripper, the mug
and the saucer were at every instant, in the PR2-like ``torso_lift_link`` frame --
and :func:`write_bag` records it the way a robot would, as a ROS 1 ``.bag``, a
ROS 2 sqlite3 bag or a ROS 2 mcap bag:

* ``/tf`` at 50 Hz: the head panning at a constant rate (``torso_lift_link ->
  head_pan_link``), the shoulder turning slowly (``torso_lift_link ->
  r_shoulder_pan_link``) and the gripper (``r_shoulder_pan_link ->
  r_gripper_tool_frame``);
* ``/tf_static`` once: the head camera chain ``head_pan_link -> head_tilt_link ->
  head_mount_kinect_rgb_optical_frame`` (with the optical frame's rotation);
* ``/ar_pose_marker`` at 15 Hz: ``AlvarMarkers`` with the mug's marker (id 4)
  and an unrelated one (id 9), in the camera's optical frame, stamped between tf
  samples and recorded 30 ms later;
* ``/saucer_pose`` at 10 Hz: a ``PoseStamped`` in ``head_tilt_link``;
* ``/joint_states`` at 30 Hz when the scenario has an ``opening``: a ``JointState``
  with the elbow and the gripper joint ``r_gripper_joint`` (the opening, metres).

The tests import these bags and compare with the truth (:meth:`Scenario.truth`).
"""

from __future__ import annotations

import sqlite3
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from imitrec.poses import compose, inverse, pose_from_xyz_yaw

T0 = 1_700_000_000 * 1_000_000_000  # the bag's start, ns since the epoch
FRAME = "torso_lift_link"
CAMERA = "head_mount_kinect_rgb_optical_frame"
GRIPPER = "r_gripper_tool_frame"
SHOULDER = "r_shoulder_pan_link"
GRASP = pose_from_xyz_yaw([0.0, 0.0, -0.07])  # the mug in the gripper frame, held

ALVAR_MARKER = "Header header\nuint32 id\nuint32 confidence\ngeometry_msgs/PoseStamped pose\n"
ALVAR_MARKERS = "Header header\nAlvarMarker[] markers\n"
TF_MESSAGE = "geometry_msgs/TransformStamped[] transforms\n"

# the static head chain
PAN_OFFSET = pose_from_xyz_yaw([-0.01707, 0.0, 0.38145])
TILT = np.array([0.068, 0.0, 0.0, *Rotation.from_euler("y", 0.6).as_quat()])
OPTICAL = np.array(
    [0.1, 0.0125, 0.15, *Rotation.from_euler("ZYX", [-np.pi / 2, 0, -np.pi / 2]).as_quat()]
)
SHOULDER_OFFSET = np.array([0.0, -0.188, 0.0])

MAP = {
    "frame": FRAME,
    "action": "place_mug_on_saucer",
    "entities": {
        "hand": {"kind": "end_effector", "tf": GRIPPER},
        "mug": {"kind": "object", "marker": 4, "properties": {"category": "mug"}},
        "saucer": {"kind": "object", "topic": "/saucer_pose", "properties": {"category": "saucer"}},
    },
}


def smooth_path(waypoints: list[tuple[float, np.ndarray]]) -> Callable[[np.ndarray], np.ndarray]:
    """Poses ``(N, 7)`` at times ``(N,)`` along waypoints ``[(time, pose (7,)), ...]``.

    Between two waypoints the pose moves with a smooth (cosine) time law: straight
    in translation, slerp in rotation; before the first and after the last it rests.
    """
    times = np.array([t for t, _ in waypoints])
    poses = np.array([p for _, p in waypoints])

    def at(query) -> np.ndarray:
        query = np.atleast_1d(np.asarray(query, dtype=float))
        out = np.empty((len(query), 7))
        for i, t in enumerate(query):
            k = int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 1))
            if k == len(times) - 1 or t <= times[0]:
                out[i] = poses[min(k, len(times) - 1)] if t > times[0] else poses[0]
                continue
            u = (t - times[k]) / (times[k + 1] - times[k])
            s = (1 - np.cos(np.pi * u)) / 2
            a, b = poses[k], poses[k + 1]
            rot = Slerp([0, 1], Rotation.from_quat([a[3:], b[3:]]))([s])
            out[i, :3] = (1 - s) * a[:3] + s * b[:3]
            out[i, 3:] = rot.as_quat()[0]
        return out

    return at


@dataclass
class Scenario:
    """What happened during one recording (all poses in ``torso_lift_link``).

    ``gripper`` is a function of time; the mug either stands at ``mug`` or, with
    ``held=True``, hangs ``GRASP`` below the gripper; the saucer stands at ``saucer``.
    """

    gripper: Callable[[np.ndarray], np.ndarray]
    duration: float = 6.0
    mug: np.ndarray = field(default_factory=lambda: pose_from_xyz_yaw([0.6, -0.1, -0.22], 0.3))
    saucer: np.ndarray = field(
        default_factory=lambda: pose_from_xyz_yaw([0.65, 0.15, -0.245], -0.4)
    )
    held: bool = False
    tf_rate: float = 50.0
    marker_rate: float = 15.0
    pose_rate: float = 10.0
    marker_start: float = 0.2
    pose_start: float = 0.3
    pose_end: float | None = None
    head_rate: float = 0.15  # rad/s, the head pans
    shoulder_rate: float = 0.05  # rad/s
    marker_gaps: list[tuple[float, float]] = field(default_factory=list)
    tf_type: str = "tf2_msgs/msg/TFMessage"
    streams: frozenset[str] = frozenset({"tf", "tf_static", "markers", "saucer"})
    static_chain: bool = True  # False: leave out head_tilt -> camera (no tf path)
    extra_frames: int = 0  # more moving frames on /tf, as a real robot publishes
    opening: Callable[[np.ndarray], np.ndarray] | None = None  # the gripper joint over time
    joint_rate: float = 30.0
    saucer_quaternion: tuple | None = None  # written as is in every PoseStamped (bad data)
    extra_statics: tuple[tuple[str, str], ...] = ()  # more static (parent, child) edges

    # -- the truth

    def head(self, t) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        pan = pose_from_xyz_yaw(np.zeros((len(t), 3)), self.head_rate * t - 0.2)
        return compose(np.broadcast_to(PAN_OFFSET, pan.shape), pan)

    def camera(self, t) -> np.ndarray:
        """The camera's optical frame in ``torso_lift_link``, ``(N, 7)``."""
        head = self.head(t)
        return compose(
            compose(head, np.broadcast_to(TILT, head.shape)), np.broadcast_to(OPTICAL, head.shape)
        )

    def tilt(self, t) -> np.ndarray:
        head = self.head(t)
        return compose(head, np.broadcast_to(TILT, head.shape))

    def shoulder(self, t) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        return pose_from_xyz_yaw(
            np.broadcast_to(SHOULDER_OFFSET, (len(t), 3)), self.shoulder_rate * t
        )

    def truth(self, entity: str, t) -> np.ndarray:
        """The true pose ``(N, 7)`` of ``hand``, ``mug`` or ``saucer`` at bag times ``t``."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if entity == "hand":
            return self.gripper(t)
        if entity == "mug":
            if self.held:
                hand = self.gripper(t)
                return compose(hand, np.broadcast_to(GRASP, hand.shape))
            return np.tile(self.mug, (len(t), 1))
        return np.tile(self.saucer, (len(t), 1))

    def marker_times(self) -> np.ndarray:
        t = np.arange(self.marker_start, self.duration, 1 / self.marker_rate) + 0.007
        return t[t < self.duration]


# --------------------------------------------------------------------------- typestores


def typestore(ros1: bool):
    """A ROS 1 (Noetic) or ROS 2 (Humble) type store with AlvarMarkers and both tf types."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    types = {}
    types.update(get_types_from_msg(ALVAR_MARKER, "ar_track_alvar_msgs/msg/AlvarMarker"))
    types.update(get_types_from_msg(ALVAR_MARKERS, "ar_track_alvar_msgs/msg/AlvarMarkers"))
    for name in ("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage"):
        if name not in store.fielddefs:
            types.update(get_types_from_msg(TF_MESSAGE, name))
    store.register(types)
    return store


class _Messages:
    """Builds messages of one type store."""

    def __init__(self, store, ros1: bool):
        self.store = store
        self.ros1 = ros1
        self.t = store.types

    def header(self, ns: int, frame: str):
        time = self.t["builtin_interfaces/msg/Time"](
            sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000
        )
        extra = {"seq": 0} if self.ros1 else {}
        return self.t["std_msgs/msg/Header"](stamp=time, frame_id=frame, **extra)

    def pose(self, p):
        t = self.t
        return t["geometry_msgs/msg/Pose"](
            position=t["geometry_msgs/msg/Point"](x=float(p[0]), y=float(p[1]), z=float(p[2])),
            orientation=t["geometry_msgs/msg/Quaternion"](
                x=float(p[3]), y=float(p[4]), z=float(p[5]), w=float(p[6])
            ),
        )

    def transform(self, ns: int, parent: str, child: str, p):
        t = self.t
        return t["geometry_msgs/msg/TransformStamped"](
            header=self.header(ns, parent),
            child_frame_id=child,
            transform=t["geometry_msgs/msg/Transform"](
                translation=t["geometry_msgs/msg/Vector3"](
                    x=float(p[0]), y=float(p[1]), z=float(p[2])
                ),
                rotation=t["geometry_msgs/msg/Quaternion"](
                    x=float(p[3]), y=float(p[4]), z=float(p[5]), w=float(p[6])
                ),
            ),
        )

    def tf(self, msgtype: str, transforms):
        return self.t[msgtype](transforms=transforms)

    def pose_stamped(self, ns: int, frame: str, p):
        return self.t["geometry_msgs/msg/PoseStamped"](
            header=self.header(ns, frame), pose=self.pose(p)
        )

    def markers(self, ns: int, frame: str, markers: dict[int, np.ndarray]):
        t = self.t
        items = [
            t["ar_track_alvar_msgs/msg/AlvarMarker"](
                header=self.header(ns, frame),
                id=marker_id,
                confidence=0,
                pose=self.pose_stamped(ns, frame, p),
            )
            for marker_id, p in markers.items()
        ]
        return t["ar_track_alvar_msgs/msg/AlvarMarkers"](
            header=self.header(ns, frame), markers=items
        )


def joint_state(build: _Messages, ns: int, names: list[str], positions: list[float]):
    """A ``sensor_msgs/JointState`` of ``names`` at ``positions`` (no velocities, efforts)."""
    empty = np.zeros(0, dtype=np.float64)
    return build.t["sensor_msgs/msg/JointState"](
        header=build.header(ns, ""),
        name=list(names),
        position=np.asarray(positions, dtype=np.float64),
        velocity=empty,
        effort=empty,
    )


def _ns(seconds: float) -> int:
    return T0 + int(round(seconds * 1e9))


def messages(scenario: Scenario, build: _Messages) -> list[tuple[str, str, int, object]]:
    """``(topic, msgtype, record_ns, message)`` of a scenario, in record order."""
    out = []
    s = scenario
    if "tf_static" in s.streams:
        statics = [build.transform(T0, "base_link", FRAME, pose_from_xyz_yaw([-0.05, 0, 0.8]))]
        statics.append(build.transform(T0, "head_pan_link", "head_tilt_link", TILT))
        if s.static_chain:
            statics.append(build.transform(T0, "head_tilt_link", CAMERA, OPTICAL))
        for parent, child in s.extra_statics:  # identity transforms (a cycle, two parents)
            statics.append(build.transform(T0, parent, child, pose_from_xyz_yaw([0, 0, 0])))
        out.append(("/tf_static", s.tf_type, T0, build.tf(s.tf_type, statics)))
    if "tf" in s.streams:
        times = np.arange(0.0, s.duration + 1e-9, 1 / s.tf_rate)
        head = s.head(times)
        shoulder = s.shoulder(times)
        hand = compose(inverse(shoulder), s.gripper(times))
        for k, t in enumerate(times):
            ns = _ns(t)
            transforms = [
                build.transform(ns, FRAME, "head_pan_link", head[k]),
                build.transform(ns, FRAME, SHOULDER, shoulder[k]),
                build.transform(ns, SHOULDER, GRIPPER, hand[k]),
            ]
            for j in range(s.extra_frames):
                link = pose_from_xyz_yaw([0.1 * j, 0.0, 0.0], 0.01 * j * t)
                transforms.append(build.transform(ns, FRAME, f"link_{j}", link))
            out.append(("/tf", s.tf_type, ns + 2_000_000, build.tf(s.tf_type, transforms)))
    if "markers" in s.streams:
        times = s.marker_times()
        camera = s.camera(times)
        mug = s.truth("mug", times)
        other = np.tile(pose_from_xyz_yaw([0.9, 0.4, -0.2]), (len(times), 1))
        mug_cam = compose(inverse(camera), mug)
        other_cam = compose(inverse(camera), other)
        for k, t in enumerate(times):
            seen = {9: other_cam[k]}
            if not any(a <= t <= b for a, b in s.marker_gaps):
                seen[4] = mug_cam[k]
            ns = _ns(t)
            out.append(
                (
                    "/ar_pose_marker",
                    "ar_track_alvar_msgs/msg/AlvarMarkers",
                    ns + 30_000_000,
                    build.markers(ns, CAMERA, seen),
                )
            )
    if "saucer" in s.streams:
        times = np.arange(s.pose_start, s.pose_end or s.duration, 1 / s.pose_rate) + 0.003
        saucer = compose(inverse(s.tilt(times)), s.truth("saucer", times))
        raw = saucer.copy()
        if s.saucer_quaternion is not None:
            raw[:, 3:] = s.saucer_quaternion
        for k, t in enumerate(times):
            ns = _ns(t)
            out.append(
                (
                    "/saucer_pose",
                    "geometry_msgs/msg/PoseStamped",
                    ns + 20_000_000,
                    build.pose_stamped(ns, "head_tilt_link", raw[k]),
                )
            )
    if s.opening is not None:
        times = np.arange(0.0, s.duration, 1 / s.joint_rate) + 0.011
        opening = s.opening(times)
        for k, t in enumerate(times):
            ns = _ns(t)
            message = joint_state(
                build, ns, ["r_elbow_flex_joint", "r_gripper_joint"], [-1.2, float(opening[k])]
            )
            out.append(("/joint_states", "sensor_msgs/msg/JointState", ns + 5_000_000, message))
    out.sort(key=lambda item: item[2])
    return out


def write_bag(path: Path, fmt: str, scenario: Scenario, compression: str = "") -> Path:
    """Record ``scenario`` at ``path`` as ``fmt`` (``ros1``, ``sqlite3`` or ``mcap``).

    ``path`` is the ``.bag`` file for ROS 1 and the bag directory for ROS 2;
    ``compression`` (ROS 1): ``bz2`` or ``lz4`` chunks.
    """
    from rosbags.rosbag1 import Writer as Writer1
    from rosbags.rosbag2 import StoragePlugin
    from rosbags.rosbag2 import Writer as Writer2

    ros1 = fmt == "ros1"
    store = typestore(ros1)
    build = _Messages(store, ros1)
    items = messages(scenario, build)
    if ros1:
        writer = Writer1(path)
        if compression:
            writer.set_compression(Writer1.CompressionFormat[compression.upper()])
    else:
        plugin = StoragePlugin.MCAP if fmt == "mcap" else StoragePlugin.SQLITE3
        writer = Writer2(path, version=9, storage_plugin=plugin)
    serialize = store.serialize_ros1 if ros1 else store.serialize_cdr
    connections = {}
    with writer:
        for topic, msgtype, ns, message in items:
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, msgtype, typestore=store)
            writer.write(connections[topic], ns, serialize(message, msgtype))
    return path


def drop_definitions(bag_dir: Path, msgtype: str | None = None) -> None:
    """Delete the message definitions of a ROS 2 sqlite3 bag (of ``msgtype``, or all).

    Such a bag is what older ROS 2 versions record: types without definitions.
    """
    (db,) = bag_dir.glob("*.db3")
    with sqlite3.connect(db) as connection:
        if msgtype is None:
            connection.execute("DELETE FROM message_definitions")
        else:
            connection.execute("DELETE FROM message_definitions WHERE topic_type = ?", (msgtype,))


def reach(
    start: np.ndarray, goal: np.ndarray, rest: float = 1.0, move: float = 3.0, duration: float = 6.0
):
    """A gripper that rests at ``start``, moves to ``goal`` in ``move`` s, then rests."""
    return smooth_path([(rest, start), (rest + move, goal), (duration, goal)])
