"""The posegraph method's parameters: one flat frozen dataclass, with
defaults per sensor where the sensors differ.

MRCLAM-like landmark data have 67 Hz odometry and a noisy range-bearing
camera, so nodes are sparser and measurement noise larger than for a laser
robot. The fields whose default depends on the sensor default to None, "the
sensor's default" (`SENSOR_DEFAULTS`); `PosegraphParams.resolved` fills them
in once the data, and so the sensor, are known. Built with the shared strict
loader (`algorithms.params.load`): unknown keys, wrong types and negative
values are errors naming the key.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

from mrslam.core.motion_model import OdometryNoise
from mrslam.core.streams import Dataset

from .backend import SOLVERS, SolverParams
from .encounters import EncounterNoise, MergeRule
from .frontend import CommonParams
from .landmark_graph import LandmarkParams
from .laser_graph import LoopParams, SequentialParams
from .scan_match import ScanMatchParams
from .timeline import KeyframeRule

SENSORS = ("auto", "laser", "landmarks")
KERNEL_CHOICES = ("none", "huber", "cauchy")


@dataclass(frozen=True)
class PosegraphParams:
    solver: str = "batch"  # batch (Levenberg-Marquardt) or isam2 (incremental)
    sensor: str = "auto"  # auto: laser if every robot has scans, else landmarks
    odom_noise: tuple[float, float, float, float] = (0.05, 0.05, 0.05, 0.05)  # motion model a1..a4
    odom_floor: tuple[float, float, float] = (0.002, 0.002, 0.002)
    keyframe_distance: float = 0.3
    keyframe_angle: float = 0.3
    detection_kernel: str = "huber"
    detection_k: float = 1.345
    merge_min_points: int = 3
    merge_min_spread: float = 1.0
    merge_inlier: float = 0.3
    merge_window: float = 60.0
    batch_growth: float = 1.5
    max_iterations: int = 100
    landmark_kernel: str = "huber"
    landmark_k: float = 1.345

    # None: the sensor's default (SENSOR_DEFAULTS).
    keyframe_period: float | None = None
    merge_dt: float | None = None
    detection_sigma: tuple[float, float, float] | None = None  # range m, bearing rad, heading rad
    landmark_sigma: tuple[float, float] | None = None  # bearing rad, range m
    isam2_period: float | None = None
    relinearize_threshold: float | None = None
    relinearize_skip: int | None = None

    # Laser data only (not used on landmark data).
    usable_range: float = 20.0
    local_map: int = 5
    sequential_min_inliers: float = 0.4
    loop_every: int = 2
    loop_radius: float = 4.0
    loop_min_path: float = 5.0
    loop_candidates: int = 2
    loop_window_xy: float = 1.0
    loop_window_theta: float = 0.35
    loop_min_inliers: float = 0.6
    loop_max_ambiguity: float = 0.85
    loop_kernel: str = "cauchy"
    loop_k: float = 3.0
    grid: bool = True  # occupancy grid from the smoothed poses
    grid_resolution: float = 0.05

    def __post_init__(self):
        choices = {
            "solver": SOLVERS,
            "sensor": SENSORS,
            "detection_kernel": KERNEL_CHOICES,
            "landmark_kernel": KERNEL_CHOICES,
            "loop_kernel": KERNEL_CHOICES,
        }
        for name, allowed in choices.items():
            value = getattr(self, name)
            if value not in allowed:
                raise ValueError(f"{name} must be one of {', '.join(map(repr, allowed))}, got {value!r}")
        # every number here is a noise level, a count, a distance or a period
        for f in fields(self):
            value = getattr(self, f.name)
            if value is None or isinstance(value, (bool, str)):
                continue
            numbers = value if isinstance(value, tuple) else (value,)
            if any(v < 0 for v in numbers):
                raise ValueError(f"{f.name} must be >= 0, got {list(numbers) if isinstance(value, tuple) else value}")
        if self.max_iterations < 1:
            raise ValueError(f"max_iterations must be >= 1, got {self.max_iterations}")

    def resolved(self, dataset: Dataset) -> PosegraphParams:
        """These params on `dataset`: `sensor` decided from its streams and
        every field left None given that sensor's default."""
        sensor = self.sensor
        if sensor == "auto":
            sensor = "laser" if all(rs.scans is not None for rs in dataset.robots.values()) else "landmarks"
        defaults = SENSOR_DEFAULTS[sensor]
        unset = {f.name: getattr(defaults, f.name) for f in fields(defaults) if getattr(self, f.name) is None}
        return replace(self, sensor=sensor, **unset)


