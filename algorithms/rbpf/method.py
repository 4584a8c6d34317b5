"""Method `rbpf`: every robot runs its own grid RBPF (GMapping's scheme, see
the package) in its own odometry start frame; no merging.

Params: any field of `RBPFParams` (e.g. ``particles``, ``linear_update``).
Returns, per robot, the trajectory of the best particle (highest lineage
log-likelihood at the end) at each processed scan, read back through its
ancestors, and that particle's map (`robot_maps`; `grid_map` too when there
is a single robot, since `MethodResult` has room for one map).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mrslam.algorithms.interface import MethodDeclaration, MethodResult, PhaseTimer
from mrslam.algorithms.params import load
from mrslam.core.streams import Dataset, GridMap, Poses

from .feed import run_robot
from .params import RBPFParams


@dataclass
class RBPFResult(MethodResult):
    robot_maps: dict[str, GridMap] = field(default_factory=dict)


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
        assert rs.scans is not None  # the declaration requires scans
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


METHOD = MethodDeclaration("rbpf", parse_params, run, requires=("scan",))
