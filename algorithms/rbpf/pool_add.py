"""Adding a different grid to different particles of one filter
(`add_grids`), on the copy-on-write tile pool of `grid.TiledMaps`.

`TiledMaps.add` adds one grid to every particle; the hybrid method's batch
update needs m^a(i) + lup(m^b(j(i))), a grid per group of particles. This
module is that hook, built on the layout `grid` documents (tables of pool
slots, reference counts, a free stack, int16 log-odds and packed endpoint
statistics per cell): for each tile a group's grid touches, the group's
particles that share a slot with particles outside the group get one
private copy between them (copy on write), and the evidence is merged into
it once. Particles of one group that shared a tile still share it
afterwards.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .dense import DenseGrid
from .grid import (
    CH_HITS,
    CH_LO,
    HITS_MAX,
    HITS_SHIFT,
    LO_SCALE,
    MEAN_BITS,
    MEAN_MASK,
    MEAN_STEPS,
    TiledMaps,
    alloc_slot,
    clear_tile,
    copy_tile,
)


@nb.njit(cache=True, inline="always")
def merge_hits(packed, n1, m1x, m1y):
    """Packed endpoint statistics of a cell plus n1 endpoints whose mean is
    (m1x, m1y) in 1 / MEAN_STEPS of a cell."""
    n0 = packed >> HITS_SHIFT
    m0x = ((packed >> MEAN_BITS) & MEAN_MASK) + 0.5
    m0y = (packed & MEAN_MASK) + 0.5
    n = n0 + n1
    qx = min(max(int((n0 * m0x + n1 * m1x) / n), 0), MEAN_MASK)
    qy = min(max(int((n0 * m0y + n1 * m1y) / n), 0), MEAN_MASK)
    return (min(n, HITS_MAX) << HITS_SHIFT) | (qx << MEAN_BITS) | qy


@nb.njit(cache=True, inline="always")
def merge_hits_at_centre(packed, n1):
    """`merge_hits` with the new endpoints at the cell's centre (a moved
    endpoint mean does not survive the rotation)."""
    centre = MEAN_STEPS >> 1
    return merge_hits(packed, n1, centre, centre)


@nb.njit(cache=True)
def _merge(cells, slot, q_lo, hits, mean, gy0, gy1, gx0, gx1, ix0, iy0, oy, ox, lo_min, lo_max):
    """cells[slot] += grid evidence over global cells [gy0, gy1) x [gx0, gx1)."""
    for gy in range(gy0, gy1):
        for gx in range(gx0, gx1):
            r = gy - iy0
            c = gx - ix0
            ly = gy - oy
            lx = gx - ox
            v = cells[slot, ly, lx, CH_LO] + q_lo[r, c]
            cells[slot, ly, lx, CH_LO] = min(max(v, lo_min), lo_max)
            n1 = hits[r, c]
            if n1 > 0:
                cells[slot, ly, lx, CH_HITS] = merge_hits(
                    cells[slot, ly, lx, CH_HITS], n1, mean[r, c, 0] * MEAN_STEPS, mean[r, c, 1] * MEAN_STEPS
                )


@nb.njit(cache=True)
def _add_group(
    cells, refcount, free, counters, tables, tx0, ty0, shift, members, q_lo, hits, mean, ix0, iy0, lo_min, lo_max
):
    size = 1 << shift
    h, w = q_lo.shape
    m = members.shape[0]
    old = np.empty(m, np.int32)
    new = np.empty(m, np.int32)
    for ty in range(iy0 >> shift, ((iy0 + h - 1) >> shift) + 1):
        gy0 = max(ty * size, iy0)
        gy1 = min((ty + 1) * size, iy0 + h)
        for tx in range(ix0 >> shift, ((ix0 + w - 1) >> shift) + 1):
            gx0 = max(tx * size, ix0)
            gx1 = min((tx + 1) * size, ix0 + w)
            evidence = False
            for gy in range(gy0, gy1):
                for gx in range(gx0, gx1):
                    if q_lo[gy - iy0, gx - ix0] != 0 or hits[gy - iy0, gx - ix0] != 0:
                        evidence = True
                        break
                if evidence:
                    break
            if not evidence:
                continue
            jy = ty - ty0
            jx = tx - tx0
            done = 0
            for i in range(m):
                p = members[i]
                slot = tables[p, jy, jx]
                k = 0
                while k < done and old[k] != slot:
                    k += 1
                if k < done:
                    tables[p, jy, jx] = new[k]
                    continue
                # First member seen with this slot: how many of the group hold it.
                count = 0
                for j in range(i, m):
                    if tables[members[j], jy, jx] == slot:
                        count += 1
                if slot < 0:
                    target = alloc_slot(free, counters)
                    clear_tile(cells, target)
                    refcount[target] = count
                elif refcount[slot] > count:
                    target = alloc_slot(free, counters)
                    copy_tile(cells, target, slot)
                    refcount[target] = count
                    refcount[slot] -= count
                else:
                    target = slot
                _merge(
                    cells, target, q_lo, hits, mean, gy0, gy1, gx0, gx1, ix0, iy0, ty * size, tx * size, lo_min, lo_max
                )
                old[done] = slot
                new[done] = target
                done += 1
                tables[p, jy, jx] = target


def _fresh_tiles_bound(maps: TiledMaps, members: np.ndarray, tile_box) -> int:
    """Upper bound on the new slots one group can need: one per distinct
    slot among its members, per tile of the box."""
    (jy0, jy1), (jx0, jx1) = tile_box
    sub = maps.tables[members][:, jy0:jy1, jx0:jx1].reshape(len(members), -1)
    srt = np.sort(sub, axis=0)
    return int(np.count_nonzero(np.diff(srt, axis=0)) + srt.shape[1])


def add_grids(maps: TiledMaps, grids: list[DenseGrid], owner, l_min: float, l_max: float) -> None:
    """Add grid owner[i] to the map of particle i, for every i with
    owner[i] >= 0. The grids are in the maps' frame and lattice (e.g. from
    `grids.warp_grid`); log-odds are clamped to [l_min, l_max] as the
    engine does. Particles of one grid that shared a tile still share it."""
    owner = np.asarray(owner, dtype=np.int64)
    if owner.shape != (maps.n,):
        raise ValueError(f"owner: need one entry per particle ({maps.n}), got shape {owner.shape}")
    maps.materialise_all()
    res = maps.resolution
    lim = (int(round(l_min * LO_SCALE)), int(round(l_max * LO_SCALE)))
    for g, grid in enumerate(grids):
        members = np.flatnonzero(owner == g).astype(np.int64)
        h, w = grid.shape
        if len(members) == 0 or h == 0 or w == 0:
            continue
        ix0, iy0 = grid.cell_offset(res)
        maps.cover((ix0 * res, iy0 * res), ((ix0 + w - 1) * res, (iy0 + h - 1) * res), margin=0)
        tx0, ty0 = (int(v) for v in maps.tile_origin)
        box = (
            ((iy0 >> maps.shift) - ty0, ((iy0 + h - 1) >> maps.shift) - ty0 + 1),
            ((ix0 >> maps.shift) - tx0, ((ix0 + w - 1) >> maps.shift) - tx0 + 1),
        )
        maps.reserve(_fresh_tiles_bound(maps, members, box))
        q_lo = np.round(grid.logodds.astype(np.float64) * LO_SCALE).astype(np.int32)
        hits = (grid.hits if grid.hits is not None else np.zeros((h, w))).astype(np.int32)
        mean = (grid.mean if grid.mean is not None else np.full((h, w, 2), 0.5)).astype(np.float32)
        _add_group(
            maps.cells,
            maps.refcount,
            maps.free,
            maps.counters,
            maps.tables,
            tx0,
            ty0,
            maps.shift,
            members,
            q_lo,
            hits,
            mean,
            ix0,
            iy0,
            lim[0],
            lim[1],
        )
