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
    /<r>/ground_truth_path nav_msgs/msg/Path                frame world (once)
    /tf                    tf2_msgs/msg/TFMessage           <r>/odom -> <r>/base_link (odometry)
    /tf_static             tf2_msgs/msg/TFMessage           <r>/base_link -> <r>/laser (once)

The last three are for viewers (Foxglove's 3D panel places a scan through
/tf); `read_dataset` skips them. /tf and the paths hold at most one pose per
TF_PERIOD_S of each stream (the first of each such interval), the paths one
message at their stream's first time. A run's estimate file
(`write_trajectories`) adds the like for its frames (`/<r>/estimate_path`,
/tf from its frame to each `<r>/odom`, `/estimate/map`,
`/estimate/landmarks`), and an evaluation's alignment file
(`write_alignment`) /tf_static from `world` to the estimate's frames.

One metadata record named `dataset` holds the provenance (name, citation,
protocol, input checksums, converter version, time origin, skip counts).
`header.stamp` and the MCAP log time both carry the data time: seconds since
the dataset's time origin, which the metadata records.

Every read checks the file first: its CRCs (chunks, data section, summary),
its framing and structure (header, profile `ros2`, footer and summary,
statistics that agree with the records, every message on a known channel
with a known schema), then the content the reader needs (the `dataset` or
`estimate` metadata, odometry for every listed robot, payloads that decode
as their topic's type with header stamps equal to their log times). Any
problem raises FormatError naming the file and the place.
"""

from __future__ import annotations

import functools
import io
import json
import math
import re
import struct
import zlib
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Footer, Header, Metadata, Schema, Statistics
from mcap.writer import CompressionType, Writer
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from mrslam.core.streams import (
    Dataset,
    GridMap,
    LandmarkMap,
    LandmarkObservations,
    Odometry,
    Poses,
    RobotDetections,
    RobotStreams,
    Scans,
    robot_name,
    robot_number,
)

from .atomic import atomic_file
from .cdr_columns import columns_from_messages, decode_columns
from .errors import DataError, FormatError, MissingFileError
from .registry import NAME_RE

REALISATION_RE = re.compile(r"^[1-9][0-9]{0,8}\Z")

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
TF_MESSAGE = "tf2_msgs/msg/TFMessage"
PATH = "nav_msgs/msg/Path"
MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"
METADATA_NAME = "dataset"
# The most a chunk may claim to hold uncompressed (files written here chunk at
# 1 MiB; one map message may be a few MB): zstd reserves what the record claims.
MAX_CHUNK_BYTES = 1 << 30
GROUND_TRUTH_PATH = "/{robot}/ground_truth_path"
# Viewer topics hold at most one pose per this interval of their stream:
# no faster than the odometry, which keeps the files small, and fast enough
# for a viewer interpolating between transforms.
TF_PERIOD_S = 0.1


def register_custom_types(store):
    """Add the project's own message types (datasets/msg) to a type store."""
    for name in CUSTOM_TYPES:
        pkg, _, msg = name.split("/")
        text = (MSG_DIR / pkg / "msg" / f"{msg}.msg").read_text()
        store.register(get_types_from_msg(text, name))
    return store


@functools.cache
def typestore():
    """The ROS 2 type store with the project's own message types added: one
    per process, which keeps the (de)serialisers rosbags generates for each
    type on first use."""
    return register_custom_types(get_typestore(Stores.LATEST))


def prepare() -> None:
    """Generate the (de)serialisers of every message type the project reads
    and writes now rather than on first use, so that processes forked
    afterwards (`pipelines/chunk.py`) start with them."""
    store = typestore()
    for name in (*CUSTOM_TYPES, ODOMETRY, LASER_SCAN, POSE_STAMPED, OCCUPANCY_GRID, TF_MESSAGE, PATH, MARKER_ARRAY):
        store.get_msgdef(name)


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
        # the data-section CRC (off by default in the library) lets a reader
        # check every byte before the summary, metadata records included
        self._writer = Writer(stream, compression=CompressionType.ZSTD, enable_data_crcs=True)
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
            channel_id=channel,
            log_time=ns,
            publish_time=ns,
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
    for t, (x, y, th), (v, w) in zip(odom.t, odom.pose, odom.twist, strict=True):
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


def scan_fields(scans: Scans) -> dict:
    """A LaserScan's fields but its header and ranges, the same for every
    scan of `scans`: angle_max from the beam count, scan_time the median
    spacing, no intensities."""
    return {
        "angle_min": scans.angle_min,
        "angle_max": scans.angle_min + scans.angle_increment * (scans.n_beams - 1),
        "angle_increment": scans.angle_increment,
        "time_increment": 0.0,
        "scan_time": float(np.median(np.diff(scans.t))) if len(scans) > 1 else 0.0,
        "range_min": scans.range_min,
        "range_max": scans.range_max,
        "intensities": np.zeros(0, dtype=np.float32),
    }


def _write_scans(out: _McapOut, r: str, scans: Scans) -> None:
    fields = scan_fields(scans)
    for t, ranges in zip(scans.t, scans.ranges, strict=True):
        msg = out._t[LASER_SCAN](header=out.header(t, f"{r}/laser"), ranges=ranges, **fields)
        out.write(f"/{r}/scan", LASER_SCAN, msg, t)


def _write_ground_truth(out: _McapOut, r: str, gt: Poses) -> None:
    T = out._t
    for t, (x, y, th) in zip(gt.t, gt.pose, strict=True):
        msg = T[POSE_STAMPED](header=out.header(t, "world"), pose=out.pose(x, y, th))
        out.write(f"/{r}/ground_truth", POSE_STAMPED, msg, t)


def _write_landmarks(out: _McapOut, r: str, obs: LandmarkObservations) -> None:
    T = out._t["mrslam_msgs/msg/LandmarkObservation"]
    for t, lid, rng, brg in zip(obs.t, obs.landmark_id, obs.range, obs.bearing, strict=True):
        msg = T(header=out.header(t, f"{r}/base_link"), landmark_id=int(lid), range=float(rng), bearing=float(brg))
        out.write(f"/{r}/landmarks", "mrslam_msgs/msg/LandmarkObservation", msg, t)


def _write_detections(out: _McapOut, r: str, det: RobotDetections) -> None:
    T = out._t["mrslam_msgs/msg/RobotDetection"]
    for t, k, rng, brg, hdg in zip(det.t, det.robot, det.range, det.bearing, det.heading, strict=True):
        msg = T(
            header=out.header(t, f"{r}/base_link"),
            observed_robot=robot_name(k),
            observed_index=int(k),
            range=float(rng),
            bearing=float(brg),
            relative_heading=float(hdg),
        )
        out.write(f"/{r}/robot_detections", "mrslam_msgs/msg/RobotDetection", msg, t)


def _write_world(out: _McapOut, ds: Dataset, t0: float) -> None:
    T = out._t
    if ds.landmark_map is not None:
        lm = ds.landmark_map
        msg = T["mrslam_msgs/msg/LandmarkArray"](
            header=out.header(t0, "world"),
            landmark_id=lm.landmark_id.astype(np.int32),
            x=lm.xy[:, 0].copy(),
            y=lm.xy[:, 1].copy(),
            sd_x=lm.sd[:, 0].copy(),
            sd_y=lm.sd[:, 1].copy(),
        )
        out.write("/world/landmarks", "mrslam_msgs/msg/LandmarkArray", msg, t0)
    if ds.grid_map is not None:
        out.write("/world/map", OCCUPANCY_GRID, _occupancy_grid(out, ds.grid_map, t0, "world"), t0)


def _occupancy_grid(out: _McapOut, g: GridMap, t: float, frame: str):
    """`g` as a nav_msgs/msg/OccupancyGrid in `frame`, stamped `t`."""
    T = out._t
    rows, cols = g.occupancy.shape
    # ROS occupancy values: 100 occupied, 0 free, -1 unknown.
    data = np.where(g.occupancy > 0, 100, np.where(g.occupancy == 0, 0, -1)).astype(np.int8)
    sec, nsec = split_stamp(t)
    return T[OCCUPANCY_GRID](
        header=out.header(t, frame),
        info=T["nav_msgs/msg/MapMetaData"](
            map_load_time=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec),
            resolution=float(g.resolution),
            width=cols,
            height=rows,
            origin=out.pose(float(g.origin[0]), float(g.origin[1]), 0.0),
        ),
        data=data.ravel(),
    )


