"""Which instants of a robot become graph nodes, and the odometry factors
between them.

A node is placed at every keyframe (the robot moved `distance` or turned
`angle` since the last one, or `period` seconds passed) and at the time of
each measurement that involves the robot (its own observations, and the
times other robots detect it), unless another node lies within `merge_dt`;
a measurement is then attached to its nearest node and re-expressed in that
node's frame through the odometry between the two instants, which over
`merge_dt` is far more accurate than the measurement itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mrslam.core.motion_model import OdometryNoise, decompose
from mrslam.core.se2 import between, wrap
from mrslam.core.streams import Odometry


@dataclass(frozen=True)
class KeyframeRule:
    distance: float = 0.3
    angle: float = 0.3
    period: float = np.inf
    merge_dt: float = 0.1


def odom_at(odom: Odometry, t, unwrapped: np.ndarray | None = None) -> np.ndarray:
    """Odometry poses (N, 3) at times `t` (linear in x, y and unwrapped
    heading), clamped to the recorded span; `unwrapped` is the heading
    already unwrapped, for callers that interpolate often."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    th = np.unwrap(odom.pose[:, 2]) if unwrapped is None else unwrapped
    return np.column_stack(
        [np.interp(t, odom.t, odom.pose[:, 0]), np.interp(t, odom.t, odom.pose[:, 1]), wrap(np.interp(t, odom.t, th))]
    )


def keyframes(t: np.ndarray, pose: np.ndarray, rule: KeyframeRule) -> np.ndarray:
    """Indices into (t, pose) of the keyframes, the first sample always one."""
    keep = [0]
    # plain floats: this loop runs once per odometry sample
    x, y, th, tt = (a.tolist() for a in (pose[:, 0], pose[:, 1], np.unwrap(pose[:, 2]), t))
    last = 0
    for i in range(1, len(tt)):
        if (
            math.hypot(x[i] - x[last], y[i] - y[last]) >= rule.distance
            or abs(th[i] - th[last]) >= rule.angle
            or tt[i] - tt[last] >= rule.period
        ):
            keep.append(i)
            last = i
    return np.asarray(keep, dtype=np.int64)


def node_times(key_times: np.ndarray, event_times: np.ndarray, merge_dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Sorted node times and, per node, whether it is a keyframe: every
    keyframe, plus each event farther than `merge_dt` from every node kept
    so far (events are taken in time order)."""
    key_times = np.sort(np.asarray(key_times, dtype=float))
    kept_events: list[float] = []
    for e in np.unique(np.asarray(event_times, dtype=float)):
        j = np.searchsorted(key_times, e)
        near = min(
            abs(e - key_times[j - 1]) if j > 0 else np.inf, abs(key_times[j] - e) if j < len(key_times) else np.inf
        )
        if near > merge_dt and (not kept_events or e - kept_events[-1] > merge_dt):
            kept_events.append(e)
    times = np.concatenate([key_times, kept_events])
    is_key = np.concatenate([np.ones(len(key_times), bool), np.zeros(len(kept_events), bool)])
    order = np.argsort(times, kind="stable")
    return times[order], is_key[order]


def nearest(times: np.ndarray, t) -> np.ndarray:
    """Index of the node nearest in time to each of `t`."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    j = np.clip(np.searchsorted(times, t), 1, max(len(times) - 1, 1))
    if len(times) == 1:
        return np.zeros(len(t), dtype=np.int64)
    return np.where(np.abs(t - times[j - 1]) <= np.abs(times[j] - t), j - 1, j).astype(np.int64)


def odometry_covariance(delta, noise: OdometryNoise, floor=(1e-3, 1e-3, 1e-3)) -> np.ndarray:
    """Covariance (3, 3) of a relative odometry pose `delta`, from the
    motion model's standard deviations of (rot1, trans, rot2), in the
    tangent space GTSAM's BetweenFactorPose2 uses (perturbation on the
    right, i.e. in the frame of the end pose); `floor` adds independent
    standard deviations so that a robot standing still is not a rigid
    constraint."""
    delta = np.asarray(delta, dtype=float)
    rot1, trans, rot2 = (v[0] for v in decompose(np.zeros((1, 3)), delta[None], noise.min_trans))
    fold = lambda r: min(abs(r), np.pi - abs(r))  # noqa: E731 -- as the motion model sizes noise
    sd = np.array(
        [
            noise.a1 * fold(rot1) + noise.a2 * trans,
            noise.a3 * trans + noise.a4 * (fold(rot1) + fold(rot2)),
            noise.a1 * fold(rot2) + noise.a2 * trans,
        ]
    )
    c, s = np.cos(rot1), np.sin(rot1)
    J = np.array([[-trans * s, c, 0.0], [trans * c, s, 0.0], [1.0, 0.0, 1.0]])
    cov = J @ np.diag(sd**2) @ J.T
    ce, se = np.cos(delta[2]), np.sin(delta[2])
    to_end = np.array([[ce, se, 0.0], [-se, ce, 0.0], [0.0, 0.0, 1.0]])
    return to_end @ cov @ to_end.T + np.diag(np.asarray(floor, dtype=float) ** 2)


@dataclass
class Track:
    """One robot's nodes: times, odometry poses there, which are keyframes,
    and (laser) the scan row of each keyframe (-1 for other nodes); the
    odometry steps between consecutive nodes and their covariances."""

    robot: int
    t: np.ndarray
    odom: np.ndarray
    is_key: np.ndarray
    scan_row: np.ndarray
    source: Odometry
    unwrapped: np.ndarray
    steps: np.ndarray | None = None
    step_cov: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.t)

    def attach(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For times `t`: whether the odometry covers them, the nearest
        node, and the robot's pose then in that node's frame."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        inside = (t >= self.source.t[0]) & (t <= self.source.t[-1])
        node = nearest(self.t, t)
        return inside, node, between(self.odom[node], odom_at(self.source, t, self.unwrapped))

    def with_steps(self, noise: OdometryNoise, floor) -> Track:
        self.steps = between(self.odom[:-1], self.odom[1:])
        self.step_cov = np.array([odometry_covariance(d, noise, floor) for d in self.steps]).reshape(-1, 3, 3)
        return self


def build_track(
    robot: int,
    odom: Odometry,
    key_times: np.ndarray,
    event_times: np.ndarray,
    merge_dt: float,
    scan_times: np.ndarray | None = None,
) -> Track:
    inside = (event_times >= odom.t[0]) & (event_times <= odom.t[-1])
    t, is_key = node_times(key_times, np.asarray(event_times)[inside], merge_dt)
    scan_row = np.full(len(t), -1, dtype=np.int64)
    if scan_times is not None:
        rows = np.searchsorted(scan_times, t[is_key])
        scan_row[is_key] = rows
    unwrapped = np.unwrap(odom.pose[:, 2])
    return Track(
        robot=robot,
        t=t,
        odom=odom_at(odom, t, unwrapped),
        is_key=is_key,
        scan_row=scan_row,
        source=odom,
        unwrapped=unwrapped,
    )