@dataclass(frozen=True)
class SensorDefaults:
    """The defaults of the PosegraphParams fields that depend on the sensor."""

    keyframe_period: float
    merge_dt: float
    detection_sigma: tuple[float, float, float]
    landmark_sigma: tuple[float, float]
    isam2_period: float
    relinearize_threshold: float
    relinearize_skip: int


SENSOR_DEFAULTS = {
    "laser": SensorDefaults(
        keyframe_period=math.inf,
        merge_dt=0.1,
        detection_sigma=(0.05, 0.02, 0.05),
        landmark_sigma=(0.05, 0.1),
        isam2_period=0.0,
        relinearize_threshold=0.05,
        relinearize_skip=5,
    ),
    # landmarks seen by every robot sit at the root of the Bayes tree;
    # relinearising them at iSAM2's default threshold redoes the whole tree
    "landmarks": SensorDefaults(
        keyframe_period=5.0,
        merge_dt=0.5,
        detection_sigma=(0.15, 0.05, 0.05),
        landmark_sigma=(0.05, 0.15),
        isam2_period=2.0,
        relinearize_threshold=0.1,
        relinearize_skip=10,
    ),
}


def _sensor_values(p: PosegraphParams) -> SensorDefaults:
    """The sensor-dependent fields of resolved params (none left None)."""
    values = {f.name: getattr(p, f.name) for f in fields(SensorDefaults)}
    assert all(v is not None for v in values.values()), "params not resolved"
    return SensorDefaults(**values)


def common_params(p: PosegraphParams) -> CommonParams:
    """The graph builders' shared parameters, from resolved params."""
    s = _sensor_values(p)
    r, b, h = s.detection_sigma
    return CommonParams(
        solver=p.solver,
        keyframe=KeyframeRule(
            distance=p.keyframe_distance, angle=p.keyframe_angle, period=s.keyframe_period, merge_dt=s.merge_dt
        ),
        odom_noise=OdometryNoise(*p.odom_noise),
        odom_floor=p.odom_floor,
        encounter=EncounterNoise(range=r, bearing=b, heading=h, kernel=p.detection_kernel, k=p.detection_k),
        merge=MergeRule(
            min_points=p.merge_min_points, min_spread=p.merge_min_spread, inlier=p.merge_inlier, window=p.merge_window
        ),
        period=s.isam2_period,
        batch_growth=p.batch_growth,
        solver_params=SolverParams(
            max_iterations=p.max_iterations,
            relinearize_threshold=s.relinearize_threshold,
            relinearize_skip=s.relinearize_skip,
        ),
    )


def landmark_params(p: PosegraphParams) -> LandmarkParams:
    bearing, rng = _sensor_values(p).landmark_sigma
    return LandmarkParams(bearing_sigma=bearing, range_sigma=rng, kernel=p.landmark_kernel, k=p.landmark_k)


def laser_params(p: PosegraphParams) -> tuple[ScanMatchParams, SequentialParams, LoopParams]:
    ms = ScanMatchParams(usable_range=p.usable_range)
    seq = SequentialParams(local_map=p.local_map, min_inliers=p.sequential_min_inliers)
    loop = LoopParams(
        every=p.loop_every,
        radius=p.loop_radius,
        min_path=p.loop_min_path,
        candidates=p.loop_candidates,
        window_xy=p.loop_window_xy,
        window_theta=p.loop_window_theta,
        min_inliers=p.loop_min_inliers,
        max_ambiguity=p.loop_max_ambiguity,
        kernel=p.loop_kernel,
        k=p.loop_k,
    )
    return ms, seq, loop