# ---------------------------------------------------------------------------
# viewer topics: transforms, paths, markers


def thinned(t: np.ndarray, period: float = TF_PERIOD_S) -> np.ndarray:
    """Indices of the first time in each `period`-long interval from t[0]
    (times in file order, non-decreasing)."""
    t = np.asarray(t, dtype=np.float64)
    if len(t) == 0:
        return np.zeros(0, dtype=np.int64)
    # the small offset keeps a time one period after another, but rounded
    # just below it, in the next interval
    _, first = np.unique(np.floor((t - t[0]) / period + 1e-6), return_index=True)
    return np.sort(first)


def _transform(out: _McapOut, t: float, parent: str, child: str, pose) -> object:
    """geometry_msgs/msg/TransformStamped: `child` at planar `pose` in `parent`."""
    T = out._t
    x, y, th = (float(v) for v in pose)
    qx, qy, qz, qw = yaw_to_quat(th)
    return T["geometry_msgs/msg/TransformStamped"](
        header=out.header(t, parent),
        child_frame_id=child,
        transform=T["geometry_msgs/msg/Transform"](
            translation=T["geometry_msgs/msg/Vector3"](x=x, y=y, z=0.0),
            rotation=T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
        ),
    )


def _write_static(out: _McapOut, transforms: list[tuple[str, str, tuple]], t: float) -> None:
    """One /tf_static message holding every (parent, child, pose), at `t`."""
    if transforms:
        msg = out._t[TF_MESSAGE](transforms=[_transform(out, t, *tr) for tr in transforms])
        out.write("/tf_static", TF_MESSAGE, msg, t)


def _write_tf(out: _McapOut, parent: str, child: str, poses: Poses) -> None:
    """`child` in `parent` over time on /tf, thinned to TF_PERIOD_S."""
    TF = out._t[TF_MESSAGE]
    for k in thinned(poses.t):
        t = float(poses.t[k])
        out.write("/tf", TF_MESSAGE, TF(transforms=[_transform(out, t, parent, child, poses.pose[k])]), t)


def _write_path(out: _McapOut, topic: str, frame: str, poses: Poses) -> None:
    """`poses` (thinned to TF_PERIOD_S) as one nav_msgs/msg/Path in `frame`,
    at the first pose's time: the whole path shows from the start."""
    if len(poses) == 0:
        return
    T = out._t
    keep = thinned(poses.t)
    stamped = [
        T[POSE_STAMPED](header=out.header(float(poses.t[k]), frame), pose=out.pose(*map(float, poses.pose[k])))
        for k in keep
    ]
    t0 = float(poses.t[0])
    out.write(topic, PATH, T[PATH](header=out.header(t0, frame), poses=stamped), t0)


def _landmark_markers(out: _McapOut, lm: LandmarkMap, t: float, frame: str):
    """One cylinder per landmark (marker id = landmark id) in `frame`."""
    T = out._t
    M = T["visualization_msgs/msg/Marker"]
    empty_image = T["sensor_msgs/msg/CompressedImage"](
        header=out.header(t, frame), format="", data=np.zeros(0, dtype=np.uint8)
    )
    markers = [
        M(
            header=out.header(t, frame),
            ns="landmarks",
            id=int(lid),
            type=M.CYLINDER,
            action=M.ADD,
            pose=out.pose(float(x), float(y), 0.0),
            scale=T["geometry_msgs/msg/Vector3"](x=0.15, y=0.15, z=0.4),
            color=T["std_msgs/msg/ColorRGBA"](r=1.0, g=0.6, b=0.0, a=1.0),
            lifetime=T["builtin_interfaces/msg/Duration"](sec=0, nanosec=0),
            frame_locked=False,
            points=[],
            colors=[],
            texture_resource="",
            texture=empty_image,
            uv_coordinates=[],
            text=str(int(lid)),
            mesh_resource="",
            mesh_file=T["visualization_msgs/msg/MeshFile"](filename="", data=np.zeros(0, dtype=np.uint8)),
            mesh_use_embedded_materials=False,
        )
        for lid, (x, y) in zip(lm.landmark_id, lm.xy, strict=True)
    ]
    return T[MARKER_ARRAY](markers=markers)


