"""The occupancy grids of all particles of one filter, in shared tiles.

The plane is cut into square tiles of `tile_size` cells. Every particle has
a table (tile row, tile column) -> slot in one pool of tiles; particles that
descend from the same ancestor point at the same slots until one of them
writes, and only the tiles a scan touches are then copied (copy on write,
with a reference count per slot). Resampling copies tables, never cells, so
N particles cost far less than N grids.

A cell holds two int16 values:
- log-odds occupancy in units of 1 / LO_SCALE (0: unknown);
- the beam endpoints that fell in it: their number (3 bits, saturating at
  HITS_MAX) and their mean position inside the cell (6 bits for x, 6 for
  y, in 1/64 of the cell side). GMapping matches endpoints against this
  mean rather than the cell centre, which removes most of the quantisation
  a 5 cm grid would put into the scan matcher; 4 bytes a cell keep the
  copies made on write small.

Cell (ix, iy) covers [ix, ix + 1) x [iy, iy + 1) resolutions in the map
frame; global cell and tile indices may be negative (the map grows in
every direction), the tables cover a rectangle of tiles that grows on
demand.

What changes many particles' maps at once is built on this module's pool
interface (`take_slot`, `release`, `alloc_slot` in kernels, the `USED` and
`FREE_TOP` counters): a different grid per group of particles
(`pool_add.add_grids`) and another filter's maps moved by a transform
(`pool_transfer.transfer`). They import this module, never the reverse.
"""

from __future__ import annotations

from typing import Any, Protocol

import numba as nb
import numpy as np

from .dense import DenseGrid
from .tile_memory import GrowingRows

LO_SCALE = 1000.0
CH_LO, CH_HITS = 0, 1
CHANNELS = 2
MEAN_BITS = 6
MEAN_STEPS = 1 << MEAN_BITS  # positions per cell side
MEAN_MASK = MEAN_STEPS - 1
HITS_SHIFT = 2 * MEAN_BITS
HITS_MAX = 7  # beyond it the mean becomes a moving average
# The pool's two counters (`TiledMaps.counters`, passed to the kernels):
USED, FREE_TOP = 0, 1  # slots ever used, height of the free stack


@nb.njit(cache=True, inline="always")
def pack_hits(n, mx, my):
    return (n << HITS_SHIFT) | (mx << MEAN_BITS) | my


