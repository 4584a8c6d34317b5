"""Moving a particle's log-odds grid into another robot's frame (the `lup`
of the seed's Algorithm 1), with OpenCV's warps.

The engine's `transform_grid` does the same resampling in numpy; it costs
a meshgrid and two compositions per cell, which for a RADISH-sized map
times 30 particles is most of a second, whereas `cv2.warpAffine` does it in
about a millisecond per map.
"""

from __future__ import annotations

import cv2
import numpy as np

from mrslam.algorithms.map_merging.alignment import pixel_affine
from mrslam.algorithms.rbpf import DenseGrid
from mrslam.core.se2 import compose


def warp_grid(grid: DenseGrid, transform, resolution: float | None = None) -> DenseGrid:
    """`grid` expressed in the frame where its own frame sits at
    `transform`: nearest-neighbour resampling of the log-odds and endpoint
    counts onto a lattice anchored at the new frame's origin (so that it can
    be added to a filter's map cell for cell). The per-cell endpoint means
    do not survive a rotation: cells fall back to their centre (0.5)."""
    res = float(resolution or grid.resolution)
    if not np.isclose(res, grid.resolution, rtol=1e-9):
        raise ValueError(f"warp_grid keeps the resolution ({grid.resolution}), got {res}")
    h, w = grid.shape
    if h == 0 or w == 0:
        return DenseGrid(np.zeros((0, 0), np.float32), (0.0, 0.0), res)
    x0, y0 = grid.origin
    corners = np.array(
        [[x0, y0, 0.0], [x0 + w * res, y0, 0.0], [x0, y0 + h * res, 0.0], [x0 + w * res, y0 + h * res, 0.0]]
    )
    moved = compose(np.asarray(transform, float), corners)[:, :2]
    lo = np.floor(moved.min(axis=0) / res).astype(np.int64)
    hi = np.ceil(moved.max(axis=0) / res).astype(np.int64)
    nw, nh = (int(v) for v in hi - lo)
    origin = (float(lo[0] * res), float(lo[1] * res))
    m = pixel_affine(transform, origin, grid.origin, res)
    size = (nw, nh)
    lo_out = cv2.warpAffine(
        grid.logodds, m, size, flags=cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT, borderValue=0.0
    )
    hits = mean = None
    if grid.hits is not None:
        hits = cv2.warpAffine(
            grid.hits.astype(np.int32), m, size, flags=cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT, borderValue=0
        )
        mean = np.full((nh, nw, 2), 0.5, np.float32)
    return DenseGrid(lo_out, origin, res, hits=hits, mean=mean)


def blur_grid(grid: DenseGrid, sd: float) -> DenseGrid:
    """Log-odds smoothed by a Gaussian of `sd` metres: the expected grid
    when the whole map is displaced by an isotropic error of that size. The
    evidence is spread, not created: the log-odds sum is preserved."""
    if sd <= 0.25 * grid.resolution or grid.logodds.size == 0:
        return grid
    lo = cv2.GaussianBlur(grid.logodds, (0, 0), sd / grid.resolution, borderType=cv2.BORDER_CONSTANT)
    return DenseGrid(lo, grid.origin, grid.resolution, hits=grid.hits, mean=grid.mean)
