"""A dataset as a ROS 2 bag, for SLAM systems outside this package.

`write_ros2_bag` turns a `Dataset` (a canonical MCAP's realisation) into a
rosbag2 folder that `ros2 bag play` replays to a SLAM node: metadata.yaml
(bag version 8, which Iron and later read; storage `mcap`, serialisation
`cdr`) beside `<folder name>.mcap`, whose channels embed their message
definitions, so that `ros2 bag info`, rosbags and Foxglove read it without
the mrslam_msgs package (`ros2 bag play` skips, with a warning, topics whose
type its environment cannot load). `read_ros2_bag` reads it back.

Topics (robot r = robot1, robot2, ...):

    /<r>/odom              nav_msgs/msg/Odometry                frame <r>/odom, child <r>/base_link
    /<r>/scan              sensor_msgs/msg/LaserScan            frame <r>/laser
    /<r>/robot_detections  mrslam_msgs/msg/RobotDetection       frame <r>/base_link (where the dataset has them)
    /<r>/landmarks         mrslam_msgs/msg/LandmarkObservation  frame <r>/base_link (where the dataset has them)
    /tf                    tf2_msgs/msg/TFMessage               <r>/odom -> <r>/base_link at every odometry message
    /tf_static             tf2_msgs/msg/TFMessage               <r>/base_link -> <r>/laser, one message
    /clock                 rosgraph_msgs/msg/Clock              every 10 ms, first to last message

The messages are those of the canonical MCAP (datasets/mcap_io.py) without
its ground truth (`/<r>/ground_truth`, `/world/...`): a SLAM system must not
see it; `carmen_export.write_tum_ground_truth` writes it for the evaluation.
/tf is at the odometry's full rate (the canonical file's is thinned for
viewers): a SLAM node looks the odometry up at each scan's stamp. The
datasets record no laser mounting (the scans are taken at the robot's
pose), so base_link -> laser is the identity.

Time: header stamps and bag timestamps are the canonical times, seconds
since the dataset's time origin (the bag starts near 1970-01-01; run the
SLAM node with use_sim_time). Messages are in time order; at one instant
/clock comes first, then /tf, then the robots' topics, so that the clock
never runs ahead of the data and a scan's transform is there when the scan
arrives. The clock ticks at a steady 100 Hz rather than at each message, so
that the node's timers (map updates, pose publication) run through gaps in
the data too. Play the bag without `--clock`: the player's own clock would
be a second publisher on /clock.

QoS (metadata.yaml `offered_qos_profiles` and each MCAP channel's metadata,
as `ros2 bag record` writes what the publishers offered): /tf_static
reliable and transient_local, so that a node started after the player
still gets the mounting (the player offers what the bag recorded); every
other topic reliable and volatile, which best-effort subscribers (sensor
data QoS) accept too.

Exactness: times to the nanosecond, float32 ranges and float64 positions,
twists and observations as they are (NaN included). A heading is written
as the quaternion about z whose yaw, decoded as the canonical reader does
(`mcap_types.quat_to_yaw`), is the heading to the bit where one exists, as for
every heading read from a canonical MCAP (`yaw_quaternions`; the plain
half-angle encoding misses such headings by an ulp about 7 % of the time),
and within an ulp otherwise.

Running one robot's SLAM (robot1; play everything, or only
`--topics /robot1/scan /robot1/odom /tf /tf_static /clock`):

slam_toolbox, online_async: in a copy of its
config/mapper_params_online_async.yaml set

    slam_toolbox:
      ros__parameters:
        use_sim_time: true
        scan_topic: /robot1/scan
        odom_frame: robot1/odom
        base_frame: robot1/base_link
        map_frame: robot1/map
        max_laser_range: 20.0     # at most the scans' range_max (a reading at range_max is no return)

    ros2 launch slam_toolbox online_async_launch.py use_sim_time:=true slam_params_file:=robot1.yaml
    ros2 bag play <out>/<dataset>/r<k>/ros2

Cartographer: in a copy of cartographer_ros's configuration_files/revo_lds.lua
(2D, one LaserScan, no IMU) set

    map_frame = "robot1/map",
    tracking_frame = "robot1/base_link",
    published_frame = "robot1/odom",      -- it publishes map -> odom; the bag has odom -> base_link
    odom_frame = "robot1/odom",
    provide_odom_frame = false,
    use_odometry = true,
    TRAJECTORY_BUILDER_2D.max_range = 20.  -- below the scans' range_max (revo_lds says 8 m)

    ros2 run cartographer_ros cartographer_node -configuration_directory <dir> \\
        -configuration_basename robot1.lua --ros-args -p use_sim_time:=true \\
        -r scan:=/robot1/scan -r odom:=/robot1/odom
    ros2 run cartographer_ros cartographer_occupancy_grid_node --ros-args -p use_sim_time:=true
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import yaml
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import CompressionFormat, CompressionMode, ReaderError, StoragePlugin, Writer

from mrslam.core.streams import (
    Dataset,
    LandmarkObservations,
    Odometry,
    RobotDetections,
    RobotStreams,
    Scans,
    robot_name,
    robot_number,
)
from mrslam.records.atomic import atomic_dir
from mrslam.records.errors import DataError, FormatError, MissingFileError
from mrslam.records.mcap_types import LASER_SCAN, ODOMETRY, TF_MESSAGE, quat_to_yaw, split_stamp, typestore

from .mcap_io import scan_fields

BAG_VERSION: Literal[8] = 8
CLOCK = "rosgraph_msgs/msg/Clock"
DETECTION = "mrslam_msgs/msg/RobotDetection"
LANDMARK = "mrslam_msgs/msg/LandmarkObservation"
CLOCK_PERIOD_NS = 10_000_000  # 100 Hz
# a progress call every this many messages (and one at the end)
PROGRESS_EVERY = 100_000
# the bag's own record of what it holds (metadata.yaml custom_data)
CUSTOM_PREFIX = "mrslam."

# rmw's "infinite" duration, as `ros2 bag record` writes it
_INFINITE = QosTime(sec=9223372036, nsec=854775807)


def _offered(durability: QosDurability) -> Qos:
    """A profile as `ros2 bag record` writes a publisher's offer: discovery
    tells neither history nor depth (unknown, 0); reliable, no deadline,
    lifespan or lease."""
    return Qos(
        history=QosHistory.UNKNOWN,
        depth=0,
        reliability=QosReliability.RELIABLE,
        durability=durability,
        deadline=_INFINITE,
        lifespan=_INFINITE,
        liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=_INFINITE,
        avoid_ros_namespace_conventions=False,
    )


QOS_VOLATILE = _offered(QosDurability.VOLATILE)
QOS_LATCHED = _offered(QosDurability.TRANSIENT_LOCAL)


def yaw_quaternions(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(qz, qw) of rotations about z whose yaw, decoded by
    `mcap_types.quat_to_yaw`, is `theta`: the half-angle encoding, of an angle
    a few ulps from `theta` where that of `theta` decodes an ulp off. Exact
    for headings that are themselves decoded ones (those of a canonical
    MCAP); for others no such quaternion may exist, and the plain encoding
    (an ulp off) stays."""
    target = np.asarray(theta, dtype=np.float64)
    qz, qw = np.sin(target / 2.0), np.cos(target / 2.0)
    bad = np.flatnonzero(quat_to_yaw(0.0, 0.0, qz, qw) != target)
    below, above = target[bad], target[bad]
    for _ in range(16):
        if not len(bad):
            break
        below, above = np.nextafter(below, -np.inf), np.nextafter(above, np.inf)
        found = np.zeros(len(bad), dtype=bool)
        for angle in (below, above):
            z, w = np.sin(angle / 2.0), np.cos(angle / 2.0)
            ok = ~found & (quat_to_yaw(0.0, 0.0, z, w) == target[bad])
            qz[bad[ok]], qw[bad[ok]] = z[ok], w[ok]
            found |= ok
        bad, below, above = bad[~found], below[~found], above[~found]
    return qz, qw


