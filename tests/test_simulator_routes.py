"""Waypoint driving: arrival, speed and acceleration limits, turning in place."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mrslam.datasets.simulator.routes import MotionLimits, Route, Waypoint, drive, wrap

LIMITS = MotionLimits(v_max=0.5, w_max=1.0, a_max=0.4, alpha_max=2.0, sharp_turn=math.radians(35), tolerance=0.1)


def square_route(wait: float = 0.0) -> Route:
    return Route(
        start=(0.0, 0.0, 0.0), waypoints=(Waypoint(4, 0), Waypoint(4, 4, wait=wait), Waypoint(0, 4), Waypoint(0, 0))
    )


def test_robot_visits_every_waypoint_and_stops_at_the_last():
    traj = drive(square_route(), LIMITS, 80.0)
    for wp in square_route().waypoints:
        d = np.hypot(traj.pose[:, 0] - wp.x, traj.pose[:, 1] - wp.y)
        assert d.min() < LIMITS.tolerance
    assert np.hypot(*traj.pose[-1, :2]) < LIMITS.tolerance
    assert np.abs(traj.twist[-100:]).max() < 1e-9


def test_speeds_and_accelerations_stay_within_the_limits():
    traj = drive(square_route(), LIMITS, 80.0, dt=0.01)
    v, w = traj.twist[:, 0], traj.twist[:, 1]
    assert v.max() <= LIMITS.v_max + 1e-12 and v.min() >= -1e-12
    assert np.abs(w).max() <= LIMITS.w_max + 1e-12
    assert np.abs(np.diff(v)).max() <= LIMITS.a_max * 0.01 + 1e-12
    assert np.abs(np.diff(w)).max() <= LIMITS.alpha_max * 0.01 + 1e-12


def test_true_motion_is_the_integral_of_the_twist():
    traj = drive(square_route(), LIMITS, 40.0, dt=0.01)
    # Exact arcs: heading changes by omega * dt each step.
    np.testing.assert_allclose(wrap(np.diff(traj.pose[:, 2]) - traj.twist[:-1, 1] * 0.01), 0.0, atol=1e-12)
    step = np.hypot(*np.diff(traj.pose[:, :2], axis=0).T)
    assert np.all(step <= traj.twist[:-1, 0] * 0.01 + 1e-12)


def test_robot_turns_in_place_at_a_sharp_corner():
    traj = drive(square_route(), LIMITS, 80.0)
    near_corner = np.hypot(traj.pose[:, 0] - 4, traj.pose[:, 1]) < 0.15
    turning = near_corner & (np.abs(traj.twist[:, 1]) > 0.5)
    assert turning.sum() > 50
    assert traj.twist[turning, 0].max() < 0.05


def test_robot_keeps_driving_through_a_gentle_corner():
    route = Route(start=(0.0, 0.0, 0.0), waypoints=(Waypoint(4, 0), Waypoint(8, 1)))
    traj = drive(route, LIMITS, 30.0)
    near = np.hypot(traj.pose[:, 0] - 4, traj.pose[:, 1]) < 0.3
    assert traj.twist[near, 0].min() > 0.3


def test_robot_waits_at_a_waypoint_and_not_before_its_start_time():
    route = Route(start=(0.0, 0.0, 0.0), waypoints=(Waypoint(2, 0, wait=3.0), Waypoint(4, 0)), start_time=2.0)
    traj = drive(route, LIMITS, 30.0)
    assert np.all(traj.twist[traj.t < 2.0] == 0)
    at_wp = (np.hypot(traj.pose[:, 0] - 2, traj.pose[:, 1]) < 0.1) & (np.abs(traj.twist[:, 0]) < 1e-9)
    assert at_wp.sum() * 0.01 >= 3.0


def test_cruise_speed_of_a_leg_caps_the_speed():
    route = Route(start=(0.0, 0.0, 0.0), waypoints=(Waypoint(5, 0, speed=0.2),))
    traj = drive(route, LIMITS, 40.0)
    assert traj.twist[:, 0].max() == pytest.approx(0.2, abs=1e-9)


def test_trajectory_interpolates_poses_between_steps():
    traj = drive(square_route(), LIMITS, 20.0)
    mid = traj.at(np.array([traj.t[500] + 0.005]))
    np.testing.assert_allclose(mid[0, :2], 0.5 * (traj.pose[500, :2] + traj.pose[501, :2]), atol=1e-12)
