"""Sensor models: limits, occlusion and noise statistics.

Statistical checks use N >= 2000 residuals and accept a sample standard
deviation within 10 % of the configured one (for N = 2000 its own
standard error is about 1.6 %, so a correct model fails with odds far
below one in a million); means must lie within 5 standard errors of 0.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from mrslam.core.motion_model import decompose, recompose, step_sigmas
from mrslam.core.se2 import integrate
from mrslam.datasets.simulator.routes import wrap
from mrslam.datasets.simulator.sensors import (
    DetectorConfig,
    LandmarkSensorConfig,
    LaserConfig,
    MocapConfig,
    OdometryConfig,
    landmark_sensor,
    laser,
    motion_capture,
    odometry,
    robot_detector,
    sample_times,
)
from mrslam.datasets.simulator.world import build_world


def odometry_increments(poses, min_trans):
    return np.stack(decompose(poses[:-1], poses[1:], min_trans), axis=1)


STD_TOL = 0.10


def assert_standard_normal(z: np.ndarray, what: str) -> None:
    z = np.asarray(z, dtype=np.float64).ravel()
    assert len(z) >= 2000, f"{what}: only {len(z)} samples"
    assert abs(z.std(ddof=1) - 1.0) < STD_TOL, f"{what}: normalised std {z.std(ddof=1):.3f}"
    assert abs(z.mean()) < 5.0 / math.sqrt(len(z)), f"{what}: mean {z.mean():.4f}"


def rng(seed=0):
    return np.random.default_rng(seed)


def room(**extra):
    """A 10 x 10 m room centred on the origin, 0.1 m walls (faces at +-4.95)."""
    spec = {
        "bounds": [-6, -6, 6, 6],
        "walls": [{"points": [[-5, -5], [5, -5], [5, 5], [-5, 5], [-5, -5]], "thickness": 0.1}],
    }
    spec.update(extra)
    return build_world(spec)


def curvy_path(n: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """True poses of a robot driving at 0.3 m/s with a varying turn rate,
    including stretches of turning in place."""
    t = np.arange(n) * dt
    v = np.where((t % 20) < 15, 0.3, 0.0)
    w = 0.6 * np.sin(0.3 * t) + np.where(v == 0, 0.8, 0.0)
    th = np.concatenate([[0.0], np.cumsum(w[:-1] * dt)])
    x = np.concatenate([[0.0], np.cumsum(v[:-1] * dt * np.cos(th[:-1] + 0.5 * w[:-1] * dt))])
    y = np.concatenate([[0.0], np.cumsum(v[:-1] * dt * np.sin(th[:-1] + 0.5 * w[:-1] * dt))])
    return t, np.column_stack([x, y, wrap(th)])


# ---------------------------------------------------------------------------
# odometry


def test_odometry_starts_at_the_origin_of_its_frame_and_follows_the_motion():
    t, truth = curvy_path(400, 0.05)
    truth = truth + [3.0, -2.0, 0.0]
    cfg = OdometryConfig(rate=20, a1=0, a2=0, a3=0, a4=0)
    od = odometry(t, truth, cfg, rng())
    assert od.pose[0].tolist() == [0.0, 0.0, 0.0]
    # Noise-free odometry is the true path expressed from its start.
    np.testing.assert_allclose(od.pose[:, :2], truth[:, :2] - truth[0, :2], atol=1e-9)
    np.testing.assert_allclose(wrap(od.pose[:, 2] - truth[:, 2]), 0.0, atol=1e-9)


def test_odometry_twist_integrates_back_to_the_increments():
    t, truth = curvy_path(200, 0.05)
    od = odometry(t, truth, OdometryConfig(), rng())
    inc = odometry_increments(od.pose, 1e-4)
    np.testing.assert_allclose(od.twist[1:, 1] * 0.05, wrap(inc[:, 0] + inc[:, 2]), atol=1e-9)
    assert od.twist[0].tolist() == [0.0, 0.0]
    assert (od.twist[1:, 0] >= 0).all()


def test_odometry_noise_matches_the_motion_model_sigmas():
    t, truth = curvy_path(6000, 0.05)
    cfg = OdometryConfig(rate=20, a1=0.1, a2=0.05, a3=0.08, a4=0.02)
    od = odometry(t, truth, cfg, rng(3))
    true_inc = odometry_increments(truth, cfg.min_trans)
    noisy_inc = odometry_increments(od.pose, cfg.min_trans)
    sd = np.stack(step_sigmas(*true_inc.T, cfg.noise), axis=1)
    moving = true_inc[:, 1] > 1e-3
    for k, name in enumerate(["rot1", "trans", "rot2"]):
        use = moving & (sd[:, k] > 0)
        assert_standard_normal(wrap(noisy_inc[use, k] - true_inc[use, k]) / sd[use, k], name)


def test_turning_in_place_puts_the_whole_rotation_in_rot2():
    inc = odometry_increments(np.array([[1.0, 1.0, 0.0], [1.0, 1.0, 0.5]]), 1e-4)
    assert inc.tolist() == [[0.0, 0.0, 0.5]]
    assert integrate(np.array([1.0, 1.0, 0.0]), recompose(*inc.T))[-1].tolist() == [1.0, 1.0, 0.5]


# ---------------------------------------------------------------------------
# laser


def test_laser_ranges_match_the_walls_within_noise_and_respect_the_limits():
    w = room()
    cfg = LaserConfig(fov=math.pi, beams=181, range_max=4.5, range_sd=0.0)
    t = np.array([0.0])
    scans, true = laser(t, np.array([[1.0, 0.0, 0.0]]), cfg, w, rng())
    r = scans.ranges[0]
    assert r[90] == pytest.approx(3.95, abs=1e-5)  # straight ahead
    assert r[70] == pytest.approx(3.95 / math.cos(math.radians(20)), abs=1e-5)
    assert np.isinf(r[0]) and np.isinf(r[180])  # side walls at 4.95 m: beyond range_max
    assert scans.angle_min == pytest.approx(-math.pi / 2) and scans.n_beams == 181
    assert scans.range_max == pytest.approx(4.5)


def test_laser_range_noise_and_dropouts_match_the_configuration():
    w = room()
    cfg = LaserConfig(fov=math.radians(270), beams=271, range_max=10.0, range_sd=0.03, dropout=0.05)
    t = sample_times(10, 2.0)
    poses = np.column_stack([np.linspace(-1, 1, len(t)), np.zeros(len(t)), np.linspace(0, 1, len(t))])
    scans, true = laser(t, poses, cfg, w, rng(7))
    lost = ~np.isfinite(scans.ranges)
    n = lost.size
    assert abs(lost.mean() - 0.05) < 5 * math.sqrt(0.05 * 0.95 / n)
    ok = ~lost
    assert_standard_normal((scans.ranges[ok].astype(np.float64) - true[ok]) / 0.03, "laser range")


# ---------------------------------------------------------------------------
# landmarks


def test_landmark_behind_a_wall_is_not_seen_and_one_in_front_is():
    w = build_world(
        {
            "bounds": [-1, -3, 8, 3],
            "walls": [{"points": [[3, -1], [3, 1]], "thickness": 0.1}],
            "landmarks": [{"id": 1, "xy": [5.0, 0.0]}, {"id": 2, "xy": [2.0, 1.5]}],
        }
    )
    cfg = LandmarkSensorConfig(range_max=6.0, p_miss=0.0)
    t = sample_times(5, 2.0)
    obs = landmark_sensor(t, np.zeros((len(t), 3)), cfg, w, rng())
    assert set(obs.landmark_id.tolist()) == {2}
    assert len(obs) == len(t)


def test_pole_landmark_is_seen_although_it_is_a_solid_obstacle():
    w = build_world({"bounds": [-1, -3, 8, 3], "circles": [{"center": [2, 0], "radius": 0.05, "landmark": 4}]})
    obs = landmark_sensor(np.array([0.0]), np.zeros((1, 3)), LandmarkSensorConfig(p_miss=0.0), w, rng())
    assert obs.landmark_id.tolist() == [4]


def test_landmarks_outside_the_field_of_view_or_range_are_not_seen():
    w = build_world(
        {
            "bounds": [-9, -9, 9, 9],
            "landmarks": [
                {"id": 1, "xy": [0.0, 2.0]},
                {"id": 2, "xy": [-2.0, 0.0]},
                {"id": 3, "xy": [7.0, 0.0]},
                {"id": 4, "xy": [2.0, -1.0]},
            ],
        }
    )
    cfg = LandmarkSensorConfig(fov=math.radians(120), range_max=5.0, p_miss=0.0)
    obs = landmark_sensor(np.array([0.0]), np.zeros((1, 3)), cfg, w, rng())
    assert obs.landmark_id.tolist() == [4]


def test_landmark_noise_and_missed_detections_match_the_configuration():
    xy = [[2.0, 0.5], [3.0, -1.0], [1.5, 1.5], [4.0, 0.0]]
    w = build_world({"bounds": [-1, -3, 6, 3], "landmarks": [{"id": i + 1, "xy": p} for i, p in enumerate(xy)]})
    cfg = LandmarkSensorConfig(rate=50, range_max=5.0, range_sd=0.04, bearing_sd=math.radians(1.5), p_miss=0.2)
    t = sample_times(50, 20.0)
    obs = landmark_sensor(t, np.zeros((len(t), 3)), cfg, w, rng(11))
    n_possible = len(t) * len(xy)
    assert abs(1 - len(obs) / n_possible - 0.2) < 5 * math.sqrt(0.2 * 0.8 / n_possible)
    lm = np.asarray(xy)[obs.landmark_id - 1]
    assert_standard_normal((obs.range - np.hypot(lm[:, 0], lm[:, 1])) / 0.04, "landmark range")
    assert_standard_normal(wrap(obs.bearing - np.arctan2(lm[:, 1], lm[:, 0])) / math.radians(1.5), "landmark bearing")


# ---------------------------------------------------------------------------
# robot detections


def facing_pair(n):
    a = np.tile([0.0, 0.0, 0.0], (n, 1))
    b = np.tile([3.0, 0.5, math.pi - 0.2], (n, 1))
    return a, b


def test_robot_behind_a_wall_is_not_detected():
    w = build_world({"bounds": [-1, -3, 5, 3], "walls": [{"points": [[1.5, -1], [1.5, 1]], "thickness": 0.1}]})
    t = sample_times(5, 4.0)
    a, b = facing_pair(len(t))
    det = robot_detector(t, a, {2: b}, DetectorConfig(range_max=5.0, p_miss=0.0), w, rng())
    assert len(det) == 0
    # Control: the same pair without the wall sees each other every time.
    open_field = build_world({"bounds": [-1, -3, 5, 3]})
    det = robot_detector(t, a, {2: b}, DetectorConfig(range_max=5.0, p_miss=0.0), open_field, rng())
    assert len(det) == len(t) and set(det.robot.tolist()) == {2}


def test_robot_out_of_range_or_behind_the_observer_is_not_detected():
    w = build_world({"bounds": [-9, -9, 9, 9]})
    t = np.array([0.0, 1.0])
    a = np.zeros((2, 3))
    others = {2: np.array([[6.0, 0.0, 0.0], [-2.0, 0.0, 0.0]])}
    det = robot_detector(t, a, others, DetectorConfig(fov=math.pi, range_max=5.0, p_miss=0.0), w, rng())
    assert len(det) == 0


def test_detection_noise_matches_the_configuration():
    w = build_world({"bounds": [-1, -3, 5, 3]})
    cfg = DetectorConfig(rate=50, range_max=5.0, range_sd=0.05, bearing_sd=0.03, heading_sd=0.08, p_miss=0.0)
    t = sample_times(50, 60.0)
    a, b = facing_pair(len(t))
    det = robot_detector(t, a, {2: b}, cfg, w, rng(5))
    assert len(det) == len(t)
    assert_standard_normal((det.range - math.hypot(3.0, 0.5)) / 0.05, "detection range")
    assert_standard_normal(wrap(det.bearing - math.atan2(0.5, 3.0)) / 0.03, "detection bearing")
    assert_standard_normal(wrap(det.heading - (math.pi - 0.2)) / 0.08, "relative heading")


def test_detector_without_heading_reports_nan():
    w = build_world({"bounds": [-1, -3, 5, 3]})
    t = np.array([0.0])
    a, b = facing_pair(1)
    det = robot_detector(t, a, {2: b}, DetectorConfig(measures_heading=False, p_miss=0.0), w, rng())
    assert np.isnan(det.heading).all() and len(det) == 1


# ---------------------------------------------------------------------------
# motion capture


def test_motion_capture_noise_is_millimetric_as_configured():
    t = sample_times(100, 30.0)
    _, truth = curvy_path(len(t), 0.01)
    cfg = MocapConfig(xy_sd=0.001, yaw_sd=0.002)
    gt = motion_capture(t, truth, cfg, rng(2))
    assert len(gt) == len(t)
    assert_standard_normal((gt.pose[:, 0] - truth[:, 0]) / 0.001, "mocap x")
    assert_standard_normal((gt.pose[:, 1] - truth[:, 1]) / 0.001, "mocap y")
    assert_standard_normal(wrap(gt.pose[:, 2] - truth[:, 2]) / 0.002, "mocap yaw")


def test_motion_capture_drops_frames_in_bursts_at_the_configured_rate():
    t = sample_times(100, 200.0)
    cfg = MocapConfig(dropout=0.02, dropout_frames=5)
    gt = motion_capture(t, np.zeros((len(t), 3)), cfg, rng(4))
    lost = 1 - len(gt) / len(t)
    assert 0.01 < lost < 0.03
    gaps = np.round(np.diff(gt.t) * 100).astype(int) - 1
    assert (gaps[gaps > 0] >= 5).all()


def test_sample_times_cover_the_duration_at_the_rate():
    t = sample_times(10, 2.0)
    assert len(t) == 21 and t[0] == 0.0 and t[-1] == pytest.approx(2.0)