# ---------------------------------------------------------------------------
# the streams of a bag


@dataclass
class _Stream:
    """One topic: its messages' times (ns, non-decreasing) and a function
    making message i."""

    topic: str
    msgtype: str
    ns: np.ndarray
    message: Callable[[int], object]
    qos: Qos = QOS_VOLATILE


class _Messages:
    """Message constructors over the type store's classes."""

    def __init__(self, store):
        self.T = store.types

    def stamp(self, ns: int):
        return self.T["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    def header(self, t: float, frame: str):
        """A header stamped `t` seconds, as the canonical MCAP stamps it."""
        sec, nsec = split_stamp(t)
        return self.T["std_msgs/msg/Header"](stamp=self.stamp(sec * 1_000_000_000 + nsec), frame_id=frame)

    def transform(self, header, child: str, x: float, y: float, qz: float, qw: float):
        T = self.T
        return T["geometry_msgs/msg/TransformStamped"](
            header=header,
            child_frame_id=child,
            transform=T["geometry_msgs/msg/Transform"](
                translation=T["geometry_msgs/msg/Vector3"](x=x, y=y, z=0.0),
                rotation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=qz, w=qw),
            ),
        )


def _odometry_streams(m: _Messages, r: str, odom: Odometry) -> list[_Stream]:
    T = m.T
    qz, qw = yaw_quaternions(odom.pose[:, 2])
    zeros36 = np.zeros(36)
    vec3 = T["geometry_msgs/msg/Vector3"]

    def odometry(i: int):
        x, y, _ = (float(v) for v in odom.pose[i])
        v, w = (float(a) for a in odom.twist[i])
        return T[ODOMETRY](
            header=m.header(float(odom.t[i]), f"{r}/odom"),
            child_frame_id=f"{r}/base_link",
            pose=T["geometry_msgs/msg/PoseWithCovariance"](
                pose=T["geometry_msgs/msg/Pose"](
                    position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
                    orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=float(qz[i]), w=float(qw[i])),
                ),
                covariance=zeros36,
            ),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](
                twist=T["geometry_msgs/msg/Twist"](linear=vec3(x=v, y=0.0, z=0.0), angular=vec3(x=0.0, y=0.0, z=w)),
                covariance=zeros36,
            ),
        )

    def tf(i: int):
        x, y, _ = (float(v) for v in odom.pose[i])
        t = float(odom.t[i])
        return T[TF_MESSAGE](
            transforms=[m.transform(m.header(t, f"{r}/odom"), f"{r}/base_link", x, y, float(qz[i]), float(qw[i]))]
        )

    ns = _ns(odom.t)
    return [_Stream("/tf", TF_MESSAGE, ns, tf), _Stream(f"/{r}/odom", ODOMETRY, ns, odometry)]


