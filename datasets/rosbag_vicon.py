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

import csv
import io
import json
import math
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.rosbag1 import Writer
from rosbags.typesys import Stores, get_typestore
from scipy.spatial.transform import Rotation

if TYPE_CHECKING:
    from rosbags.interfaces import Connection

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

from .atomic import atomic_files, write_text
from .errors import ConfigError, FormatError, MissingFileError
from .mcap_io import quat_to_yaw, register_custom_types, yaw_to_quat
from .text_lines import parse_integer, parse_number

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
# Vicon CSV


@dataclass(frozen=True)
class ViconTrack:
    """One subject's valid frames: frame numbers, poses (x, y in metres,
    yaw) and the number of frames skipped because its markers were hidden."""

    frames: np.ndarray
    pose: np.ndarray
    occluded: int


@dataclass(frozen=True)
class ViconCsv:
    rate: float
    tracks: dict[str, ViconTrack]  # subject name (before the colon) -> track


_UNITS = {"mm": 1e-3, "m": 1.0, "rad": 1.0, "deg": math.pi / 180.0}


def _yaw_from_rotation(rot: np.ndarray, rotation: str) -> np.ndarray:
    if rotation == "helical":
        mats = Rotation.from_rotvec(rot).as_matrix()
    else:
        mats = Rotation.from_euler("XYZ", rot).as_matrix()
    return np.arctan2(mats[:, 1, 0], mats[:, 0, 0])


def read_vicon_csv(path: str | Path, *, rotation: str = "helical") -> ViconCsv:
    """Parse a Vicon Tracker object export (layout: module docstring)."""
    path = Path(path)
    if rotation not in ("helical", "euler_xyz"):
        raise ValueError(f"rotation must be 'helical' or 'euler_xyz', got {rotation!r}")
    if not path.is_file():
        raise MissingFileError(path, "no such Vicon CSV file")
    rows = _csv_rows(path)
    head = _csv_header(path, rows)
    track_rows = _csv_frames(path, rows[5:], head)
    tracks = {subject: _track(path, rows_, head.rate, rotation) for subject, rows_ in track_rows.items()}
    return ViconCsv(rate=head.rate, tracks=tracks)


def _csv_rows(path: Path) -> list[tuple[int, list[str]]]:
    """(line, stripped cells) of every record. Undecodable bytes become
    U+FFFD, so that the line that has them is named (a bad number, a bad
    label) instead of a decoding error without a line."""
    rows = []
    with path.open(newline="", encoding="utf-8-sig", errors="replace") as f:
        reader = csv.reader(f)
        start = 1
        try:
            for cells in reader:
                rows.append((start, [c.strip() for c in cells]))
                start = reader.line_num + 1
        except csv.Error as err:  # a NUL byte, an unterminated quote, a field over csv's size limit
            raise FormatError(path, f"not a CSV record: {err}", line=reader.line_num or 1) from None
    return rows


@dataclass(frozen=True)
class _CsvHeader:
    rate: float
    subjects: list[tuple[str, int]]  # name, first column
    width: int
    scale: np.ndarray  # unit of each column


def _header_row(path: Path, rows: list[tuple[int, list[str]]], n: int) -> tuple[int, list[str]]:
    if len(rows) < n:
        raise FormatError(path, "file ends inside the header (5 header lines expected)", line=len(rows) + 1)
    return rows[n - 1]


def _csv_header(path: Path, rows: list[tuple[int, list[str]]]) -> _CsvHeader:
    line, cells = _header_row(path, rows, 1)
    kind = cells[0] if cells else ""
    if kind not in ("Objects", "Segments"):
        raise FormatError(path, f"expected 'Objects' (a Vicon Tracker object export), got {kind!r}", line=line)
    line, cells = _header_row(path, rows, 2)
    rate = parse_number(cells[0]) if cells else None
    if rate is None:
        raise FormatError(path, f"expected the frame rate, got {','.join(cells)!r}", line=line)
    if not (math.isfinite(rate) and rate > 0):
        raise FormatError(path, f"frame rate must be > 0, got {rate}", line=line)
    subjects = _csv_subjects(path, *_header_row(path, rows, 3))
    width = max(c for _, c in subjects) + 6
    _csv_labels(path, *_header_row(path, rows, 4), width)
    scale = _csv_units(path, *_header_row(path, rows, 5), _header_row(path, rows, 4)[1], width)
    return _CsvHeader(rate=rate, subjects=subjects, width=width, scale=scale)


