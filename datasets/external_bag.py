"""The ROS 2 bag shapes of an outside system's results: a rosbag2 folder
or one MCAP file, read with rosbags' AnyReader into trajectories per robot
and a map. The sources, names, TF rule and map thresholds are those of
`external_results` (its docstring), which calls `read_bag`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.highlevel import AnyReader, AnyReaderError

from mrslam.core.se2 import compose, wrap
from mrslam.core.streams import GridMap, Poses
from mrslam.records.errors import FormatError
from mrslam.records.mcap_types import quat_to_yaw

from .detections import interpolate_poses

PATH = "nav_msgs/msg/Path"
POSE_TYPES = ("geometry_msgs/msg/PoseStamped", "geometry_msgs/msg/PoseWithCovarianceStamped")
TF_MESSAGE = "tf2_msgs/msg/TFMessage"
OCCUPANCY_GRID = "nav_msgs/msg/OccupancyGrid"
OCCUPIED_MIN = 65
FREE_MAX = 25
QUAT_TOLERANCE = 0.01
ORIGIN_YAW_TOLERANCE = 1e-6  # rad

Found = tuple[Poses, str]  # a trajectory and the note saying where it came from
_Track = tuple[np.ndarray, np.ndarray, int]  # one frame pair's stamps (ns), poses, repeats dropped


def visible(folder: Path) -> list[Path]:
    """The folder's entries but hidden ones (an interrupted atomic write's temporaries)."""
    return sorted(p for p in folder.iterdir() if not p.name.startswith("."))


# ---------------------------------------------------------------------------
# bags


def bag_location(folder: Path) -> Path | None:
    """The bag `folder` is or holds, or None."""
    if folder.is_file():
        if folder.suffix != ".mcap":
            raise FormatError(folder, "a results file must be a .mcap (or give the folder)")
        return folder
    if (folder / "metadata.yaml").is_file():
        return folder
    bags = [p for p in visible(folder) if (p / "metadata.yaml").is_file() or p.suffix == ".mcap"]
    if len(bags) > 1:
        raise FormatError(folder, f"several bags ({', '.join(p.name for p in bags)}): one run's results are one bag")
    return bags[0] if bags else None


@contextmanager
def _damaged(path: Path) -> Iterator[None]:
    """Whatever rosbags raises on a damaged or foreign bag, as one line."""
    try:
        yield
    except FormatError:
        raise
    except Exception as err:
        kind = "" if isinstance(err, AnyReaderError) else f"{type(err).__name__}: "
        raise FormatError(path, f"not a readable ROS 2 bag: {kind}{' '.join(str(err).split())[:300]}") from None


class _Bag:
    """An open bag: its topics, their messages, errors naming both."""

    def __init__(self, path: Path, reader: Any):
        self.path, self.reader = path, reader
        self.conns: dict[str, list] = {}
        for c in reader.connections:
            self.conns.setdefault(c.topic, []).append(c)

    def fail(self, topic: str, problem: str) -> FormatError:
        return FormatError(self.path, f"topic {topic}: {problem}")

    def type_of(self, topic: str, want: Sequence[str]) -> str | None:
        """The topic's type, which must be one of `want`; None without the topic."""
        types = sorted({c.msgtype for c in self.conns.get(topic, [])})
        if types and (len(types) > 1 or types[0] not in want):
            raise self.fail(topic, f"type {', '.join(types)}, expected {' or '.join(want)}")
        return types[0] if types else None

    def messages(self, topic: str, msgtype: str) -> Iterator[Any]:
        for data in self.raw(topic):
            yield self.decode(data, msgtype)

    def raw(self, topic: str) -> Iterator[bytes]:
        with _damaged(self.path):
            for _, _, data in self.reader.messages(connections=self.conns[topic]):
                yield data

    def decode(self, data: bytes, msgtype: str) -> Any:
        with _damaged(self.path):
            return self.reader.deserialize(data, msgtype)

    def last(self, topic: str, msgtype: str) -> tuple[Any, int]:
        """The last message on `topic` (None without one; only it decoded) and the count."""
        last, n = None, 0
        for data in self.raw(topic):
            last, n = data, n + 1
        return (None if last is None else self.decode(last, msgtype)), n