def _scan_stream(m: _Messages, r: str, scans: Scans) -> _Stream:
    """As the canonical MCAP writes a scan (`mcap_io.scan_fields`)."""
    fields = scan_fields(scans)

    def scan(i: int):
        return m.T[LASER_SCAN](header=m.header(float(scans.t[i]), f"{r}/laser"), ranges=scans.ranges[i], **fields)

    return _Stream(f"/{r}/scan", LASER_SCAN, _ns(scans.t), scan)


def _detection_stream(m: _Messages, r: str, det: RobotDetections) -> _Stream:
    def detection(i: int):
        return m.T[DETECTION](
            header=m.header(float(det.t[i]), f"{r}/base_link"),
            observed_robot=robot_name(int(det.robot[i])),
            observed_index=int(det.robot[i]),
            range=float(det.range[i]),
            bearing=float(det.bearing[i]),
            relative_heading=float(det.heading[i]),
        )

    return _Stream(f"/{r}/robot_detections", DETECTION, _ns(det.t), detection)


def _landmark_stream(m: _Messages, r: str, obs: LandmarkObservations) -> _Stream:
    def landmark(i: int):
        return m.T[LANDMARK](
            header=m.header(float(obs.t[i]), f"{r}/base_link"),
            landmark_id=int(obs.landmark_id[i]),
            range=float(obs.range[i]),
            bearing=float(obs.bearing[i]),
        )

    return _Stream(f"/{r}/landmarks", LANDMARK, _ns(obs.t), landmark)


def _ns(t: np.ndarray) -> np.ndarray:
    """`mcap_types.stamp_ns` of each time (both round half to even)."""
    return np.rint(np.asarray(t, dtype=np.float64) * 1e9).astype(np.int64)


