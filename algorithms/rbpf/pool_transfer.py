"""Adding one filter's particle maps, moved by a rigid transform, into
another's, tile pool to tile pool (`transfer`): the map fusion
of the hybrid method's batch update (robot b's maps into robot a's) with
lup "mean".

Destination particle k gets source particle j(k)'s grid moved by the
transform mu added in: every destination cell takes the source cell under
its centre mapped back by mu^-1, the nearest-neighbour rule of the
engine's `transform_grid`, so the result is what adding
`transform_grid(src.dense(j), mu)` would give, without building a dense
grid per particle and warping each.

Work is done once per distinct destination tile, not once per particle:
b's particles share most of their tiles (copy on write since their common
ancestors; tests/benchmarks/RESULTS.md, "Integration (particle
regeneration + batch update)", has the counts), so two source particles
that hold the same slots in every source tile a destination tile reads
move it identically; and when, in addition, their
destination particles held the same slot there (a's particles share tiles
too), the fused tile is the same. Each distinct (old slot, source tiles)
pair is computed once, into the old slot itself when nobody else holds it,
else into a fresh slot that all its particles share, with the reference
counts of the engine's copy on write, so a later scan that writes into one
particle's tile copies it first as for any shared tile. The moved source
tile, the costly part (a rotated read), is gathered once per distinct
(destination tile, source tiles) and added into every fused tile that
takes it (fewer gathers than fused tiles: RESULTS, as above).

Deferred (`defer`, the hybrid's `fusion: lazy`): the slots, tables and
reference counts are set as above, and each fused tile's cells are
computed when the tile is first read (`DeferredFills`); the tiles of
particles that die before anything reads them are never computed.
"""

from __future__ import annotations

import math
import sys
import time
from contextlib import nullcontext

import numba as nb
import numpy as np

from mrslam.core.se2 import compose, inverse

from .dense import DenseGrid
from .grid import CH_HITS, CH_LO, CHANNELS, HITS_SHIFT, LO_SCALE, TiledMaps, alloc_slot
from .pool_add import add_grids, merge_hits_at_centre

# The fill reads a cell's two int16 channels as one 32-bit word, log-odds in
# the low half.
if sys.byteorder != "little" or CH_LO != 0 or CHANNELS != 2:
    raise ImportError("pool_transfer assumes little-endian cells (log-odds, endpoints)")

# jobs[t] = (target slot, old slot or -1, k: index of the source particle to
# read, i, j: destination tile box[0] + i, box[2] + j)
_JOB_FIELDS = 5


@nb.njit(cache=True, inline="always")
def _row_start(u0, v0, c, s, tx, ty, ly, size, one):
    """Source cell coordinates, in 32.32 fixed point, of the centre of the
    first cell of row ly of destination tile (ty, tx). Along the row they
    step by (cos, sin) cells; in fixed point the floor is a shift, and the
    drift over a tile row is 1e-8 cell, so only centres within that of a
    cell edge could round apart from the direct formula."""
    yy = ty * size + ly + 0.5
    fu = np.int64(math.floor((u0 + c * (tx * size + 0.5) - s * yy) * one))
    fv = np.int64(math.floor((v0 + s * (tx * size + 0.5) + c * yy) * one))
    return fu, fv


@nb.njit(cache=True, inline="always")
def _footprint(ty, tx, size, shift, u0, v0, c, s, one, step_u, step_v):
    """Source tile rows [y0, y1) and columns [x0, x1) covering every source
    cell the fill reads for destination tile (ty, tx): the source
    coordinates are monotone along rows and columns, so their extremes are
    those of the four corner cells, computed as the fill computes them."""
    lo_x = 1 << 62
    lo_y = 1 << 62
    hi_x = -(1 << 62)
    hi_y = -(1 << 62)
    for ly in (0, size - 1):
        fu, fv = _row_start(u0, v0, c, s, tx, ty, ly, size, one)
        for lx in (0, size - 1):
            sx = (fu + lx * step_u) >> 32
            sy = (fv + lx * step_v) >> 32
            lo_x = min(lo_x, sx)
            hi_x = max(hi_x, sx)
            lo_y = min(lo_y, sy)
            hi_y = max(hi_y, sy)
    return lo_y >> shift, (hi_y >> shift) + 1, lo_x >> shift, (hi_x >> shift) + 1


@nb.njit(cache=True, inline="always")
def _steps(c, s, one):
    return np.int64(round(c * one)), np.int64(round(s * one))


