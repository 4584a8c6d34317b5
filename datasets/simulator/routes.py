"""Differential-drive robots following waypoint routes.

The controller steers toward the current waypoint; when the heading error
is larger than `sharp_turn` it stops and turns in place (until nearly
aligned), otherwise it drives and turns at once. Linear and angular speeds are limited and
changed at most at the acceleration limits (a trapezoidal profile on each
leg); before a waypoint where the robot has to stop (a wait, a sharp
corner, the end) the speed is capped by what lets it brake in time.

The true trajectory is integrated with exact constant-twist arcs at a
fixed step, so that the poses are the ground truth every sensor samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mrslam.core.se2 import wrap


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class MotionLimits:
    v_max: float = 0.3  # m/s
    w_max: float = 1.0  # rad/s
    a_max: float = 0.5  # m/s^2
    alpha_max: float = 2.0  # rad/s^2
    sharp_turn: float = math.radians(35.0)
    tolerance: float = 0.1  # m, a waypoint counts as reached within this
    # A turn in place lasts until the heading error is below a fifth of
    # `sharp_turn`; the rest is corrected while driving.
    heading_gain: float = 2.5  # 1/s, steering gain while driving


@dataclass(frozen=True)
class Waypoint:
    x: float
    y: float
    speed: float | None = None  # cruise speed on the leg toward it (else v_max)
    wait: float = 0.0  # seconds to stand still once reached


@dataclass(frozen=True)
class Route:
    start: tuple[float, float, float]
    waypoints: tuple[Waypoint, ...]
    start_time: float = 0.0  # stands still before


@dataclass(frozen=True)
class Trajectory:
    """True motion at a fixed step: poses (N, 3) in the world frame and the
    commanded twist (N, 2) held over the step that starts at each pose."""

    t: np.ndarray
    pose: np.ndarray
    twist: np.ndarray

    def at(self, t: np.ndarray) -> np.ndarray:
        """Poses at arbitrary times (linear between steps, heading
        unwrapped first); times outside the run are held at the ends."""
        t = np.asarray(t, dtype=np.float64)
        theta = np.unwrap(self.pose[:, 2])
        out = np.empty((len(t), 3))
        out[:, 0] = np.interp(t, self.t, self.pose[:, 0])
        out[:, 1] = np.interp(t, self.t, self.pose[:, 1])
        out[:, 2] = wrap(np.interp(t, self.t, theta))
        return out


def _must_stop_at(route: Route, i: int, limits: MotionLimits) -> bool:
    """Whether the robot has to be (nearly) at rest when reaching waypoint i."""
    wps = route.waypoints
    if i == len(wps) - 1 or wps[i].wait > 0:
        return True
    prev = (route.start[0], route.start[1]) if i == 0 else (wps[i - 1].x, wps[i - 1].y)
    here, nxt = wps[i], wps[i + 1]
    a_in = math.atan2(here.y - prev[1], here.x - prev[0])
    a_out = math.atan2(nxt.y - here.y, nxt.x - here.x)
    return abs(_wrap(a_out - a_in)) > limits.sharp_turn


def _arrive_cap(limits: MotionLimits, dist: float) -> float:
    """Highest speed from which the robot can still brake to a crawl by the
    edge of the waypoint's tolerance circle."""
    crawl = 0.05 * limits.v_max
    return max(crawl, math.sqrt(2.0 * limits.a_max * max(dist - limits.tolerance, 0.0)))


def _steer(err: float, limits: MotionLimits) -> float:
    """Turn rate toward a heading error, slow enough to stop on it."""
    w_brake = math.sqrt(2.0 * limits.alpha_max * abs(err))
    return math.copysign(min(limits.w_max, w_brake, limits.heading_gain * abs(err)), err)


def drive(route: Route, limits: MotionLimits, duration: float, dt: float = 0.01) -> Trajectory:
    """Integrate the route for `duration` seconds at step `dt`."""
    n = int(round(duration / dt)) + 1
    t = np.arange(n) * dt
    pose = np.empty((n, 3))
    twist = np.zeros((n, 2))
    x, y, th = route.start
    th = _wrap(th)
    v = w = 0.0
    wps = route.waypoints
    stops = [_must_stop_at(route, i, limits) for i in range(len(wps))]
    target = 0
    pending_wait = 0.0  # a wait that starts once the robot stands still
    spinning = False
    wait_until = -math.inf
    dv, dw = limits.a_max * dt, limits.alpha_max * dt
    for k in range(n):
        pose[k] = (x, y, th)
        now = t[k]
        v_cmd = w_cmd = 0.0
        if pending_wait > 0 and v == 0.0 and w == 0.0:
            wait_until, pending_wait = now + pending_wait, 0.0
        if now >= route.start_time and now >= wait_until and pending_wait == 0 and target < len(wps):
            wp = wps[target]
            ex, ey = wp.x - x, wp.y - y
            dist = math.hypot(ex, ey)
            if dist < limits.tolerance:
                pending_wait = wp.wait
                target += 1
            else:
                err = _wrap(math.atan2(ey, ex) - th)
                # Hysteresis: a turn in place goes on until nearly aligned.
                spinning = abs(err) > (0.2 * limits.sharp_turn if spinning else limits.sharp_turn)
                if spinning:
                    # Stop first, then turn in place.
                    w_cmd = _steer(err, limits) if v <= 0.1 * limits.v_max else 0.0
                else:
                    cruise = limits.v_max if wp.speed is None else min(wp.speed, limits.v_max)
                    if stops[target]:
                        cruise = min(cruise, _arrive_cap(limits, dist))
                    v_cmd = cruise * math.cos(err)
                    w_cmd = _steer(err, limits)
        v += max(-dv, min(dv, v_cmd - v))
        w += max(-dw, min(dw, w_cmd - w))
        twist[k] = (v, w)
        # Exact constant-twist arc, in chord form (no 0/0 as w -> 0).
        half = 0.5 * w * dt
        chord = v * dt * (math.sin(half) / half if half != 0.0 else 1.0)
        x += chord * math.cos(th + half)
        y += chord * math.sin(th + half)
        th = _wrap(th + w * dt)
    return Trajectory(t=t, pose=pose, twist=twist)