def _write_dataset_frames(out: _McapOut, ds: Dataset, t0: float) -> None:
    """The viewer topics of a dataset: each laser's mounting (none is
    recorded: the scans are taken at the robot's pose, so identity), the
    odometry on /tf and each ground truth as a path."""
    _write_static(
        out,
        [(f"{r}/base_link", f"{r}/laser", (0.0, 0.0, 0.0)) for r in ds.robot_names() if ds.robots[r].scans is not None],
        t0,
    )
    for r in ds.robot_names():
        rs = ds.robots[r]
        _write_tf(out, f"{r}/odom", f"{r}/base_link", Poses(t=rs.odom.t, pose=rs.odom.pose))
        if rs.ground_truth is not None:
            _write_path(out, GROUND_TRUTH_PATH.format(robot=r), "world", rs.ground_truth)


def write_dataset(path: str | Path, ds: Dataset) -> Path:
    """Write `ds` as the canonical MCAP file at `path`, atomically."""
    path = Path(path)
    if not NAME_RE.match(ds.name):
        raise ValueError(f"dataset name {ds.name!r}: want lower-case letters, digits and _")
    store = typestore()
    with atomic_file(path) as tmp, open(tmp, "wb") as f:
        out = _McapOut(f, store)
        t0 = first_time(ds)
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
        _write_dataset_frames(out, ds, t0)
        out.metadata(
            METADATA_NAME,
            {k: str(v) for k, v in sorted(ds.metadata.items())}
            | {"name": ds.name, "robots": ",".join(ds.robot_names())},
        )
        out.finish()
    return path


def first_time(ds: Dataset) -> float:
    """The earliest odometry, scan or ground-truth time of `ds` (0 if none)."""
    firsts = [
        s.t[0] for rs in ds.robots.values() for s in (rs.odom, rs.scans, rs.ground_truth) if s is not None and len(s)
    ]
    return float(min(firsts)) if firsts else 0.0


# ---------------------------------------------------------------------------
# reading: integrity and structure
#
# Every read parses the container here rather than through the mcap
# library's readers: its SeekingReader checks chunk CRCs only when asked and
# never the data-section or summary CRC, its StreamReader never the summary
# CRC, and neither keeps a record's fields inside the record's own length,
# so a damaged file can decode as plausible numbers. Here every record is
# framed by its length within its section, every CRC the file records is
# compared, and the summary is checked against what the data section holds.
# The library's record classes still decode the records' fields.

MAGIC = b"\x89MCAP0\r\n"
_HEAD = 9  # opcode (1 byte) and record length (8)
_FOOTER_SIZE = _HEAD + 20  # summary_start, summary_offset_start, summary_crc
_MESSAGE_HEAD = 22  # channel_id, sequence, log_time, publish_time
# what the record classes raise on bytes that do not hold the record they read
_RECORD_ERRORS = (McapError, struct.error, UnicodeDecodeError)
# what decoding a CDR payload raises when it does not hold the message type
_DECODE_ERRORS = (SerdeError, struct.error, ValueError)
ROBOT_NAME = re.compile(r"^robot\d+$")


@dataclass
class _Contents:
    """A validated MCAP file: schemas and channels, statistics, metadata
    records by name, and (when read) each channel's messages in file order
    as (log times, payloads)."""

    schemas: dict[int, Schema]
    channels: dict[int, Channel]
    statistics: Statistics
    metadata: dict[str, dict[str, str]]
    messages: dict[int, tuple[list[int], list[bytes]]] | None

    def topic_counts(self) -> dict[str, int]:
        counts: dict[str, int] = {}
        for cid, n in self.statistics.channel_message_counts.items():
            topic = self.channels[cid].topic
            counts[topic] = counts.get(topic, 0) + n
        return counts


def _why(exc: Exception) -> str:
    text = str(exc)
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