def _csv_subjects(path: Path, line: int, cells: list[str]) -> list[tuple[str, int]]:
    subjects: list[tuple[str, int]] = []
    for col, cell in enumerate(cells):
        if not cell:
            continue
        if col < 2 or (col - 2) % 6:
            raise FormatError(
                path,
                f"subject name {cell!r} in column {col + 1}: names must start a group of six columns from column 3",
                line=line,
            )
        subject = cell.removeprefix("Global Angle ").strip().split(":")[0]
        subjects.append((subject, col))
    if not subjects:
        raise FormatError(path, "no subject names", line=line)
    names = [s for s, _ in subjects]
    if len(set(names)) != len(names):
        raise FormatError(path, f"subject named twice: {names}", line=line)
    return subjects


def _csv_labels(path: Path, line: int, header: list[str], width: int) -> None:
    expected = ["Frame", "Sub Frame"] + ["RX", "RY", "RZ", "TX", "TY", "TZ"] * ((width - 2) // 6)
    if header[:width] != expected or any(header[width:]):
        raise FormatError(
            path, f"expected the column labels {','.join(expected[:8])},..., got {','.join(header)!r}", line=line
        )


def _csv_units(path: Path, line: int, units: list[str], header: list[str], width: int) -> np.ndarray:
    scale = np.ones(width)
    for col in range(2, width):
        unit = units[col] if col < len(units) else ""
        want = ("rad", "deg") if (col - 2) % 6 < 3 else ("mm", "m")
        if unit not in want:
            raise FormatError(
                path, f"column {col + 1} ({header[col]}): unit {unit!r}, expected {' or '.join(want)}", line=line
            )
        scale[col] = _UNITS[unit]
    return scale


# Frame numbers count from 1; below 2**53 every one is exact as a float64 time.
MAX_FRAME = 2**53


def _frame_number(path: Path, line: int, cells: list[str], rate: float) -> int:
    frame, sub = parse_integer(cells[0]), parse_integer(cells[1] or "0")
    if frame is None or sub is None:
        raise FormatError(
            path, f"frame number {cells[0]!r} / sub frame {cells[1]!r} is not an integer of at most 64 bits", line=line
        )
    if sub != 0:
        raise FormatError(path, f"sub frame {sub}: only whole frames are supported", line=line)
    if not 1 <= frame <= MAX_FRAME:
        raise FormatError(path, f"frame number {frame}: frame numbers count from 1 and stay below 2**53", line=line)
    if not math.isfinite((frame - 1) / rate):
        raise FormatError(path, f"frame {frame} at the frame rate of {rate} Hz is beyond any time", line=line)
    return frame


# subject -> (line, frame, six values in metres and radians) of its visible frames, and its occluded count
_TrackRows = tuple[list[tuple[int, int, list[float]]], int]


def _csv_frames(path: Path, rows: list[tuple[int, list[str]]], head: _CsvHeader) -> dict[str, _TrackRows]:
    found: dict[str, list[tuple[int, int, list[float]]]] = {s: [] for s, _ in head.subjects}
    occluded = {s: 0 for s, _ in head.subjects}
    last_frame = None
    for line, cells in rows:
        if not any(cells):
            continue
        if any(cells[head.width :]):
            raise FormatError(path, f"{len(cells)} columns, expected {head.width}", line=line)
        cells = cells + [""] * (head.width - len(cells))
        frame = _frame_number(path, line, cells, head.rate)
        if last_frame is not None and frame <= last_frame:
            raise FormatError(path, f"frame {frame} after frame {last_frame}: time going backwards", line=line)
        last_frame = frame
        for subject, col in head.subjects:
            group = cells[col : col + 6]
            if not any(group):
                occluded[subject] += 1
                continue
            nums = _group_values(path, line, frame, subject, group)
            found[subject].append((line, frame, [v * u for v, u in zip(nums, head.scale[col : col + 6], strict=True)]))
    return {s: (found[s], occluded[s]) for s in found}


def _group_values(path: Path, line: int, frame: int, subject: str, group: list[str]) -> list[float]:
    if not all(group):
        raise FormatError(
            path,
            f"frame {frame}, subject {subject}: some of RX..TZ are empty (a hidden frame has all six empty)",
            line=line,
        )
    nums = [parse_number(v) for v in group]
    if any(v is None for v in nums):
        raise FormatError(
            path, f"frame {frame}, subject {subject}: non-numeric value in {','.join(group)!r}", line=line
        )
    values = [float(v) for v in nums if v is not None]
    if not all(map(math.isfinite, values)):
        raise FormatError(path, f"frame {frame}, subject {subject}: non-finite value", line=line)
    return values


def _track(path: Path, rows: _TrackRows, rate: float, rotation: str) -> ViconTrack:
    found, occluded = rows
    v = np.asarray([r[2] for r in found], dtype=np.float64).reshape(-1, 6)
    with np.errstate(invalid="ignore", over="ignore"):
        yaw = _yaw_from_rotation(v[:, :3], rotation) if len(v) else np.zeros(0)
    bad = np.flatnonzero(~np.isfinite(yaw))
    if bad.size:
        # a rotation too large for its rotation matrix (e.g. RZ = 1e300 rad)
        line, frame, _ = found[int(bad[0])]
        raise FormatError(path, f"frame {frame}: rotation {v[bad[0], :3].tolist()} has no finite heading", line=line)
    return ViconTrack(
        frames=np.asarray([r[1] for r in found], dtype=np.int64),
        pose=np.column_stack([v[:, 3], v[:, 4], yaw]),
        occluded=occluded,
    )


def _csv_number(v: float, digits: int) -> str:
    text = f"{v:.{digits}f}"
    return "0" if float(text) == 0.0 else text.rstrip("0").rstrip(".")


def write_vicon_csv(
    path: str | Path, tracks: Mapping[str, tuple[np.ndarray, np.ndarray]], rate: float, *, height: float = 0.25
) -> Path:
    """Write subject -> (frame numbers, poses (N, 3) in m and rad) as a
    Tracker object export; frames a subject lacks get empty cells. The
    markers float at `height` metres; roll and pitch are zero."""
    path = Path(path)
    names = list(tracks)
    last = max((int(f[-1]) for f, _ in tracks.values() if len(f)), default=0)
    out = io.StringIO()
    out.write(f"Objects\n{_csv_number(rate, 6)}\n")
    out.write(",," + ",,,,,,".join(f"Global Angle {n}:{n}" for n in names) + ",,,,,\n")
    out.write("Frame,Sub Frame" + ",RX,RY,RZ,TX,TY,TZ" * len(names) + "\n")
    out.write(",," + ",".join(["rad,rad,rad,mm,mm,mm"] * len(names)) + "\n")
    by_frame = []
    for n in names:
        frames, pose = tracks[n]
        cells = np.full(last + 1, "", dtype=object)
        z = _csv_number(height * 1000.0, 4)
        for f, (x, y, th) in zip(frames, pose, strict=True):
            cells[int(f)] = f"0,0,{_csv_number(th, 7)},{_csv_number(x * 1000.0, 4)},{_csv_number(y * 1000.0, 4)},{z}"
        by_frame.append(cells)
    for f in range(1, last + 1):
        out.write(f"{f},0," + ",".join(c[f] or ",,,,," for c in by_frame) + "\n")
    return write_text(path, out.getvalue())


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


# what one chunk of a bag may decompress to, as for MCAP chunks (mcap_io)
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


# ---------------------------------------------------------------------------
# Bags: writing


class _BagOut:
    def __init__(self, writer: Writer, store, epoch_ns: int):
        self.w, self.store, self.epoch_ns = writer, store, epoch_ns
        self.T = store.types
        self.conns: dict[str, Connection] = {}
        self.seq: dict[str, int] = {}
        self.queue: list[tuple[int, int, str, str, object]] = []

    def header(self, topic: str, t_ns: int, frame_id: str):
        seq = self.seq.get(topic, 0)
        self.seq[topic] = seq + 1
        return self.T["std_msgs/msg/Header"](
            seq=seq,
            stamp=self.T["builtin_interfaces/msg/Time"](sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000),
            frame_id=frame_id,
        )

    def ns(self, t: float) -> int:
        return self.epoch_ns + int(round(float(t) * 1e9))

    def pose(self, x: float, y: float, th: float):
        T = self.T
        qx, qy, qz, qw = yaw_to_quat(float(th))
        return T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=0.0),
            orientation=T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
        )

    def topic(self, topic: str, msgtype: str) -> None:
        if topic not in self.conns:
            self.conns[topic] = self.w.add_connection(topic, msgtype, typestore=self.store)

    def put(self, topic: str, msgtype: str, t_ns: int, msg) -> None:
        self.topic(topic, msgtype)
        self.queue.append((t_ns, len(self.queue), topic, msgtype, msg))

    def flush(self) -> None:
        for t_ns, _, topic, msgtype, msg in sorted(self.queue, key=lambda q: (q[0], q[1])):
            self.w.write(self.conns[topic], t_ns, self.store.serialize_ros1(msg, msgtype))


