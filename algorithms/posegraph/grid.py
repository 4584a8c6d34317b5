"""An occupancy grid from the smoothed trajectories: the scans inserted at
the poses the graph gives for their times, with the ray casting and
log-odds of the grid RBPF (`algorithms.rbpf`, one "particle"), so that the
maps of posegraph and of the filters are made alike and compare fairly.
A scan is inserted once the robot moved `spacing` (m, rad) since the last
one inserted: a robot standing still would otherwise pile up evidence in
the few cells it sees."""

from __future__ import annotations

import numpy as np

from mrslam.algorithms.rbpf import LaserGeometry, RBPFParams, TiledMaps
from mrslam.algorithms.rbpf.raycast import cast_scan
from mrslam.core.se2 import wrap
from mrslam.core.streams import GridMap, Poses, Scans

from .timeline import KeyframeRule, keyframes


def _at(traj: Poses, t: np.ndarray) -> np.ndarray:
    th = np.unwrap(traj.pose[:, 2])
    return np.column_stack(
        [np.interp(t, traj.t, traj.pose[:, 0]), np.interp(t, traj.t, traj.pose[:, 1]), wrap(np.interp(t, traj.t, th))]
    )


def grid_map(
    trajectories: dict[str, Poses],
    scans: dict[str, Scans],
    params: RBPFParams = RBPFParams(),  # noqa: B008 -- a frozen dataclass
    spacing: tuple[float, float] = (0.1, 0.1),
) -> GridMap:
    maps = TiledMaps(1, params.resolution, params.tile_size)
    rule = KeyframeRule(distance=spacing[0], angle=spacing[1])
    for r, traj in trajectories.items():
        sc = scans[r]
        inside = np.flatnonzero((sc.t >= traj.t[0]) & (sc.t <= traj.t[-1]))
        poses = _at(traj, sc.t[inside])
        chosen = keyframes(sc.t[inside], poses, rule)
        laser = LaserGeometry.from_scans(sc)
        # a beam with no return clears space up to the sensor's range, not
        # up to the filters' usable range
        usable = min(params.usable_range, laser.range_max)
        for pose, ranges in zip(poses[chosen], sc.ranges[inside[chosen]], strict=True):
            cast_scan(maps, params, laser, pose, laser.check(ranges), usable_range=usable)
    return maps.dense(0).to_grid_map(params.occupied_threshold)