def read_bag(
    bag: Path, frame: str, robots: list[str], names: dict[str, dict[str, str]]
) -> tuple[dict[str, Poses], GridMap | None, list[Path], str, list[str]]:
    """(trajectories, map, files read, source, notes) of `bag`; `names`:
    each robot's topic and frame names."""
    files = [bag] if bag.is_file() else sorted(p for p in bag.iterdir() if p.is_file())
    source = "mcap" if bag.is_file() else f"ros2 bag ({'sqlite3' if any(bag.glob('*.db3*')) else 'mcap'})"
    with _damaged(bag):
        reader = AnyReader([bag])
        reader.open()
    try:
        b, notes = _Bag(bag, reader), list[str]()
        # a TF topic is read on first use (a bag of Paths needs none), for every robot's pairs at once
        pairs = {
            (n[a], n[c]) for n in names.values() for a, c in (("map_frame", "odom_frame"), ("odom_frame", "base_frame"))
        }
        cache: dict[str, dict[tuple[str, str], _Track]] = {}

        def tf(topic: str) -> dict[tuple[str, str], _Track]:
            if topic not in cache:
                cache[topic] = _transforms(b, topic, pairs)
            return cache[topic]

        trajectories = {r: p for r in robots if (p := _trajectory(b, r, names[r], tf, notes)) is not None}
        if not trajectories:
            n = names[robots[0]]
            raise FormatError(
                bag,
                f"no trajectory for any of {', '.join(robots)}: looked for {n['path']}, {n['pose']}, "
                f"{n['map_frame']} -> {n['odom_frame']} on {n['tf']} (and so on per robot); "
                f"the bag has {', '.join(sorted(b.conns)) or 'no topics'}",
            )
        grid = _map(b, frame, robots, names, notes)
    finally:
        with _damaged(bag):
            reader.close()
    return trajectories, grid, files, source, notes


def _trajectory(
    b: _Bag, r: str, n: dict[str, str], tf: Callable[[str], dict[tuple[str, str], _Track]], notes: list[str]
) -> Poses | None:
    """Robot r's trajectory from the first source present; None without one (both noted)."""
    found = _from_path(b, n["path"], n["map_frame"]) if b.type_of(n["path"], [PATH]) else None
    msgtype = b.type_of(n["pose"], POSE_TYPES)
    if found is None and msgtype:
        found = _from_poses(b, n["pose"], msgtype, n["map_frame"])
    found = found or _chain(b, r, n, tf)
    if found is None:
        notes.append(
            f"{r}: no trajectory (no message on {n['path']} or {n['pose']}, no {n['map_frame']} -> "
            f"{n['odom_frame']} on {n['tf']} or {n['tf_static']}): left out"
        )
        return None
    notes.append(f"{r}: trajectory from {found[1]}")
    return found[0]


# ---------------------------------------------------------------------------
# poses


def _planar(b: _Bag, topic: str, where: str, stamp: Any, p: Any, q: Any) -> tuple[int, tuple[float, float, float]]:
    """(stamp ns, (x, y, yaw)) of a stamp, a position and a quaternion, checked."""
    if not 0 <= int(stamp.nanosec) < 1_000_000_000:
        raise b.fail(topic, f"{where}: stamp nanosec {stamp.nanosec} is not below 1e9")
    values = [float(v) for v in (p.x, p.y, q.x, q.y, q.z, q.w)]
    if not all(map(math.isfinite, values)):
        raise b.fail(topic, f"{where}: pose {values} (x y qx qy qz qw) is not finite")
    norm = math.sqrt(sum(v * v for v in values[2:]))
    if abs(norm - 1.0) > QUAT_TOLERANCE:
        raise b.fail(topic, f"{where}: quaternion {values[2:]} has norm {norm:.6g}, not a rotation")
    yaw = float(quat_to_yaw(*(v / norm for v in values[2:])))
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec), (values[0], values[1], yaw)


def _check_frame(b: _Bag, topic: str, where: str, frame_id: str, want: str, empty_ok: bool = False) -> None:
    if frame_id.lstrip("/") != want and not (empty_ok and not frame_id):
        raise b.fail(topic, f"{where}: frame_id {frame_id!r}, expected the map frame {want!r}")