def _put_odometry(out: _BagOut, r: str, odom: Odometry) -> None:
    T = out.T
    vec3 = T["geometry_msgs/msg/Vector3"]
    zeros = np.zeros(36)
    for t, (x, y, th), (v, w) in zip(odom.t, odom.pose, odom.twist, strict=True):
        ns = out.ns(t)
        msg = T[ODOMETRY](
            header=out.header(TOPICS["odom"], ns, f"{r}/odom"),
            child_frame_id=f"{r}/base_link",
            pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=out.pose(x, y, th), covariance=zeros),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](
                twist=T["geometry_msgs/msg/Twist"](
                    linear=vec3(x=float(v), y=0.0, z=0.0), angular=vec3(x=0.0, y=0.0, z=float(w))
                ),
                covariance=zeros,
            ),
        )
        out.put(TOPICS["odom"], ODOMETRY, ns, msg)


def _put_scans(out: _BagOut, r: str, scans: Scans) -> None:
    T = out.T
    n = scans.n_beams
    period = float(np.median(np.diff(scans.t))) if len(scans) > 1 else 0.0
    empty = np.zeros(0, dtype=np.float32)
    out.topic(TOPICS["scan"], LASER_SCAN)
    for t, ranges in zip(scans.t, scans.ranges, strict=True):
        ns = out.ns(t)
        msg = T[LASER_SCAN](
            header=out.header(TOPICS["scan"], ns, f"{r}/laser"),
            angle_min=scans.angle_min,
            angle_max=scans.angle_min + scans.angle_increment * (n - 1),
            angle_increment=scans.angle_increment,
            time_increment=0.0,
            scan_time=period,
            range_min=scans.range_min,
            range_max=scans.range_max,
            ranges=ranges,
            intensities=empty,
        )
        out.put(TOPICS["scan"], LASER_SCAN, ns, msg)