@nb.njit(cache=True, inline="always")
def _src_slot(src_tables, q, jy, jx):
    if 0 <= jy < src_tables.shape[1] and 0 <= jx < src_tables.shape[2]:
        return src_tables[q, jy, jx]
    return -1


@nb.njit(cache=True, parallel=True)
def _signatures(src_tables, stx0, sty0, shift, res, src_p, inv, box, rep):
    """rep[k, i, j]: the first k2 <= k whose source particle holds the same
    slots as src_p[k] in every source tile that destination tile
    (box[0] + i, box[2] + j) reads, so that both move it identically; -1
    when that particle has none of those tiles."""
    size = 1 << shift
    c = math.cos(inv[2])
    s = math.sin(inv[2])
    one = float(1 << 32)
    step_u, step_v = _steps(c, s, one)
    u0 = inv[0] / res
    v0 = inv[1] / res
    nty = box[1] - box[0]
    ntx = box[3] - box[2]
    n = src_p.shape[0]
    for t in nb.prange(nty * ntx):
        i = t // ntx
        j = t % ntx
        y0, y1, x0, x1 = _footprint(box[0] + i, box[2] + j, size, shift, u0, v0, c, s, one, step_u, step_v)
        hashes = np.empty(n, np.int64)
        for k in range(n):
            q = src_p[k]
            h = np.int64(0)
            present = False
            for sty in range(y0, y1):
                for stx in range(x0, x1):
                    v = _src_slot(src_tables, q, sty - sty0, stx - stx0)
                    present = present or v >= 0
                    h = h * np.int64(1000003) + np.int64(v + 1)
            hashes[k] = h
            rep[k, i, j] = -1
            if not present:
                continue
            r = k
            for k2 in range(k):
                if rep[k2, i, j] != k2 or hashes[k2] != h:
                    continue
                q2 = src_p[k2]
                same = True
                for sty in range(y0, y1):
                    for stx in range(x0, x1):
                        if _src_slot(src_tables, q, sty - sty0, stx - stx0) != _src_slot(
                            src_tables, q2, sty - sty0, stx - stx0
                        ):
                            same = False
                if same:
                    r = k2
                    break
            rep[k, i, j] = r


@nb.njit(cache=True)
def _plan(refcount, pending, free, counters, tables, tx0, ty0, dst_p, box, rep, commit, jobs, released):
    """One job per destination tile and distinct (slot the destination
    particle holds there, source representative) among the particles. A
    job whose old slot nobody else holds (no other particle, no other job)
    and that awaits no deferred fill is filled in place; every other job
    gets a fresh slot, its particles point at it and move their references
    off the old slot, and old slots
    nobody holds any more are listed in `released`, to be freed once the
    fill (which still reads them) is done. Without `commit`, only counts.
    Returns (jobs, fresh slots, released)."""
    n = dst_p.shape[0]
    olds = np.empty(n, np.int32)
    reps = np.empty(n, np.int32)
    counts = np.empty(n, np.int32)
    tgts = np.empty(n, np.int32)
    nj = 0
    nf = 0
    nr = 0
    for i in range(rep.shape[1]):
        jy = box[0] + i - ty0
        for j in range(rep.shape[2]):
            jx = box[2] + j - tx0
            m = 0
            for k in range(n):
                r = rep[k, i, j]
                if r < 0:
                    continue
                old = tables[dst_p[k], jy, jx]
                u = 0
                while u < m and not (olds[u] == old and reps[u] == r):
                    u += 1
                if u == m:
                    olds[m] = old
                    reps[m] = r
                    counts[m] = 0
                    m += 1
                counts[u] += 1
            for u in range(m):
                old = olds[u]
                alone = old >= 0 and refcount[old] == counts[u] and pending[old] < 0
                for w in range(m):
                    if w != u and olds[w] == old:
                        alone = False
                if alone:
                    tgts[u] = old
                else:
                    nf += 1
                    if commit:
                        tgts[u] = alloc_slot(free, counters)
                        refcount[tgts[u]] = 0
                if commit:
                    jobs[nj, 0] = tgts[u]
                    jobs[nj, 1] = old
                    jobs[nj, 2] = reps[u]
                    jobs[nj, 3] = i
                    jobs[nj, 4] = j
                nj += 1
            if not commit:
                continue
            for k in range(n):
                r = rep[k, i, j]
                if r < 0:
                    continue
                p = dst_p[k]
                old = tables[p, jy, jx]
                u = 0
                while not (olds[u] == old and reps[u] == r):
                    u += 1
                if tgts[u] == old:
                    continue
                tables[p, jy, jx] = tgts[u]
                refcount[tgts[u]] += 1
                if old >= 0:
                    refcount[old] -= 1
                    if refcount[old] == 0:
                        released[nr] = old
                        nr += 1
    return nj, nf, nr


