"""Map update: every beam of a scan, ray cast into each particle's grid
(cells along the beam become freer, the end cell more occupied), writing
through copy on write into the shared tile pool of `grid.TiledMaps`."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .grid import (
    CH_HITS,
    CH_LO,
    FREE_TOP,
    HITS_MAX,
    HITS_SHIFT,
    LO_SCALE,
    MEAN_BITS,
    MEAN_MASK,
    MEAN_STEPS,
    USED,
    TiledMaps,
    alloc_slot,
    clear_tile,
    copy_tile,
    pack_hits,
)
from .laser import LaserGeometry
from .params import RBPFParams


@nb.njit(cache=True, inline="always")
def _writable(cells, refcount, free, counters, tables, p, jy, jx):
    """Slot of particle p's tile (jy, jx), made private to p first."""
    slot = tables[p, jy, jx]
    if slot >= 0 and refcount[slot] == 1:
        return slot
    new = alloc_slot(free, counters)
    if slot < 0:
        clear_tile(cells, new)
    else:
        copy_tile(cells, new, slot)
        refcount[slot] -= 1
    refcount[new] = 1
    tables[p, jy, jx] = new
    return new


@nb.njit(cache=True, inline="always")
def _beam(r, usable, range_min, range_max, clear_no_return):
    """(kind, length) of a beam: 0 skipped, 1 ends on a hit, 2 clears only."""
    if not r > range_min:
        return 0, r
    if r >= range_max:
        if not clear_no_return:
            return 0, r
        # no return: nothing within the laser's reach, which may be shorter
        # than the usable range
        return 2, min(usable, range_max)
    if r >= usable:
        return 2, usable
    return 1, r


@nb.njit(cache=True, parallel=True)
def _pending_under(
    tables,
    pending,
    wanted,
    tx0,
    ty0,
    shift,
    res,
    particles,
    poses,
    ranges,
    cos_a,
    sin_a,
    usable,
    range_min,
    range_max,
    clear_no_return,
):
    """Mark in `wanted` every tile awaiting a deferred fill that the rays of
    `_integrate` could write. The line between two points half a tile apart
    lies in their bounding box, and a ray's cells lie within one cell of its
    line, so the tiles of those boxes grown by one cell hold every cell the
    ray visits: a few more tiles than the ray itself, at a sixteenth of the
    steps."""
    size = 1 << shift
    half = 0.5 * size * res
    ty_n = tables.shape[1]
    tx_n = tables.shape[2]
    inv = 1.0 / res
    for k in nb.prange(particles.shape[0]):
        p = particles[k]
        x = poses[k, 0]
        y = poses[k, 1]
        c = math.cos(poses[k, 2])
        s = math.sin(poses[k, 2])
        for b in range(ranges.shape[0]):
            kind, r = _beam(ranges[b], usable, range_min, range_max, clear_no_return)
            if kind == 0:
                continue
            dx = c * cos_a[b] - s * sin_a[b]
            dy = s * cos_a[b] + c * sin_a[b]
            steps = int(math.ceil(r / half))
            ax = x
            ay = y
            for i in range(1, steps + 1):
                t = r if i == steps else i * half
                bx = x + t * dx
                by = y + t * dy
                jx0 = (int(math.floor(min(ax, bx) * inv)) - 1 >> shift) - tx0
                jx1 = (int(math.floor(max(ax, bx) * inv)) + 1 >> shift) - tx0
                jy0 = (int(math.floor(min(ay, by) * inv)) - 1 >> shift) - ty0
                jy1 = (int(math.floor(max(ay, by) * inv)) + 1 >> shift) - ty0
                for jy in range(max(jy0, 0), min(jy1, ty_n - 1) + 1):
                    for jx in range(max(jx0, 0), min(jx1, tx_n - 1) + 1):
                        slot = tables[p, jy, jx]
                        if slot >= 0 and pending[slot] >= 0:
                            wanted[slot] = 1
                ax = bx
                ay = by