def _streams(ds: Dataset) -> list[_Stream]:
    """Every topic of the bag; at equal times, the earlier stream first."""
    m = _Messages(typestore())
    per_robot: list[_Stream] = []
    tf: list[_Stream] = []
    mounts = []
    for r in ds.robot_names():
        rs = ds.robots[r]
        tf_stream, odom_stream = _odometry_streams(m, r, rs.odom)
        tf.append(tf_stream)
        per_robot.append(odom_stream)
        if rs.scans is not None:
            per_robot.append(_scan_stream(m, r, rs.scans))
            mounts.append(r)
        if rs.detections is not None:
            per_robot.append(_detection_stream(m, r, rs.detections))
        if rs.landmarks is not None:
            per_robot.append(_landmark_stream(m, r, rs.landmarks))
    data = tf + per_robot
    where = f"{ds.name} realisation {ds.realisation}"
    firsts = [int(s.ns[0]) for s in data if len(s.ns)]
    if not firsts:
        raise DataError(where, "no messages to write (no odometry or observations)")
    first, last = min(firsts), max(int(s.ns[-1]) for s in data if len(s.ns))
    if first < 0:
        raise DataError(where, f"a time before 0 s ({first} ns); a bag's times are unsigned")
    static = []
    if mounts:

        def mounting(_: int):
            # identity: the scans are taken at the robot's pose
            header = m.T["std_msgs/msg/Header"]
            return m.T[TF_MESSAGE](
                transforms=[
                    m.transform(
                        header(stamp=m.stamp(first), frame_id=f"{r}/base_link"), f"{r}/laser", 0.0, 0.0, 0.0, 1.0
                    )
                    for r in mounts
                ]
            )

        static = [_Stream("/tf_static", TF_MESSAGE, np.array([first], dtype=np.int64), mounting, QOS_LATCHED)]
    ticks = np.arange(first // CLOCK_PERIOD_NS, -(-last // CLOCK_PERIOD_NS) + 1, dtype=np.int64) * CLOCK_PERIOD_NS

    def clock(i: int):
        return m.T[CLOCK](clock=m.stamp(int(ticks[i])))

    return [_Stream("/clock", CLOCK, ticks, clock), *static, *data]


def _in_time_order(streams: list[_Stream]) -> Iterator[tuple[int, int]]:
    """(stream, message) indices in time order; ties by stream order, then
    message order (a stable merge of the streams)."""
    ns = np.concatenate([s.ns for s in streams])
    which = np.concatenate([np.full(len(s.ns), k, dtype=np.int64) for k, s in enumerate(streams)])
    index = np.concatenate([np.arange(len(s.ns), dtype=np.int64) for s in streams])
    for j in np.lexsort((index, which, ns)):
        yield int(which[j]), int(index[j])


# ---------------------------------------------------------------------------
# writing and reading


def write_ros2_bag(folder: str | Path, ds: Dataset, *, progress: Callable[[int, int], None] | None = None) -> Path:
    """Write `ds` as a rosbag2 folder at `folder` (replaced atomically:
    on any error nothing partial is left and what was there stays), see the
    module docstring. `progress(done, total)` is called every
    PROGRESS_EVERY messages and at the end."""
    folder = Path(folder)
    streams = _streams(ds)
    store = typestore()
    total = sum(len(s.ns) for s in streams)
    with atomic_dir(folder) as tmp:
        # the storage file is named after the bag's folder: write the bag
        # under its final name inside the temporary, then lift its files out
        bag = tmp / folder.name
        writer = Writer(bag, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP)
        # zstd chunks inside the MCAP file, as `ros2 bag record --storage-preset-profile
        # zstd_fast` writes them: the bag itself is uncompressed to rosbag2
        writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        custom = {
            "dataset": ds.name,
            "realisation": str(ds.realisation),
            "robots": ",".join(ds.robot_names()),
            "time": "seconds since the dataset's time origin",
        }
        for key, value in custom.items():
            writer.set_custom_data(CUSTOM_PREFIX + key, value)
        with writer:
            conns = {}
            for s in streams:
                if s.topic not in conns:
                    conns[s.topic] = writer.add_connection(
                        s.topic, s.msgtype, typestore=store, offered_qos_profiles=[s.qos]
                    )
            for done, (k, i) in enumerate(_in_time_order(streams), start=1):
                s = streams[k]
                writer.write(conns[s.topic], int(s.ns[i]), store.serialize_cdr(s.message(i), s.msgtype))
                if progress is not None and done % PROGRESS_EVERY == 0:
                    progress(done, total)
        for f in sorted(bag.iterdir()):
            f.rename(tmp / f.name)
        bag.rmdir()
    if progress is not None:
        progress(total, total)
    return folder


def _t(ns: list[int]) -> np.ndarray:
    a = np.asarray(ns, dtype=np.int64)
    return (a // 1_000_000_000).astype(np.float64) + (a % 1_000_000_000).astype(np.float64) * 1e-9


def read_ros2_bag(folder: str | Path) -> Dataset:
    """The streams of a bag `write_ros2_bag` wrote, every message
    deserialised with rosbags (from the definitions the bag embeds), each
    header stamp checked against its bag timestamp; times and headings are
    decoded as the canonical MCAP reader decodes them. FormatError naming
    the folder on any problem."""
    folder = Path(folder)
    if not (folder / "metadata.yaml").is_file():
        raise MissingFileError(folder, "no rosbag2 folder (no metadata.yaml)")
    custom = _custom_data(folder)
    msgs: dict[str, list] = {}
    try:
        with AnyReader([folder], default_typestore=typestore()) as reader:
            for conn, ns, raw in reader.messages():
                msg = reader.deserialize(raw, conn.msgtype)
                stamp = getattr(msg, "header", None)
                if stamp is not None and stamp.stamp.sec * 1_000_000_000 + stamp.stamp.nanosec != ns:
                    raise FormatError(folder, f"{conn.topic}: a header stamp differs from its bag time {ns} ns")
                msgs.setdefault(conn.topic, []).append(msg)
    except (AnyReaderError, ReaderError) as exc:
        raise FormatError(folder, f"not a readable rosbag2 folder ({exc})") from None
    robots = sorted({t.split("/")[1] for t in msgs if t.endswith("/odom")}, key=robot_number)
    streams = {r: _robot(r, msgs) for r in robots}
    meta = {"realisation": str(custom.get(CUSTOM_PREFIX + "realisation", "1"))}
    return Dataset(name=str(custom.get(CUSTOM_PREFIX + "dataset", folder.name)), robots=streams, metadata=meta)


def _custom_data(folder: Path) -> dict:
    """metadata.yaml's custom_data (rosbags' reader keeps it to itself)."""
    try:
        info = yaml.safe_load((folder / "metadata.yaml").read_text(encoding="utf-8"))
        custom = info["rosbag2_bagfile_information"].get("custom_data") or {}
    except (yaml.YAMLError, UnicodeDecodeError, TypeError, KeyError, AttributeError) as exc:
        raise FormatError(folder / "metadata.yaml", f"not rosbag2 metadata ({type(exc).__name__})") from None
    return custom if isinstance(custom, dict) else {}


def _stamps(msgs: list) -> np.ndarray:
    return _t([m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec for m in msgs])


def _field(msgs: list, name: str) -> np.ndarray:
    return np.array([getattr(m, name) for m in msgs])


def _robot(r: str, msgs: dict[str, list]) -> RobotStreams:
    od = msgs[f"/{r}/odom"]
    quat = np.array([[m.pose.pose.orientation.x, m.pose.pose.orientation.y, m.pose.pose.orientation.z,
                      m.pose.pose.orientation.w] for m in od])  # fmt: skip
    odom = Odometry(
        t=_stamps(od),
        pose=np.column_stack(
            [[m.pose.pose.position.x for m in od], [m.pose.pose.position.y for m in od], quat_to_yaw(*quat.T)]
        ),
        twist=np.array([[m.twist.twist.linear.x, m.twist.twist.angular.z] for m in od]),
    )
    rs = RobotStreams(name=r, odom=odom)
    if sc := msgs.get(f"/{r}/scan"):
        rs.scans = Scans(
            t=_stamps(sc),
            ranges=np.stack([np.asarray(m.ranges, dtype=np.float32) for m in sc]),
            angle_min=sc[0].angle_min,
            angle_increment=sc[0].angle_increment,
            range_min=sc[0].range_min,
            range_max=sc[0].range_max,
        )
    if de := msgs.get(f"/{r}/robot_detections"):
        rs.detections = RobotDetections(
            t=_stamps(de),
            robot=_field(de, "observed_index"),
            range=_field(de, "range"),
            bearing=_field(de, "bearing"),
            heading=_field(de, "relative_heading"),
        )
    if lm := msgs.get(f"/{r}/landmarks"):
        rs.landmarks = LandmarkObservations(
            t=_stamps(lm),
            landmark_id=_field(lm, "landmark_id"),
            range=_field(lm, "range"),
            bearing=_field(lm, "bearing"),
        )
    return rs
