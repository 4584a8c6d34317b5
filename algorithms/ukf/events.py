"""The filters' inputs: checked for NaN and order once, then merged into
one time-ordered list of events.

Events at the same time are taken landmark measurements first, then robot
detections, each in robot order; so a landmark that several robots see at
once updates the map robot by robot (the paper's sequential update), each
update drawing its sigma points from the covariance the previous one left.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mrslam.algorithms.interface import MethodInputError
from mrslam.core.se2 import between
from mrslam.core.streams import Dataset, Odometry

LANDMARK = 0
DETECTION = 1


class InputError(MethodInputError):
    """Input data the filter cannot use, with where it is."""


@dataclass(frozen=True)
class Event:
    t: float
    kind: int
    robot: str
    row: int  # row in that robot's landmark or detection stream


def twist_of(name: str, odom: Odometry) -> np.ndarray:
    """The twist held over each odometry interval, checked. Where the data
    set has no twist (NaN), it is derived from consecutive odometry poses
    (the arc between them), which is what the twist would integrate to."""
    t = odom.t
    if len(t) < 2:
        raise InputError(f"{name}: odometry has {len(t)} record(s); need at least 2")
    _finite(name, "odom.t", t, t)
    dt = np.diff(t)
    if np.any(dt <= 0):
        k = int(np.argmax(dt <= 0))
        raise InputError(f"{name}: odometry stamps not strictly increasing at row {k + 1} (t={t[k + 1]:.6f} s)")
    twist = odom.twist.copy()
    missing = ~np.all(np.isfinite(twist[:-1]), axis=1)
    if missing.any():
        _finite(name, "odom.pose", odom.pose, t)
        inc = between(odom.pose[:-1], odom.pose[1:])
        turn = inc[:, 2]
        chord = np.hypot(inc[:, 0], inc[:, 1]) * np.sign(inc[:, 0] + (inc[:, 0] == 0))
        arc = chord / np.sinc(turn / (2.0 * np.pi))
        derived = np.column_stack([arc / dt, turn / dt])
        twist[:-1][missing] = derived[missing]
    twist[-1] = 0.0  # no command after the last stamp
    return twist


def _finite(name: str, what: str, arr: np.ndarray, t: np.ndarray) -> None:
    bad = ~np.isfinite(arr)
    if bad.ndim > 1:
        bad = bad.any(axis=1)
    if bad.any():
        k = int(np.argmax(bad))
        when = f" (t={t[k]:.6f} s)" if np.isfinite(t[k]) else ""
        raise InputError(f"{name}: {what} is not finite at row {k}{when}: {arr[k]!r}")


def check_inputs(ds: Dataset) -> None:
    for name in ds.robot_names():
        rs = ds.robots[name]
        if rs.landmarks is not None:
            lm = rs.landmarks
            for what, arr in (("landmarks.t", lm.t), ("landmarks.range", lm.range), ("landmarks.bearing", lm.bearing)):
                _finite(name, what, arr, lm.t)
            if np.any(lm.range <= 0):
                k = int(np.argmax(lm.range <= 0))
                raise InputError(f"{name}: landmarks.range <= 0 at row {k} (t={lm.t[k]:.6f} s)")
        if rs.detections is not None:
            de = rs.detections
            for what, arr in (
                ("detections.t", de.t),
                ("detections.range", de.range),
                ("detections.bearing", de.bearing),
            ):
                _finite(name, what, arr, de.t)


def build_events(ds: Dataset, with_detections: bool) -> list[Event]:
    rows = []
    for name in ds.robot_names():
        rs = ds.robots[name]
        idx = rs.index
        if rs.landmarks is not None:
            for k, t in enumerate(rs.landmarks.t):
                rows.append((float(t), LANDMARK, idx, k, name))
        if with_detections and rs.detections is not None:
            for k, t in enumerate(rs.detections.t):
                rows.append((float(t), DETECTION, idx, k, name))
    rows.sort(key=lambda r: (r[0], r[1], r[2], r[3]))
    return [Event(t=r[0], kind=r[1], robot=r[4], row=r[3]) for r in rows]