@nb.njit(cache=True, inline="always")
def _lookup(kidx, off, shift, u0, v0, c, s, one, step_u, step_v, ty, tx, y0, x0, fw):
    """For each cell of destination tile (ty, tx), the source cell under its
    centre mapped back (nearest neighbour, the rule of the engine's
    `transform_grid`): kidx = which source tile of the footprint (row-major
    from (y0, x0), fw wide), off = the cell within it."""
    size = 1 << shift
    mask = size - 1
    for ly in range(size):
        fu, fv = _row_start(u0, v0, c, s, tx, ty, ly, size, one)
        for lx in range(size):
            sx = fu >> 32
            sy = fv >> 32
            fu += step_u
            fv += step_v
            kidx[ly * size + lx] = ((sy >> shift) - y0) * fw + (sx >> shift) - x0
            off[ly * size + lx] = ((sy & mask) << shift) | (sx & mask)


@nb.njit(cache=True, inline="always")
def _lo(word):
    """The log-odds half of a cell read as one 32-bit word (sign-extended)."""
    return np.int32(np.int16(word & 0xFFFF))


@nb.njit(cache=True, parallel=True)
def _fill(
    cells,
    words,
    src_words,
    src_tables,
    stx0,
    sty0,
    shift,
    res,
    src_p,
    inv,
    box,
    jobs,
    groups,
    tiles,
    order,
    lo_min,
    lo_max,
):
    """Every job's slot: the old slot's content (or nothing) plus the moved
    source tile. `words` and `src_words` are the pools with each tile's
    cells in one row of 32-bit words, log-odds in the low half and the
    packed endpoints in the high half (`cells`: the same memory as int16
    channels). Jobs come sorted by (destination tile, source
    representative): `groups` bounds the runs of equal pairs, `tiles` the
    runs of groups of one destination tile. Per destination tile the
    geometry (which source cell each cell reads) is computed once; per
    group the footprint's source tiles are copied side by side into one
    buffer, the moved tile gathered from it, then added into each job."""
    size = 1 << shift
    cells_n = size * size
    c = math.cos(inv[2])
    s = math.sin(inv[2])
    u0 = inv[0] / res
    v0 = inv[1] / res
    one = float(1 << 32)
    step_u, step_v = _steps(c, s, one)
    for w in nb.prange(order.shape[0]):
        d = order[w]
        lead = groups[tiles[d]]
        ty = box[0] + jobs[lead, 3]
        tx = box[2] + jobs[lead, 4]
        y0, y1, x0, x1 = _footprint(ty, tx, size, shift, u0, v0, c, s, one, step_u, step_v)
        fw = x1 - x0
        kidx = np.empty(cells_n, np.int32)
        at = np.empty(cells_n, np.int32)
        _lookup(kidx, at, shift, u0, v0, c, s, one, step_u, step_v, ty, tx, y0, x0, fw)
        for k in range(cells_n):
            at[k] += kidx[k] * cells_n  # index into the footprint buffer
        footprint = np.empty((y1 - y0) * fw * cells_n, np.int32)
        moved = np.empty(cells_n, np.int32)
        hit_cells = np.empty(cells_n, np.int32)
        hit_n = np.empty(cells_n, np.int32)
        for g in range(tiles[d], tiles[d + 1]):
            q = src_p[jobs[groups[g], 2]]
            for sty in range(y0, y1):
                for stx in range(x0, x1):
                    u = ((sty - y0) * fw + stx - x0) * cells_n
                    sl = _src_slot(src_tables, q, sty - sty0, stx - stx0)
                    if sl < 0:
                        footprint[u : u + cells_n] = 0
                    else:
                        footprint[u : u + cells_n] = src_words[sl]
            nh = 0
            for k in range(cells_n):
                moved[k] = footprint[at[k]]
                n1 = moved[k] >> (16 + HITS_SHIFT)
                if n1 > 0:
                    hit_cells[nh] = k
                    hit_n[nh] = n1
                    nh += 1
            for t in range(groups[g], groups[g + 1]):
                slot = jobs[t, 0]
                old = jobs[t, 1]
                tile = words[slot]
                if old < 0:
                    for k in range(cells_n):
                        tile[k] = min(max(_lo(moved[k]), lo_min), lo_max) & 0xFFFF
                else:
                    base = words[old]
                    for k in range(cells_n):
                        lo = min(max(_lo(base[k]) + _lo(moved[k]), lo_min), lo_max)
                        tile[k] = (base[k] & np.int32(-65536)) | (lo & 0xFFFF)
                for h in range(nh):
                    k = hit_cells[h]
                    cells[slot, k, CH_HITS] = merge_hits_at_centre(cells[slot, k, CH_HITS], hit_n[h])