def _put_landmarks(out: _BagOut, r: str, obs: LandmarkObservations) -> None:
    T = out.T[LANDMARK_OBS]
    out.topic(TOPICS["landmarks"], LANDMARK_OBS)
    for t, lid, rng, brg in zip(obs.t, obs.landmark_id, obs.range, obs.bearing, strict=True):
        ns = out.ns(t)
        out.put(
            TOPICS["landmarks"],
            LANDMARK_OBS,
            ns,
            T(
                header=out.header(TOPICS["landmarks"], ns, f"{r}/base_link"),
                landmark_id=int(lid),
                range=float(rng),
                bearing=float(brg),
            ),
        )


def _put_detections(out: _BagOut, r: str, det: RobotDetections) -> None:
    T = out.T[ROBOT_DETECTION]
    out.topic(TOPICS["detections"], ROBOT_DETECTION)
    for t, k, rng, brg, hdg in zip(det.t, det.robot, det.range, det.bearing, det.heading, strict=True):
        ns = out.ns(t)
        out.put(
            TOPICS["detections"],
            ROBOT_DETECTION,
            ns,
            T(
                header=out.header(TOPICS["detections"], ns, f"{r}/base_link"),
                observed_robot=robot_name(k),
                observed_index=int(k),
                range=float(rng),
                bearing=float(brg),
                relative_heading=float(hdg),
            ),
        )