class _Scanner:
    """One pass over the bytes of an MCAP file; every problem raises
    FormatError naming the file and the place."""

    def __init__(self, path: Path, data: bytes):
        self.path = path
        self.buf = memoryview(data)
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.metadata: dict[str, dict[str, str]] = {}
        self.messages: dict[int, tuple[list[int], list[bytes]]] = {}
        self.counts = {"chunks": 0, "metadata": 0, "attachments": 0}
        self.data_crc = 0

    def fail(self, reason: str):
        raise FormatError(self.path, reason)

    # -- framing and record decoding

    def records(self, buf: memoryview, start: int, end: int, where: str):
        """(offset, opcode, body) of each record in buf[start:end]."""
        pos = start
        while pos < end:
            if end - pos < _HEAD:
                self.fail(f"{where}: {end - pos} stray bytes at byte {pos}, too few for a record")
            opcode = buf[pos]
            (length,) = struct.unpack_from("<Q", buf, pos + 1)
            if length > end - pos - _HEAD:
                self.fail(
                    f"{where}: record at byte {pos} (opcode 0x{opcode:02x}) claims {length} bytes, "
                    f"past the end of the section at byte {end}"
                )
            yield pos, opcode, buf[pos + _HEAD : pos + _HEAD + length]
            pos += _HEAD + length

    def decode(self, cls, body: memoryview, where: str):
        try:
            return cls.read(ReadDataStream(io.BytesIO(body)))
        except _RECORD_ERRORS as exc:
            self.fail(f"{where}: malformed {cls.__name__} record ({_why(exc)})")

    # -- the file

    def run(self, with_messages: bool) -> _Contents:
        """Check the file from its ends inwards: magic, footer, summary
        (CRC, records), data section (framing, DataEnd CRC, records), then
        the statistics against what was read."""
        buf = self.buf
        n = len(buf)
        if n == 0:
            self.fail("empty file (0 bytes), not an MCAP file")
        if bytes(buf[:8]) != MAGIC:
            self.fail("not an MCAP file (no MCAP magic at the start)")
        if n < 2 * len(MAGIC) + _FOOTER_SIZE or bytes(buf[-8:]) != MAGIC:
            self.fail(f"truncated MCAP file: no MCAP magic at the end ({n} bytes)")
        footer_at = n - len(MAGIC) - _FOOTER_SIZE
        if buf[footer_at] != Opcode.FOOTER or struct.unpack_from("<Q", buf, footer_at + 1)[0] != 20:
            self.fail(f"no Footer record before the final magic (byte {footer_at})")
        footer = self.decode(Footer, buf[footer_at + _HEAD : footer_at + _FOOTER_SIZE], "footer")
        start = footer.summary_start
        if start == 0:
            self.fail("no summary section (was the file finished?)")
        if not len(MAGIC) < start <= footer_at:
            self.fail(f"the footer puts the summary section at byte {start}, outside the file ({n} bytes)")
        if footer.summary_crc:
            crc = zlib.crc32(buf[start : footer_at + _FOOTER_SIZE - 4])
            if crc != footer.summary_crc:
                self.fail(f"summary section CRC mismatch (recorded {footer.summary_crc:08x}, computed {crc:08x})")
        summary = self.summary(start, footer_at)
        data_records = list(self.records(buf, len(MAGIC), start, "data section"))
        self.data_end(data_records)
        chunks = self.data_section(data_records, with_messages)
        if not self.data_crc:
            # without a data-section CRC only the chunks' own CRCs cover their bytes
            for at, body in chunks:
                self.chunk(at, body, False)
        self.cross_check(summary, with_messages)
        channels = self.channels if with_messages else summary["channels"]
        return _Contents(
            schemas=self.schemas if with_messages else summary["schemas"],
            channels=channels,
            statistics=summary["statistics"],
            metadata=self.metadata,
            messages=self.messages if with_messages else None,
        )

    def summary(self, start: int, end: int) -> dict:
        """The summary section's schemas, channels and statistics."""
        schemas: dict = {}
        channels: dict = {}
        out: dict = {"schemas": schemas, "channels": channels, "statistics": None}
        for at, opcode, body in self.records(self.buf, start, end, "summary section"):
            where = f"summary section, byte {at}"
            if opcode == Opcode.SCHEMA:
                rec = self.decode(Schema, body, where)
                schemas[rec.id] = rec
            elif opcode == Opcode.CHANNEL:
                rec = self.decode(Channel, body, where)
                channels[rec.id] = rec
            elif opcode == Opcode.STATISTICS:
                if out["statistics"] is not None:
                    self.fail(f"{where}: a second Statistics record")
                out["statistics"] = self.decode(Statistics, body, where)
            elif opcode in (
                Opcode.HEADER,
                Opcode.FOOTER,
                Opcode.MESSAGE,
                Opcode.CHUNK,
                Opcode.DATA_END,
                Opcode.METADATA,
                Opcode.ATTACHMENT,
            ):
                self.fail(f"{where}: a {Opcode(opcode).name} record, which belongs in the data section")
        if out["statistics"] is None:
            self.fail("the summary section has no Statistics record")
        for cid, ch in channels.items():
            if ch.schema_id and ch.schema_id not in schemas:
                self.fail(
                    f"summary section: channel {cid} ({ch.topic}) refers to schema {ch.schema_id}, "
                    "which the summary does not define"
                )
        return out

    def data_end(self, records: list) -> None:
        """The DataEnd record closes the data section; its CRC covers
        everything before it."""
        if not records or records[-1][1] != Opcode.DATA_END:
            self.fail("no DataEnd record just before the summary section")
        at, _, body = records[-1]
        if len(body) < 4:
            self.fail(f"the DataEnd record at byte {at} is {len(body)} bytes long, too short")
        (self.data_crc,) = struct.unpack_from("<I", body)
        if self.data_crc:
            crc = zlib.crc32(self.buf[:at])
            if crc != self.data_crc:
                self.fail(f"data section CRC mismatch (recorded {self.data_crc:08x}, computed {crc:08x})")

    def data_section(self, records: list, with_messages: bool) -> list[tuple[int, memoryview]]:
        """Read the data section's records in file order (chunks too when
        `with_messages`); return the chunks left unread."""
        first_at, first_opcode, first_body = records[0]
        if first_opcode != Opcode.HEADER:
            self.fail(f"the first record (byte {first_at}) is not a Header")
        header = self.decode(Header, first_body, "header")
        if header.profile != "ros2":
            self.fail(f"MCAP profile is {header.profile!r}, expected 'ros2'")
        chunks = []
        for at, opcode, body in records[1:-1]:
            where = f"data section, byte {at}"
            if opcode == Opcode.CHUNK:
                self.counts["chunks"] += 1
                if with_messages:
                    self.chunk(at, body, True)
                else:
                    chunks.append((at, body))
            elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL, Opcode.MESSAGE):
                if with_messages:  # else the chunks, which may define their channels, stay unread
                    self.content(opcode, body, where)
            elif opcode == Opcode.METADATA:
                self.counts["metadata"] += 1
                rec = self.decode(Metadata, body, where)
                self.metadata[rec.name] = dict(rec.metadata)
            elif opcode == Opcode.ATTACHMENT:
                self.counts["attachments"] += 1
            elif opcode in (Opcode.HEADER, Opcode.FOOTER, Opcode.DATA_END, Opcode.STATISTICS):
                self.fail(f"{where}: an out-of-place {Opcode(opcode).name} record")
        return chunks

    def chunk(self, at: int, body: memoryview, with_messages: bool) -> None:
        """Decompress the chunk record at byte `at` and check its CRC; read
        its records when `with_messages`."""
        where = f"chunk at byte {at}"
        chunk = self.decode(Chunk, body, where)
        # Chunk.read takes what the record holds when its length field claims more
        (claimed,) = struct.unpack_from("<Q", body, 32 + len(chunk.compression.encode()))
        if claimed != len(chunk.data):
            self.fail(f"{where}: claims {claimed} compressed bytes, holds {len(chunk.data)}")
        if chunk.uncompressed_size > MAX_CHUNK_BYTES:
            # zstd would make room for what the record claims before reading a byte
            self.fail(f"{where}: claims {chunk.uncompressed_size} bytes uncompressed, over the {MAX_CHUNK_BYTES} read")
        try:
            if chunk.compression == "zstd":
                # zstd sizes its output by the frame's own header where it has one
                framed = zstandard.frame_content_size(chunk.data)
                if framed > chunk.uncompressed_size:
                    self.fail(f"{where}: its zstd frame declares {framed} bytes, the record {chunk.uncompressed_size}")
                data = zstandard.decompress(chunk.data, chunk.uncompressed_size)
            elif chunk.compression == "":
                data = chunk.data
            else:
                self.fail(f"{where}: compression {chunk.compression!r}, which canonical files do not use")
        except zstandard.ZstdError as exc:
            self.fail(f"{where}: cannot decompress ({exc})")
        if len(data) != chunk.uncompressed_size:
            self.fail(f"{where}: {len(data)} bytes uncompressed, the record says {chunk.uncompressed_size}")
        if chunk.uncompressed_crc:
            crc = zlib.crc32(data)
            if crc != chunk.uncompressed_crc:
                self.fail(f"{where}: CRC mismatch (recorded {chunk.uncompressed_crc:08x}, computed {crc:08x})")
        if not with_messages:
            return
        inner = memoryview(data)
        times = []
        for pos, opcode, body in self.records(inner, 0, len(inner), where):
            if opcode in (Opcode.SCHEMA, Opcode.CHANNEL, Opcode.MESSAGE):
                t = self.content(opcode, body, f"{where}, offset {pos}")
                if t is not None:
                    times.append(t)
            elif opcode in Opcode.__members__.values():
                self.fail(f"{where}, offset {pos}: a {Opcode(opcode).name} record inside a chunk")
            # records of opcodes this version of the format does not define are skipped, as the spec says
        if times and (min(times), max(times)) != (chunk.message_start_time, chunk.message_end_time):
            self.fail(
                f"{where}: its messages span log times {min(times)}..{max(times)} ns, the record says "
                f"{chunk.message_start_time}..{chunk.message_end_time}"
            )

    def content(self, opcode: int, body: memoryview, where: str) -> int | None:
        """A schema, channel or message record, in file order; a message's log time."""
        if opcode == Opcode.MESSAGE:
            if len(body) < _MESSAGE_HEAD:
                self.fail(f"{where}: a Message record of {len(body)} bytes")
            cid, _, log_time, _ = struct.unpack_from("<HIQQ", body)
            if cid not in self.channels:
                self.fail(f"{where}: a message on channel {cid}, which no Channel record before it defines")
            times, payloads = self.messages.setdefault(cid, ([], []))
            times.append(log_time)
            payloads.append(bytes(body[_MESSAGE_HEAD:]))
            return log_time
        elif opcode == Opcode.SCHEMA:
            rec = self.decode(Schema, body, where)
            if rec.id == 0:
                self.fail(f"{where}: a Schema record with the reserved id 0")
            self.schemas[rec.id] = rec
        else:
            rec = self.decode(Channel, body, where)
            if rec.schema_id and rec.schema_id not in self.schemas:
                self.fail(
                    f"{where}: channel {rec.id} ({rec.topic}) refers to schema {rec.schema_id}, "
                    "which no Schema record before it defines"
                )
            self.channels[rec.id] = rec
        return None

    def cross_check(self, summary: dict, with_messages: bool) -> None:
        """The summary's statistics agree with the data section."""
        stats = summary["statistics"]
        seen = {"chunks": stats.chunk_count, "metadata": stats.metadata_count, "attachments": stats.attachment_count}
        for what, n in seen.items():
            if self.counts[what] != n:
                self.fail(f"the statistics count {n} {what} records, the data section holds {self.counts[what]}")
        counts = {cid: n for cid, n in stats.channel_message_counts.items() if n}
        unknown = sorted(set(counts) - set(summary["channels"]))
        if unknown:
            self.fail(f"the statistics count messages on channel {unknown[0]}, which the summary does not define")
        if sum(counts.values()) != stats.message_count:
            self.fail(
                f"the statistics count {stats.message_count} messages in all but "
                f"{sum(counts.values())} over the channels"
            )
        if not with_messages:
            return
        if (len(self.schemas), len(self.channels)) != (stats.schema_count, stats.channel_count):
            self.fail(
                f"the statistics count {stats.schema_count} schemas and {stats.channel_count} channels, "
                f"the data section defines {len(self.schemas)} and {len(self.channels)}"
            )
        for cid, ch in summary["channels"].items():
            if cid not in self.channels or self.channels[cid] != ch:
                self.fail(f"channel {cid} ({ch.topic}) differs between the summary and the data section")
        read = {cid: len(times) for cid, (times, _) in self.messages.items()}
        if read != counts:
            cid = next(c for c in sorted(set(read) | set(counts)) if read.get(c) != counts.get(c))
            topic = self.channels[cid].topic if cid in self.channels else f"channel {cid}"
            self.fail(f"{topic}: {read.get(cid, 0)} messages read, the statistics count {counts.get(cid, 0)}")
        if read:
            first = min(min(times) for times, _ in self.messages.values())
            last = max(max(times) for times, _ in self.messages.values())
            if (first, last) != (stats.message_start_time, stats.message_end_time):
                self.fail(
                    f"messages span log times {first}..{last} ns, the statistics say "
                    f"{stats.message_start_time}..{stats.message_end_time}"
                )


