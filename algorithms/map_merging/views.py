"""One map as relativePose reads it (`MapView`): the occupancy images,
occupied cells, wall target and overlap screen it derives from the map,
each computed once. An attempt that tries one map against several others
(three robots alone: every map is in two pairs) reads each map once;
results are those of computing everything afresh."""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from mrslam.algorithms.rbpf import DenseGrid

from .alignment import WallTarget
from .hough import FREE, OCCUPIED, OccupancyImage, occupancy_image


class MapView:
    """`grid` and what relativePose derives from it, computed when first
    asked for and kept; the grid must not change while the view is used."""

    def __init__(self, grid: DenseGrid):
        self.grid = grid
        self._images: dict[tuple[float, float, float], OccupancyImage] = {}
        self._points: dict[tuple[float, float, float], np.ndarray] = {}
        self._walls: dict[tuple[float, float, float], WallTarget] = {}
        self._screen: dict[tuple[float, float, float], np.ndarray] = {}

    def image(self, resolution: float, occupied: float, free: float) -> OccupancyImage:
        key = (resolution, occupied, free)
        if key not in self._images:
            self._images[key] = occupancy_image(self.grid, resolution, occupied, free)
        return self._images[key]

    def points(self, resolution: float, occupied: float, free: float) -> np.ndarray:
        """The occupied cells' centres of `image` (`OccupancyImage.occupied_points`)."""
        key = (resolution, occupied, free)
        if key not in self._points:
            self._points[key] = self.image(*key).occupied_points()
        return self._points[key]

    def walls(self, resolution: float, occupied: float, free: float) -> WallTarget:
        """`image` as the wall target b's cells are fitted to."""
        key = (resolution, occupied, free)
        if key not in self._walls:
            self._walls[key] = WallTarget(self.image(*key))
        return self._walls[key]

    def screen(self, resolution: float, occupied: float, free: float) -> np.ndarray:
        """`image` as the overlap screen scores it (`merge.OccupiedOverlap`):
        1 on and next to occupied cells, -1 on other free cells, else 0."""
        key = (resolution, occupied, free)
        if key not in self._screen:
            state = self.image(*key).state
            occ = state == OCCUPIED
            self._screen[key] = np.where(ndimage.binary_dilation(occ), 1, np.where(state == FREE, -1, 0)).astype(
                np.int8
            )
        return self._screen[key]


def view_of(map_or_view: DenseGrid | MapView) -> MapView:
    """A view of a map, or the view given."""
    return map_or_view if isinstance(map_or_view, MapView) else MapView(map_or_view)
