"""The two queues through which a robot's data reach Howard's filter.

After robot j joins at time t0 (its pose then known in every particle):
- the causal queue holds j's readings after t0, fed to the filter as they
  arrive;
- the acausal queue holds j's readings up to t0, newest first, fed to a
  "virtual robot" j' that starts at j's pose at t0 and drives backwards in
  time. Feeding the odometry poses in reverse order makes the engine's
  increment between(odom_k, odom_{k-1}) exactly the recorded increment
  inverted, expressed in the frame of the later pose, which is where the
  virtual robot is; everything else (proposal by scan matching, weighting,
  resampling, map update, the 1 m / 0.5 rad processing rule) is the
  engine's ordinary `step`.

Each queue owns one robot slot of the filter. A reading is a scan with the
odometry pose at its time (interpolated exactly as the `rbpf` method does).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mrslam.algorithms.rbpf import LaserGeometry, ParticleFilter, odometry_at
from mrslam.core.se2 import between, compose, inverse
from mrslam.core.streams import Odometry, RobotStreams


@dataclass
class RobotLog:
    """One robot's readings: scans and the odometry pose at each scan time."""

    name: str
    t: np.ndarray  # (K,)
    odom: np.ndarray  # (K, 3) odometry pose at each scan
    ranges: np.ndarray  # (K, B)
    laser: LaserGeometry
    odometry: Odometry  # the full stream, for poses between scans

    @classmethod
    def from_streams(cls, rs: RobotStreams) -> RobotLog:
        s = rs.scans
        assert s is not None, f"{rs.name} has no scans"  # the method declares it requires scans
        return cls(
            name=rs.name,
            t=s.t,
            odom=odometry_at(rs.odom, s.t),
            ranges=s.ranges,
            laser=LaserGeometry.from_scans(s),
            odometry=rs.odom,
        )

    def __len__(self) -> int:
        return len(self.t)

    def odom_at(self, t: float) -> np.ndarray:
        return odometry_at(self.odometry, np.array([float(t)]))[0]


class _Queue:
    """Readings of `log` in processing order (`order`, indices into the
    log) feeding one new robot slot of `pf`. `poses` (N, 3) is where every
    particle puts the robot at time `t0`; the slot starts at the first
    reading, reached from t0 by the odometry alone (the gap is at most one
    scan period, so its motion noise is left out)."""

    direction = 0

    def __init__(self, pf: ParticleFilter, log: RobotLog, poses, t0: float, order: np.ndarray):
        self.pf = pf
        self.log = log
        self.order = np.asarray(order, dtype=np.intp)
        self.next = 0
        self.t0 = float(t0)
        poses = np.broadcast_to(np.asarray(poses, dtype=float), (pf.n, 3))
        at_t0 = log.odom_at(t0)
        if len(self.order):
            # the odometry pose that the slot's particle poses correspond to
            self.ref_odom = log.odom[self.order[0]].copy()
            poses = compose(poses, between(at_t0, self.ref_odom))
        else:
            self.ref_odom = at_t0
        self.slot = pf.add_robot(log.laser, poses)
        self.processed = 0

    def __len__(self) -> int:
        return len(self.order) - self.next

    def empty(self) -> bool:
        return self.next >= len(self.order)

    def next_time(self) -> float:
        return float(self.log.t[self.order[self.next]])

    def poses(self) -> np.ndarray:
        return self.pf.poses(self.slot)

    def pose_at(self, t: float) -> np.ndarray:
        """Every particle's pose of the robot at time `t`, from its current
        pose and the odometry between (either way in time)."""
        return compose(self.poses(), between(self.ref_odom, self.log.odom_at(t)))

    def start_frame(self) -> np.ndarray:
        """Every particle's pose of the robot's odometry start frame."""
        return compose(self.poses(), inverse(self.ref_odom))

    def advance(self) -> tuple[float, float]:
        """Feed the next reading; returns the time window it swept, for
        detections to be looked up in."""
        k = int(self.order[self.next])
        self.next += 1
        if self.pf.step(self.log.odom[k], self.log.ranges[k], t=float(self.log.t[k]), robot=self.slot):
            self.processed += 1
        self.ref_odom = self.log.odom[k].copy()
        return self._window(float(self.log.t[k]))

    def _window(self, t: float) -> tuple[float, float]:
        raise NotImplementedError


class CausalQueue(_Queue):
    """The robot's readings after t0, oldest first. Windows are (lo, hi]."""

    direction = +1

    def __init__(self, pf: ParticleFilter, log: RobotLog, poses, t0: float, include_t0: bool = False):
        first = np.searchsorted(log.t, t0, side="left" if include_t0 else "right")
        super().__init__(pf, log, poses, t0, np.arange(first, len(log)))
        self.swept = -np.inf if include_t0 else self.t0

    def pending(self, now: float) -> bool:
        """Is a reading due by time `now`?"""
        return not self.empty() and self.next_time() <= now

    def _window(self, t: float) -> tuple[float, float]:
        lo, self.swept = self.swept, max(self.swept, t)
        return lo, self.swept


class AcausalQueue(_Queue):
    """The robot's readings up to t0, newest first, for the virtual robot
    driving backwards. Windows are [lo, hi)."""

    direction = -1

    def __init__(self, pf: ParticleFilter, log: RobotLog, poses, t0: float):
        last = np.searchsorted(log.t, t0, side="right")
        super().__init__(pf, log, poses, t0, np.arange(last - 1, -1, -1))
        # a detection at t0 itself belongs to this side too
        self.swept = float(np.nextafter(self.t0, np.inf))

    def pending(self, now: float = np.inf) -> bool:
        del now
        return not self.empty()

    def _window(self, t: float) -> tuple[float, float]:
        # the last reading also sweeps everything before it
        lo = -np.inf if self.empty() else min(self.swept, t)
        hi, self.swept = self.swept, lo
        return lo, hi
