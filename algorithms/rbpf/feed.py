"""Feeding one robot's filter: the odometry at each scan's time, and a
filter run over a robot's whole log (what the `rbpf` method does per
robot, and the other methods where a robot runs alone)."""

from __future__ import annotations

import numpy as np

from mrslam.algorithms.interface import PhaseTimer
from mrslam.core.se2 import wrap
from mrslam.core.streams import Odometry, Poses

from .filter import ParticleFilter
from .laser import LaserGeometry
from .params import RBPFParams


def odometry_at(odom: Odometry | Poses, t: np.ndarray) -> np.ndarray:
    """Odometry (or any timed) poses at times `t`: the recorded pose where the times are the
    same, else linear in x, y and unwrapped heading, held at the ends."""
    t = np.asarray(t, dtype=float)
    if len(odom.t) == len(t) and np.array_equal(odom.t, t):
        return odom.pose.copy()
    theta = np.unwrap(odom.pose[:, 2])
    return np.column_stack(
        [
            np.interp(t, odom.t, odom.pose[:, 0]),
            np.interp(t, odom.t, odom.pose[:, 1]),
            wrap(np.interp(t, odom.t, theta)),
        ]
    )


def run_robot(odom: Odometry, scans, params: RBPFParams, seed, timer: PhaseTimer | None = None) -> ParticleFilter:
    """One robot's filter, fed with every scan and the odometry at its time."""
    pf = ParticleFilter(params, LaserGeometry.from_scans(scans), seed=seed, timer=timer)
    for t, pose, ranges in zip(scans.t, odometry_at(odom, scans.t), scans.ranges, strict=True):
        pf.step(pose, ranges, t=float(t))
    return pf
