"""ROS 1 bags plus a Vicon Tracker CSV: the VICON-lab recording layout.

A recording of this kind (the real experiment of Saeedi, Trentini and Li,
or our `vicon_lab` simulation) is one ROS 1 bag per robot and one CSV file
that the motion-capture software exported.

Bags (`robotK.bag`)
    /odom               nav_msgs/Odometry       pose -> (x, y, yaw), twist -> (v, omega)
    /scan               sensor_msgs/LaserScan   one beam geometry per bag
    /landmarks          mrslam_msgs/LandmarkObservation   optional
    /robot_detections   mrslam_msgs/RobotDetection        optional
    /world/landmarks    mrslam_msgs/LandmarkArray         optional, once (true landmarks)
    /world/map          nav_msgs/OccupancyGrid            optional, once (true map)
  A topic is also found under the robot's namespace (`/robot1/odom`). The
  custom types come from `msg/mrslam_msgs/msg/*.msg`; the reader uses the
  definitions stored in the bag itself. Data time is `header.stamp` (the
  bag's record time where a stamp is zero). Odometry and scans must have
  strictly increasing stamps, landmark observations and detections
  non-decreasing ones (one camera frame can see several things). Values
  must be finite, but for the markers the streams define: a NaN or +inf
  range is a beam with no return (read as +inf), a NaN twist or relative
  heading one not known; ranges are >= 0, and a detection names another
  robot. A bag rosbags cannot read (whatever its parser raises) is a
  FormatError naming the bag; errors about a message name its topic and
  its number on that topic.

Vicon CSV (what Vicon Tracker's "Export CSV" of objects writes; Nexus
writes "Segments" files of the same shape), comma separated:

    line 1  Objects                                  (or Segments)
    line 2  100                                      frame rate, Hz
    line 3  ,,Global Angle robot1:robot1,,,,,,Global Angle robot2:robot2,,,,,
    line 4  Frame,Sub Frame,RX,RY,RZ,TX,TY,TZ,RX,RY,RZ,TX,TY,TZ
    line 5  ,,rad,rad,rad,mm,mm,mm,rad,rad,rad,mm,mm,mm
    line 6+ 1,0,0,0,1.5707963,1000.1234,2000.5678,250.0000,...

  Assumptions, since the export dialog has options the file does not
  record: each subject owns six columns starting at its name cell (the
  name is `Subject:Segment`, an optional "Global Angle " prefix is
  dropped, and the part before the colon names the robot); RX RY RZ are
  the helical (axis-angle) rotation vector of the object in the world
  frame (`rotation="euler_xyz"` reads them as intrinsic X-Y-Z Euler angles
  instead); the units row says rad or deg and mm or m; the yaw is the
  heading of the object's x axis in the floor plane. A frame in which a
  subject's markers were occluded has its six cells empty: it is skipped
  and counted in `metadata["skipped.vicon_occluded"]`; a partly empty or
  non-numeric group is a FormatError naming the line. Numbers are ASCII
  decimals (`text_lines.parse_number`); frame numbers count from 1 (below
  2**53) and must increase; a rotation must give a finite heading.

Time axis
    t = 0 is the earliest `header.stamp` of any robot message in the bags;
    `metadata["time_origin_unix"]` holds it in seconds. The CSV has no
    clock of its own: frame f is at `vicon_start + (f - 1) / rate`, where
    `vicon_start` (ROS time, s) defaults to that same origin, i.e. the
    motion capture is assumed to have been started with the recording.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.typesys import Stores, get_typestore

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
    robot_names,
)
from mrslam.records.errors import ConfigError, FormatError, MissingFileError
from mrslam.records.mcap_types import quat_to_yaw, register_custom_types

from .vicon_csv import read_vicon_csv

ODOMETRY = "nav_msgs/msg/Odometry"
LASER_SCAN = "sensor_msgs/msg/LaserScan"
OCCUPANCY_GRID = "nav_msgs/msg/OccupancyGrid"
LANDMARK_OBS = "mrslam_msgs/msg/LandmarkObservation"
ROBOT_DETECTION = "mrslam_msgs/msg/RobotDetection"
LANDMARK_ARRAY = "mrslam_msgs/msg/LandmarkArray"

TOPICS = {"odom": "/odom", "scan": "/scan", "landmarks": "/landmarks", "detections": "/robot_detections"}
WORLD_LANDMARKS = "/world/landmarks"
WORLD_MAP = "/world/map"
TYPES = {"odom": ODOMETRY, "scan": LASER_SCAN, "landmarks": LANDMARK_OBS, "detections": ROBOT_DETECTION}

# 2015-01-01T00:00:00Z: a plausible clock for simulated recordings, so that
# stamps look like those of a real lab recording of the time.
DEFAULT_EPOCH = 1_420_070_400.0
VICON_FILE = "vicon.csv"


def ros1_typestore():
    """ROS 1 Noetic types plus the project's own messages."""
    return register_custom_types(get_typestore(Stores.ROS1_NOETIC))


