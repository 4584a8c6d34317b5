"""The canonical MCAP file: one per dataset, ROS 2 message schemas. The
container and the message types are the records' (`mrslam.records`:
`mcap_types`, `mcap_writer`, `mcap_reader`, `viewer_topics`), as are a
run's estimate file (`estimates`) and an evaluation's alignment file
(`alignment`); this module writes and reads the dataset file.

Profile `ros2`, message encoding `cdr`, schema encoding `ros2msg`, schemas
registered under their full type names (`nav_msgs/msg/Odometry`), so that
evo (`evo_traj mcap`), rosbags and Foxglove read the files as they are.
Serialisation goes through the rosbags type store, the same code evo reads
with; the container is written by the `mcap` library.

Topics (see docs/mcap.md, "Canonical MCAP"):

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
(`estimates.write_trajectories`) adds the like for its frames (`/<r>/estimate_path`,
/tf from its frame to each `<r>/odom`, `/estimate/map`,
`/estimate/landmarks`), and an evaluation's alignment file
(`alignment.write_alignment`) /tf_static from `world` to the estimate's frames.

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

import re
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

import numpy as np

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
from mrslam.records.atomic import atomic_file
from mrslam.records.errors import FormatError
from mrslam.records.mcap_reader import (
    DECODE_ERRORS,
    FIELDS,
    POSE,
    ROBOT_NAME,
    TYPES,
    Topic,
    decode_topic,
    expect_type,
    poses_of,
    scan_file,
    topics_of,
    why,
)
from mrslam.records.mcap_types import LASER_SCAN, OCCUPANCY_GRID, ODOMETRY, POSE_STAMPED, typestore
from mrslam.records.mcap_writer import McapOut, occupancy_grid
from mrslam.records.viewer_topics import write_path, write_static, write_tf

from .registry import NAME_RE

REALISATION_RE = re.compile(r"^[1-9][0-9]{0,8}\Z")
METADATA_NAME = "dataset"
GROUND_TRUTH_PATH = "/{robot}/ground_truth_path"


def _write_odometry(out: McapOut, r: str, odom: Odometry) -> None:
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


def _write_scans(out: McapOut, r: str, scans: Scans) -> None:
    fields = scan_fields(scans)
    for t, ranges in zip(scans.t, scans.ranges, strict=True):
        msg = out._t[LASER_SCAN](header=out.header(t, f"{r}/laser"), ranges=ranges, **fields)
        out.write(f"/{r}/scan", LASER_SCAN, msg, t)


def _write_ground_truth(out: McapOut, r: str, gt: Poses) -> None:
    T = out._t
    for t, (x, y, th) in zip(gt.t, gt.pose, strict=True):
        msg = T[POSE_STAMPED](header=out.header(t, "world"), pose=out.pose(x, y, th))
        out.write(f"/{r}/ground_truth", POSE_STAMPED, msg, t)


def _write_landmarks(out: McapOut, r: str, obs: LandmarkObservations) -> None:
    T = out._t["mrslam_msgs/msg/LandmarkObservation"]
    for t, lid, rng, brg in zip(obs.t, obs.landmark_id, obs.range, obs.bearing, strict=True):
        msg = T(header=out.header(t, f"{r}/base_link"), landmark_id=int(lid), range=float(rng), bearing=float(brg))
        out.write(f"/{r}/landmarks", "mrslam_msgs/msg/LandmarkObservation", msg, t)


def _write_detections(out: McapOut, r: str, det: RobotDetections) -> None:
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


def _write_world(out: McapOut, ds: Dataset, t0: float) -> None:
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
        out.write("/world/map", OCCUPANCY_GRID, occupancy_grid(out, ds.grid_map, t0, "world"), t0)


def _write_dataset_frames(out: McapOut, ds: Dataset, t0: float) -> None:
    """The viewer topics of a dataset: each laser's mounting (none is
    recorded: the scans are taken at the robot's pose, so identity), the
    odometry on /tf and each ground truth as a path."""
    write_static(
        out,
        [(f"{r}/base_link", f"{r}/laser", (0.0, 0.0, 0.0)) for r in ds.robot_names() if ds.robots[r].scans is not None],
        t0,
    )
    for r in ds.robot_names():
        rs = ds.robots[r]
        write_tf(out, f"{r}/odom", f"{r}/base_link", Poses(t=rs.odom.t, pose=rs.odom.pose))
        if rs.ground_truth is not None:
            write_path(out, GROUND_TRUTH_PATH.format(robot=r), "world", rs.ground_truth)


def write_dataset(path: str | Path, ds: Dataset) -> Path:
    """Write `ds` as the canonical MCAP file at `path`, atomically."""
    path = Path(path)
    if not NAME_RE.match(ds.name):
        raise ValueError(f"dataset name {ds.name!r}: want lower-case letters, digits and _")
    store = typestore()
    with atomic_file(path) as tmp, open(tmp, "wb") as f:
        out = McapOut(f, store)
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
    contents = scan_file(path, with_messages=False)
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


def read_dataset(path: str | Path) -> Dataset:
    """Read a canonical MCAP file back into typed per-robot streams, after
    checking its CRCs, its structure and that its payloads decode as the
    types their topics carry; any problem raises FormatError."""
    path = Path(path)
    contents = scan_file(path, with_messages=True)
    if METADATA_NAME not in contents.metadata:
        raise FormatError(path, f"no {METADATA_NAME!r} metadata record (not a canonical dataset file?)")
    meta = contents.metadata[METADATA_NAME]
    robots = _check_dataset(path, meta, contents.topic_counts())
    store = typestore()
    topics = topics_of(path, contents)
    per_robot: dict[str, dict[str, dict]] = defaultdict(dict)
    for name, topic in topics.items():
        parts = name.strip("/").split("/", 1)
        if len(parts) != 2 or parts[1] not in FIELDS or parts[1] == "estimate" or not ROBOT_NAME.match(parts[0]):
            continue  # a topic this project does not define: left for other tools
        if parts[0] not in robots:
            raise FormatError(path, f"{name}: {parts[0]} is not among the robots the 'dataset' metadata lists")
        per_robot[parts[0]][parts[1]] = cols = decode_topic(store, topic, parts[1], path)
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


def _world_message(store, topic: Topic, path: Path):
    expect_type(path, topic, TYPES[topic.name])
    try:
        msg = store.deserialize_cdr(topic.payloads[0], topic.msgtype)
    except DECODE_ERRORS as exc:
        raise FormatError(path, f"{topic.name}: cannot decode {topic.msgtype} ({why(exc)})") from None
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
            pose=poses_of(c, "pose.pose.").pose,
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
        gt = poses_of(kinds["ground_truth"], "pose.")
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
