"""Grid Rao-Blackwellised particle filter SLAM (GMapping's scheme) with
copy-on-write tile maps: the engine under the `rbpf`, `hybrid` and
`howard` methods.

    pf = ParticleFilter(RBPFParams(particles=30), LaserGeometry.from_scans(scans), seed=0)
    for odom_pose, ranges, t in readings:
        pf.step(odom_pose, ranges, t)          # True when the scan was processed
    t, poses = pf.trajectory()                 # best particle, through its ancestors
    grid = pf.map_of()                         # its map, a DenseGrid (log-odds)

Multi-robot hooks: `add_robot` (another robot's poses inside the same
particles, Howard's joint filter), `transform_grid` (a map into another
frame), `fuse_grids` / `ParticleFilter.add_map` (log-odds sum, keeping
shared tiles shared), `particle(i)` / `select` / `resample` /
`insert_scan` for methods that drive the steps themselves.

Modules: `params` (RBPFParams), `laser` (beam geometry), `grid` (tile pool,
per-particle tables, copy on write), `raycast` (map update), `scan_matcher`
(hill climbing, likelihood), `tile_memory` (the pool's memory, grown in
place), `motion` (proposal), `resampling`, `lineage` (trajectories and scans through
resampling), `full_map` (full maps cast from a lineage, for endpoint-only
particle maps), `dense` (dense grids and the hooks), `pool_add` /
`pool_transfer` (per-particle additions and moved maps, the multi-robot
fusion: `add_grids` / `transfer`), `filter` (ParticleFilter), `feed` (a
robot's log into a filter: `run_robot`, `odometry_at`). The method `rbpf`
is the adapter `method.py`.
"""

from .dense import DenseGrid, fuse_grids, transform_grid
from .feed import odometry_at, run_robot
from .filter import MapHandle, Particle, ParticleFilter, RobotSlot
from .full_map import ScanPiece
from .grid import TiledMaps
from .laser import LaserGeometry
from .params import RBPFParams
from .resampling import low_variance_indices, neff, normalized_weights
from .scan_matcher import MatchResult

__all__ = [
    "DenseGrid",
    "LaserGeometry",
    "MapHandle",
    "MatchResult",
    "Particle",
    "ParticleFilter",
    "RBPFParams",
    "RobotSlot",
    "ScanPiece",
    "TiledMaps",
    "fuse_grids",
    "low_variance_indices",
    "neff",
    "normalized_weights",
    "odometry_at",
    "run_robot",
    "transform_grid",
]
