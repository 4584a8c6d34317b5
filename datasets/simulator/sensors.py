"""Sensor models: each turns true poses into one noisy stream.

Every function takes the true poses at its own sample times and its own
`numpy.random.Generator`, and draws its noise for the whole run in one
go, so that a stream depends only on its seed and its configuration.
All sensors sit at the robot's centre, aligned with its heading.

Angles are radians, bearings counter-clockwise from the robot's x axis,
wrapped to [-pi, pi).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mrslam.core.motion_model import OdometryNoise, corrupt_steps, decompose, recompose
from mrslam.core.se2 import integrate
from mrslam.core.streams import LandmarkObservations, Odometry, Poses, RobotDetections, Scans

from .raycast import cast_scans, lines_clear
from .routes import wrap
from .world import World


@dataclass(frozen=True)
class OdometryConfig:
    rate: float = 20.0
    # Thrun's odometry motion model (Probabilistic Robotics, table 5.6) with
    # standard deviations: sd_rot = a1|rot| + a2 trans,
    # sd_trans = a3 trans + a4 (|rot1| + |rot2|).
    a1: float = 0.05
    a2: float = 0.01
    a3: float = 0.05
    a4: float = 0.01
    # Below this translation the heading of travel is meaningless; the whole
    # rotation is then taken as rot2 (turning in place).
    min_trans: float = 1e-4

    @property
    def noise(self) -> OdometryNoise:
        return OdometryNoise(self.a1, self.a2, self.a3, self.a4, self.min_trans)


@dataclass(frozen=True)
class LaserConfig:
    rate: float = 10.0
    fov: float = math.pi
    beams: int = 181
    range_min: float = 0.02
    range_max: float = 5.6
    range_sd: float = 0.01
    dropout: float = 0.0  # probability that a beam returns nothing

    @property
    def angles(self) -> np.ndarray:
        return -self.fov / 2.0 + self.angle_increment * np.arange(self.beams)

    @property
    def angle_increment(self) -> float:
        return self.fov / (self.beams - 1)


@dataclass(frozen=True)
class LandmarkSensorConfig:
    rate: float = 5.0
    fov: float = math.pi
    range_min: float = 0.1
    range_max: float = 4.0
    range_sd: float = 0.05
    bearing_sd: float = math.radians(2.0)
    p_miss: float = 0.1


@dataclass(frozen=True)
class DetectorConfig:
    rate: float = 5.0
    fov: float = math.pi
    range_min: float = 0.1
    range_max: float = 4.0
    range_sd: float = 0.05
    bearing_sd: float = math.radians(2.0)
    heading_sd: float = math.radians(5.0)
    measures_heading: bool = True
    p_miss: float = 0.1
    off_before: float = 0.0  # s: no detection before (the detector is off)


@dataclass(frozen=True)
class MocapConfig:
    rate: float = 100.0
    xy_sd: float = 0.001
    yaw_sd: float = math.radians(0.1)
    dropout: float = 0.0  # fraction of frames lost to marker occlusion
    dropout_frames: int = 5  # frames per occlusion burst


def sample_times(rate: float, duration: float, phase: float = 0.0) -> np.ndarray:
    """k / rate + phase for every sample inside [0, duration]."""
    n = int(math.floor((duration - phase) * rate + 1e-9)) + 1
    return phase + np.arange(max(n, 0)) / rate


# ---------------------------------------------------------------------------
# odometry


def odometry(t: np.ndarray, true_poses: np.ndarray, cfg: OdometryConfig, rng: np.random.Generator) -> Odometry:
    """Noisy integrated odometry starting at (0, 0, 0) in the odom frame.
    The twist at sample k is the mean velocity over (t_{k-1}, t_k] implied
    by the noisy increment, as a wheel-encoder driver reports it (0 at the
    first sample)."""
    steps = decompose(true_poses[:-1], true_poses[1:], cfg.min_trans)
    r1, tr, r2 = corrupt_steps(*steps, cfg.noise, rng)
    pose = integrate(np.zeros(3), recompose(r1, tr, r2))
    dt = np.diff(t)
    turn = r1 + r2
    twist = np.zeros((len(t), 2))
    # Arc length, not chord: a constant-twist arc over dt then covers the
    # noisy translation exactly (np.sinc(x) = sin(pi x) / (pi x)).
    twist[1:, 0] = tr / (dt * np.sinc(turn / (2.0 * np.pi)))
    twist[1:, 1] = turn / dt
    return Odometry(t=t, pose=pose, twist=twist)


# ---------------------------------------------------------------------------
# laser


def laser(
    t: np.ndarray,
    true_poses: np.ndarray,
    cfg: LaserConfig,
    world: World,
    rng: np.random.Generator,
    moving: np.ndarray | None = None,
) -> tuple[Scans, np.ndarray]:
    """Noisy scans and the true ranges they came from. `moving` (K, R, 3)
    are circles present at each scan only (other robots)."""
    if moving is None:
        moving = np.zeros((len(t), 0, 3))
    true = cast_scans(
        np.ascontiguousarray(true_poses),
        cfg.angles,
        cfg.range_max,
        world.segments,
        world.circles,
        np.ascontiguousarray(moving, dtype=np.float64),
    )
    noise = rng.standard_normal(true.shape) * cfg.range_sd
    lost = rng.random(true.shape) < cfg.dropout
    ranges = true + noise
    ranges[lost | (ranges >= cfg.range_max) | ~np.isfinite(true)] = np.inf
    # Noise must not push a close return below what the device can report.
    ranges = np.maximum(ranges, cfg.range_min)
    scans = Scans(
        t=t,
        ranges=ranges.astype(np.float32),
        angle_min=float(-cfg.fov / 2.0),
        angle_increment=float(cfg.angle_increment),
        range_min=cfg.range_min,
        range_max=cfg.range_max,
    )
    return scans, true


# ---------------------------------------------------------------------------
# landmarks and robots


def _in_view(rel_range: np.ndarray, rel_bearing: np.ndarray, fov: float, rmin: float, rmax: float):
    return (rel_range >= rmin) & (rel_range <= rmax) & (np.abs(rel_bearing) <= fov / 2.0)


def relative(observer: np.ndarray, target_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Range and bearing of target points as seen from observer poses
    (broadcasting over leading axes)."""
    dx = target_xy[..., 0] - observer[..., 0]
    dy = target_xy[..., 1] - observer[..., 1]
    return np.hypot(dx, dy), wrap(np.arctan2(dy, dx) - observer[..., 2])