@nb.njit(cache=True)
def _integrate(
    cells,
    refcount,
    free,
    counters,
    tables,
    tx0,
    ty0,
    shift,
    res,
    particles,
    poses,
    ranges,
    cos_a,
    sin_a,
    usable,
    range_min,
    range_max,
    clear_no_return,
    l_free,
    l_occ,
    l_min,
    l_max,
    start,
    endpoints_only,
):
    """Ray cast particles[start:]; returns where it stopped (the pool is
    short of free tiles). With `endpoints_only` only the end cells of hits
    are written (the particle maps GMapping's ROS wrapper keeps)."""
    n_beams = ranges.shape[0]
    mask = (1 << shift) - 1
    cap = cells.shape[0]
    ty_n = tables.shape[1]
    tx_n = tables.shape[2]
    inv = 1.0 / res
    ends = np.empty((n_beams, 2), np.float64)
    kind = np.zeros(n_beams, np.int8)  # 0 skip, 1 hit, 2 free only
    for k in range(start, particles.shape[0]):
        p = particles[k]
        x = poses[k, 0]
        y = poses[k, 1]
        c = math.cos(poses[k, 2])
        s = math.sin(poses[k, 2])
        ix0 = int(math.floor(x * inv))
        iy0 = int(math.floor(y * inv))
        bx0 = ix0
        bx1 = ix0
        by0 = iy0
        by1 = iy0
        for b in range(n_beams):
            kind[b], r = _beam(ranges[b], usable, range_min, range_max, clear_no_return)
            if kind[b] == 0:
                continue
            ex = x + r * (c * cos_a[b] - s * sin_a[b])
            ey = y + r * (s * cos_a[b] + c * sin_a[b])
            ends[b, 0] = ex
            ends[b, 1] = ey
            ix = int(math.floor(ex * inv))
            iy = int(math.floor(ey * inv))
            bx0 = min(bx0, ix)
            bx1 = max(bx1, ix)
            by0 = min(by0, iy)
            by1 = max(by1, iy)
        # Every tile this particle can touch lies in the bounding box of its rays.
        bound = ((bx1 >> shift) - (bx0 >> shift) + 1) * ((by1 >> shift) - (by0 >> shift) + 1)
        if counters[FREE_TOP] + cap - counters[USED] < bound:
            return k
        cur_jx = -1
        cur_jy = -1
        slot = -1
        for b in range(n_beams):
            if kind[b] == 0:
                continue
            ex = ends[b, 0]
            ey = ends[b, 1]
            x1 = int(math.floor(ex * inv))
            y1 = int(math.floor(ey * inv))
            cx = ix0
            cy = iy0
            dx = abs(x1 - cx)
            dy = -abs(y1 - cy)
            sx = 1 if cx < x1 else -1
            sy = 1 if cy < y1 else -1
            err = dx + dy
            # The line reaches (x1, y1) after exactly max(dx, -dy) steps; the
            # cells before it become freer, then the end cell (a hit) more occupied.
            steps = dx if dx > -dy else -dy
            if endpoints_only:
                if kind[b] != 1:
                    continue
                steps = 0
                cx = x1
                cy = y1
            for _ in range(steps):
                jx = (cx >> shift) - tx0
                jy = (cy >> shift) - ty0
                if 0 <= jx < tx_n and 0 <= jy < ty_n:
                    if jx != cur_jx or jy != cur_jy:
                        slot = _writable(cells, refcount, free, counters, tables, p, jy, jx)
                        cur_jx = jx
                        cur_jy = jy
                    lx = cx & mask
                    ly = cy & mask
                    v = cells[slot, ly, lx, CH_LO] + l_free
                    cells[slot, ly, lx, CH_LO] = v if v > l_min else l_min
                e2 = 2 * err
                if e2 >= dy:
                    err += dy
                    cx += sx
                if e2 <= dx:
                    err += dx
                    cy += sy
            if kind[b] != 1:
                continue
            # The tile lookup of the loop above, written out again: numba
            # compiled the loop several times slower with it in a helper.
            jx = (cx >> shift) - tx0
            jy = (cy >> shift) - ty0
            if 0 <= jx < tx_n and 0 <= jy < ty_n:
                if jx != cur_jx or jy != cur_jy:
                    slot = _writable(cells, refcount, free, counters, tables, p, jy, jx)
                    cur_jx = jx
                    cur_jy = jy
                lx = cx & mask
                ly = cy & mask
                v = cells[slot, ly, lx, CH_LO] + l_occ
                cells[slot, ly, lx, CH_LO] = v if v < l_max else l_max
                packed = cells[slot, ly, lx, CH_HITS]
                n = (packed >> HITS_SHIFT) + 1
                if n > HITS_MAX:
                    n = HITS_MAX
                # Running mean of the endpoints, in 1/MEAN_STEPS of a cell.
                mx = ((packed >> MEAN_BITS) & MEAN_MASK) + 0.5
                my = (packed & MEAN_MASK) + 0.5
                mx += ((ex * inv - cx) * MEAN_STEPS - mx) / n
                my += ((ey * inv - cy) * MEAN_STEPS - my) / n
                qx = min(max(int(mx), 0), MEAN_MASK)
                qy = min(max(int(my), 0), MEAN_MASK)
                cells[slot, ly, lx, CH_HITS] = pack_hits(n, qx, qy)
    return particles.shape[0]


