"""Robot sightings as evidence about a placement (docs/methods.md, "Merge
safeguard"): the check the default merge rule adds to wall evidence.

A placement of one side's frame (robot b, or the joint filter's robots) in
the other's says where every robot of each side was at every scan of every
robot of the other. A scan at which it puts a robot clearly in the
observer's view with no detection of it is a miss; a placement whose
misses are several and more than half of its checks is refused, as is one
that puts a robot on top of another at several scans. The rule,
its margins and why detections far from the placement are not held
against it: docs/methods.md, "Merge safeguard".

The detector is the laser line-of-sight one datasets synthesise detections
with (`datasets/detections.py`); a dataset that states none gets no check.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from mrslam.algorithms.rbpf import LaserGeometry, odometry_at
from mrslam.core.se2 import compose
from mrslam.core.streams import Poses


@dataclass(frozen=True)
class Detector:
    """The line-of-sight detector a dataset states (`datasets/detections.py`)."""

    max_range: float
    clearance: float
    beam_window: int = 2


@dataclass(frozen=True)
class SightingRule:
    margin_m: float = 0.5  # "clearly in view": this far inside the range, the scan free this far past it
    min_m: float = 1.0  # ... and at least this far away (robots do not overlap; the detector sees none at 0)
    margin_beams: int = 3  # ... and this many beams inside the field of view beyond the detector's window
    slack_s: float = 0.5  # a detection this close in time to a scan counts for it
    min_misses: int = 3  # refused with at least this many misses ...
    share: float = 0.5  # ... that are more than this share of the checks (expected sightings + detections)
    body_m: float = 0.25  # two robots' centres closer than this: one on top of the other ...
    min_bodies: int = 8  # ... at this many scans (the two robots' together) refuses the placement

    def __post_init__(self):
        if min(self.margin_m, self.min_m, self.slack_s, self.body_m) < 0 or self.margin_beams < 0:
            raise ValueError("sighting margins, slack and body_m must be >= 0")
        if self.min_misses < 1 or not 0.0 <= self.share < 1.0 or self.min_bodies < 1:
            raise ValueError("sighting min_misses and min_bodies must be >= 1 and share in [0, 1)")


@dataclass(frozen=True)
class Track:
    """One robot over its processed scans: times, poses in its side's frame,
    and (for an observer) the scans' ranges."""

    t: np.ndarray
    pose: np.ndarray
    laser: LaserGeometry
    ranges: np.ndarray | None = None


@dataclass(frozen=True)
class Sightings:
    expected: int  # scans where the placement puts the other robot clearly in view
    missed: int  # of those, with no detection of it
    detected: int  # detections of the other robot while both tracks run
    stacked: int = 0  # scans where the placement puts the other robot's centre within body_m of the observer's

    def refutes(self, rule: SightingRule) -> bool:
        missing = self.missed >= rule.min_misses and self.missed > rule.share * (self.expected + self.detected)
        return missing or self.stacked >= rule.min_bodies

    def __add__(self, other: Sightings) -> Sightings:
        return Sightings(
            self.expected + other.expected,
            self.missed + other.missed,
            self.detected + other.detected,
            self.stacked + other.stacked,
        )


NONE = Sightings(0, 0, 0, 0)


@dataclass(frozen=True)
class SightingLog:
    """What a run's sightings are read from: the dataset's detector and the
    times of its detections, (observer, target) -> times."""

    detector: Detector
    detections: Mapping[tuple[str, str], np.ndarray]


class ScanLog:
    """One robot's processed scans (times, ranges), appended as a run goes."""

    def __init__(self) -> None:
        self._t: list[float] = []
        self._ranges: list[np.ndarray] = []
        self._arrays: tuple[np.ndarray, np.ndarray] | None = None

    def add(self, t: float, ranges) -> None:
        self._t.append(float(t))
        self._ranges.append(np.asarray(ranges, dtype=np.float32))
        self._arrays = None

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        if self._arrays is None:
            width = len(self._ranges[0]) if self._ranges else 0
            self._arrays = (np.array(self._t), np.array(self._ranges).reshape(len(self._t), width))
        return self._arrays

    def track(self, t: np.ndarray, pose: np.ndarray, laser: LaserGeometry) -> Track:
        """The observer's Track of a trajectory (t, pose) at these scans:
        the times both hold."""
        st, ranges = self.arrays()
        k = np.clip(np.searchsorted(st, t), 0, max(len(st) - 1, 0))
        ok = (st[k] == t) if len(st) else np.zeros(len(t), bool)
        return Track(t[ok], pose[ok], laser, ranges[k[ok]])