def _robot_names(names: Sequence[str], where) -> list[str]:
    ordered = sorted(names, key=lambda n: int(n[5:]) if n[5:].isdigit() else 0)
    want = robot_names(len(names))
    if ordered != want:
        raise ConfigError(where, f"robots must be named robot1..robot{len(names)}, got {sorted(names)}")
    return want


# ---------------------------------------------------------------------------
# ---------------------------------------------------------------------------
# Bags: reading


def _stamp_ns(msg, fallback: int) -> int:
    st = msg.header.stamp
    ns = int(st.sec) * 1_000_000_000 + int(st.nanosec)
    return ns if ns > 0 else fallback


def _find_topic(conns: dict, topic: str, robot: str):
    for name in (topic, f"/{robot}{topic}"):
        if name in conns:
            return conns[name]
    return None


class _TopicRows:
    """Rows of one topic with the time-order check; `fail` makes the error
    naming the bag, the topic and the message at hand."""

    def __init__(self, path: Path, topic: str, strict: bool):
        self.path, self.topic, self.strict = path, topic, strict
        self.t: list[int] = []
        self.rows: list = []

    def fail(self, problem: str) -> FormatError:
        return FormatError(self.path, f"topic {self.topic}: message {len(self.t) + 1}: {problem}")

    def add(self, t_ns: int, row) -> None:
        if self.t:
            prev = self.t[-1]
            if t_ns < prev or (self.strict and t_ns == prev):
                raise FormatError(
                    self.path,
                    f"topic {self.topic}: message {len(self.t) + 1} has "
                    f"stamp {t_ns / 1e9:.9f} s, {'not after' if t_ns == prev else 'before'} "
                    f"message {len(self.t)} ({prev / 1e9:.9f} s): time going backwards",
                )
        self.t.append(t_ns)
        self.rows.append(row)


def _all_finite(*values: float) -> bool:
    return all(map(math.isfinite, values))


def _odom_row(rows: _TopicRows, msg) -> tuple:
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    tw = msg.twist.twist
    with np.errstate(all="ignore"):
        pose = (float(p.x), float(p.y), float(quat_to_yaw(q.x, q.y, q.z, q.w)))
    twist = (float(tw.linear.x), float(tw.angular.z))
    if not _all_finite(*pose):
        raise rows.fail(f"pose (x, y, yaw) {pose} is not finite")
    if any(map(math.isinf, twist)):
        raise rows.fail(f"twist (v, omega) {twist} is infinite (NaN marks one that is not known)")
    return pose + twist


def _scan_row(rows: _TopicRows, msg, geometry: list):
    g = (float(msg.angle_min), float(msg.angle_increment), float(msg.range_min), float(msg.range_max), len(msg.ranges))
    if not _all_finite(*g):
        raise rows.fail(f"beam geometry {g} is not finite")
    if not geometry:
        geometry.append(g)
    elif not np.allclose(g, geometry[0], rtol=0, atol=1e-6):
        raise FormatError(rows.path, f"topic /scan: beam geometry changes from {geometry[0]} to {g}")
    r = np.array(msg.ranges, dtype=np.float32)
    r[np.isnan(r)] = np.inf
    negative = np.flatnonzero(r < 0)
    if negative.size:
        raise rows.fail(f"range of beam {negative[0]} (0-based) is {float(r[negative[0]])!r}; ranges must be >= 0")
    return r