def scan_bounds(
    poses: np.ndarray, ranges: np.ndarray, cos_a: np.ndarray, sin_a: np.ndarray, usable: float
) -> tuple[np.ndarray, np.ndarray]:
    """(lo_xy, hi_xy) of all rays of a scan from every pose in `poses`."""
    r = np.minimum(np.where(np.isfinite(ranges), ranges, usable), usable)
    lx, ly = r * cos_a, r * sin_a
    c, s = np.cos(poses[:, 2:3]), np.sin(poses[:, 2:3])
    ex = poses[:, 0:1] + c * lx - s * ly
    ey = poses[:, 1:2] + s * lx + c * ly
    lo = np.array([min(ex.min(), poses[:, 0].min()), min(ey.min(), poses[:, 1].min())])
    hi = np.array([max(ex.max(), poses[:, 0].max()), max(ey.max(), poses[:, 1].max())])
    return lo, hi


def integrate_scan(
    maps: TiledMaps,
    poses: np.ndarray,
    ranges: np.ndarray,
    cos_a: np.ndarray,
    sin_a: np.ndarray,
    *,
    usable_range: float,
    range_min: float,
    range_max: float,
    clear_no_return: bool,
    l_free: float,
    l_occ: float,
    l_min: float,
    l_max: float,
    particles=None,
    endpoints_only: bool = False,
) -> None:
    """Insert one scan into the maps of `particles` (default 0 .. len(poses) - 1),
    particle particles[k] seen from poses[k]. Beams at or beyond `usable_range` (and beams with
    no return, if `clear_no_return`: up to range_max at most) clear free space up to it and mark no
    endpoint."""
    poses = np.ascontiguousarray(poses, dtype=np.float64)
    ranges = np.ascontiguousarray(ranges, dtype=np.float64)
    if particles is None:
        particles = np.arange(len(poses))
    particles = np.ascontiguousarray(particles, dtype=np.int64)
    if (
        particles.shape != (len(poses),)
        or len(particles)
        and not (0 <= particles.min() and particles.max() < maps.n and len(np.unique(particles)) == len(particles))
    ):
        raise ValueError("particles: need one distinct particle index per pose")
    lo, hi = scan_bounds(poses, ranges, cos_a, sin_a, min(usable_range, range_max))
    maps.cover(lo, hi)
    q = lambda v: int(round(v * LO_SCALE))  # noqa: E731

    if maps.has_pending():
        # The tiles the rays will write must hold their deferred fills first.
        wanted = np.zeros(maps.capacity, np.uint8)
        _pending_under(
            maps.tables,
            maps.pending,
            wanted,
            int(maps.tile_origin[0]),
            int(maps.tile_origin[1]),
            maps.shift,
            maps.resolution,
            particles,
            poses,
            ranges,
            cos_a,
            sin_a,
            float(usable_range),
            float(range_min),
            float(range_max),
            bool(clear_no_return),
        )
        maps.materialise(np.flatnonzero(wanted))
    start = 0
    while start < len(poses):
        start = _integrate(
            maps.cells,
            maps.refcount,
            maps.free,
            maps.counters,
            maps.tables,
            int(maps.tile_origin[0]),
            int(maps.tile_origin[1]),
            maps.shift,
            maps.resolution,
            particles,
            poses,
            ranges,
            cos_a,
            sin_a,
            float(usable_range),
            float(range_min),
            float(range_max),
            bool(clear_no_return),
            q(l_free),
            q(l_occ),
            q(l_min),
            q(l_max),
            start,
            bool(endpoints_only),
        )
        if start < len(poses):
            # The kernel stopped before a particle whose rays might need more
            # fresh tiles than the pool has; room for a few particles' worth.
            tiles = _box_tiles(maps, lo, hi)
            maps.reserve(max(tiles * 4, maps.capacity // 2))


def cast_scan(
    maps: TiledMaps,
    params: RBPFParams,
    laser: LaserGeometry,
    poses: np.ndarray,
    ranges: np.ndarray,
    *,
    particles=None,
    endpoints_only: bool = False,
    usable_range: float | None = None,
) -> None:
    """`integrate_scan` with the map settings of `params` and the beam
    geometry of `laser` (`usable_range` other than the params' where given)."""
    integrate_scan(
        maps,
        np.asarray(poses, dtype=float).reshape(-1, 3),
        ranges,
        laser.cos,
        laser.sin,
        usable_range=params.usable_range if usable_range is None else usable_range,
        range_min=laser.range_min,
        range_max=laser.range_max,
        clear_no_return=params.clear_no_return,
        l_free=params.l_free,
        l_occ=params.l_occ,
        l_min=params.l_min,
        l_max=params.l_max,
        particles=particles,
        endpoints_only=endpoints_only,
    )


def _box_tiles(maps: TiledMaps, lo, hi) -> int:
    t_lo = np.floor(np.asarray(lo) / maps.resolution).astype(np.int64) >> maps.shift
    t_hi = np.floor(np.asarray(hi) / maps.resolution).astype(np.int64) >> maps.shift
    return int(np.prod(t_hi - t_lo + 1))
