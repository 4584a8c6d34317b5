"""The multi-robot protocol for single-robot logs, and the odometry model."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mrslam.core import motion_model as mm
from mrslam.core.se2 import between, compose, wrap
from mrslam.core.streams import Poses, Scans
from mrslam.datasets.detections import DetectionSensor, synthesize
from mrslam.datasets.log_split import scan_times, segment_bounds, split_log
from mrslam.records.errors import ConfigError, FormatError


def corridor_log(n=400, beams=181, free=20.0):
    """A robot driving a 10 m x 10 m square loop twice in free space."""
    s = np.linspace(0, 80, n)
    side = (s // 10) % 4
    u = s % 10
    x = np.select([side == 0, side == 1, side == 2, side == 3], [u, 10 + 0 * u, 10 - u, 0 * u])
    y = np.select([side == 0, side == 1, side == 2, side == 3], [0 * u, u, 10 + 0 * u, 10 - u])
    th = wrap(side * np.pi / 2)
    t = np.arange(n) * 0.5 + 100.0
    scans = Scans(
        t=t,
        ranges=np.full((n, beams), free, np.float32),
        angle_min=-np.pi / 2,
        angle_increment=np.pi / (beams - 1),
        range_min=0.0,
        range_max=30.0,
    )
    return t, np.column_stack([x, y, th]), scans


PROTOCOL = {
    "split": {"segments": 2},
    "odometry": {"source": "simulated"},
    "detections": {"max_range": 6.0, "range_sigma": 0.0, "bearing_sigma": 0.0, "heading_sigma": 0.0},
}


def test_segments_start_in_their_own_frame_at_time_zero():
    t, ref, scans = corridor_log()
    robots, meta = split_log(t, ref, scans, PROTOCOL, seed=1)
    assert list(robots) == ["robot1", "robot2"]
    for rs in robots.values():
        assert rs.odom.t[0] == 0.0 and rs.scans.t[0] == 0.0
        np.testing.assert_array_equal(rs.odom.pose[0], [0.0, 0.0, 0.0])
    # ground truth stays in the log frame: robot2 starts where the log was half way
    np.testing.assert_allclose(robots["robot2"].ground_truth.pose[0], ref[200])
    assert len(robots["robot1"].scans) + len(robots["robot2"].scans) == len(t)
    assert "simulated" in meta["protocol.odometry"]
    # the detector, for a method that reads it (the hybrid's sighting check)
    assert json.loads(meta["protocol.detector"]) == {
        "model": "laser line of sight",
        "max_range": 6.0,
        "clearance": DetectionSensor().clearance,
        "beam_window": DetectionSensor().beam_window,
    }


def test_split_is_deterministic_for_a_seed_and_differs_across_seeds():
    t, ref, scans = corridor_log()
    a, _ = split_log(t, ref, scans, PROTOCOL, seed=1)
    b, _ = split_log(t, ref, scans, PROTOCOL, seed=1)
    c, _ = split_log(t, ref, scans, PROTOCOL, seed=2)
    np.testing.assert_array_equal(a["robot2"].odom.pose, b["robot2"].odom.pose)
    assert not np.array_equal(a["robot2"].odom.pose, c["robot2"].odom.pose)


def test_noise_free_odometry_reproduces_the_reference_relative_to_the_start():
    t, ref, scans = corridor_log()
    proto = PROTOCOL | {"odometry": {"source": "simulated", "noise": {"a1": 0, "a2": 0, "a3": 0, "a4": 0}}}
    robots, _ = split_log(t, ref, scans, proto, seed=1)
    rs = robots["robot2"]
    expected = between(rs.ground_truth.pose[0], rs.ground_truth.pose)
    np.testing.assert_allclose(rs.odom.pose, expected, atol=1e-9)


def test_concurrent_false_keeps_the_log_time_axis():
    t, ref, scans = corridor_log()
    proto = PROTOCOL | {"split": {"segments": 2, "concurrent": False}}
    robots, _ = split_log(t, ref, scans, proto, seed=1)
    assert robots["robot2"].scans.t[0] == pytest.approx(t[200] - t[0])


def test_bad_boundaries_are_config_errors():
    with pytest.raises(ConfigError, match="boundaries"):
        segment_bounds(100, 2, [0.0, 0.7, 0.5])
    with pytest.raises(ConfigError, match="needs 3 values"):
        segment_bounds(100, 2, [0.0, 1.0])
    with pytest.raises(ConfigError, match="fewer than 2"):
        segment_bounds(3, 2, [0.0, 0.01, 1.0])


def test_detections_only_within_range_and_with_line_of_sight():
    t = np.arange(5.0)
    beams = 181

    def scan(r):
        return Scans(
            t=t,
            ranges=np.full((5, beams), r, np.float32),
            angle_min=-np.pi / 2,
            angle_increment=np.pi / (beams - 1),
            range_min=0,
            range_max=30,
        )

    still = lambda x, y, th: Poses(t=t, pose=np.tile([x, y, th], (5, 1)))  # noqa: E731
    sensor = DetectionSensor(max_range=6.0, range_sigma=0, bearing_sigma=0, heading_sigma=0, clearance=0.3)
    rng = np.random.default_rng(0)
    # robot 2 four metres ahead of robot 1, facing it
    open_space = synthesize({1: (scan(20.0), still(0, 0, 0)), 2: (scan(20.0), still(4, 0, np.pi))}, sensor, rng)
    d = open_space[1]
    assert len(d) == 5 and set(d.robot) == {2}
    np.testing.assert_allclose(d.range, 4.0)
    np.testing.assert_allclose(d.bearing, 0.0, atol=1e-12)
    np.testing.assert_allclose(np.abs(d.heading), np.pi)
    # a wall at 2 m in robot 1's scan hides robot 2
    walled = synthesize({1: (scan(2.0), still(0, 0, 0)), 2: (scan(20.0), still(4, 0, np.pi))}, sensor, rng)
    assert len(walled[1]) == 0 and len(walled[2]) == 5
    # out of range
    far = synthesize({1: (scan(20.0), still(0, 0, 0)), 2: (scan(20.0), still(8, 0, 0))}, sensor, rng)
    assert len(far[1]) == 0
    # behind the 180 degree laser: outside the field of view
    behind = synthesize({1: (scan(20.0), still(0, 0, 0)), 2: (scan(20.0), still(-3, 0, np.pi))}, sensor, rng)
    assert len(behind[1]) == 0 and len(behind[2]) == 0


def test_odometry_noise_matches_the_configured_standard_deviations():
    rng = np.random.default_rng(7)
    n = 20000
    rot1 = np.full(n, 0.3)
    trans = np.full(n, 0.5)
    rot2 = np.full(n, -0.2)
    noise = mm.OdometryNoise(0.1, 0.05, 0.08, 0.02)
    r1, tr, r2 = mm.corrupt_steps(rot1, trans, rot2, noise, rng)
    # sd_rot = a1|rot| + a2 trans ; sd_trans = a3 trans + a4(|rot1|+|rot2|)
    assert np.std(r1 - rot1) == pytest.approx(0.1 * 0.3 + 0.05 * 0.5, rel=0.05)
    assert np.std(tr - trans) == pytest.approx(0.08 * 0.5 + 0.02 * 0.5, rel=0.05)
    assert np.std(r2 - rot2) == pytest.approx(0.1 * 0.2 + 0.05 * 0.5, rel=0.05)
    assert abs(np.mean(tr - trans)) < 3 * 0.05 / np.sqrt(n)


def test_decompose_and_recompose_are_inverse_and_fold_backward_steps():
    rng = np.random.default_rng(1)
    p0 = np.column_stack([rng.normal(size=50), rng.normal(size=50), rng.uniform(-3, 3, 50)])
    p1 = p0 + np.column_stack([rng.normal(size=50), rng.normal(size=50), rng.normal(size=50)])
    p1[:, 2] = wrap(p1[:, 2])
    inc = mm.recompose(*mm.decompose(p0, p1, min_trans=0.0))
    np.testing.assert_allclose(compose(p0, inc), p1, atol=1e-9)
    # a 5 cm step straight backwards: rot1 ~ pi, but the noise is sized as ~0
    assert mm._fold(np.array([np.pi - 0.01]))[0] == pytest.approx(0.01)


# ---------------------------------------------------------------- scan times


def test_scan_times_as_logged_must_increase_and_the_error_names_the_line():
    t = np.array([1.0, 2.0, 2.0, 3.0])
    assert scan_times(t[[0, 1, 3]], "log", None, "a.log")[1] == "as logged"
    with pytest.raises(FormatError, match=r"^a.log:17: FLASER scan 3 time 2.000000 does not increase") as err:
        scan_times(t, "log", None, "a.log", lines=np.array([5, 9, 17, 21]))
    assert err.value.line == 17
    # without the lines (records not from a file, line 0), the scan number alone
    with pytest.raises(FormatError, match=r"^a.log: FLASER scan 3 "):
        scan_times(t, "log", None, "a.log", lines=np.zeros(4, np.int64))


def test_scan_times_repair_counts_what_it_repaired_and_leaves_the_rest():
    t = np.array([1.0, 2.0, 1.5, 4.0, 4.0, 6.0])
    fixed, note = scan_times(t, "repair", None, "a.log")
    assert np.all(np.diff(fixed) > 0) and note == "2 non-increasing stamps repaired by interpolation"
    np.testing.assert_array_equal(fixed[[0, 1, 3, 5]], t[[0, 1, 3, 5]])
