"""Dense log-odds grids: what leaves a filter, and the hooks the
multi-robot methods need to move a map into another frame and fuse two maps.

A `DenseGrid` follows the `GridMap` layout: cell [row, col] has its
lower-left corner at origin + (col, row) * resolution, rows grow along +y.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mrslam.core.se2 import compose, inverse
from mrslam.core.streams import GridMap


@dataclass
class DenseGrid:
    """Log-odds (H, W) float32; optionally the beam endpoints seen per cell
    (`hits`, (H, W)) and their mean position inside the cell (`mean`,
    (H, W, 2), x and y as fractions of the cell side)."""

    logodds: np.ndarray
    origin: tuple[float, float]
    resolution: float
    hits: np.ndarray | None = None
    mean: np.ndarray | None = None

    def __post_init__(self):
        self.logodds = np.asarray(self.logodds, dtype=np.float32)
        if self.logodds.ndim != 2:
            raise ValueError(f"logodds: expected (H, W), got {self.logodds.shape}")
        self.origin = (float(self.origin[0]), float(self.origin[1]))
        for name, extra in (("hits", ()), ("mean", (2,))):
            a = getattr(self, name)
            if a is not None and a.shape != self.logodds.shape + extra:
                raise ValueError(f"{name}: expected {self.logodds.shape + extra}, got {a.shape}")

    @property
    def shape(self) -> tuple[int, int]:
        return self.logodds.shape

    def cell_offset(self, resolution: float) -> tuple[int, int]:
        """Global (ix, iy) of cell [0, 0] on a grid of `resolution` anchored
        at the frame origin; the grids must line up cell for cell."""
        if not np.isclose(self.resolution, resolution, rtol=1e-9, atol=0):
            raise ValueError(f"resolution {self.resolution} differs from the map's {resolution}")
        ix, iy = (o / resolution for o in self.origin)
        if abs(ix - round(ix)) > 1e-6 or abs(iy - round(iy)) > 1e-6:
            raise ValueError(f"origin {self.origin} is not on the {resolution} m cell lattice")
        return int(round(ix)), int(round(iy))

    def occupancy(self, occupied: float = 0.0, free: float = 0.0) -> np.ndarray:
        """int8: 1 occupied (log-odds > `occupied`), 0 free (< `free`), -1 unknown."""
        occ = np.full(self.logodds.shape, -1, np.int8)
        occ[self.logodds < free] = 0
        occ[self.logodds > occupied] = 1
        return occ

    def to_grid_map(self, occupied: float = 0.0, free: float = 0.0) -> GridMap:
        return GridMap(occupancy=self.occupancy(occupied, free), origin=self.origin, resolution=self.resolution)

    def cell_centres(self) -> tuple[np.ndarray, np.ndarray]:
        h, w = self.shape
        xs = self.origin[0] + (np.arange(w) + 0.5) * self.resolution
        ys = self.origin[1] + (np.arange(h) + 0.5) * self.resolution
        return xs, ys


def transform_grid(grid: DenseGrid, transform, resolution: float | None = None) -> DenseGrid:
    """`grid` expressed in another frame: a point p of the grid's frame lies
    at transform (+) p in the new one. Nearest-neighbour resampling of the
    log-odds onto a lattice anchored at the new frame's origin (so the
    result can be added to a filter's map); the per-cell endpoint means do
    not survive a rotation and are dropped (cells fall back to their centre),
    the endpoint counts are carried along."""
    res = float(resolution or grid.resolution)
    t = np.asarray(transform, dtype=float)
    h, w = grid.shape
    if h == 0 or w == 0:
        return DenseGrid(np.zeros((0, 0), np.float32), (0.0, 0.0), res)
    x0, y0 = grid.origin
    corners = np.array(
        [
            [x0, y0, 0.0],
            [x0 + w * grid.resolution, y0, 0.0],
            [x0, y0 + h * grid.resolution, 0.0],
            [x0 + w * grid.resolution, y0 + h * grid.resolution, 0.0],
        ]
    )
    moved = compose(t, corners)[:, :2]
    lo_i = np.floor(moved.min(axis=0) / res).astype(int)
    hi_i = np.ceil(moved.max(axis=0) / res).astype(int)
    nw, nh = hi_i - lo_i
    xs = (lo_i[0] + np.arange(nw) + 0.5) * res
    ys = (lo_i[1] + np.arange(nh) + 0.5) * res
    qx, qy = np.meshgrid(xs, ys)
    back = compose(inverse(t), np.stack([qx, qy, np.zeros_like(qx)], axis=-1))
    col = np.floor((back[..., 0] - x0) / grid.resolution).astype(np.int64)
    row = np.floor((back[..., 1] - y0) / grid.resolution).astype(np.int64)
    inside = (col >= 0) & (col < w) & (row >= 0) & (row < h)
    logodds = np.zeros((nh, nw), np.float32)
    logodds[inside] = grid.logodds[row[inside], col[inside]]
    hits = None
    if grid.hits is not None:
        hits = np.zeros((nh, nw), np.int32)
        hits[inside] = grid.hits[row[inside], col[inside]]
    return DenseGrid(
        logodds,
        (lo_i[0] * res, lo_i[1] * res),
        res,
        hits=hits,
        mean=None if hits is None else np.full((nh, nw, 2), 0.5, np.float32),
    )


def fuse_grids(a: DenseGrid, b: DenseGrid, l_min: float = -20.0, l_max: float = 20.0) -> DenseGrid:
    """Log-odds sum of two grids in the same frame and lattice, over the
    union of their extents (independent evidence about the same cells)."""
    if not np.isclose(a.resolution, b.resolution, rtol=1e-9, atol=0):
        raise ValueError(f"resolutions differ: {a.resolution} and {b.resolution}")
    res = a.resolution
    grids = [g for g in (a, b) if g.logodds.size]
    if not grids:
        return DenseGrid(np.zeros((0, 0), np.float32), a.origin, res)
    offs = [g.cell_offset(res) for g in grids]
    ix0 = min(o[0] for o in offs)
    iy0 = min(o[1] for o in offs)
    ix1 = max(o[0] + g.shape[1] for o, g in zip(offs, grids, strict=True))
    iy1 = max(o[1] + g.shape[0] for o, g in zip(offs, grids, strict=True))
    shape = (iy1 - iy0, ix1 - ix0)
    logodds = np.zeros(shape, np.float64)
    hits = np.zeros(shape, np.int64)
    msum = np.zeros(shape + (2,), np.float64)
    for (ox, oy), g in zip(offs, grids, strict=True):
        sl = (slice(oy - iy0, oy - iy0 + g.shape[0]), slice(ox - ix0, ox - ix0 + g.shape[1]))
        logodds[sl] += g.logodds
        if g.hits is not None:
            hits[sl] += g.hits
            mean = g.mean if g.mean is not None else np.full(g.shape + (2,), 0.5)
            msum[sl] += g.hits[..., None] * mean
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(hits[..., None] > 0, msum / hits[..., None], 0.5)
    return DenseGrid(
        np.clip(logodds, l_min, l_max).astype(np.float32),
        (ix0 * res, iy0 * res),
        res,
        hits=hits.astype(np.int32),
        mean=mean.astype(np.float32),
    )