_fill_serial = nb.njit(cache=True)(_fill.py_func)
_PARALLEL_TILES = 16


def transfer(
    dst: TiledMaps,
    src: TiledMaps,
    dst_particles,
    src_particles,
    transform,
    l_min: float,
    l_max: float,
    defer: bool = False,
) -> int:
    """Add to the map of dst particle dst_particles[k] the map of src
    particle src_particles[k], moved by `transform` (the pose of src's
    frame in dst's): the same result as adding
    `transform_grid(src.dense(q), transform)` to each, without building a
    dense grid per particle. Both pools must have the same resolution and
    tile size. Returns the number of tiles computed (distinct fused tiles).

    Passes: which particles read the same source tiles for each destination
    tile (parallel); the distinct (old slot, source) pairs, counted, then
    given slots (serial: the pool's allocation and reference counts); the
    fill of those slots (parallel over the distinct moved tiles: each job
    writes its own slot). With `defer`, the fill is left to the first read
    of each tile (`DeferredFills`); `src` must not change afterwards."""
    if not np.isclose(dst.resolution, src.resolution, rtol=1e-9) or dst.tile_size != src.tile_size:
        raise ValueError("transfer needs pools of equal resolution and tile size")
    dst_p = np.ascontiguousarray(dst_particles, dtype=np.int64)
    src_p = np.ascontiguousarray(src_particles, dtype=np.int64)
    if dst_p.shape != src_p.shape or len(np.unique(dst_p)) != len(dst_p):
        raise ValueError("need one distinct destination particle per source particle")
    rows = src.tables[src_p]
    if not len(dst_p) or not (rows >= 0).any():
        return 0
    res, size = src.resolution, src.tile_size
    present = np.argwhere((rows >= 0).any(axis=0))  # (jy, jx) of the union
    (jy0, jx0), (jy1, jx1) = present.min(axis=0), present.max(axis=0) + 1
    stx0, sty0 = (int(v) for v in src.tile_origin)
    lo = np.array([(stx0 + jx0) * size, (sty0 + jy0) * size], float) * res
    hi = np.array([(stx0 + jx1) * size, (sty0 + jy1) * size], float) * res
    corners = np.array([[lo[0], lo[1], 0], [hi[0], lo[1], 0], [lo[0], hi[1], 0], [hi[0], hi[1], 0]])
    moved = compose(np.asarray(transform, float), corners)[:, :2]
    dst.cover(moved.min(axis=0) - res, moved.max(axis=0) + res, margin=1)
    tx0, ty0 = (int(v) for v in dst.tile_origin)
    t_lo = np.floor((moved.min(axis=0) - res) / res).astype(np.int64) >> src.shift
    t_hi = (np.floor((moved.max(axis=0) + res) / res).astype(np.int64) >> src.shift) + 1
    box = np.array([t_lo[1], t_hi[1], t_lo[0], t_hi[0]], np.int64)
    inv = inverse(np.asarray(transform, float))
    rep = np.empty((len(src_p), box[1] - box[0], box[3] - box[2]), np.int32)
    _signatures(src.tables, stx0, sty0, src.shift, res, src_p, inv, box, rep)
    none = np.empty((0, _JOB_FIELDS), np.int64)
    count, fresh, _ = _plan(
        dst.refcount,
        dst.pending,
        dst.free,
        dst.counters,
        dst.tables,
        tx0,
        ty0,
        dst_p,
        box,
        rep,
        False,
        none,
        np.empty(0, np.int32),
    )
    # Deferred, the fresh tiles' memory is committed when first written: by
    # their fills, or, for tiles whose particles die first, by whatever tile
    # takes the slot next.
    dst.reserve(fresh, commit=not defer)
    jobs = np.empty((count, _JOB_FIELDS), np.int64)
    released = np.empty(int(np.count_nonzero(rep >= 0)), np.int32)
    n_jobs, _, n_rel = _plan(
        dst.refcount, dst.pending, dst.free, dst.counters, dst.tables, tx0, ty0, dst_p, box, rep, True, jobs, released
    )
    jobs = jobs[:n_jobs][np.lexsort((jobs[:n_jobs, 2], jobs[:n_jobs, 4], jobs[:n_jobs, 3]))]
    lim = (int(round(l_min * LO_SCALE)), int(round(l_max * LO_SCALE)))
    fill = _Fill(src, stx0, sty0, res, src_p, inv, box, jobs, lim)
    if defer:
        if dst.deferred is None:
            dst.deferred = DeferredFills(dst)
        dst.deferred.add(fill, released[:n_rel])
        return n_jobs
    # Old tiles still awaiting a deferred fill are filled before they are read.
    dst.materialise(jobs[:, 1][jobs[:, 1] >= 0])
    fill.run(dst, np.arange(n_jobs))
    dst.release(released[:n_rel])
    return n_jobs