def landmark_sensor(
    t: np.ndarray, true_poses: np.ndarray, cfg: LandmarkSensorConfig, world: World, rng: np.random.Generator
) -> LandmarkObservations:
    """Range-bearing observations of every landmark in range, in the field of
    view and in line of sight, each missed with probability `p_miss`."""
    n_t, n_l = len(t), len(world.landmark_ids)
    noise = rng.standard_normal((n_t, n_l, 2))
    missed = rng.random((n_t, n_l)) < cfg.p_miss
    rng_, brg = relative(true_poses[:, None, :], world.landmark_xy[None, :, :])
    cand = _in_view(rng_, brg, cfg.fov, cfg.range_min, cfg.range_max) & ~missed
    ti, li = np.nonzero(cand)
    clear = lines_clear(
        np.ascontiguousarray(true_poses[ti, :2]),
        np.ascontiguousarray(world.landmark_xy[li]),
        world.segments,
        world.circles,
    )
    ti, li = ti[clear], li[clear]
    return LandmarkObservations(
        t=t[ti],
        landmark_id=world.landmark_ids[li],
        range=rng_[ti, li] + cfg.range_sd * noise[ti, li, 0],
        bearing=wrap(brg[ti, li] + cfg.bearing_sd * noise[ti, li, 1]),
    )


def robot_detector(
    t: np.ndarray,
    true_poses: np.ndarray,
    others: dict[int, np.ndarray],
    cfg: DetectorConfig,
    world: World,
    rng: np.random.Generator,
) -> RobotDetections:
    """Range, bearing and relative heading of each other robot (index ->
    its true poses at the same times) in range, in view and in line of
    sight of the walls and obstacles; robots do not hide one another."""
    idx = np.array(sorted(others), dtype=np.int64)
    n_t, n_r = len(t), len(idx)
    target = np.stack([others[k] for k in idx], axis=1) if n_r else np.zeros((n_t, 0, 3))
    noise = rng.standard_normal((n_t, n_r, 3))
    missed = rng.random((n_t, n_r)) < cfg.p_miss
    rng_, brg = relative(true_poses[:, None, :], target[..., :2])
    hdg = wrap(target[..., 2] - true_poses[:, None, 2])
    # every sample's noise is drawn above, so that off_before blanks detections
    # without changing the noise of the others
    cand = _in_view(rng_, brg, cfg.fov, cfg.range_min, cfg.range_max) & ~missed & (t >= cfg.off_before)[:, None]
    ti, ri = np.nonzero(cand)
    clear = lines_clear(
        np.ascontiguousarray(true_poses[ti, :2]),
        np.ascontiguousarray(target[ti, ri, :2]),
        world.segments,
        world.circles,
    )
    ti, ri = ti[clear], ri[clear]
    heading = (
        wrap(hdg[ti, ri] + cfg.heading_sd * noise[ti, ri, 2]) if cfg.measures_heading else np.full(len(ti), np.nan)
    )
    return RobotDetections(
        t=t[ti],
        robot=idx[ri],
        range=rng_[ti, ri] + cfg.range_sd * noise[ti, ri, 0],
        bearing=wrap(brg[ti, ri] + cfg.bearing_sd * noise[ti, ri, 1]),
        heading=heading,
    )


# ---------------------------------------------------------------------------
# motion capture


def motion_capture(t: np.ndarray, true_poses: np.ndarray, cfg: MocapConfig, rng: np.random.Generator) -> Poses:
    """Ground truth as a motion-capture system records it: millimetre noise
    and, optionally, bursts of frames lost to occluded markers."""
    noise = rng.standard_normal((len(t), 3)) * (cfg.xy_sd, cfg.xy_sd, cfg.yaw_sd)
    starts = rng.random(len(t)) < cfg.dropout / max(cfg.dropout_frames, 1)
    lost = np.zeros(len(t), dtype=bool)
    for k in np.nonzero(starts)[0]:
        lost[k : k + cfg.dropout_frames] = True
    pose = true_poses + noise
    pose[:, 2] = wrap(pose[:, 2])
    return Poses(t=t[~lost], pose=pose[~lost])