def _in_order(b: _Bag, topic: str, rows: list[tuple[int, tuple]], what: str) -> tuple[Poses, str]:
    """Poses of a stream that must increase in time, exact repeats dropped (and counted)."""
    keep: list[int] = []
    for k, (ns, pose) in enumerate(rows):
        if keep and ns <= rows[keep[-1]][0]:
            j = keep[-1]
            if (ns, pose) == rows[j]:
                continue
            how = "repeats the stamp of" if ns == rows[j][0] else "is before"
            raise b.fail(topic, f"{what} {k + 1} ({ns / 1e9:.9f} s) {how} {what} {j + 1}: times must increase")
        keep.append(k)
    xyt = np.array([rows[k][1] for k in keep], dtype=np.float64).reshape(-1, 3)
    poses = Poses(t=np.array([rows[k][0] for k in keep]) / 1e9, pose=np.column_stack([xyt[:, :2], wrap(xyt[:, 2])]))
    return poses, f"{len(keep)} poses" + (
        f", {len(rows) - len(keep)} repeated dropped" if len(keep) < len(rows) else ""
    )


def _from_path(b: _Bag, topic: str, map_frame: str) -> Found | None:
    msg, n = b.last(topic, PATH)
    if msg is None:
        return None
    _check_frame(b, topic, f"message {n}", msg.header.frame_id, map_frame)
    if not msg.poses:
        raise b.fail(topic, f"the last message ({n}) is an empty Path")
    rows = []
    for k, ps in enumerate(msg.poses, 1):
        where = f"message {n}, pose {k}"
        _check_frame(b, topic, where, ps.header.frame_id, map_frame, empty_ok=True)
        rows.append(_planar(b, topic, where, ps.header.stamp, ps.pose.position, ps.pose.orientation))
    poses, counts = _in_order(b, topic, rows, f"message {n}: pose")
    return poses, f"{topic} ({PATH}, the last of {n} messages: {counts})"


def _from_poses(b: _Bag, topic: str, msgtype: str, map_frame: str) -> Found | None:
    rows = []
    for k, msg in enumerate(b.messages(topic, msgtype), 1):
        _check_frame(b, topic, f"message {k}", msg.header.frame_id, map_frame)
        pose = msg.pose.pose if msgtype == POSE_TYPES[1] else msg.pose
        rows.append(_planar(b, topic, f"message {k}", msg.header.stamp, pose.position, pose.orientation))
    if not rows:
        return None
    poses, counts = _in_order(b, topic, rows, "message")
    return poses, f"{topic} ({msgtype}, {counts})"


# ---------------------------------------------------------------------------
# the TF chain


def _transforms(b: _Bag, topic: str, pairs: set[tuple[str, str]]) -> dict[tuple[str, str], _Track]:
    """(parent, child) -> (stamps ns, poses, repeats dropped) of the wanted
    pairs on a TF topic, sorted by stamp as tf2's buffer indexes them."""
    got: dict[tuple[str, str], list] = {}
    if not b.type_of(topic, [TF_MESSAGE]):
        return {}
    for k, msg in enumerate(b.messages(topic, TF_MESSAGE), 1):
        for tr in msg.transforms:
            pair = (tr.header.frame_id.lstrip("/"), tr.child_frame_id.lstrip("/"))
            if pair in pairs:
                where, tf = f"message {k}, {pair[0]} -> {pair[1]}", tr.transform
                got.setdefault(pair, []).append(_planar(b, topic, where, tr.header.stamp, tf.translation, tf.rotation))
    out = {}
    for pair, items in got.items():
        items.sort(key=lambda item: item[0])  # stable
        kept = [items[0]]
        for item in items[1:]:
            if item[0] != kept[-1][0]:
                kept.append(item)
            elif item[1] != kept[-1][1]:
                raise b.fail(topic, f"{pair[0]} -> {pair[1]}: two transforms stamped {item[0] / 1e9:.9f} s differ")
        ns = np.array([s for s, _ in kept], dtype=np.int64)
        out[pair] = (ns, np.array([p for _, p in kept], dtype=np.float64), len(items) - len(kept))
    return out


