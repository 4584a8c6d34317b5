"""The grid Rao-Blackwellised particle filter (GMapping's scheme).

Each particle carries one pose per robot slot, a log-weight and an
occupancy grid shared by its robots. A robot slot is fed by `step` with its
odometry pose and scan; one robot per filter is plain single-robot SLAM,
several robots in one filter is Howard's joint filter (a robot joining
later is added with `add_robot`, at poses given per particle).

Per reading: every particle's pose is moved by a sample of the odometry
motion model. Once the robot has moved far enough since the last processed
scan (GMapping's linear/angular update), the scan is processed:
1. each particle's pose is refined by scan matching against its own map
   (the motion sample is kept where matching fails);
2. its log-weight grows by the scan likelihood at that pose;
3. if Neff < resample_threshold * N, particles are drawn by low-variance
   resampling (maps are shared, not copied) and the log-weights reset;
4. the scan is ray cast into each particle's map (with `particle_maps:
   endpoints` only its hits' end cells, and `map_of` casts full maps from a
   particle's ancestry: docs/methods.md, "The RBPF engine's particle maps").
The first scan into an empty map is only inserted.
"""

from __future__ import annotations

from contextlib import nullcontext
from dataclasses import dataclass

import numpy as np

from mrslam.algorithms.interface import PhaseTimer
from mrslam.core.se2 import between
from mrslam.core.streams import GridMap

from .dense import DenseGrid
from .full_map import FullMaps
from .grid import TiledMaps
from .laser import LaserGeometry
from .lineage import Lineage
from .motion import sample_motion
from .params import RBPFParams
from .raycast import cast_scan
from .resampling import low_variance_indices, neff, normalized_weights
from .scan_matcher import MatchResult, match_scan


@dataclass
class RobotSlot:
    """One robot inside the filter: its laser, every particle's pose of it,
    and its odometry bookkeeping."""

    laser: LaserGeometry
    poses: np.ndarray  # (N, 3)
    last_odom: np.ndarray | None = None
    moved_linear: float = 0.0
    moved_angular: float = 0.0
    processed: int = 0


@dataclass
class MapHandle:
    """Particle `index`'s grid inside a filter's tile pool."""

    maps: TiledMaps
    index: int

    def dense(self, crop: bool = True, region=None) -> DenseGrid:
        return self.maps.dense(self.index, crop=crop, region=region)

    def slots(self) -> np.ndarray:
        """The pool slots of its tiles (equal slots mean shared storage)."""
        row = self.maps.tables[self.index]
        return row[row >= 0]


@dataclass
class Particle:
    index: int
    poses: np.ndarray  # (R, 3): one pose per robot slot
    log_weight: float  # since the last resampling
    cumulative: float  # log-likelihood of the whole lineage
    map: MapHandle

    @property
    def pose(self) -> np.ndarray:
        return self.poses[0]


