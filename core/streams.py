"""Typed, format-free per-robot data streams.

These are what every converter produces and what the canonical MCAP reader
returns: plain numpy arrays, one record per row, times in seconds on the
dataset's time axis (docs/mcap.md, "Canonical MCAP"). No algorithm ever sees a file
format; they all take a `Dataset`.

Angles are radians, lengths metres, poses (x, y, theta) with theta wrapped
to [-pi, pi).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


def robot_name(k: int) -> str:
    """The name of robot k (1, 2, ...), as every dataset spells it."""
    return f"robot{int(k)}"


def robot_number(name: str) -> int:
    """k of `robot_name(k)`."""
    return int(name.removeprefix("robot"))


def robot_names(n: int) -> list[str]:
    """The names of robots 1 .. n."""
    return [robot_name(k) for k in range(1, n + 1)]


def _as(a, dtype, ndim: int, name: str, cols: int | None = None) -> np.ndarray:
    arr = np.ascontiguousarray(a, dtype=dtype)
    if arr.ndim != ndim or (cols is not None and arr.shape[1] != cols):
        want = f"(N, {cols})" if cols is not None else "(N,)"
        raise ValueError(f"{name}: expected shape {want}, got {arr.shape}")
    return arr


def _same_length(owner: str, **arrays: np.ndarray) -> None:
    lengths = {k: len(v) for k, v in arrays.items()}
    if len(set(lengths.values())) > 1:
        raise ValueError(f"{owner}: columns differ in length: {lengths}")


@dataclass(frozen=True)
class Odometry:
    """Wheel odometry: integrated pose in the robot's own odom frame
    (`<r>/odom`, starting where the odometry starts) and, where the source
    has it, the twist (v, omega); NaN where unknown."""

    t: np.ndarray
    pose: np.ndarray
    twist: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "t", _as(self.t, np.float64, 1, "odom.t"))
        object.__setattr__(self, "pose", _as(self.pose, np.float64, 2, "odom.pose", 3))
        object.__setattr__(self, "twist", _as(self.twist, np.float64, 2, "odom.twist", 2))
        _same_length("odom", t=self.t, pose=self.pose, twist=self.twist)

    def __len__(self) -> int:
        return len(self.t)


@dataclass(frozen=True)
class Scans:
    """Planar laser scans, all with the same beam geometry. `ranges` holds
    float32 metres; a beam with no return holds +inf (ROS convention);
    readings at or above `range_max` mean the same. The beam geometry is
    held at float32 precision, as sensor_msgs/LaserScan stores it, so that a
    round trip through MCAP is exact."""

    t: np.ndarray
    ranges: np.ndarray
    angle_min: float
    angle_increment: float
    range_min: float
    range_max: float

    def __post_init__(self):
        object.__setattr__(self, "t", _as(self.t, np.float64, 1, "scans.t"))
        object.__setattr__(self, "ranges", _as(self.ranges, np.float32, 2, "scans.ranges"))
        for name in ("angle_min", "angle_increment", "range_min", "range_max"):
            object.__setattr__(self, name, float(np.float32(getattr(self, name))))
        _same_length("scans", t=self.t, ranges=self.ranges)

    @property
    def n_beams(self) -> int:
        return int(self.ranges.shape[1])

    @property
    def angles(self) -> np.ndarray:
        return self.angle_min + self.angle_increment * np.arange(self.n_beams)

    def __len__(self) -> int:
        return len(self.t)


@dataclass(frozen=True)
class Poses:
    """Timed planar poses (ground truth, in the `world` frame)."""

    t: np.ndarray
    pose: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "t", _as(self.t, np.float64, 1, "poses.t"))
        object.__setattr__(self, "pose", _as(self.pose, np.float64, 2, "poses.pose", 3))
        _same_length("poses", t=self.t, pose=self.pose)

    def __len__(self) -> int:
        return len(self.t)


@dataclass(frozen=True)
class LandmarkObservations:
    """Range-bearing observations of landmarks with known ids."""

    t: np.ndarray
    landmark_id: np.ndarray
    range: np.ndarray
    bearing: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "t", _as(self.t, np.float64, 1, "landmarks.t"))
        object.__setattr__(self, "landmark_id", _as(self.landmark_id, np.int64, 1, "landmarks.landmark_id"))
        object.__setattr__(self, "range", _as(self.range, np.float64, 1, "landmarks.range"))
        object.__setattr__(self, "bearing", _as(self.bearing, np.float64, 1, "landmarks.bearing"))
        _same_length("landmarks", t=self.t, landmark_id=self.landmark_id, range=self.range, bearing=self.bearing)

    def __len__(self) -> int:
        return len(self.t)


@dataclass(frozen=True)
class RobotDetections:
    """Observations of another robot: its 1-based index (robotK -> K), range,
    bearing, and its heading relative to the observer's heading (NaN where
    the sensor does not measure it)."""

    t: np.ndarray
    robot: np.ndarray
    range: np.ndarray
    bearing: np.ndarray
    heading: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "t", _as(self.t, np.float64, 1, "detections.t"))
        object.__setattr__(self, "robot", _as(self.robot, np.int64, 1, "detections.robot"))
        object.__setattr__(self, "range", _as(self.range, np.float64, 1, "detections.range"))
        object.__setattr__(self, "bearing", _as(self.bearing, np.float64, 1, "detections.bearing"))
        object.__setattr__(self, "heading", _as(self.heading, np.float64, 1, "detections.heading"))
        _same_length(
            "detections", t=self.t, robot=self.robot, range=self.range, bearing=self.bearing, heading=self.heading
        )

    def __len__(self) -> int:
        return len(self.t)


@dataclass(frozen=True)
class LandmarkMap:
    """True landmark positions in the `world` frame, with their standard
    deviations where the source gives them (else 0)."""

    landmark_id: np.ndarray
    xy: np.ndarray
    sd: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "landmark_id", _as(self.landmark_id, np.int64, 1, "landmark_map.landmark_id"))
        object.__setattr__(self, "xy", _as(self.xy, np.float64, 2, "landmark_map.xy", 2))
        object.__setattr__(self, "sd", _as(self.sd, np.float64, 2, "landmark_map.sd", 2))
        _same_length("landmark_map", landmark_id=self.landmark_id, xy=self.xy, sd=self.sd)

    def __len__(self) -> int:
        return len(self.landmark_id)


@dataclass(frozen=True)
class GridMap:
    """A ground-truth occupancy grid in the `world` frame: `occupancy[row,
    col]` is 1 for occupied, 0 for free, -1 for unknown; cell (0, 0) has its
    lower-left corner at `origin` (x, y), rows grow along +y."""

    occupancy: np.ndarray
    origin: tuple[float, float]
    resolution: float

    def __post_init__(self):
        object.__setattr__(self, "occupancy", _as(self.occupancy, np.int8, 2, "grid.occupancy"))


@dataclass
class RobotStreams:
    """Everything one robot recorded. Streams a robot does not have are None."""

    name: str
    odom: Odometry
    scans: Scans | None = None
    ground_truth: Poses | None = None
    landmarks: LandmarkObservations | None = None
    detections: RobotDetections | None = None

    @property
    def index(self) -> int:
        """robotK -> K."""
        return robot_number(self.name)


@dataclass
class Dataset:
    """One dataset on a common time axis: robots `robot1` ... `robotK`."""

    name: str
    robots: dict[str, RobotStreams]
    landmark_map: LandmarkMap | None = None
    grid_map: GridMap | None = None
    metadata: dict[str, str] = field(default_factory=dict)

    def robot_names(self) -> list[str]:
        return sorted(self.robots, key=robot_number)

    @property
    def realisation(self) -> int:
        """Which data realisation the dataset is (1 unless its metadata says;
        the canonical MCAP reader checks the value)."""
        return int(self.metadata.get("realisation", 1))
