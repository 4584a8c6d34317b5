"""Full maps built from a particle's ancestry, for filters whose particle
maps hold endpoints only (`RBPFParams.particle_maps`; docs/methods.md, "The RBPF
engine's particle maps").

A map with free space is asked for rarely (a merge attempt, the end of a
run) and for one particle at a time, so it is cast then: every scan the
particle's ancestry took in, at the pose it took it in at (`Lineage.inserts`).
The scans every current particle shares (`Lineage.settled`: all descend
from one particle some events back, and that point only moves forward) are
cast once into a settled map that grows with the run; a request copies it
and casts the rest of its particle's own scans. The last map built is kept:
a request for a descendant of its particle (the best particle of one
attempt is often the ancestor of the next one's) only casts the scans since.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

from .dense import DenseGrid
from .grid import TiledMaps
from .laser import LaserGeometry
from .lineage import Insert, Lineage
from .params import RBPFParams
from .raycast import cast_scan


@dataclass(frozen=True)
class ScanPiece:
    """Scans cast in addition to a lineage's: one laser, the poses (K, 3)
    and ranges (K, B) to cast them at (another filter's scans, moved)."""

    laser: LaserGeometry
    poses: np.ndarray
    ranges: np.ndarray


class FullMaps:
    """The settled full map of one filter's lineage, and full maps of its
    particles on request. `laser(robot)` gives a robot slot's laser."""

    def __init__(self, params: RBPFParams, laser: Callable[[int], LaserGeometry]):
        self.params = params
        self.laser = laser
        self.settled = TiledMaps(1, params.resolution, params.tile_size)
        self.upto = 0  # events before it are cast into `settled`
        self.scans_cast = 0  # over the run, settled and requests together
        # the last map built from the lineage alone: (events then, its particle then, map)
        self.last: tuple[int, int, TiledMaps] | None = None

    def _cast_all(self, maps: TiledMaps, inserts: Iterable[Insert]) -> None:
        for ins in inserts:
            cast_scan(maps, self.params, self.laser(ins.robot), ins.pose, ins.ranges)
            self.scans_cast += 1

    def advance(self, lineage: Lineage, n: int) -> None:
        """Cast the newly shared scans into the settled map."""
        e, j = lineage.settled(n)
        if e > self.upto:
            self._cast_all(self.settled, lineage.inserts(j, since=self.upto, end=e))
            self.upto = e

    def of(self, lineage: Lineage, n: int, particle: int, extra: Iterable[ScanPiece] = (), **dense) -> DenseGrid:
        """Particle `particle`'s full map (the lineage's scans, then `extra`),
        as `TiledMaps.dense(**dense)` gives it."""
        extra = list(extra)
        if not extra and self.last is not None:
            at, q, maps = self.last
            if lineage.ancestor(particle, at) == q:
                self._cast_all(maps, lineage.inserts(particle, since=at))
                self.last = (len(lineage), int(particle), maps)
                return maps.dense(0, **dense)
        self.advance(lineage, n)
        maps = self.settled.copy()
        self._cast_all(maps, lineage.inserts(particle, since=self.upto))
        for piece in extra:
            for pose, ranges in zip(piece.poses, piece.ranges, strict=True):
                cast_scan(maps, self.params, piece.laser, pose, ranges)
                self.scans_cast += 1
        if not extra:  # with extra scans cast last, a later extension would cast in another order
            self.last = (len(lineage), int(particle), maps)
        return maps.dense(0, **dense)
