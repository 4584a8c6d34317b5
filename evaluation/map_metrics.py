"""Map and landmark error against ground truth.

Both are computed in the world frame after mapping the estimate through the
team alignment found from the trajectories (so a map is judged in the same
frame its robots are)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from mrslam.core.streams import GridMap, LandmarkMap

from .trajectory_metrics import Alignment


def landmark_rmse(est: LandmarkMap, truth: LandmarkMap, alignment: Alignment) -> tuple[float, int]:
    """RMSE of estimated landmark positions (matched by id) and the count."""
    common, ie, it = np.intersect1d(est.landmark_id, truth.landmark_id, return_indices=True)
    if len(common) == 0:
        return float("nan"), 0
    c, s = np.cos(alignment.rotation), np.sin(alignment.rotation)
    xy = est.xy[ie] @ np.array([[c, s], [-s, c]]) + alignment.translation
    err = np.hypot(*(xy - truth.xy[it]).T)
    return float(np.sqrt(np.mean(err**2))), int(len(common))


def occupied_points(grid: GridMap) -> np.ndarray:
    rows, cols = np.nonzero(grid.occupancy > 0)
    return _cell_centres(grid, rows, cols)


def _cell_centres(grid: GridMap, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    return np.column_stack(
        [grid.origin[0] + (cols + 0.5) * grid.resolution, grid.origin[1] + (rows + 0.5) * grid.resolution]
    )


def obstacle_surface(truth: GridMap) -> np.ndarray:
    """Occupied cells next to a free one (4-neighbourhood): what a range
    sensor can hit. The inside of a solid obstacle is never observed, so a
    true map that fills its obstacles must not count those cells as missed."""
    occupied = truth.occupancy > 0
    return occupied & ndimage.binary_dilation(truth.occupancy == 0)


@dataclass(frozen=True)
class MapAgreement:
    """Where an estimated occupancy grid and the true one agree, in the true
    map's frame: the estimate's occupied cell centres (`walls`, flagged
    `wall_true` when within the tolerance of a true occupied cell) and the
    true obstacle surface the estimate could have seen (`surface`, flagged
    `surface_found` when within the tolerance of an estimated wall)."""

    walls: np.ndarray
    wall_true: np.ndarray
    surface: np.ndarray
    surface_found: np.ndarray

    @property
    def precision(self) -> float:
        return float(self.wall_true.mean()) if len(self.walls) else float("nan")

    @property
    def recall(self) -> float:
        return float(self.surface_found.mean()) if len(self.walls) and len(self.surface) else float("nan")


def map_agreement(est: GridMap, truth: GridMap, alignment: Alignment, tolerance: float = 0.1) -> MapAgreement:
    """The cells behind `occupancy_precision_recall`.

    Distances are between cell centres in the plane, not on either grid's
    lattice: snapping estimated points to the true grid's cells made the
    answer depend on the two resolutions (with 0.1 m true cells and a 0.1 m
    tolerance, an estimated wall point in the diagonal neighbour of a true
    wall cell was rejected however close to it it lay)."""
    pts = occupied_points(est)
    c, s = np.cos(alignment.rotation), np.sin(alignment.rotation)
    pts = pts @ np.array([[c, s], [-s, c]]) + alignment.translation
    relevant = obstacle_surface(truth) & _known_region(est, truth, alignment)
    surface = _cell_centres(truth, *np.nonzero(relevant))
    return MapAgreement(
        walls=pts,
        wall_true=_within(pts, occupied_points(truth), tolerance),
        surface=surface,
        surface_found=_within(surface, pts, tolerance),
    )


def occupancy_precision_recall(
    est: GridMap, truth: GridMap, alignment: Alignment, tolerance: float = 0.1
) -> tuple[float, float]:
    """Precision: share of estimated occupied cells within `tolerance` of a
    true occupied cell. Recall: share of the true obstacle surface
    (`obstacle_surface`) within `tolerance` of an estimated occupied cell,
    counted only where the estimate mapped anything (known cells), so
    unexplored areas are not held against it. NaN where there is nothing to
    count."""
    agreement = map_agreement(est, truth, alignment, tolerance)
    return agreement.precision, agreement.recall


def _within(query: np.ndarray, points: np.ndarray, tolerance: float) -> np.ndarray:
    """For each query point, whether some point lies within `tolerance`."""
    if len(points) == 0:
        return np.zeros(len(query), bool)
    distance, _ = cKDTree(points).query(query, distance_upper_bound=tolerance)
    return distance <= tolerance


def _known_region(est: GridMap, truth: GridMap, alignment: Alignment) -> np.ndarray:
    """True-grid cells that fall on a known (free or occupied) estimated cell."""
    rows, cols = np.indices(truth.occupancy.shape)
    wx = truth.origin[0] + (cols + 0.5) * truth.resolution
    wy = truth.origin[1] + (rows + 0.5) * truth.resolution
    c, s = np.cos(alignment.rotation), np.sin(alignment.rotation)
    dx, dy = wx - alignment.translation[0], wy - alignment.translation[1]
    ex, ey = c * dx + s * dy, -s * dx + c * dy
    ec = np.floor((ex - est.origin[0]) / est.resolution).astype(int)
    er = np.floor((ey - est.origin[1]) / est.resolution).astype(int)
    ok = (ec >= 0) & (ec < est.occupancy.shape[1]) & (er >= 0) & (er < est.occupancy.shape[0])
    known = np.zeros(truth.occupancy.shape, bool)
    known[ok] = est.occupancy[er[ok], ec[ok]] >= 0
    # a wall cell is known when the free space next to it was seen
    return ndimage.binary_dilation(known, iterations=max(1, int(round(0.15 / truth.resolution))))