def _chain(b: _Bag, r: str, n: dict[str, str], tf: Callable[[str], dict[tuple[str, str], _Track]]) -> Found | None:
    """map -> base_link at each map -> odom stamp within the odometry's span
    (a static map -> odom: at each odom -> base_link stamp); module docstring
    of `external_results`."""
    mo, ob = (n["map_frame"], n["odom_frame"]), (n["odom_frame"], n["base_frame"])
    tracks = [track for topic in (n["tf"], n["tf_static"]) if (track := tf(topic).get(mo)) is not None]
    if not tracks:
        return None
    if len(tracks) > 1:
        raise b.fail(n["tf"], f"{mo[0]} -> {mo[1]} is on both {n['tf']} and {n['tf_static']}")
    if ob not in tf(n["tf"]):
        raise b.fail(n["tf"], f"{r}: {mo[0]} -> {mo[1]} but no {ob[0]} -> {ob[1]} transforms")
    o_ns, o_pose, o_repeats = tf(n["tf"])[ob]
    link = f"TF {mo[0]} -> {mo[1]} -> {ob[1]}"
    m_ns, m_pose, m_repeats = tracks[0]
    if mo in tf(n["tf_static"]):  # holds at every time
        return Poses(t=o_ns / 1e9, pose=compose(m_pose[-1], o_pose)), f"{link} (static map -> odom)"
    inside = (m_ns >= o_ns[0]) & (m_ns <= o_ns[-1])
    if not inside.any():
        span = f"{o_ns[0] / 1e9:.9f} .. {o_ns[-1] / 1e9:.9f} s"
        raise b.fail(n["tf"], f"{r}: no {mo[0]} -> {mo[1]} stamp within {ob[0]} -> {ob[1]}'s {span}")
    t = m_ns[inside]
    before, after = int((m_ns < o_ns[0]).sum()), int((m_ns > o_ns[-1]).sum())
    odom_at, _ = interpolate_poses(Poses(t=o_ns / 1e9, pose=o_pose), t / 1e9)
    return Poses(t=t / 1e9, pose=compose(m_pose[inside], odom_at)), (
        f"{link} on {n['tf']} ({len(t)} poses, one per map -> odom stamp; outside the odometry's span "
        f"{before} before and {after} after dropped; {m_repeats + o_repeats} repeated transforms dropped)"
    )


# ---------------------------------------------------------------------------
# the map


def _map(b: _Bag, frame: str, robots: list[str], names: dict[str, dict[str, str]], notes: list[str]) -> GridMap | None:
    if frame == "per_robot" and len(robots) > 1:
        if have := [names[r]["map"] for r in robots if names[r]["map"] in b.conns]:
            notes.append(f"map: {', '.join(have)} not read: per-robot maps of several robots share no frame")
        return None
    topic, map_frame = names[robots[0]]["map"], names[robots[0]]["map_frame"]
    msg, count = b.last(topic, OCCUPANCY_GRID) if b.type_of(topic, [OCCUPANCY_GRID]) else (None, 0)
    if msg is None:
        notes.append(f"map: no message on {topic}")
        return None
    where = f"message {count}"
    _check_frame(b, topic, where, msg.header.frame_id, map_frame)
    info = msg.info
    _, (x, y, yaw) = _planar(
        b, topic, f"{where}: origin", msg.header.stamp, info.origin.position, info.origin.orientation
    )
    if abs(yaw) > ORIGIN_YAW_TOLERANCE:
        raise b.fail(topic, f"{where}: the origin is rotated by {math.degrees(yaw):.6g} deg; only unrotated maps")
    # float32 in the message: its shortest decimal (0.05, not 0.0500000007) is what the system was set to
    resolution = float(str(np.float32(info.resolution)))
    rows, cols = int(info.height), int(info.width)
    if not (math.isfinite(resolution) and resolution > 0) or len(msg.data) != rows * cols:
        raise b.fail(topic, f"{where}: {len(msg.data)} cells for {rows} x {cols}, resolution {resolution} (want > 0)")
    data = np.asarray(msg.data, dtype=np.int8).reshape(rows, cols)
    occ = np.full(data.shape, -1, dtype=np.int8)
    occ[(data >= 0) & (data <= FREE_MAX)] = 0
    occ[(data >= OCCUPIED_MIN) & (data <= 100)] = 1
    notes.append(f"map: the last of {count} messages on {topic}")
    return GridMap(occupancy=occ, origin=(x, y), resolution=resolution)