def _range_bearing(rows: _TopicRows, msg) -> tuple[float, float]:
    rng, bearing = float(msg.range), float(msg.bearing)
    if not (_all_finite(rng, bearing) and rng >= 0):
        raise rows.fail(f"range {rng!r}, bearing {bearing!r}: they must be finite and the range >= 0")
    return rng, bearing


def _detection_row(rows: _TopicRows, msg, robot: str) -> tuple:
    rng, bearing = _range_bearing(rows, msg)
    index, heading = int(msg.observed_index), float(msg.relative_heading)
    if index < 1 or robot_name(index) == robot:
        raise rows.fail(f"observed_index {index} is not another robot (robots count from 1)")
    if math.isinf(heading):
        raise rows.fail(f"relative_heading {heading!r} is infinite (NaN marks one not measured)")
    return index, rng, bearing, heading


# what one chunk of a bag may decompress to, as for MCAP chunks (records/mcap_reader.py)
MAX_CHUNK_BYTES = 1 << 30


class _ChunkTooLarge(ValueError):
    pass


def _bounded(decompressor_type) -> Any:
    """A chunk decompressor that stops at MAX_CHUNK_BYTES (+1 byte to tell)
    instead of decompressing whatever a chunk expands to."""

    def decompress(data: bytes) -> bytes:
        out = decompressor_type().decompress(data, max_length=MAX_CHUNK_BYTES + 1)
        if len(out) > MAX_CHUNK_BYTES:
            raise _ChunkTooLarge(f"a chunk decompresses to more than {MAX_CHUNK_BYTES} bytes")
        return out

    return decompress


@contextmanager
def _bounded_chunks() -> Iterator[None]:
    """rosbags takes each chunk's decompressor from its module's table when
    the bag is opened: bounded ones for that time (bz2 and lz4, the two
    compressions ROS 1 bags use)."""
    import bz2

    import lz4.frame  # type: ignore[import-untyped]
    from rosbags.rosbag1 import reader as rosbag1_reader

    table = rosbag1_reader.decompressors
    saved = dict(table)
    table.update(bz2=_bounded(bz2.BZ2Decompressor), lz4=_bounded(lz4.frame.LZ4FrameDecompressor))
    try:
        yield
    finally:
        table.clear()
        table.update(saved)


def _read_bag(robot: str, path: Path, topics: Mapping[str, str], require_scan: bool) -> dict:
    if not path.is_file():
        raise MissingFileError(path, f"bag of {robot} not found")
    with _damaged(path), _bounded_chunks():
        reader = AnyReader([path])
        reader.open()
    try:
        return _read_open_bag(robot, path, reader, topics, require_scan)
    finally:
        with _damaged(path):
            reader.close()


@contextmanager
def _damaged(path: Path) -> Iterator[None]:
    """What rosbags raises on a damaged or foreign file, as one FormatError:
    besides its own errors, whatever its parser meets (struct.error,
    UnicodeDecodeError, ValueError, ...), so this wraps only calls into it."""
    try:
        yield
    except Exception as err:
        # one line: rosbags quotes whole message definitions in some errors
        problem = " ".join(str(err).split())
        if len(problem) > 300:
            problem = problem[:300] + " ..."
        kind = "" if isinstance(err, (AnyReaderError, _ChunkTooLarge)) else f"{type(err).__name__}: "
        raise FormatError(path, f"not a readable ROS 1 bag: {kind}{problem}") from None


def _messages(path: Path, reader, connections: list) -> Iterator[tuple[Any, int, Any]]:
    """(connection, record time, message) of the bag's messages on `connections`."""
    with _damaged(path):
        for conn, bag_ns, raw in reader.messages(connections=connections):
            yield conn, bag_ns, reader.deserialize(raw, conn.msgtype)