def _read_bytes(path: Path) -> bytes:
    if not path.is_file():
        raise MissingFileError(path, "no such MCAP file")
    try:
        return path.read_bytes()
    except OSError as exc:
        raise DataError(path, f"cannot read the file ({exc.strerror})") from None


def _scan(path: str | Path, with_messages: bool) -> _Contents:
    """Validate the file at `path` (CRCs, framing, summary against data) and
    return what it holds; its messages too when `with_messages`, else only
    the summary, metadata and record counts (no decompression when a
    data-section CRC covers the chunks)."""
    path = Path(path)
    return _Scanner(path, _read_bytes(path)).run(with_messages)


@dataclass(frozen=True)
class McapSummary:
    """The summary of a validated MCAP file: messages per topic, message
    count and log time range in nanoseconds, metadata records by name."""

    topic_counts: dict[str, int]
    message_count: int
    start_ns: int
    end_ns: int
    metadata: dict[str, dict[str, str]]


def read_summary(path: str | Path) -> McapSummary:
    """The summary of the MCAP file at `path`, after checking the file's
    CRCs and structure (nothing is decoded)."""
    contents = _scan(path, with_messages=False)
    stats = contents.statistics
    counts = dict(sorted(contents.topic_counts().items()))
    if METADATA_NAME in contents.metadata:
        _check_dataset(Path(path), contents.metadata[METADATA_NAME], counts)
    return McapSummary(
        topic_counts=counts,
        message_count=stats.message_count,
        start_ns=stats.message_start_time,
        end_ns=stats.message_end_time,
        metadata=contents.metadata,
    )


def read_metadata(path: str | Path) -> dict[str, str]:
    """The `dataset` metadata record ({} if the file has none), after
    checking the file's CRCs and structure."""
    return dict(read_summary(path).metadata.get(METADATA_NAME, {}))


def topic_counts(path: str | Path) -> dict[str, int]:
    """Messages per topic, from the summary section (no decoding), after
    checking the file's CRCs and structure."""
    return read_summary(path).topic_counts


