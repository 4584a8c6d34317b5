"""The canonical MCAP file: one per dataset, ROS 2 message schemas.

Profile `ros2`, message encoding `cdr`, schema encoding `ros2msg`, schemas
registered under their full type names (`nav_msgs/msg/Odometry`), so that
evo (`evo_traj mcap`), rosbags and Foxglove read the files as they are.
Serialisation goes through the rosbags type store, the same code evo reads
with; the container is written by the `mcap` library.

Topics (see README, "Canonical MCAP"):

    /<r>/odom              nav_msgs/msg/Odometry            frame <r>/odom -> <r>/base_link
    /<r>/scan              sensor_msgs/msg/LaserScan        frame <r>/laser
    /<r>/ground_truth      geometry_msgs/msg/PoseStamped    frame world
    /<r>/landmarks         mrslam_msgs/msg/LandmarkObservation  frame <r>/base_link
    /<r>/robot_detections  mrslam_msgs/msg/RobotDetection   frame <r>/base_link
    /world/landmarks       mrslam_msgs/msg/LandmarkArray    frame world (once)
    /world/map             nav_msgs/msg/OccupancyGrid       frame world (once)

One metadata record named `dataset` holds the provenance (name, citation,
protocol, input checksums, converter version, time origin, skip counts).
`header.stamp` and the MCAP log time both carry the data time: seconds since
the dataset's time origin, which the metadata records.
"""
from __future__ import annotations

import json
import math
from collections import defaultdict
from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from .atomic import atomic_file
from .cdr_columns import columns_from_messages, decode_columns
from .errors import FormatError, MissingFileError
from .streams import (
    Dataset,
    GridMap,
    LandmarkMap,
    LandmarkObservations,
    Odometry,
    Poses,
    RobotDetections,
    RobotStreams,
    Scans,
)

MSG_DIR = Path(__file__).resolve().parent / "msg"
CUSTOM_TYPES = (
    "mrslam_msgs/msg/LandmarkObservation",
    "mrslam_msgs/msg/RobotDetection",
    "mrslam_msgs/msg/LandmarkArray",
)
ODOMETRY = "nav_msgs/msg/Odometry"
LASER_SCAN = "sensor_msgs/msg/LaserScan"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
OCCUPANCY_GRID = "nav_msgs/msg/OccupancyGrid"
METADATA_NAME = "dataset"


def register_custom_types(store):
    """Add the project's own message types (datasets/msg) to a type store."""
    for name in CUSTOM_TYPES:
        pkg, _, msg = name.split("/")
        text = (MSG_DIR / pkg / "msg" / f"{msg}.msg").read_text()
        store.register(get_types_from_msg(text, name))
    return store


def typestore():
    """The ROS 2 type store with the project's own message types added."""
    return register_custom_types(get_typestore(Stores.LATEST))


# ---------------------------------------------------------------------------
# time and angle conversions


def split_stamp(t: float) -> tuple[int, int]:
    """Seconds -> (sec, nanosec) with 0 <= nanosec < 1e9."""
    ns = int(round(t * 1e9))
    return ns // 1_000_000_000, ns % 1_000_000_000


def stamp_ns(t: float) -> int:
    return int(round(t * 1e9))