def _read_open_bag(robot, path, reader, topics, require_scan) -> dict:
    conns = {c.topic: c for c in reader.connections}
    found = {}
    for kind, topic in topics.items():
        conn = _find_topic(conns, topic, robot)
        if conn is None:
            if kind == "odom" or (kind == "scan" and require_scan):
                raise FormatError(
                    path,
                    f"missing topic {topic} ({TYPES[kind]}); the bag has {', '.join(sorted(conns)) or 'no topics'}",
                )
            continue
        if conn.msgtype != TYPES[kind]:
            raise FormatError(path, f"topic {conn.topic}: type {conn.msgtype}, expected {TYPES[kind]}")
        found[conn.topic] = kind
    world = {t: conns[t] for t in (WORLD_LANDMARKS, WORLD_MAP) if t in conns}
    rows = {kind: _TopicRows(path, topic, strict=kind in ("odom", "scan")) for topic, kind in found.items()}
    geometry: list = []
    out: dict[str, Any] = {"world": {}}
    wanted = [conns[t] for t in found] + list(world.values())
    for conn, bag_ns, msg in _messages(path, reader, wanted):
        if conn.topic in world:
            if conn.topic not in out["world"]:
                out["world"][conn.topic] = _world(path, conn.topic, msg)
            continue
        kind = found[conn.topic]
        t = _stamp_ns(msg, bag_ns)
        stream = rows[kind]
        if kind == "odom":
            stream.add(t, _odom_row(stream, msg))
        elif kind == "scan":
            stream.add(t, _scan_row(stream, msg, geometry))
        elif kind == "landmarks":
            stream.add(t, (int(msg.landmark_id), *_range_bearing(stream, msg)))
        else:
            stream.add(t, _detection_row(stream, msg, robot))
    out["rows"] = rows
    out["geometry"] = geometry[0] if geometry else None
    return out


def _seconds(t_ns: list[int], t0_ns: int) -> np.ndarray:
    return (np.asarray(t_ns, dtype=np.int64) - t0_ns) / 1e9


def _streams(robot: str, bag: dict, t0: int) -> RobotStreams:
    rows = bag["rows"]
    od = rows["odom"]
    a = np.asarray(od.rows, dtype=np.float64).reshape(-1, 5)
    rs = RobotStreams(name=robot, odom=Odometry(t=_seconds(od.t, t0), pose=a[:, :3], twist=a[:, 3:]))
    if "scan" in rows:
        sc, g = rows["scan"], bag["geometry"]
        n = g[4] if g else 0
        ranges = np.vstack(sc.rows) if sc.rows else np.zeros((0, n), dtype=np.float32)
        angle_min, inc, rmin, rmax = g[:4] if g else (0.0, 0.0, 0.0, 0.0)
        rs.scans = Scans(
            t=_seconds(sc.t, t0),
            ranges=ranges,
            angle_min=angle_min,
            angle_increment=inc,
            range_min=rmin,
            range_max=rmax,
        )
    if "landmarks" in rows:
        lm = rows["landmarks"]
        a = np.asarray(lm.rows, dtype=np.float64).reshape(-1, 3)
        rs.landmarks = LandmarkObservations(
            t=_seconds(lm.t, t0), landmark_id=a[:, 0].astype(np.int64), range=a[:, 1], bearing=a[:, 2]
        )
    if "detections" in rows:
        d = rows["detections"]
        a = np.asarray(d.rows, dtype=np.float64).reshape(-1, 4)
        rs.detections = RobotDetections(
            t=_seconds(d.t, t0), robot=a[:, 0].astype(np.int64), range=a[:, 1], bearing=a[:, 2], heading=a[:, 3]
        )
    return rs


def _world(path: Path, topic: str, msg) -> LandmarkMap | GridMap:
    """The true landmarks or map a bag carries, checked: the evaluator
    scores against them."""
    if topic == WORLD_LANDMARKS:
        return _landmark_map(path, msg)
    return _grid_map(path, msg)


def _landmark_map(path: Path, msg) -> LandmarkMap:
    columns = [np.asarray(c, dtype=np.float64) for c in (msg.x, msg.y, msg.sd_x, msg.sd_y)]
    n = len(msg.landmark_id)
    if any(len(c) != n for c in columns):
        raise FormatError(path, f"topic {WORLD_LANDMARKS}: {n} ids but {[len(c) for c in columns]} x, y, sd_x, sd_y")
    xy, sd = np.column_stack(columns[:2]).reshape(n, 2), np.column_stack(columns[2:]).reshape(n, 2)
    if not (np.isfinite(xy).all() and np.isfinite(sd).all() and (sd >= 0).all()):
        raise FormatError(path, f"topic {WORLD_LANDMARKS}: positions and sd must be finite, sd >= 0")
    ids = np.asarray(msg.landmark_id, dtype=np.int64)
    if len(np.unique(ids)) != n:
        raise FormatError(path, f"topic {WORLD_LANDMARKS}: a landmark id is listed twice")
    return LandmarkMap(landmark_id=ids, xy=xy, sd=sd)