def _check_dataset(path: Path, meta: dict[str, str], counts: dict[str, int]) -> list[str]:
    """The robots the `dataset` metadata lists, each with odometry."""
    robots = [r for r in meta.get("robots", "").split(",") if r]
    if not robots:
        raise FormatError(path, "the 'dataset' metadata lists no robots")
    for r in robots:
        if not ROBOT_NAME.match(r):
            raise FormatError(path, f"the 'dataset' metadata lists {r!r}, not a robot name (robot<K>)")
        if counts.get(f"/{r}/odom", 0) == 0:
            raise FormatError(path, f"{r} has no odometry messages (/{r}/odom)")
    return robots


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
TYPES = {
    "odom": ODOMETRY,
    "scan": LASER_SCAN,
    "ground_truth": POSE_STAMPED,
    "estimate": POSE_STAMPED,
    "landmarks": "mrslam_msgs/msg/LandmarkObservation",
    "robot_detections": "mrslam_msgs/msg/RobotDetection",
    "/world/landmarks": "mrslam_msgs/msg/LandmarkArray",
    "/world/map": OCCUPANCY_GRID,
}


@dataclass
class _Topic:
    """One topic's messages in file order."""

    name: str
    msgtype: str | None
    encoding: str
    log_times: np.ndarray
    payloads: list[bytes]


def _topics(path: Path, contents: _Contents) -> dict[str, _Topic]:
    out: dict[str, _Topic] = {}
    assert contents.messages is not None  # scanned with its messages
    for cid, (times, payloads) in contents.messages.items():
        ch = contents.channels[cid]
        if ch.topic in out:
            raise FormatError(path, f"two channels carry topic {ch.topic}")
        msgtype = contents.schemas[ch.schema_id].name if ch.schema_id else None
        out[ch.topic] = _Topic(ch.topic, msgtype, ch.message_encoding, np.array(times, dtype=np.uint64), payloads)
    return out


def _expect(path: Path, topic: _Topic, msgtype: str) -> None:
    if topic.msgtype != msgtype:
        carries = "no schema" if topic.msgtype is None else topic.msgtype
        raise FormatError(path, f"{topic.name} carries {carries}, expected {msgtype}")
    if topic.encoding != "cdr":
        raise FormatError(path, f"{topic.name}: message encoding {topic.encoding!r}, expected 'cdr'")


def _columns(store, topic: _Topic, kind: str, path: Path) -> dict[str, np.ndarray]:
    _expect(path, topic, TYPES[kind])
    try:
        cols = decode_columns(store, TYPES[kind], topic.payloads)
        if cols is None:
            msgs = [store.deserialize_cdr(r, topic.msgtype) for r in topic.payloads]
            cols = columns_from_messages(msgs, FIELDS[kind])
    except _DECODE_ERRORS as exc:
        raise FormatError(path, f"{topic.name}: cannot decode {topic.msgtype} ({_why(exc)})") from None
    sec = cols["header.stamp.sec"].astype(np.int64)
    nsec = cols["header.stamp.nanosec"].astype(np.int64)
    # the writer puts the same time in the header and in the log time: a
    # payload that decodes but disagrees was not written as this type
    ns = sec * 1_000_000_000 + nsec
    bad = np.flatnonzero((nsec >= 1_000_000_000) | (sec < 0) | (ns != topic.log_times.astype(np.int64)))
    if len(bad):
        k = int(bad[0])
        raise FormatError(
            path,
            f"{topic.name}: message {k} has header stamp {int(sec[k])} s {int(nsec[k])} ns, "
            f"not its log time {int(topic.log_times[k])} ns",
        )
    _check_time_order(path, topic.name, kind, ns)
    t = sec.astype(np.float64) + nsec.astype(np.float64) * 1e-9
    return cols | {"t": t}


# the fields of a dataset's streams that must be finite; the twist and a
# detection's relative heading are NaN where the source does not measure
# them, and a scan's +inf is a beam without return (ROS convention)
FINITE = {
    "odom": [f"pose.pose.{p}" for p in POSE],
    "ground_truth": [f"pose.{p}" for p in POSE],
    "scan": ["angle_min", "angle_increment", "range_min", "range_max"],
    "landmarks": ["range", "bearing"],
    "robot_detections": ["range", "bearing"],
}


def _check_finite(path: Path, name: str, kind: str, cols: dict) -> None:
    for key in FINITE.get(kind, ()):
        bad = np.flatnonzero(~np.isfinite(np.asarray(cols[key], dtype=np.float64)))
        if len(bad):
            raise FormatError(path, f"{name}: message {int(bad[0])} has {key} {cols[key][bad[0]]}, not a finite number")
    if kind == "scan":
        ranges = np.asarray(cols["ranges"], dtype=np.float32)
        beams = np.argwhere(np.isnan(ranges) | (ranges == -np.inf))
        if len(beams):
            k, beam = map(int, beams[0])
            raise FormatError(
                path, f"{name}: message {k} has range {ranges[k, beam]} at beam {beam} (want metres or +inf)"
            )


# streams of one reading per instant; the observation streams hold several
# readings of one instant (every landmark seen in one scan) in a row
STRICTLY_INCREASING = ("odom", "scan", "ground_truth", "estimate")


def _check_time_order(path: Path, name: str, kind: str, ns: np.ndarray) -> None:
    """Stamps in order, as every converter writes them: a reversed or
    duplicated stamp makes interpolation and alignment silently wrong."""
    step = np.diff(ns)
    bad = np.flatnonzero(step <= 0 if kind in STRICTLY_INCREASING else step < 0)
    if len(bad):
        k = int(bad[0])
        what = "the same as" if step[k] == 0 else "before"
        raise FormatError(
            path, f"{name}: message {k + 1} has stamp {int(ns[k + 1])} ns, {what} message {k}'s ({int(ns[k])} ns)"
        )


def _yaw(cols: dict, prefix: str) -> np.ndarray:
    return quat_to_yaw(*(cols[f"{prefix}orientation.{a}"].astype(np.float64) for a in "xyzw"))


def _poses(cols: dict, prefix: str) -> Poses:
    return Poses(
        t=cols["t"],
        pose=np.column_stack([cols[f"{prefix}position.x"], cols[f"{prefix}position.y"], _yaw(cols, prefix)]),
    )