def unpack_hits(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(hits, mean (..., 2) as fractions of the cell side) of packed cells."""
    v = v.astype(np.int32)
    mean = np.stack([(v >> MEAN_BITS) & MEAN_MASK, v & MEAN_MASK], axis=-1)
    return v >> HITS_SHIFT, ((mean + 0.5) / MEAN_STEPS).astype(np.float32)


def pack_hits_array(hits: np.ndarray, mean: np.ndarray) -> np.ndarray:
    n = np.clip(hits, 0, HITS_MAX).astype(np.int32)
    m = np.clip(np.floor(mean * MEAN_STEPS), 0, MEAN_MASK).astype(np.int32)
    return ((n << HITS_SHIFT) | (m[..., 0] << MEAN_BITS) | m[..., 1]).astype(np.int16)


@nb.njit(cache=True, inline="always")
def copy_tile(cells, dst, src):
    """cells[dst] = cells[src], as one flat copy: numba's assignment of a 3-d
    slice loops over every index and costs several times as much."""
    flat = cells.reshape(cells.size)
    n = cells.size // cells.shape[0]
    flat[dst * n : (dst + 1) * n] = flat[src * n : (src + 1) * n]


@nb.njit(cache=True, inline="always")
def clear_tile(cells, dst):
    """cells[dst] = 0, as one flat fill (see `copy_tile`)."""
    flat = cells.reshape(cells.size)
    n = cells.size // cells.shape[0]
    flat[dst * n : (dst + 1) * n] = 0


@nb.njit(cache=True, inline="always")
def alloc_slot(free, counters):
    """A slot from the free stack, else the next never-used one (the caller
    has reserved room)."""
    top = counters[FREE_TOP]
    if top > 0:
        counters[FREE_TOP] = top - 1
        return free[top - 1]
    slot = counters[USED]
    counters[USED] = slot + 1
    return slot


@nb.njit(cache=True, inline="always")
def slot_at(tables, p, tx0, ty0, shift, ix, iy):
    """Pool slot of the tile holding cell (ix, iy) of particle p, or -1."""
    jx = (ix >> shift) - tx0
    jy = (iy >> shift) - ty0
    if jx < 0 or jy < 0 or jy >= tables.shape[1] or jx >= tables.shape[2]:
        return -1
    return tables[p, jy, jx]


class DeferredFillsLike(Protocol):
    """What a pool and its readers use of `pool_transfer.DeferredFills`
    (a module that imports this one, so not imported here)."""

    open: int  # fills still pending
    filled: int
    dropped: int
    seconds: float
    timer: Any  # interface.PhaseTimer or None

    def add(self, fill: Any, released: np.ndarray) -> None: ...  # fill: a pool_transfer._Fill

    def fill(self, slots: np.ndarray) -> None: ...

    def fill_all(self) -> None: ...

    def drop(self, slots: np.ndarray) -> None: ...


class TiledMaps:
    """Grids of `n` particles sharing one pool of tiles."""

    def __init__(self, n: int, resolution: float, tile_size: int = 32, capacity: int = 256):
        if tile_size < 4 or tile_size & (tile_size - 1):
            raise ValueError(f"tile_size must be a power of 2 >= 4, got {tile_size}")
        self.resolution = float(resolution)
        self.tile_size = int(tile_size)
        self.shift = int(tile_size).bit_length() - 1
        capacity = max(int(capacity), 1)
        self._rows = GrowingRows(capacity, (tile_size, tile_size, CHANNELS), np.int16)
        self.refcount = np.zeros(capacity, np.int32)
        self.free = np.empty(capacity, np.int32)
        # Deferred fusion (`pool_transfer.DeferredFills`): per slot, the
        # deferred transfer whose fill it still awaits (-1: none; the map
        # kernels test it before reading a tile) and that fill's job in it,
        # and the references pending fills hold on the old tiles they will
        # read (counted in refcount too).
        self.pending = np.full(capacity, -1, np.int32)
        self.pending_job = np.full(capacity, -1, np.int32)
        self.holds = np.zeros(capacity, np.int32)
        self.deferred: DeferredFillsLike | None = None
        self.counters = np.zeros(2, np.int64)  # [USED, FREE_TOP]
        self.tables = np.full((n, 0, 0), -1, np.int32)
        self.tile_origin = np.zeros(2, np.int64)  # global (tile x, tile y) of tables[:, 0, 0]

    # ------------------------------------------------------------ bookkeeping

    @property
    def n(self) -> int:
        return self.tables.shape[0]

    @property
    def cells(self) -> np.ndarray:
        """The pool: (capacity, tile_size, tile_size, CHANNELS)."""
        return self._rows.array

    @property
    def capacity(self) -> int:
        return self.cells.shape[0]

    @property
    def tile_bytes(self) -> int:
        return self.tile_size * self.tile_size * CHANNELS * 2

    @property
    def slots_used(self) -> int:
        """Slots ever handed out (those below it are live or on the free stack)."""
        return int(self.counters[USED])

    def free_slots(self) -> np.ndarray:
        """The slots on the free stack, bottom first."""
        return self.free[: int(self.counters[FREE_TOP])]

    def available(self) -> int:
        return int(self.counters[FREE_TOP] + self.capacity - self.counters[USED])

    def take_slot(self, refs: int) -> int:
        """A cleared slot with `refs` references (room is made if needed)."""
        self.reserve(1)
        slot = int(alloc_slot(self.free, self.counters))
        self.cells[slot] = 0
        self.refcount[slot] = refs
        return slot

    def release(self, slots: np.ndarray) -> None:
        """Push `slots` (no longer referenced) on the free stack."""
        top = int(self.counters[FREE_TOP])
        self.free[top : top + len(slots)] = slots
        self.counters[FREE_TOP] = top + len(slots)

    def reserve(self, k: int, commit: bool = True) -> None:
        """Make room for `k` more tiles (their memory committed now, or, without
        `commit`, when first written)."""
        missing = int(k) - self.available()
        if missing <= 0:
            return
        # Grow by at least a quarter, so that a filter growing scan by scan
        # commits its memory in a few large steps (one call each; the numpy
        # fallback reallocates every time).
        new_cap = max(self.capacity + self.capacity // 4, self.capacity + missing)
        self._rows.grow(new_cap, populate=commit)
        for name, fill in (("refcount", 0), ("free", 0), ("pending", -1), ("pending_job", -1), ("holds", 0)):
            a = getattr(self, name)
            grown = np.full(new_cap, fill, a.dtype)
            grown[: len(a)] = a
            setattr(self, name, grown)

    def cover(self, lo_xy, hi_xy, margin: int = 2) -> None:
        """Grow the tables so that the box [lo_xy, hi_xy] (map frame, metres)
        lies inside, with `margin` spare tiles on a side that had to grow."""
        t_lo = np.floor(np.asarray(lo_xy, float) / self.resolution).astype(np.int64) >> self.shift
        t_hi = np.floor(np.asarray(hi_xy, float) / self.resolution).astype(np.int64) >> self.shift
        ty, tx = self.tables.shape[1:]
        if ty == 0:
            new_lo, new_hi = t_lo - margin, t_hi + margin
        else:
            old_lo = self.tile_origin
            old_hi = self.tile_origin + np.array([tx, ty]) - 1
            if np.all(t_lo >= old_lo) and np.all(t_hi <= old_hi):
                return
            new_lo = np.where(t_lo < old_lo, t_lo - margin, old_lo)
            new_hi = np.where(t_hi > old_hi, t_hi + margin, old_hi)
        size = new_hi - new_lo + 1
        tables = np.full((self.n, int(size[1]), int(size[0])), -1, np.int32)
        if ty:
            ox, oy = (self.tile_origin - new_lo).astype(int)
            tables[:, oy : oy + ty, ox : ox + tx] = self.tables
        self.tables = tables
        self.tile_origin = new_lo.astype(np.int64)

    def _recount(self) -> None:
        used = self.slots_used
        live = self.tables[self.tables >= 0]
        counts = np.bincount(live, minlength=used).astype(np.int32) + self.holds[:used]
        released = np.flatnonzero((self.refcount[:used] > 0) & (counts == 0)).astype(np.int32)
        self.refcount[:used] = counts
        self.release(released)
        if self.deferred is not None:
            self.deferred.drop(released)  # fills nobody will read any more

    # ------------------------------------------------------------ deferred fusion

    def has_pending(self) -> bool:
        return self.deferred is not None and self.deferred.open > 0

    def materialise(self, slots) -> None:
        """Fill the deferred tiles among `slots` (and those they read)."""
        if self.has_pending():
            assert self.deferred is not None
            self.deferred.fill(np.asarray(slots, dtype=np.int64).ravel())

    def materialise_all(self) -> None:
        if self.has_pending():
            assert self.deferred is not None
            self.deferred.fill_all()

    def select(self, indices) -> None:
        """Particle k takes the map of particle indices[k] (resampling): the
        tables are copied, the tiles shared."""
        self.tables = np.ascontiguousarray(self.tables[np.asarray(indices, dtype=np.intp)])
        self._recount()

    def copy(self) -> TiledMaps:
        """An independent copy with a pool of its own (deferred fills are
        materialised first)."""
        self.materialise_all()
        used, top = self.slots_used, int(self.counters[FREE_TOP])
        out = TiledMaps(self.n, self.resolution, self.tile_size, capacity=max(used, 1))
        out.cells[:used] = self.cells[:used]
        out.refcount[:used] = self.refcount[:used]
        out.holds[:used] = self.holds[:used]
        out.free[:top] = self.free[:top]
        out.counters[:] = self.counters
        out.tables = self.tables.copy()
        out.tile_origin = self.tile_origin.copy()
        return out

    def share(self, source: int) -> None:
        """Every particle takes the map of `source`."""
        self.select(np.full(self.n, source))

    # ------------------------------------------------------------ memory

    def unique_slots(self) -> np.ndarray:
        return np.unique(self.tables[self.tables >= 0])

    def unique_bytes(self) -> int:
        """Bytes held by the distinct tiles the particles refer to."""
        return len(self.unique_slots()) * self.tile_bytes

    def unshared_bytes(self) -> int:
        """Bytes the same maps would need with one private copy per particle."""
        return int(np.count_nonzero(self.tables >= 0)) * self.tile_bytes

    # ------------------------------------------------------------ dense access

    def _cells_of(self, p: int, region=None) -> tuple[np.ndarray, tuple[int, int]]:
        """Cells (H, W, 2) of particle p over the table extent, or over the
        tiles that overlap `region` (x0, y0, x1, y1), and the global index
        (ix, iy) of the first cell."""
        s = self.tile_size
        row = self.tables[p]
        ty, tx = row.shape
        jx0 = jy0 = 0
        if region is not None:
            x0, y0, x1, y1 = (float(v) for v in region)
            lo = (np.floor(np.array([x0, y0]) / self.resolution).astype(np.int64) >> self.shift) - self.tile_origin
            hi = (np.floor(np.array([x1, y1]) / self.resolution).astype(np.int64) >> self.shift) - self.tile_origin
            jx0, jy0 = (int(v) for v in np.clip(lo, 0, [tx, ty]))
            jx1, jy1 = (int(v) for v in np.clip(hi + 1, 0, [tx, ty]))
            row = row[jy0:jy1, jx0:jx1]
            ty, tx = row.shape
        blocks = np.zeros((ty, tx, s, s, CHANNELS), np.int16)
        present = row >= 0
        self.materialise(row[present])
        blocks[present] = self.cells[row[present]]
        dense = blocks.transpose(0, 2, 1, 3, 4).reshape(ty * s, tx * s, CHANNELS)
        return dense, ((int(self.tile_origin[0]) + jx0) * s, (int(self.tile_origin[1]) + jy0) * s)

    def dense(self, p: int, crop: bool = True, region=None, endpoints: bool = True) -> DenseGrid:
        """Particle p's map as a dense log-odds grid: the whole map, or the
        tiles overlapping `region` (x0, y0, x1, y1 in metres), cropped to the
        cells that were ever observed unless `crop` is False; with the beam
        endpoints' counts and means unless `endpoints` is False (unpacking
        them costs more than the rest)."""
        cells, (ix0, iy0) = self._cells_of(p, region)
        if crop:
            seen = (cells[..., CH_LO] != 0) | (cells[..., CH_HITS] > 0)
            rows = np.flatnonzero(seen.any(axis=1))
            cols = np.flatnonzero(seen.any(axis=0))
            if len(rows) == 0:
                cells = cells[:0, :0]
            else:
                cells = cells[rows[0] : rows[-1] + 1, cols[0] : cols[-1] + 1]
                ix0 += int(cols[0])
                iy0 += int(rows[0])
        hits, mean = unpack_hits(cells[..., CH_HITS]) if endpoints else (None, None)
        return DenseGrid(
            logodds=cells[..., CH_LO].astype(np.float32) / LO_SCALE,
            origin=(ix0 * self.resolution, iy0 * self.resolution),
            resolution=self.resolution,
            hits=hits,
            mean=mean,
        )

    def add(self, grid: DenseGrid, l_min: float, l_max: float) -> None:
        """Add the log-odds (and endpoint statistics) of `grid`, given in this
        map's frame and resolution, to the map of every particle. Tiles stay
        shared: a shared tile is changed once, in place, for all its owners."""
        ix0, iy0 = grid.cell_offset(self.resolution)
        h, w = grid.logodds.shape
        if h == 0 or w == 0:
            return
        self.materialise_all()
        res = self.resolution
        self.cover((ix0 * res, iy0 * res), ((ix0 + w - 1) * res, (iy0 + h - 1) * res), margin=0)
        s, shift = self.tile_size, self.shift
        tx_lo, ty_lo = ix0 >> shift, iy0 >> shift
        tx_hi, ty_hi = (ix0 + w - 1) >> shift, (iy0 + h - 1) >> shift
        q_lo = np.round(grid.logodds.astype(np.float64) * LO_SCALE)
        hits = grid.hits if grid.hits is not None else np.zeros((h, w), np.int32)
        mean = grid.mean if grid.mean is not None else np.full((h, w, 2), 0.5, np.float32)
        lim = (round(l_min * LO_SCALE), round(l_max * LO_SCALE))
        for ty in range(ty_lo, ty_hi + 1):
            for tx in range(tx_lo, tx_hi + 1):
                # The part of the grid inside this tile, in tile and grid indices.
                gx0, gy0 = max(tx * s, ix0), max(ty * s, iy0)
                gx1, gy1 = min((tx + 1) * s, ix0 + w), min((ty + 1) * s, iy0 + h)
                src = (slice(gy0 - iy0, gy1 - iy0), slice(gx0 - ix0, gx1 - ix0))
                dst = (slice(gy0 - ty * s, gy1 - ty * s), slice(gx0 - tx * s, gx1 - tx * s))
                d_lo, d_hits, d_mean = q_lo[src], hits[src], mean[src]
                if not (d_lo.any() or d_hits.any()):
                    continue
                jy, jx = ty - int(self.tile_origin[1]), tx - int(self.tile_origin[0])
                column = self.tables[:, jy, jx]
                for slot in np.unique(column):
                    if slot < 0:
                        slot = self.take_slot(int(np.count_nonzero(column < 0)))
                        column[column < 0] = slot
                    _merge_block(self.cells[slot][dst], d_lo, d_hits, d_mean, lim)


def _merge_block(block, d_lo, d_hits, d_mean, lim) -> None:
    """block (h, w, 2) += the dense evidence, in place."""
    lo = block[..., CH_LO].astype(np.float64) + d_lo
    block[..., CH_LO] = np.clip(lo, lim[0], lim[1]).astype(np.int16)
    n0, m0 = unpack_hits(block[..., CH_HITS])
    n0 = n0.astype(np.float64)
    n1 = np.asarray(d_hits, dtype=np.float64)
    n = n0 + n1
    with np.errstate(invalid="ignore", divide="ignore"):
        m = np.where((n > 0)[..., None], (n0[..., None] * m0 + n1[..., None] * d_mean) / n[..., None], m0)
    block[..., CH_HITS] = pack_hits_array(n, m)
