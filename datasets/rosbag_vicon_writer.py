"""Writing a VICON-lab recording (`write_rosbag_vicon`): one ROS 1 bag
per robot and the Vicon CSV of ground truth, in the layout
`rosbag_vicon.read_rosbag_vicon` reads; the files appear whole."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from rosbags.rosbag1 import Writer

if TYPE_CHECKING:
    from rosbags.interfaces import Connection

from mrslam.core.streams import (
    Dataset,
    LandmarkObservations,
    Odometry,
    Poses,
    RobotDetections,
    Scans,
    robot_name,
)
from mrslam.records.atomic import atomic_files
from mrslam.records.mcap_types import yaw_to_quat

from .rosbag_vicon import (
    DEFAULT_EPOCH,
    LANDMARK_ARRAY,
    LANDMARK_OBS,
    LASER_SCAN,
    OCCUPANCY_GRID,
    ODOMETRY,
    ROBOT_DETECTION,
    TOPICS,
    VICON_FILE,
    WORLD_LANDMARKS,
    WORLD_MAP,
    _robot_names,
    ros1_typestore,
)
from .vicon_csv import write_vicon_csv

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
