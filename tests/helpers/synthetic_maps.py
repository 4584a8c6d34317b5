"""Synthetic occupancy maps of known floor plans, seen from a known frame,
for the map-merging tests (tests/test_map_merging.py, tests/test_merge_gate.py)."""

from __future__ import annotations

import numpy as np

from mrslam.algorithms.rbpf import DenseGrid
from mrslam.core.se2 import compose, inverse

RES = 0.05


def _box(cx, cy, w, h):
    x0, x1, y0, y1 = cx - w / 2, cx + w / 2, cy - h / 2, cy + h / 2
    return [(x0, y0, x1, y0), (x1, y0, x1, y1), (x1, y1, x0, y1), (x0, y1, x0, y0)]


# An office floor with no symmetry: outer walls with a notch, rooms of
# different sizes, a diagonal wall and some furniture.
OFFICE = np.array(
    [
        (0, 0, 16, 0),
        (16, 0, 16, 9),
        (16, 9, 11, 9),
        (11, 9, 11, 12),
        (11, 12, 0, 12),
        (0, 12, 0, 0),
        (4, 0, 4, 3.5),
        (4, 5, 4, 8),
        (0, 8, 2.5, 8),
        (3.5, 8, 7, 8),
        (7, 8, 7, 12),
        (9, 0, 9, 2.5),
        (9, 3.8, 9, 6),
        (9, 6, 13, 6),
        (14.2, 6, 16, 6),
        (11, 9, 13.5, 7.3),
        (5.5, 3.5, 7.5, 5.5),
    ]
    + _box(12.5, 2.5, 1.2, 0.8)
    + _box(2, 10.5, 0.6, 1.4)
    + _box(6.3, 1.2, 0.5, 0.5)
    + _box(14.5, 8, 0.8, 0.5),
    dtype=float,
)
# A different building: a long hall with bays on one side.
HALL = np.array(
    [(0, 0, 24, 0), (24, 0, 24, 5), (24, 5, 0, 5), (0, 5, 0, 0)]
    + [seg for k in range(5) for seg in [(3 + 4.5 * k, 5, 3 + 4.5 * k, 3.2)]]
    + _box(20, 1.5, 1.0, 1.0),
    dtype=float,
)


def synthetic_map(
    walls: np.ndarray,
    frame,
    centre,
    radius: float,
    rng: np.random.Generator,
    noise: float = 0.01,
    extent=(-2.0, -2.0, 26.0, 14.0),
) -> DenseGrid:
    """Log-odds grid, in the frame whose pose in the world is `frame`, of
    what a robot sees within `radius` of `centre` (world): wall cells
    occupied, the other cells inside the building free, plus `noise` (a
    share of the known cells flipped at random)."""
    frame = np.asarray(frame, float)
    x0, y0, x1, y1 = extent
    corners = compose(inverse(frame), np.array([[x0, y0, 0], [x1, y0, 0], [x0, y1, 0], [x1, y1, 0]]))[:, :2]
    lo = np.floor(corners.min(axis=0) / RES).astype(int)
    hi = np.ceil(corners.max(axis=0) / RES).astype(int)
    shape = (hi[1] - lo[1], hi[0] - lo[0])
    cx = (lo[0] + np.arange(shape[1]) + 0.5) * RES
    cy = (lo[1] + np.arange(shape[0]) + 0.5) * RES
    gx, gy = np.meshgrid(cx, cy)
    world = compose(frame, np.stack([gx, gy, np.zeros_like(gx)], axis=-1))
    wx, wy = world[..., 0], world[..., 1]
    inside = np.zeros(shape, bool)
    xs, ys = walls[:, [0, 2]], walls[:, [1, 3]]
    inside |= (wx > xs.min()) & (wx < xs.max()) & (wy > ys.min()) & (wy < ys.max())
    seen = inside & (np.hypot(wx - centre[0], wy - centre[1]) < radius)
    wall = np.zeros(shape, bool)
    for xa, ya, xb, yb in walls:
        d = _segment_distance(wx, wy, xa, ya, xb, yb)
        wall |= d < 0.6 * RES
    lo_odds = np.where(seen, np.where(wall, 2.0, -1.0), 0.0)
    flip = seen & (rng.random(shape) < noise)
    lo_odds[flip] = -lo_odds[flip]
    return DenseGrid(lo_odds.astype(np.float32), (lo[0] * RES, lo[1] * RES), RES)


def _segment_distance(px, py, xa, ya, xb, yb):
    dx, dy = xb - xa, yb - ya
    t = np.clip(((px - xa) * dx + (py - ya) * dy) / (dx * dx + dy * dy), 0.0, 1.0)
    return np.hypot(px - xa - t * dx, py - ya - t * dy)
