"""The message types of the project's MCAP files (ROS 2 schemas, CDR
payloads): the type names, the rosbags type store with the project's own
messages (`records/msg`), and the conversions of times and headings that
every writer and reader shares (docs/mcap.md, "Canonical MCAP")."""

from __future__ import annotations

import functools
import json
import math
from pathlib import Path

import numpy as np
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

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


def metadata_json(value) -> str:
    """Metadata values are strings; structured ones are stored as sorted JSON."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"))