def read_dataset(path: str | Path) -> Dataset:
    """Read a canonical MCAP file back into typed per-robot streams, after
    checking its CRCs, its structure and that its payloads decode as the
    types their topics carry; any problem raises FormatError."""
    path = Path(path)
    contents = _scan(path, with_messages=True)
    if METADATA_NAME not in contents.metadata:
        raise FormatError(path, f"no {METADATA_NAME!r} metadata record (not a canonical dataset file?)")
    meta = contents.metadata[METADATA_NAME]
    robots = _check_dataset(path, meta, contents.topic_counts())
    store = typestore()
    topics = _topics(path, contents)
    per_robot: dict[str, dict[str, dict]] = defaultdict(dict)
    for name, topic in topics.items():
        parts = name.strip("/").split("/", 1)
        if len(parts) != 2 or parts[1] not in FIELDS or parts[1] == "estimate" or not ROBOT_NAME.match(parts[0]):
            continue  # a topic this project does not define: left for other tools
        if parts[0] not in robots:
            raise FormatError(path, f"{name}: {parts[0]} is not among the robots the 'dataset' metadata lists")
        per_robot[parts[0]][parts[1]] = cols = _columns(store, topic, parts[1], path)
        _check_finite(path, name, parts[1], cols)
    robot_streams = {r: _robot_streams(r, per_robot[r], path) for r in sorted(per_robot, key=robot_number)}
    world = {
        name: _world_message(store, topics[name], path) for name in ("/world/landmarks", "/world/map") if name in topics
    }
    try:
        landmark_map = _landmark_map(world.get("/world/landmarks"))
        grid_map = _grid_map(world.get("/world/map"))
    except ValueError as exc:
        raise FormatError(path, f"/world: inconsistent message ({exc})") from None
    ds_meta = {k: v for k, v in meta.items() if k not in ("name", "robots")}
    if not REALISATION_RE.match(meta.get("realisation", "1")):
        raise FormatError(path, f"the 'dataset' metadata names realisation {meta['realisation']!r}: want 1, 2, ...")
    name = meta.get("name", path.stem)
    if not NAME_RE.match(name):
        # the name becomes part of output paths (the report's figures): checked on read as on write
        raise FormatError(path, f"the 'dataset' metadata names the dataset {name!r}: want a-z, 0-9 and _")
    return Dataset(
        name=name,
        robots=robot_streams,
        landmark_map=landmark_map,
        grid_map=grid_map,
        metadata=ds_meta,
    )


def _world_message(store, topic: _Topic, path: Path):
    _expect(path, topic, TYPES[topic.name])
    try:
        msg = store.deserialize_cdr(topic.payloads[0], topic.msgtype)
    except _DECODE_ERRORS as exc:
        raise FormatError(path, f"{topic.name}: cannot decode {topic.msgtype} ({_why(exc)})") from None
    stamp = msg.header.stamp
    if stamp.sec * 1_000_000_000 + stamp.nanosec != int(topic.log_times[0]):
        raise FormatError(path, f"{topic.name}: header stamp differs from its log time")
    return msg


def _robot_streams(robot: str, kinds: dict[str, dict], path: Path) -> RobotStreams:
    try:
        return _robot_streams_of(robot, kinds)
    except ValueError as exc:  # the stream classes check shapes and lengths
        raise FormatError(path, f"{robot}: inconsistent streams ({exc})") from None


def _robot_streams_of(robot: str, kinds: dict[str, dict]) -> RobotStreams:
    if "odom" in kinds:
        c = kinds["odom"]
        odom = Odometry(
            t=c["t"],
            pose=_poses(c, "pose.pose.").pose,
            twist=np.column_stack([c["twist.twist.linear.x"], c["twist.twist.angular.z"]]),
        )
    else:
        odom = Odometry(t=np.zeros(0), pose=np.zeros((0, 3)), twist=np.zeros((0, 2)))
    scans = gt = lms = det = None
    if "scan" in kinds:
        c = kinds["scan"]
        scans = Scans(
            t=c["t"],
            ranges=np.asarray(c["ranges"], dtype=np.float32),
            angle_min=float(c["angle_min"][0]),
            angle_increment=float(c["angle_increment"][0]),
            range_min=float(c["range_min"][0]),
            range_max=float(c["range_max"][0]),
        )
    if "ground_truth" in kinds:
        gt = _poses(kinds["ground_truth"], "pose.")
    if "landmarks" in kinds:
        c = kinds["landmarks"]
        lms = LandmarkObservations(t=c["t"], landmark_id=c["landmark_id"], range=c["range"], bearing=c["bearing"])
    if "robot_detections" in kinds:
        c = kinds["robot_detections"]
        det = RobotDetections(
            t=c["t"], robot=c["observed_index"], range=c["range"], bearing=c["bearing"], heading=c["relative_heading"]
        )
    return RobotStreams(name=robot, odom=odom, scans=scans, ground_truth=gt, landmarks=lms, detections=det)


def _landmark_map(msg) -> LandmarkMap | None:
    if msg is None:
        return None
    return LandmarkMap(
        landmark_id=np.asarray(msg.landmark_id, dtype=np.int64),
        xy=np.column_stack([msg.x, msg.y]),
        sd=np.column_stack([msg.sd_x, msg.sd_y]),
    )


def _grid_map(msg) -> GridMap | None:
    if msg is None:
        return None
    info = msg.info
    data = np.asarray(msg.data, dtype=np.int8).reshape(info.height, info.width)
    occ = np.where(data >= 50, 1, np.where(data < 0, -1, 0)).astype(np.int8)
    return GridMap(occupancy=occ, origin=(info.origin.position.x, info.origin.position.y), resolution=info.resolution)


def metadata_json(value) -> str:
    """Metadata values are strings; structured ones are stored as sorted JSON."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"))


# ---------------------------------------------------------------------------
# method estimates

ESTIMATE_TOPIC = "/{robot}/estimate"
ESTIMATE_PATH = "/{robot}/estimate_path"
ESTIMATE_MAP = "/estimate/map"
ESTIMATE_LANDMARKS = "/estimate/landmarks"
ESTIMATE_METADATA = "estimate"
# the estimate file's viewer topics, which `read_trajectories` checks by type only
ESTIMATE_VIEW_TYPES = {"/tf": TF_MESSAGE, ESTIMATE_MAP: OCCUPANCY_GRID, ESTIMATE_LANDMARKS: MARKER_ARRAY}


@dataclass(frozen=True)
class EstimateScene:
    """What a viewer shows of a run beside its poses: where each robot's
    odom frame (`<r>/odom`) lies in the frame of its estimate over time,
    and the method's map and landmarks in `map_frame` (left out without one)."""

    odom_frames: dict[str, Poses] = field(default_factory=dict)
    grid_map: GridMap | None = None
    landmarks: LandmarkMap | None = None
    map_frame: str | None = None