def yaw_to_quat(theta: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation by theta about z."""
    return 0.0, 0.0, math.sin(theta / 2.0), math.cos(theta / 2.0)


def quat_to_yaw(x, y, z, w):
    """Yaw of quaternions (scalars or arrays)."""
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


# ---------------------------------------------------------------------------
# writing


class _McapOut:
    """Thin wrapper: one schema and channel per type and topic."""

    def __init__(self, stream, store):
        self._store = store
        self._writer = Writer(stream, compression=CompressionType.ZSTD)
        # The library string goes into every file; keep it free of versions
        # that change between machines so identical inputs give identical bytes.
        self._writer.start(profile="ros2", library="mrslam-eval")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._t = store.types

    def channel(self, topic: str, msgtype: str) -> int:
        if topic not in self._channels:
            if msgtype not in self._schemas:
                text, _ = self._store.generate_msgdef(msgtype, ros_version=2)
                self._schemas[msgtype] = self._writer.register_schema(
                    name=msgtype, encoding="ros2msg", data=text.encode()
                )
            self._channels[topic] = self._writer.register_channel(
                topic=topic, message_encoding="cdr", schema_id=self._schemas[msgtype]
            )
        return self._channels[topic]

    def write(self, topic: str, msgtype: str, msg, t: float) -> None:
        channel = self.channel(topic, msgtype)
        ns = stamp_ns(t)
        self._writer.add_message(
            channel_id=channel, log_time=ns, publish_time=ns,
            data=self._store.serialize_cdr(msg, msgtype),
        )

    def header(self, t: float, frame_id: str):
        sec, nsec = split_stamp(t)
        return self._t["std_msgs/msg/Header"](
            stamp=self._t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec),
            frame_id=frame_id,
        )

    def pose(self, x: float, y: float, theta: float):
        qx, qy, qz, qw = yaw_to_quat(theta)
        T = self._t
        return T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
            orientation=T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
        )

    def metadata(self, name: str, data: dict[str, str]) -> None:
        self._writer.add_metadata(name, data)

    def finish(self) -> None:
        self._writer.finish()


def _write_odometry(out: _McapOut, r: str, odom: Odometry) -> None:
    T = out._t
    zeros36 = np.zeros(36)
    vec3 = T["geometry_msgs/msg/Vector3"]
    for t, (x, y, th), (v, w) in zip(odom.t, odom.pose, odom.twist):
        msg = T[ODOMETRY](
            header=out.header(t, f"{r}/odom"),
            child_frame_id=f"{r}/base_link",
            pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=out.pose(x, y, th), covariance=zeros36),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](
                twist=T["geometry_msgs/msg/Twist"](
                    linear=vec3(x=float(v), y=0.0, z=0.0), angular=vec3(x=0.0, y=0.0, z=float(w))
                ),
                covariance=zeros36,
            ),
        )
        out.write(f"/{r}/odom", ODOMETRY, msg, t)


def _write_scans(out: _McapOut, r: str, scans: Scans) -> None:
    T = out._t
    n = scans.n_beams
    angle_max = scans.angle_min + scans.angle_increment * (n - 1)
    scan_time = float(np.median(np.diff(scans.t))) if len(scans) > 1 else 0.0
    empty = np.zeros(0, dtype=np.float32)
    for t, ranges in zip(scans.t, scans.ranges):
        msg = T[LASER_SCAN](
            header=out.header(t, f"{r}/laser"),
            angle_min=scans.angle_min, angle_max=angle_max,
            angle_increment=scans.angle_increment, time_increment=0.0,
            scan_time=scan_time, range_min=scans.range_min, range_max=scans.range_max,
            ranges=ranges, intensities=empty,
        )
        out.write(f"/{r}/scan", LASER_SCAN, msg, t)


def _write_ground_truth(out: _McapOut, r: str, gt: Poses) -> None:
    T = out._t
    for t, (x, y, th) in zip(gt.t, gt.pose):
        msg = T[POSE_STAMPED](header=out.header(t, "world"), pose=out.pose(x, y, th))
        out.write(f"/{r}/ground_truth", POSE_STAMPED, msg, t)


def _write_landmarks(out: _McapOut, r: str, obs: LandmarkObservations) -> None:
    T = out._t["mrslam_msgs/msg/LandmarkObservation"]
    for t, lid, rng, brg in zip(obs.t, obs.landmark_id, obs.range, obs.bearing):
        msg = T(header=out.header(t, f"{r}/base_link"), landmark_id=int(lid),
                range=float(rng), bearing=float(brg))
        out.write(f"/{r}/landmarks", "mrslam_msgs/msg/LandmarkObservation", msg, t)


def _write_detections(out: _McapOut, r: str, det: RobotDetections) -> None:
    T = out._t["mrslam_msgs/msg/RobotDetection"]
    for t, k, rng, brg, hdg in zip(det.t, det.robot, det.range, det.bearing, det.heading):
        msg = T(header=out.header(t, f"{r}/base_link"), observed_robot=f"robot{int(k)}",
                observed_index=int(k), range=float(rng), bearing=float(brg),
                relative_heading=float(hdg))
        out.write(f"/{r}/robot_detections", "mrslam_msgs/msg/RobotDetection", msg, t)


def _write_world(out: _McapOut, ds: Dataset, t0: float) -> None:
    T = out._t
    if ds.landmark_map is not None:
        lm = ds.landmark_map
        msg = T["mrslam_msgs/msg/LandmarkArray"](
            header=out.header(t0, "world"), landmark_id=lm.landmark_id.astype(np.int32),
            x=lm.xy[:, 0].copy(), y=lm.xy[:, 1].copy(), sd_x=lm.sd[:, 0].copy(), sd_y=lm.sd[:, 1].copy(),
        )
        out.write("/world/landmarks", "mrslam_msgs/msg/LandmarkArray", msg, t0)
    if ds.grid_map is not None:
        g = ds.grid_map
        rows, cols = g.occupancy.shape
        # ROS occupancy values: 100 occupied, 0 free, -1 unknown.
        data = np.where(g.occupancy > 0, 100, np.where(g.occupancy == 0, 0, -1)).astype(np.int8)
        sec, nsec = split_stamp(t0)
        msg = T[OCCUPANCY_GRID](
            header=out.header(t0, "world"),
            info=T["nav_msgs/msg/MapMetaData"](
                map_load_time=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec),
                resolution=float(g.resolution), width=cols, height=rows,
                origin=out.pose(float(g.origin[0]), float(g.origin[1]), 0.0),
            ),
            data=data.ravel(),
        )
        out.write("/world/map", OCCUPANCY_GRID, msg, t0)


def write_dataset(path: str | Path, ds: Dataset) -> Path:
    """Write `ds` as the canonical MCAP file at `path`, atomically."""
    path = Path(path)
    store = typestore()
    with atomic_file(path) as tmp, open(tmp, "wb") as f:
        out = _McapOut(f, store)
        t0 = _first_time(ds)
        _write_world(out, ds, t0)
        for r in ds.robot_names():
            rs = ds.robots[r]
            _write_odometry(out, r, rs.odom)
            if rs.scans is not None:
                _write_scans(out, r, rs.scans)
            if rs.ground_truth is not None:
                _write_ground_truth(out, r, rs.ground_truth)
            if rs.landmarks is not None:
                _write_landmarks(out, r, rs.landmarks)
            if rs.detections is not None:
                _write_detections(out, r, rs.detections)
        out.metadata(METADATA_NAME, {k: str(v) for k, v in sorted(ds.metadata.items())}
                     | {"name": ds.name, "robots": ",".join(ds.robot_names())})
        out.finish()
    return path


def _first_time(ds: Dataset) -> float:
    firsts = [s.t[0] for rs in ds.robots.values()
              for s in (rs.odom, rs.scans, rs.ground_truth) if s is not None and len(s)]
    return float(min(firsts)) if firsts else 0.0


# ---------------------------------------------------------------------------
# reading


def read_metadata(path: str | Path) -> dict[str, str]:
    with _open(path) as f:
        reader = make_reader(f)
        for rec in reader.iter_metadata():
            if rec.name == METADATA_NAME:
                return dict(rec.metadata)
    return {}


def _open(path: str | Path):
    path = Path(path)
    if not path.is_file():
        raise MissingFileError(path, "no such MCAP file")
    return open(path, "rb")


STAMP = ["header.stamp.sec", "header.stamp.nanosec"]
POSE = ["position.x", "position.y", "orientation.x", "orientation.y", "orientation.z", "orientation.w"]
FIELDS = {
    "odom": STAMP + [f"pose.pose.{p}" for p in POSE] + ["twist.twist.linear.x", "twist.twist.angular.z"],
    "scan": STAMP + ["angle_min", "angle_increment", "range_min", "range_max", "ranges"],
    "ground_truth": STAMP + [f"pose.{p}" for p in POSE],
    "estimate": STAMP + [f"pose.{p}" for p in POSE],
    "landmarks": STAMP + ["landmark_id", "range", "bearing"],
    "robot_detections": STAMP + ["observed_index", "range", "bearing", "relative_heading"],
}


def _read_channels(path: Path, store) -> tuple[dict[str, dict[str, str]], dict[str, tuple[str, list[bytes]]]]:
    """Raw payloads per topic (file order) and the metadata records."""
    payloads: dict[str, tuple[str, list[bytes]]] = {}
    metadata: dict[str, dict[str, str]] = {}
    with _open(path) as f:
        reader = make_reader(f)
        try:
            summary = reader.get_summary()
            if summary is None or summary.statistics is None:
                raise FormatError(path, "MCAP file has no summary section (truncated?)")
            profile = reader.get_header().profile
            if profile != "ros2":
                raise FormatError(path, f"MCAP profile is {profile!r}, expected 'ros2'")
            for rec in reader.iter_metadata():
                metadata[rec.name] = dict(rec.metadata)
            # file order: each topic's messages stay in the order written
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                payloads.setdefault(channel.topic, (schema.name, []))[1].append(message.data)
        except FormatError:
            raise
        except Exception as exc:  # the mcap library raises many types on corrupt input
            raise FormatError(path, f"cannot read MCAP: {type(exc).__name__}: {exc}") from exc
    return metadata, payloads


def _columns(store, msgtype: str, raws: list[bytes], kind: str, path: Path) -> dict[str, np.ndarray]:
    cols = decode_columns(store, msgtype, raws)
    if cols is None:
        try:
            msgs = [store.deserialize_cdr(r, msgtype) for r in raws]
        except Exception as exc:
            raise FormatError(path, f"cannot decode {msgtype}: {type(exc).__name__}: {exc}") from exc
        cols = columns_from_messages(msgs, FIELDS[kind])
    t = cols["header.stamp.sec"].astype(np.float64) + cols["header.stamp.nanosec"].astype(np.float64) * 1e-9
    return cols | {"t": t}


def _yaw(cols: dict, prefix: str) -> np.ndarray:
    return quat_to_yaw(*(cols[f"{prefix}orientation.{a}"].astype(np.float64) for a in "xyzw"))


def _poses(cols: dict, prefix: str) -> Poses:
    return Poses(t=cols["t"], pose=np.column_stack([cols[f"{prefix}position.x"], cols[f"{prefix}position.y"],
                                                    _yaw(cols, prefix)]))


def read_dataset(path: str | Path) -> Dataset:
    """Read a canonical MCAP file back into typed per-robot streams."""
    path = Path(path)
    store = typestore()
    metadata, payloads = _read_channels(path, store)
    meta = metadata.get(METADATA_NAME, {})
    world = {topic: store.deserialize_cdr(raws[0], msgtype)
             for topic, (msgtype, raws) in payloads.items() if topic.startswith("/world/")}
    per_robot: dict[str, dict[str, dict]] = defaultdict(dict)
    for topic, (msgtype, raws) in payloads.items():
        if topic.startswith("/world/"):
            continue
        parts = topic.strip("/").split("/", 1)
        if len(parts) != 2 or parts[1] not in FIELDS or not parts[0].startswith("robot"):
            continue  # a topic this project does not define: left for other tools
        per_robot[parts[0]][parts[1]] = _columns(store, msgtype, raws, parts[1], path)
    robots = {r: _robot_streams(r, per_robot[r]) for r in sorted(per_robot, key=lambda r: int(r.removeprefix("robot")))}
    name = meta.get("name", path.stem)
    ds_meta = {k: v for k, v in meta.items() if k not in ("name", "robots")}
    return Dataset(name=name, robots=robots, landmark_map=_landmark_map(world.get("/world/landmarks")),
                   grid_map=_grid_map(world.get("/world/map")), metadata=ds_meta)


def _robot_streams(robot: str, kinds: dict[str, dict]) -> RobotStreams:
    if "odom" in kinds:
        c = kinds["odom"]
        odom = Odometry(t=c["t"], pose=_poses(c, "pose.pose.").pose,
                        twist=np.column_stack([c["twist.twist.linear.x"], c["twist.twist.angular.z"]]))
    else:
        odom = Odometry(t=np.zeros(0), pose=np.zeros((0, 3)), twist=np.zeros((0, 2)))
    scans = gt = lms = det = None
    if "scan" in kinds:
        c = kinds["scan"]
        scans = Scans(t=c["t"], ranges=np.asarray(c["ranges"], dtype=np.float32),
                      angle_min=float(c["angle_min"][0]), angle_increment=float(c["angle_increment"][0]),
                      range_min=float(c["range_min"][0]), range_max=float(c["range_max"][0]))
    if "ground_truth" in kinds:
        gt = _poses(kinds["ground_truth"], "pose.")
    if "landmarks" in kinds:
        c = kinds["landmarks"]
        lms = LandmarkObservations(t=c["t"], landmark_id=c["landmark_id"], range=c["range"], bearing=c["bearing"])
    if "robot_detections" in kinds:
        c = kinds["robot_detections"]
        det = RobotDetections(t=c["t"], robot=c["observed_index"], range=c["range"], bearing=c["bearing"],
                              heading=c["relative_heading"])
    return RobotStreams(name=robot, odom=odom, scans=scans, ground_truth=gt, landmarks=lms, detections=det)


def _landmark_map(msg) -> LandmarkMap | None:
    if msg is None:
        return None
    return LandmarkMap(landmark_id=np.asarray(msg.landmark_id, dtype=np.int64),
                       xy=np.column_stack([msg.x, msg.y]), sd=np.column_stack([msg.sd_x, msg.sd_y]))


def _grid_map(msg) -> GridMap | None:
    if msg is None:
        return None
    info = msg.info
    data = np.asarray(msg.data, dtype=np.int8).reshape(info.height, info.width)
    occ = np.where(data >= 50, 1, np.where(data < 0, -1, 0)).astype(np.int8)
    return GridMap(occupancy=occ, origin=(info.origin.position.x, info.origin.position.y),
                   resolution=info.resolution)


def topic_counts(path: str | Path) -> dict[str, int]:
    """Messages per topic, from the summary section (no decoding)."""
    with _open(path) as f:
        summary = make_reader(f).get_summary()
    if summary is None or summary.statistics is None:
        raise FormatError(path, "MCAP file has no summary section (truncated?)")
    counts = summary.statistics.channel_message_counts
    return {summary.channels[cid].topic: n for cid, n in sorted(counts.items(),
            key=lambda kv: summary.channels[kv[0]].topic)}


def metadata_json(value) -> str:
    """Metadata values are strings; structured ones are stored as sorted JSON."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"))


