"""Robot-robot detections synthesised from ground truth and laser line of
sight, for logs that never recorded any (single-robot logs split into
several robots, simulated CARMEN logs).

Robot i detects robot j at the time of each of i's scans when
- both are active (j's ground truth covers that time),
- j is within `max_range` and inside i's laser field of view, and
- i's own scan shows free space up to j: the beams around j's bearing all
  reach at least (distance - clearance). In a split log the other robot was
  not physically there, so the beam shows what lies behind it; a shorter
  beam means a wall is in between.
Range, bearing and relative heading get Gaussian noise with the configured
standard deviations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mrslam.core.se2 import wrap
from mrslam.core.streams import Poses, RobotDetections, Scans


@dataclass(frozen=True)
class DetectionSensor:
    max_range: float = 6.0
    range_sigma: float = 0.05
    bearing_sigma: float = 0.02
    heading_sigma: float = 0.05
    clearance: float = 0.3
    beam_window: int = 2


def interpolate_poses(gt: Poses, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Poses at times `t` (linear in x, y and unwrapped theta); the mask says
    which times lie inside the ground truth's time span."""
    inside = (t >= gt.t[0]) & (t <= gt.t[-1])
    theta = np.unwrap(gt.pose[:, 2])
    out = np.column_stack(
        [
            np.interp(t, gt.t, gt.pose[:, 0]),
            np.interp(t, gt.t, gt.pose[:, 1]),
            wrap(np.interp(t, gt.t, theta)),
        ]
    )
    return out, inside


def line_of_sight(
    scans: Scans, rows: np.ndarray, bearing: np.ndarray, distance: np.ndarray, clearance: float, window: int
) -> np.ndarray:
    """For scan rows[k], is every beam within `window` of bearing[k] free up
    to distance[k] - clearance? Bearings outside the field of view fail."""
    idx = np.rint((bearing - scans.angle_min) / scans.angle_increment).astype(np.int64)
    in_fov = (idx >= 0) & (idx < scans.n_beams)
    ok = in_fov.copy()
    need = distance - clearance
    for off in range(-window, window + 1):
        j = np.clip(idx + off, 0, scans.n_beams - 1)
        r = scans.ranges[rows, j].astype(np.float64)
        ok &= r >= need
    return ok


def synthesize(
    observers: dict[int, tuple[Scans, Poses]], sensor: DetectionSensor, rng: np.random.Generator
) -> dict[int, RobotDetections]:
    """Detections per observer index; `observers` maps robot index -> (its
    scans, its ground truth), all on the common time axis."""
    out: dict[int, RobotDetections] = {}
    for i in sorted(observers):
        scans_i, gt_i = observers[i]
        pose_i, inside_i = interpolate_poses(gt_i, scans_i.t)
        parts = []
        for j in sorted(observers):
            if j == i:
                continue
            pose_j, inside_j = interpolate_poses(observers[j][1], scans_i.t)
            d = pose_j[:, :2] - pose_i[:, :2]
            dist = np.hypot(d[:, 0], d[:, 1])
            bearing = wrap(np.arctan2(d[:, 1], d[:, 0]) - pose_i[:, 2])
            cand = np.flatnonzero(inside_i & inside_j & (dist <= sensor.max_range) & (dist > 0))
            seen = cand[line_of_sight(scans_i, cand, bearing[cand], dist[cand], sensor.clearance, sensor.beam_window)]
            heading = wrap(pose_j[seen, 2] - pose_i[seen, 2])
            parts.append((scans_i.t[seen], np.full(len(seen), j), dist[seen], bearing[seen], heading))
        t = np.concatenate([p[0] for p in parts]) if parts else np.zeros(0)
        order = np.argsort(t, kind="stable")
        cols = [np.concatenate([p[k] for p in parts])[order] if parts else np.zeros(0) for k in range(5)]
        n = len(order)
        z = rng.standard_normal((n, 3))
        out[i] = RobotDetections(
            t=cols[0],
            robot=cols[1].astype(np.int64),
            range=np.maximum(cols[2] + sensor.range_sigma * z[:, 0], 0.0),
            bearing=wrap(cols[3] + sensor.bearing_sigma * z[:, 1]),
            heading=wrap(cols[4] + sensor.heading_sigma * z[:, 2]),
        )
    return out