class _Fill:
    """What `_fill` needs of one transfer, for any subset of its jobs."""

    def __init__(self, src: TiledMaps, stx0: int, sty0: int, res: float, src_p, inv, box, jobs, lim):
        self.src, self.stx0, self.sty0, self.res = src, stx0, sty0, res
        self.src_p, self.inv, self.box, self.jobs, self.lim = src_p, inv, box, jobs, lim

    def run(self, dst: TiledMaps, rows: np.ndarray) -> None:
        """Fill jobs[rows] (rows ascending, so still sorted by destination
        tile and source representative)."""
        jobs = self.jobs[rows]
        n = len(jobs)
        if not n:
            return
        groups = np.flatnonzero(np.any(jobs[1:, 2:] != jobs[:-1, 2:], axis=1)) + 1
        groups = np.concatenate(([0], groups, [n])).astype(np.int64)
        lead = jobs[groups[:-1], 3:5]
        tiles = np.flatnonzero(np.any(lead[1:] != lead[:-1], axis=1)) + 1
        tiles = np.concatenate(([0], tiles, [len(lead)])).astype(np.int64)
        # Neighbouring tiles cost alike (same overlap with b's map): the threads
        # take them in an interleaved order, for an even split of the work.
        order = np.argsort(np.arange(len(tiles) - 1) % 8, kind="stable")
        size = dst.tile_size
        cells_flat = dst.cells.reshape(dst.cells.shape[0], size * size, CHANNELS)
        src = self.src
        # A few tiles (a deferred fill on first read) cost less than waking the threads.
        kernel = _fill if len(tiles) > _PARALLEL_TILES else _fill_serial
        kernel(
            cells_flat,
            _words(dst),
            _words(src),
            src.tables,
            self.stx0,
            self.sty0,
            src.shift,
            self.res,
            self.src_p,
            self.inv,
            self.box,
            jobs,
            groups,
            tiles,
            order,
            self.lim[0],
            self.lim[1],
        )