# ---------------------------------------------------------------------------
# method estimates

ESTIMATE_TOPIC = "/{robot}/estimate"


def write_trajectories(path: str | Path, trajectories: dict[str, Poses], frame_of: dict[str, str],
                       metadata: dict[str, str]) -> Path:
    """Per-robot estimated trajectories as geometry_msgs/msg/PoseStamped on
    `/<r>/estimate` (readable by `evo_traj mcap`), atomically."""
    path = Path(path)
    store = typestore()
    with atomic_file(path) as tmp, open(tmp, "wb") as f:
        out = _McapOut(f, store)
        T = out._t
        for r in sorted(trajectories, key=lambda r: int(r.removeprefix("robot"))):
            traj = trajectories[r]
            for t, (x, y, th) in zip(traj.t, traj.pose):
                msg = T[POSE_STAMPED](header=out.header(t, frame_of[r]), pose=out.pose(x, y, th))
                out.write(ESTIMATE_TOPIC.format(robot=r), POSE_STAMPED, msg, t)
        out.metadata("estimate", {k: str(v) for k, v in sorted(metadata.items())})
        out.finish()
    return path


def read_trajectories(path: str | Path) -> tuple[dict[str, Poses], dict[str, str]]:
    """Back from `write_trajectories`: trajectories per robot, and metadata."""
    path = Path(path)
    store = typestore()
    metadata, payloads = _read_channels(path, store)
    trajs = {}
    for topic, (msgtype, raws) in payloads.items():
        robot = topic.strip("/").split("/")[0]
        trajs[robot] = _poses(_columns(store, msgtype, raws, "estimate", path), "pose.")
    return trajs, metadata.get("estimate", {})
