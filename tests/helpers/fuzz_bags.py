"""ROS 1 bags for the fuzz suite: the seed recording, and well-formed bags
whose values and stamps are drawn (NaN, inf, 1e308, stamps reversed,
repeated or zero), which byte damage alone would hardly produce."""

from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np
from hypothesis import strategies as st
from rosbags.rosbag1 import Writer

from mrslam.core.streams import Dataset, Odometry, Poses, RobotStreams, Scans
from mrslam.datasets.rosbag_vicon import LANDMARK_OBS, LASER_SCAN, ODOMETRY, ROBOT_DETECTION, ros1_typestore
from mrslam.datasets.rosbag_vicon_writer import write_rosbag_vicon

EPOCH = 1_500_000_000.0
BAG_NS = 10**18  # record times: increasing from here, whatever the header stamps say


def toy_bags(folder: Path) -> dict[str, bytes]:
    """robot1.bag and robot2.bag of a 2 s recording, as bytes; the frames
    of the fuzz seed's Vicon CSV (1..5 at 100 Hz) fall inside it."""
    rng = np.random.default_rng(3)
    robots = {}
    for k in (1, 2):
        t = np.arange(6) * 0.2
        pose = np.column_stack([t, -t, np.linspace(-1, 1, 6)])
        ranges = rng.uniform(0.1, 5.0, (4, 5)).astype(np.float32)
        ranges[1, 2] = np.inf
        robots[f"robot{k}"] = RobotStreams(
            name=f"robot{k}",
            odom=Odometry(t=t, pose=pose, twist=rng.normal(size=(6, 2))),
            scans=Scans(
                t=np.arange(4) * 0.3,
                ranges=ranges,
                angle_min=-math.pi / 2,
                angle_increment=math.pi / 4,
                range_min=0.02,
                range_max=5.6,
            ),
            ground_truth=Poses(t=np.arange(5) * 0.01, pose=np.zeros((5, 3))),
        )
    write_rosbag_vicon(folder, Dataset(name="toy", robots=robots), epoch=EPOCH, vicon_rate=100.0)
    return {f"robot{k}.bag": (folder / f"robot{k}.bag").read_bytes() for k in (1, 2)}


VALUES = st.one_of(
    st.floats(-10, 10),
    st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 0.0, -0.0]),
)
STAMPS = st.one_of(
    st.integers(BAG_NS - 10**9, BAG_NS + 10**9),
    st.sampled_from([0, 1, BAG_NS, 2**63 - 1]),
)


@st.composite
def recording(draw) -> dict:
    """Messages per topic: (header stamp in ns, values)."""

    def messages(width: int, max_size: int = 5):
        return draw(st.lists(st.tuples(STAMPS, st.lists(VALUES, min_size=width, max_size=width)), max_size=max_size))

    beams = draw(st.integers(1, 4))
    return {
        "odom": messages(5, 6) or [(BAG_NS, [0.0] * 5)],
        "scan": messages(4 + beams),
        "landmarks": messages(2),
        "detections": messages(3),
        "landmark_ids": draw(st.lists(st.integers(-(2**31), 2**31 - 1), min_size=5, max_size=5)),
    }


def _header(store, stamp_ns: int, frame: str):
    T = store.types
    stamp_ns = min(max(stamp_ns, 0), 2**63 - 1)
    return T["std_msgs/msg/Header"](
        seq=0,
        stamp=T["builtin_interfaces/msg/Time"](sec=min(stamp_ns // 10**9, 2**31 - 1), nanosec=stamp_ns % 10**9),
        frame_id=frame,
    )


def _odom(store, stamp: int, v: list[float]):
    T = store.types
    v3 = T["geometry_msgs/msg/Vector3"]
    half = v[2] / 2
    return T[ODOMETRY](
        header=_header(store, stamp, "odom"),
        child_frame_id="base_link",
        pose=T["geometry_msgs/msg/PoseWithCovariance"](
            pose=T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](x=v[0], y=v[1], z=0.0),
                orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(half), w=math.cos(half))
                if math.isfinite(half)
                else T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=v[2], w=v[2]),
            ),
            covariance=np.zeros(36),
        ),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](
            twist=T["geometry_msgs/msg/Twist"](linear=v3(x=v[3], y=0.0, z=0.0), angular=v3(x=0.0, y=0.0, z=v[4])),
            covariance=np.zeros(36),
        ),
    )


def _float32(x: float) -> float:
    """`x` as a LaserScan float32 field holds it (1e308 becomes inf)."""
    with np.errstate(over="ignore"):
        return float(np.float32(x))


def _scan(store, stamp: int, v: list[float]):
    v = [_float32(x) for x in v]
    with np.errstate(all="ignore"):
        angle_max = _float32(v[0] + v[1] * (len(v) - 5))
    return store.types[LASER_SCAN](
        header=_header(store, stamp, "laser"),
        angle_min=v[0],
        angle_max=angle_max,
        angle_increment=v[1],
        time_increment=0.0,
        scan_time=0.0,
        range_min=0.0,
        range_max=v[2],
        ranges=np.array(v[4:], dtype=np.float32),
        intensities=np.zeros(0, dtype=np.float32),
    )


def _landmark(store, stamp: int, v: list[float], lid: int):
    return store.types[LANDMARK_OBS](
        header=_header(store, stamp, "base_link"), landmark_id=lid, range=v[0], bearing=v[1]
    )


def _detection(store, stamp: int, v: list[float]):
    return store.types[ROBOT_DETECTION](
        header=_header(store, stamp, "base_link"),
        observed_robot="robot2",
        observed_index=2,
        range=v[0],
        bearing=v[1],
        relative_heading=v[2],
    )


@functools.cache
def _store():
    return ros1_typestore()


def odom_bag(path: Path) -> Path:
    """A bag with only /odom: two messages, 0.1 s apart, from `BAG_NS`."""
    write_recording(path, {"odom": [(BAG_NS, [0.0] * 5), (BAG_NS + 10**8, [0.1, 0, 0, 0, 0])]})
    return path


def write_recording(path: Path, rec: dict) -> None:
    """One bag of `recording()`: record times increase, header stamps are drawn."""
    store = _store()
    ids = iter(rec.get("landmark_ids", ()))

    def landmark(store, stamp: int, v: list[float]):
        return _landmark(store, stamp, v, next(ids))

    makers = {
        "/odom": (ODOMETRY, rec.get("odom"), _odom),
        "/scan": (LASER_SCAN, rec.get("scan"), _scan),
        "/landmarks": (LANDMARK_OBS, rec.get("landmarks"), landmark),
        "/robot_detections": (ROBOT_DETECTION, rec.get("detections"), _detection),
    }
    k = 0
    with Writer(path) as w:
        for topic, (msgtype, msgs, make) in makers.items():
            if not msgs:
                continue
            conn = w.add_connection(topic, msgtype, typestore=store)
            for stamp, values in msgs:
                k += 1
                w.write(conn, BAG_NS + k, store.serialize_ros1(make(store, stamp, values), msgtype))