class DeferredFills:
    """The fills of deferred transfers into one pool, done tile by tile when
    a tile is first read (the scan matcher, the ray casting, a dense map, a
    later transfer) and dropped for tiles whose particles all die first.

    A pending tile has its slot, table entries and reference counts as the
    eager transfer leaves them; only its cells are not written yet
    (`maps.pending[slot]`: the transfer it awaits, `maps.pending_job[slot]`:
    its job there). The old tile a pending
    fill reads is held (one reference per fill, `maps.holds`), so that no
    scan writes it in place and it is not freed before the fill has read it.
    Fills are done oldest transfer first, after the pending tiles they read.
    `seconds`: wall time spent filling, whoever asked; with a `timer`
    (`interface.PhaseTimer`), also its phase "deferred_fusion", carved out
    of the phase that asked and declared to complete "integration" (the
    hybrid's batch update, which deferred the fills)."""

    def __init__(self, maps: TiledMaps):
        self.maps = maps
        self.fills: list[_Fill | None] = []
        self.left: list[int] = []  # jobs of each transfer still pending
        self.open = 0
        self.seconds = 0.0
        self.filled = 0
        self.dropped = 0
        self.timer = None

    def add(self, fill: _Fill, released: np.ndarray) -> None:
        maps = self.maps
        jobs = fill.jobs
        target, old = jobs[:, 0], jobs[:, 1]
        # (No job fills in place a tile that awaits an earlier fill: `_plan`.)
        k = len(self.fills)
        self.fills.append(fill)
        self.left.append(len(jobs))
        maps.pending[target] = k
        maps.pending_job[target] = np.arange(len(jobs))
        read = old[(old >= 0) & (old != target)]
        np.add.at(maps.holds, read, 1)
        np.add.at(maps.refcount, read, 1)
        self.open += len(jobs)
        # `released` (old tiles no particle holds any more) are all held by
        # the fills that read them: nothing to free yet.
        assert np.all(maps.refcount[released] > 0)

    def fill_all(self) -> None:
        self.fill(np.flatnonzero(self.maps.pending >= 0))

    def fill(self, slots: np.ndarray) -> None:
        maps = self.maps
        pending = maps.pending
        slots = slots[(slots >= 0) & (slots < len(pending))]
        want = np.unique(slots[pending[slots] >= 0])
        if not len(want):
            return
        phase = (
            self.timer.phase("deferred_fusion", carve=True, completes="integration")
            if self.timer is not None
            else nullcontext()
        )
        with phase:
            self._fill_now(want)

    def _fill_now(self, want: np.ndarray) -> None:
        maps = self.maps
        pending = maps.pending
        t0 = time.perf_counter()
        # ... and the pending tiles their fills read, transitively.
        frontier = want
        while len(frontier):
            olds = np.empty(len(frontier), np.int64)
            which = pending[frontier]
            for k in np.unique(which):
                mine = which == k
                olds[mine] = self.fills[k].jobs[maps.pending_job[frontier[mine]], 1]
            olds = olds[(olds >= 0) & (olds != frontier)]
            olds = olds[pending[olds] >= 0]
            frontier = np.setdiff1d(olds, want)
            want = np.union1d(want, frontier)
        which = pending[want]
        for k in np.unique(which):  # oldest transfer first
            rows = np.sort(maps.pending_job[want[which == k]])
            self.fills[k].run(maps, rows)
            self._finish(k, rows)
        self.filled += len(want)
        self.seconds += time.perf_counter() - t0

    def _finish(self, k: int, rows: np.ndarray) -> None:
        """Jobs `rows` of transfer k are done (filled or dropped)."""
        maps = self.maps
        fill = self.fills[k]
        assert fill is not None  # a transfer's jobs finish once
        jobs = fill.jobs[rows]
        targets, olds = jobs[:, 0], jobs[:, 1]
        maps.pending[targets] = -1
        maps.pending_job[targets] = -1
        self.open -= len(targets)
        self.left[k] -= len(targets)
        if self.left[k] == 0:
            self.fills[k] = None  # lets go of the source pool
        self._release(olds[(olds >= 0) & (olds != targets)])

    def _release(self, olds: np.ndarray) -> None:
        """Give back the holds of finished or dropped fills on the old tiles
        they read; tiles left without references are freed."""
        maps = self.maps
        if not len(olds):
            return
        np.subtract.at(maps.holds, olds, 1)
        np.subtract.at(maps.refcount, olds, 1)
        dead = np.unique(olds[maps.refcount[olds] == 0])
        maps.release(dead.astype(np.int32))
        self.drop(dead)

    def drop(self, slots: np.ndarray) -> None:
        """Slots just freed: fills they were awaiting are not needed."""
        maps = self.maps
        slots = np.asarray(slots, dtype=np.int64)
        slots = slots[maps.pending[slots] >= 0]
        if not len(slots):
            return
        which = maps.pending[slots]
        self.dropped += len(slots)
        for k in np.unique(which):
            self._finish(k, maps.pending_job[slots[which == k]])


def _words(maps: TiledMaps) -> np.ndarray:
    """The pool as (capacity, cells per tile) 32-bit words: a cell's two
    int16 channels, log-odds first, i.e. in the low half on this
    little-endian layout."""
    return maps.cells.view(np.int32).reshape(maps.capacity, -1)


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernels on a toy pool, so
    that the first merge's timing is the merge's."""
    a, b = TiledMaps(1, 0.05, 4, capacity=4), TiledMaps(1, 0.05, 4, capacity=4)
    grid = DenseGrid(
        np.full((2, 2), 0.5, np.float32),
        (0.0, 0.0),
        0.05,
        hits=np.ones((2, 2), np.int32),
        mean=np.full((2, 2, 2), 0.5, np.float32),
    )
    b.add(grid, -20.0, 20.0)
    transfer(a, b, [0], [0], (0.1, 0.0, 0.3), -20.0, 20.0)
    add_grids(a, [grid], [0], -20.0, 20.0)