def check(
    placement,
    side_a: Mapping[str, Track],
    side_b: Mapping[str, Track],
    detections: Mapping[tuple[str, str], np.ndarray],
    detector: Detector,
    rule: SightingRule,
) -> Sightings:
    """The sightings `placement` (side b's frame in side a's) predicts
    between the two sides, against `detections`: (observer, target) ->
    the times at which the observer detected the target."""
    placed = {n: Track(tr.t, compose(placement, tr.pose), tr.laser, tr.ranges) for n, tr in side_b.items()}
    out = NONE
    for obs_side, tgt_side in ((side_a, placed), (placed, side_a)):
        for o, observer in obs_side.items():
            for g, target in tgt_side.items():
                out = out + _one_way(observer, target, detections.get((o, g)), detector, rule)
    return out


def _at(track: Track, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Poses of `track` at times `t` and which of `t` its time span covers."""
    inside = (t >= track.t[0]) & (t <= track.t[-1])
    return odometry_at(Poses(track.t, track.pose), t), inside


def _relative(observer_pose: np.ndarray, xy: np.ndarray) -> np.ndarray:
    d = xy - observer_pose[:, :2]
    c, s = np.cos(observer_pose[:, 2]), np.sin(observer_pose[:, 2])
    return np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]])


def _one_way(
    observer: Track, target: Track, seen: np.ndarray | None, detector: Detector, rule: SightingRule
) -> Sightings:
    if len(observer.t) == 0 or len(target.t) == 0:
        return NONE
    times = np.zeros(0) if seen is None else np.sort(np.asarray(seen, float))
    both = (times >= max(observer.t[0], target.t[0])) & (times <= min(observer.t[-1], target.t[-1]))
    g, inside = _at(target, observer.t)
    stacked = int(np.sum(inside & (np.hypot(*(g[:, :2] - observer.pose[:, :2]).T) < rule.body_m)))
    expected = missed = 0
    if observer.ranges is not None and len(observer.ranges):
        due = _in_clear_view(observer, g, inside, detector, rule)
        expected = len(due)
        if expected:
            padded = np.concatenate([[-np.inf], times, [np.inf]])
            k = np.searchsorted(padded, due)
            gap = np.minimum(due - padded[k - 1], padded[k] - due)
            missed = int(np.sum(gap > rule.slack_s))
    return Sightings(expected, missed, int(np.sum(both)), stacked)


def _in_clear_view(
    observer: Track, g: np.ndarray, inside: np.ndarray, detector: Detector, rule: SightingRule
) -> np.ndarray:
    """The observer's scan times at which the target, at poses `g` then
    (where `inside` its track), is clearly in view."""
    assert observer.ranges is not None
    rel = _relative(observer.pose, g[:, :2])
    d = np.hypot(rel[:, 0], rel[:, 1])
    angles = observer.laser.angles
    step = (angles[-1] - angles[0]) / max(len(angles) - 1, 1)
    beam = np.rint((np.arctan2(rel[:, 1], rel[:, 0]) - angles[0]) / step).astype(np.int64)
    edge = detector.beam_window + rule.margin_beams
    near = (d >= rule.min_m) & (d <= detector.max_range - rule.margin_m)
    view = inside & near & (beam >= edge) & (beam < len(angles) - edge)
    rows = np.flatnonzero(view)
    free = np.ones(len(rows), bool)
    for k in range(-detector.beam_window, detector.beam_window + 1):
        r = observer.ranges[rows, beam[rows] + k].astype(np.float64)
        no_return = ~np.isfinite(r) | (r >= observer.laser.range_max)
        free &= no_return | (r >= d[rows] + rule.margin_m)
    return observer.t[rows[free]]