def write_trajectories(
    path: str | Path,
    trajectories: dict[str, Poses],
    frame_of: dict[str, str],
    metadata: dict[str, str],
    scene: EstimateScene | None = None,
) -> Path:
    """Per-robot estimated trajectories as geometry_msgs/msg/PoseStamped on
    `/<r>/estimate` (readable by `evo_traj mcap`), atomically; for viewers
    also each as a nav_msgs/msg/Path on `/<r>/estimate_path`, and what
    `scene` holds: `frame_of[r]` -> `<r>/odom` on /tf, the map on
    /estimate/map (nav_msgs/msg/OccupancyGrid), the landmarks on
    /estimate/landmarks (visualization_msgs/msg/MarkerArray). Paths, map
    and landmarks are logged once, at the first estimated time."""
    path = Path(path)
    store = typestore()
    scene = scene or EstimateScene()
    with atomic_file(path) as tmp, open(tmp, "wb") as f:
        out = _McapOut(f, store)
        T = out._t
        for r in sorted(trajectories, key=robot_number):
            traj = trajectories[r]
            for t, (x, y, th) in zip(traj.t, traj.pose, strict=True):
                msg = T[POSE_STAMPED](header=out.header(t, frame_of[r]), pose=out.pose(x, y, th))
                out.write(ESTIMATE_TOPIC.format(robot=r), POSE_STAMPED, msg, t)
        _write_estimate_scene(out, trajectories, frame_of, scene)
        out.metadata(ESTIMATE_METADATA, {k: str(v) for k, v in sorted(metadata.items())})
        out.finish()
    return path


def _write_estimate_scene(
    out: _McapOut, trajectories: dict[str, Poses], frame_of: dict[str, str], scene: EstimateScene
) -> None:
    robots = sorted(trajectories, key=robot_number)
    for r in robots:
        _write_path(out, ESTIMATE_PATH.format(robot=r), frame_of[r], trajectories[r])
        if r in scene.odom_frames:
            _write_tf(out, frame_of[r], f"{r}/odom", scene.odom_frames[r])
    starts = [float(trajectories[r].t[0]) for r in robots if len(trajectories[r])]
    if scene.map_frame is None or not starts:
        return
    t0 = min(starts)
    if scene.grid_map is not None:
        out.write(ESTIMATE_MAP, OCCUPANCY_GRID, _occupancy_grid(out, scene.grid_map, t0, scene.map_frame), t0)
    if scene.landmarks is not None and len(scene.landmarks):
        out.write(ESTIMATE_LANDMARKS, MARKER_ARRAY, _landmark_markers(out, scene.landmarks, t0, scene.map_frame), t0)


def read_trajectories(path: str | Path) -> tuple[dict[str, Poses], dict[str, str]]:
    """Back from `write_trajectories`: trajectories per robot, and metadata,
    after the same checks as `read_dataset` (the viewer topics: their types
    only); any problem raises FormatError."""
    path = Path(path)
    contents = _scan(path, with_messages=True)
    if ESTIMATE_METADATA not in contents.metadata:
        raise FormatError(path, f"no {ESTIMATE_METADATA!r} metadata record (not an estimate file?)")
    store = typestore()
    trajs = {}
    for name, topic in _topics(path, contents).items():
        parts = name.strip("/").split("/")
        robot_topic = len(parts) == 2 and ROBOT_NAME.match(parts[0])
        if name in ESTIMATE_VIEW_TYPES or (robot_topic and parts[1] == "estimate_path"):
            _expect(path, topic, ESTIMATE_VIEW_TYPES.get(name, PATH))
            continue
        if not robot_topic or parts[1] != "estimate":
            raise FormatError(path, f"topic {name} in an estimate file (expected /robot<K>/estimate)")
        try:
            trajs[parts[0]] = _poses(_columns(store, topic, "estimate", path), "pose.")
        except ValueError as exc:
            raise FormatError(path, f"{name}: inconsistent poses ({exc})") from None
    return dict(sorted(trajs.items(), key=lambda kv: robot_number(kv[0]))), contents.metadata[ESTIMATE_METADATA]


# ---------------------------------------------------------------------------
# the alignment of an evaluation: world -> the estimate's frames

ALIGNMENT_METADATA = "alignment"


def write_alignment(
    path: str | Path, frames: dict[str, tuple[float, float, float]], t: float, metadata: dict[str, str]
) -> Path:
    """Where each estimate frame lies in `world` (frame -> (x, y, theta)) as
    one /tf_static message at time `t`, atomically: beside a dataset and an
    estimate file it puts the estimate in the ground truth's frame."""
    path = Path(path)
    with atomic_file(path) as tmp, open(tmp, "wb") as f:
        out = _McapOut(f, typestore())
        _write_static(out, [("world", frame, pose) for frame, pose in sorted(frames.items())], t)
        out.metadata(ALIGNMENT_METADATA, {k: str(v) for k, v in sorted(metadata.items())})
        out.finish()
    return path


def read_alignment(path: str | Path) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Back from `write_alignment`: frame -> (x, y, theta) in `world`, and
    the metadata, after the file checks; any problem raises FormatError."""
    path = Path(path)
    contents = _scan(path, with_messages=True)
    if ALIGNMENT_METADATA not in contents.metadata:
        raise FormatError(path, f"no {ALIGNMENT_METADATA!r} metadata record (not an alignment file?)")
    frames = {}
    for name, topic in _topics(path, contents).items():
        if name != "/tf_static":
            raise FormatError(path, f"topic {name} in an alignment file (expected /tf_static)")
        _expect(path, topic, TF_MESSAGE)
        for raw in topic.payloads:
            try:
                msg = typestore().deserialize_cdr(raw, TF_MESSAGE)
            except _DECODE_ERRORS as exc:
                raise FormatError(path, f"{name}: cannot decode {TF_MESSAGE} ({_why(exc)})") from None
            for tr in msg.transforms:
                q = tr.transform.rotation
                frames[tr.child_frame_id] = np.array(
                    [tr.transform.translation.x, tr.transform.translation.y, float(quat_to_yaw(q.x, q.y, q.z, q.w))]
                )
    return frames, contents.metadata[ALIGNMENT_METADATA]