def _put_world(out: _BagOut, ds: Dataset) -> None:
    T = out.T
    ns = out.ns(0.0)
    if ds.landmark_map is not None:
        lm = ds.landmark_map
        out.put(
            WORLD_LANDMARKS,
            LANDMARK_ARRAY,
            ns,
            T[LANDMARK_ARRAY](
                header=out.header(WORLD_LANDMARKS, ns, "world"),
                landmark_id=lm.landmark_id.astype(np.int32),
                x=lm.xy[:, 0].copy(),
                y=lm.xy[:, 1].copy(),
                sd_x=lm.sd[:, 0].copy(),
                sd_y=lm.sd[:, 1].copy(),
            ),
        )
    if ds.grid_map is not None:
        g = ds.grid_map
        rows, cols = g.occupancy.shape
        data = np.where(g.occupancy > 0, 100, np.where(g.occupancy == 0, 0, -1)).astype(np.int8)
        out.put(
            WORLD_MAP,
            OCCUPANCY_GRID,
            ns,
            T[OCCUPANCY_GRID](
                header=out.header(WORLD_MAP, ns, "world"),
                info=T["nav_msgs/msg/MapMetaData"](
                    map_load_time=T["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000),
                    resolution=float(g.resolution),
                    width=cols,
                    height=rows,
                    origin=out.pose(float(g.origin[0]), float(g.origin[1]), 0.0),
                ),
                data=data.ravel(),
            ),
        )


def _vicon_frames(gt: Poses, rate: float, robot: str) -> np.ndarray:
    k = gt.t * rate
    frames = np.round(k).astype(np.int64)
    if len(k) and (np.any(k < -1e-6) or np.max(np.abs(k - frames)) > 1e-3):
        raise ValueError(f"write_rosbag_vicon: {robot} ground truth is not on a {rate} Hz frame grid starting at t = 0")
    return frames + 1


def write_rosbag_vicon(
    folder: str | Path, dataset: Dataset, *, epoch: float = DEFAULT_EPOCH, vicon_rate: float | None = None
) -> list[Path]:
    """Write `robotK.bag` per robot and `vicon.csv` into `folder`.

    Dataset time t is written as ROS time `epoch + t`; the ground truth
    goes to the CSV, sampled at `vicon_rate` (default: inferred from the
    ground-truth spacing) with frame 1 at t = 0, which is what
    `read_rosbag_vicon` assumes when the first bag message is at t = 0.
    The landmark map and grid map, if any, go into every bag once. The
    files appear in `folder` only once all of them are complete; on failure
    none does and those already there stay as they were (`atomic_files`).
    """
    folder = Path(folder)
    robots = _robot_names(list(dataset.robots), None)
    store = ros1_typestore()
    epoch_ns = int(round(epoch * 1e9))
    with atomic_files(folder) as stage:
        written = []
        for r in robots:
            rs = dataset.robots[r]
            path = stage / f"{r}.bag"
            with Writer(path) as w:
                out = _BagOut(w, store, epoch_ns)
                _put_world(out, dataset)
                _put_odometry(out, r, rs.odom)
                if rs.scans is not None:
                    _put_scans(out, r, rs.scans)
                if rs.landmarks is not None:
                    _put_landmarks(out, r, rs.landmarks)
                if rs.detections is not None:
                    _put_detections(out, r, rs.detections)
                out.flush()
            written.append(path.name)
        gts = {r: gt for r in robots if (gt := dataset.robots[r].ground_truth) is not None}
        if gts:
            rate = vicon_rate
            if rate is None:
                spacing = np.concatenate([np.diff(g.t) for g in gts.values()])
                rate = float(round(1.0 / float(np.min(spacing[spacing > 0]))))
            tracks = {r: (_vicon_frames(g, rate, r), g.pose) for r, g in gts.items()}
            write_vicon_csv(stage / VICON_FILE, tracks, rate)
            written.append(VICON_FILE)
    return [folder / n for n in written]