class ParticleFilter:
    def __init__(
        self,
        params: RBPFParams | None = None,
        laser: LaserGeometry | None = None,
        seed: int | np.random.SeedSequence | np.random.Generator = 0,
        initial_pose=(0.0, 0.0, 0.0),
        timer: PhaseTimer | None = None,
    ):
        self.params = params or RBPFParams()
        self.rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
        self.timer = timer
        n = self.params.particles
        self.maps = TiledMaps(n, self.params.resolution, self.params.tile_size)
        self.log_weights = np.zeros(n)
        self.cumulative = np.zeros(n)
        self.robots: list[RobotSlot] = []
        self.lineage = Lineage()
        self._full = FullMaps(self.params, lambda robot: self.robots[robot].laser)
        self.last_neff = float(n)
        self.resamplings = 0
        self.last_match: MatchResult | None = None
        if laser is not None:
            self.add_robot(laser, initial_pose)

    # ------------------------------------------------------------ state

    @property
    def n(self) -> int:
        return len(self.log_weights)

    def poses(self, robot: int = 0) -> np.ndarray:
        return self.robots[robot].poses

    def weights(self) -> np.ndarray:
        """Normalised weights, tempered by 1 / (obs_gain * N) (see params)."""
        return normalized_weights(self.log_weights, 1.0 / (self.params.obs_gain * self.n))

    def particle(self, i: int) -> Particle:
        return Particle(
            index=i,
            poses=np.array([r.poses[i] for r in self.robots]),
            log_weight=float(self.log_weights[i]),
            cumulative=float(self.cumulative[i]),
            map=MapHandle(self.maps, i),
        )

    def best_particle(self) -> int:
        score = self.cumulative if self.params.best_by == "cumulative" else self.log_weights
        return int(np.argmax(score))

    def trajectory(self, robot: int = 0, particle: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(t, poses) of `robot` at each of its processed scans, along the
        ancestry of `particle` (default: the best one)."""
        return self.lineage.path(self.best_particle() if particle is None else particle, robot)

    @property
    def endpoint_maps(self) -> bool:
        """Do the particles' maps hold endpoints only (`RBPFParams.particle_maps`)?"""
        return self.params.particle_maps == "endpoints"

    def map_of(
        self, particle: int | None = None, crop: bool = True, region=None, endpoints: bool = True, extra=()
    ) -> DenseGrid:
        """A particle's (default: the best one's) full map as a dense grid,
        see `TiledMaps.dense`: its own map, or with endpoint-only particle
        maps one cast from its ancestry's scans (`full_map.FullMaps`), then the
        `ScanPiece`s in `extra` (those only with endpoint-only maps)."""
        i = self.best_particle() if particle is None else particle
        if self.endpoint_maps:
            return self._full.of(self.lineage, self.n, i, extra, crop=crop, region=region, endpoints=endpoints)
        if extra:
            raise ValueError("extra scans are cast only into maps built from a lineage (particle_maps: endpoints)")
        return self.maps.dense(i, crop=crop, region=region, endpoints=endpoints)

    @property
    def scans_cast_for_maps(self) -> int:
        """Scans cast to build full maps so far (endpoint-only particle maps)."""
        return self._full.scans_cast

    def map_note(self) -> str:
        """ ", endpoint-only particle maps (K scans cast for full maps)", or
        nothing for full particle maps (for a method's run notes)."""
        if not self.endpoint_maps:
            return ""
        return f", endpoint-only particle maps ({self.scans_cast_for_maps} scans cast for full maps)"

    def grid_map(self, particle: int | None = None) -> GridMap:
        p = self.params
        return self.map_of(particle).to_grid_map(occupied=p.occupied_threshold, free=0.0)

    # ------------------------------------------------------------ robots

    def add_robot(self, laser: LaserGeometry, poses=(0.0, 0.0, 0.0)) -> int:
        """A new robot slot at `poses` ((3,) for all particles, or (N, 3));
        returns its index."""
        poses = np.asarray(poses, dtype=float)
        poses = np.broadcast_to(poses, (self.n, 3)).copy()
        self.robots.append(RobotSlot(laser=laser, poses=poses))
        return len(self.robots) - 1

    # ------------------------------------------------------------ filtering

    def _phase(self, name: str):
        return self.timer.phase(name) if self.timer is not None else nullcontext()

    def step(self, odom_pose, ranges, t: float = 0.0, robot: int = 0) -> bool:
        """Feed one reading of `robot`: its odometry pose (own odom frame) and
        scan ranges at time `t`. Returns True if the scan was processed."""
        slot = self.robots[robot]
        odom = np.asarray(odom_pose, dtype=float)
        first = slot.last_odom is None
        if not first:
            inc = between(slot.last_odom, odom)
            with self._phase("motion"):
                self.predict(inc, robot)
            slot.moved_linear += float(np.hypot(inc[0], inc[1]))
            slot.moved_angular += abs(float(inc[2]))
        slot.last_odom = odom
        p = self.params
        if first or slot.moved_linear >= p.linear_update or slot.moved_angular >= p.angular_update:
            self.update(ranges, t, robot)
            slot.moved_linear = slot.moved_angular = 0.0
            return True
        return False

    def predict(self, increment, robot: int = 0) -> None:
        """Move every particle's pose of `robot` by a sample of the motion
        model for the odometry `increment` (in the robot's previous frame)."""
        slot = self.robots[robot]
        slot.poses = sample_motion(slot.poses, increment, self.params, self.rng)

    def update(self, ranges, t: float = 0.0, robot: int = 0) -> None:
        """Process a scan of `robot` now: match, weight, resample, insert."""
        slot = self.robots[robot]
        r = slot.laser.check(ranges)
        kept = r if self.endpoint_maps else None  # what a full map is built from
        if self.maps.slots_used == 0:  # nothing was ever mapped: nothing to match against
            self.lineage.record(robot, t, slot.poses, kept)
            with self._phase("map_update"):
                self._insert_into_empty(r, slot)
            slot.processed += 1
            return
        p = self.params
        beams = slot.laser.matching_beams(r, p.usable_range, p.beam_skip)
        with self._phase("scan_matching"):
            if len(beams):
                m = match_scan(self.maps, slot.poses, r[beams], slot.laser.cos[beams], slot.laser.sin[beams], p)
                slot.poses = m.poses
                self.log_weights += m.log_likelihood
                self.cumulative += m.log_likelihood
                self.last_match = m
        self.lineage.record(robot, t, slot.poses, kept)
        with self._phase("resampling"):
            self.resample()
        with self._phase("map_update"):
            self._insert(r, slot, slot.poses)
        slot.processed += 1

    def resample(self, force: bool = False) -> bool:
        """Low-variance resampling if Neff < resample_threshold * N (or if
        `force`); returns whether it happened."""
        self.last_neff = neff(self.weights())
        if not force and self.last_neff >= self.params.resample_threshold * self.n:
            return False
        self.select(low_variance_indices(self.weights(), self.rng))
        self.log_weights[:] = 0.0
        self.resamplings += 1
        return True

    def select(self, indices) -> None:
        """Particle k becomes a copy of particle indices[k] (poses, lineage,
        map: shared tiles); log-weights are carried along."""
        idx = np.asarray(indices, dtype=np.intp)
        if idx.shape != (self.n,):
            raise ValueError(f"need {self.n} indices, got shape {idx.shape}")
        for slot in self.robots:
            slot.poses = slot.poses[idx]
        self.log_weights = self.log_weights[idx]
        self.cumulative = self.cumulative[idx]
        self.maps.select(idx)
        self.lineage.select(idx)

    # ------------------------------------------------------------ maps

    def insert_scan(self, ranges, robot: int = 0, particles=None, poses=None) -> None:
        """Ray cast a scan of `robot` into the maps of `particles` (default:
        all) at `poses` (default: their current poses of that robot), without
        matching or weighting: the map-update step on its own."""
        slot = self.robots[robot]
        idx = np.arange(self.n) if particles is None else np.asarray(particles, dtype=np.int64)
        at = slot.poses[idx] if poses is None else np.asarray(poses, dtype=float).reshape(len(idx), 3)
        r = slot.laser.check(ranges)
        if self.endpoint_maps:
            rows = np.full((self.n, 3), np.nan)
            rows[idx] = at
            self.lineage.record_scan(robot, rows, r)
        self._insert(r, slot, at, idx)

    def _insert(self, r: np.ndarray, slot: RobotSlot, poses: np.ndarray, particles=None) -> None:
        cast_scan(self.maps, self.params, slot.laser, poses, r, particles=particles, endpoints_only=self.endpoint_maps)

    def _insert_into_empty(self, r: np.ndarray, slot: RobotSlot) -> None:
        if np.all(slot.poses == slot.poses[0]):
            # Identical particles get one map: insert once, share it.
            self._insert(r, slot, slot.poses[:1])
            self.maps.share(0)
        else:
            self._insert(r, slot, slot.poses)

    def add_map(self, grid: DenseGrid) -> None:
        """Fusion hook: add the log-odds of `grid` (already in this filter's
        frame and cell lattice, e.g. from `transform_grid`) to every
        particle's map. Shared tiles stay shared."""
        if self.endpoint_maps:
            raise ValueError("add_map needs particle_maps: full (a lineage does not record added grids)")
        self.maps.add(grid, self.params.l_min, self.params.l_max)
