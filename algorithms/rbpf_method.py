"""Method `rbpf`: every robot runs its own grid RBPF (GMapping's scheme, see
`rbpf/`) in its own odometry start frame; no merging.

Params: any field of `RBPFParams` (e.g. ``particles``, ``linear_update``).
Returns, per robot, the trajectory of the best particle (highest lineage
log-likelihood at the end) at each processed scan, read back through its
ancestors, and that particle's map (`robot_maps`; `grid_map` too when there
is a single robot, since `MethodResult` has room for one map).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mrslam.core.se2 import wrap
from mrslam.core.streams import Dataset, GridMap, Odometry, Poses

from .interface import MethodResult, PhaseTimer
from .params import load
from .rbpf import LaserGeometry, ParticleFilter, RBPFParams

REQUIRES = ("scan",)


@dataclass
class RBPFResult(MethodResult):
    robot_maps: dict[str, GridMap] = field(default_factory=dict)


def odometry_at(odom: Odometry, t: np.ndarray) -> np.ndarray:
    """Odometry poses at times `t`: the recorded pose where the times are the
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


def parse_params(params) -> RBPFParams:
    return load(RBPFParams, params)


def run(dataset: Dataset, params: dict, seed: int) -> MethodResult:
    p = parse_params(params)
    timer = PhaseTimer()
    trajectories: dict[str, Poses] = {}
    maps: dict[str, GridMap] = {}
    notes = []
    for name in dataset.robot_names():
        rs = dataset.robots[name]
        # Each robot gets its own stream of random numbers, fixed by (seed, robot).
        rng = np.random.default_rng(np.random.SeedSequence([seed, rs.index]))
        assert rs.scans is not None  # REQUIRES: scans
        pf = run_robot(rs.odom, rs.scans, p, rng, timer)
        with timer.phase("map_export"):
            t, pose = pf.trajectory()
            trajectories[name] = Poses(t=t, pose=pose)
            maps[name] = pf.grid_map()
        notes.append(
            f"{name}: {len(t)} of {len(rs.scans)} scans processed, {pf.resamplings} resamplings, "
            f"{pf.maps.unique_bytes() / 1e6:.1f} MB of map tiles for {p.particles} particles{pf.map_note()}"
        )
    return RBPFResult(
        trajectories=trajectories,
        frame="per_robot",
        grid_map=next(iter(maps.values())) if len(maps) == 1 else None,
        phases=timer.totals,
        phases_cpu=timer.cpu,
        deferred=timer.deferred,
        notes=notes,
        robot_maps=maps,
    )