def _grid_map(path: Path, msg) -> GridMap:
    info = msg.info
    origin = (float(info.origin.position.x), float(info.origin.position.y))
    resolution = float(info.resolution)
    if not (_all_finite(*origin, resolution) and resolution > 0):
        raise FormatError(path, f"topic {WORLD_MAP}: origin {origin} and resolution {resolution} must be finite, > 0")
    if len(msg.data) != int(info.height) * int(info.width):
        raise FormatError(path, f"topic {WORLD_MAP}: {len(msg.data)} cells for a {info.height} x {info.width} grid")
    data = np.asarray(msg.data, dtype=np.int8).reshape(info.height, info.width)
    occ = np.where(data >= 50, 1, np.where(data < 0, -1, 0)).astype(np.int8)
    return GridMap(occupancy=occ, origin=origin, resolution=resolution)


def read_rosbag_vicon(
    bags: Mapping[str, str | Path],
    vicon_csv: str | Path | None,
    *,
    name: str = "rosbag_vicon",
    topics: Mapping[str, str] | None = None,
    vicon_start: float | None = None,
    rotation: str = "helical",
    require_scan: bool = True,
) -> Dataset:
    """Read one bag per robot and the Vicon CSV into a `Dataset`.

    bags: robot name (`robot1` ... `robotK`) -> bag path.
    vicon_csv: the motion-capture export, or None for no ground truth.
    topics: overrides of the topic names of `TOPICS` (keys odom, scan,
        landmarks, detections).
    vicon_start: ROS time (s) of Vicon frame 1; default the time origin.
    rotation: how RX RY RZ encode the rotation ("helical" or "euler_xyz").
    require_scan: whether a bag without /scan is an error.
    """
    robots = _robot_names(list(bags), None)
    topic_names = dict(TOPICS) | dict(topics or {})
    read = {r: _read_bag(r, Path(bags[r]), topic_names, require_scan) for r in robots}
    firsts = [rows.t[0] for b in read.values() for rows in b["rows"].values() if rows.t]
    t0 = min(firsts) if firsts else 0
    streams = {r: _streams(r, read[r], t0) for r in robots}
    for r in robots:
        if not len(streams[r].odom):
            raise FormatError(Path(bags[r]), f"topic {topic_names['odom']} has no messages")

    meta = {
        "time_origin_unix": repr(t0 / 1e9),
        "time_origin": f"earliest header.stamp over the bags: {t0 / 1e9:.9f} s (unix time)",
    }
    if vicon_csv is not None:
        vicon_csv = Path(vicon_csv)
        vicon = read_vicon_csv(vicon_csv, rotation=rotation)
        start = t0 / 1e9 if vicon_start is None else float(vicon_start)
        offset = start - t0 / 1e9
        missing = [r for r in robots if r not in vicon.tracks]
        if missing:
            raise FormatError(
                vicon_csv, f"no subject for {', '.join(missing)} (subjects: {', '.join(vicon.tracks)})", line=3
            )
        for r in robots:
            tr = vicon.tracks[r]
            streams[r].ground_truth = Poses(t=offset + (tr.frames - 1) / vicon.rate, pose=tr.pose)
        meta["vicon.rate_hz"] = repr(vicon.rate)
        meta["skipped.vicon_occluded"] = json.dumps({r: vicon.tracks[r].occluded for r in robots}, sort_keys=True)
        ignored = sorted(set(vicon.tracks) - set(robots))
        if ignored:
            meta["vicon.ignored_subjects"] = ",".join(ignored)

    landmark_map = grid_map = None
    for r in robots:
        world = read[r]["world"]
        if landmark_map is None and WORLD_LANDMARKS in world:
            landmark_map = world[WORLD_LANDMARKS]
        if grid_map is None and WORLD_MAP in world:
            grid_map = world[WORLD_MAP]
    return Dataset(name=name, robots=streams, landmark_map=landmark_map, grid_map=grid_map, metadata=meta)
