"""Occupancy images for map merging, and their Hough transform and spectrum.

The merging works on coarse three-state images (unknown / free / occupied)
rather than on the filter's log-odds grids: a coarser lattice makes the
Hough accumulator and the agreement count cheap and tolerant of the
one-cell wall offsets two independently built maps always have.

Angles: the Hough transform runs over theta in [0, pi) with signed rho. A
line seen over the full circle would appear twice, at (theta, rho) and
(theta + pi, -rho), so nothing is lost; the spectrum is then pi-periodic,
which is what makes it translation invariant, and the rotation candidates
come in pairs phi, phi + pi that the merger tells apart by verification.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from mrslam.algorithms.rbpf import DenseGrid

UNKNOWN, FREE, OCCUPIED = 0, 1, 2


@dataclass(frozen=True)
class OccupancyImage:
    """state[row, col] in {UNKNOWN, FREE, OCCUPIED}; cell (0, 0) has its
    lower-left corner at `origin` (map frame, metres), rows grow along +y
    (the `GridMap` layout)."""

    state: np.ndarray
    origin: tuple[float, float]
    resolution: float

    @property
    def shape(self) -> tuple[int, int]:
        return self.state.shape

    def occupied_points(self) -> np.ndarray:
        """Centres (K, 2) of the occupied cells, in the map frame."""
        rows, cols = np.nonzero(self.state == OCCUPIED)
        return np.column_stack(
            [self.origin[0] + (cols + 0.5) * self.resolution, self.origin[1] + (rows + 0.5) * self.resolution]
        )


def occupancy_image(grid: DenseGrid, resolution: float, occupied: float = 0.0, free: float = -0.15) -> OccupancyImage:
    """Three-state image of `grid` on a lattice of `resolution` (an integer
    multiple of the grid's, anchored at the frame origin so that images of
    the same frame line up). A coarse cell is occupied if any fine cell is,
    else free if any is. `free` below the engine's 0 keeps out cells that a
    single no-return beam crossed: such rays go through walls and would
    otherwise pave the outside of every building with free space."""
    factor = int(round(resolution / grid.resolution))
    if factor < 1 or not np.isclose(factor * grid.resolution, resolution, rtol=1e-6):
        raise ValueError(f"merge resolution {resolution} is not a multiple of the grid's {grid.resolution}")
    h, w = grid.shape
    if h == 0 or w == 0:
        return OccupancyImage(np.zeros((0, 0), np.uint8), grid.origin, float(resolution))
    ix0, iy0 = grid.cell_offset(grid.resolution)
    # Pad so that coarse cells start on multiples of `factor` in global indices.
    px, py = ix0 % factor, iy0 % factor
    H = -(-(h + py) // factor) * factor
    W = -(-(w + px) // factor) * factor
    lo = np.zeros((H, W), np.float32)
    lo[py : py + h, px : px + w] = grid.logodds
    blocks = lo.reshape(H // factor, factor, W // factor, factor)
    occ = (blocks > occupied).any(axis=(1, 3))
    fre = (blocks < free).any(axis=(1, 3))
    state = np.where(occ, OCCUPIED, np.where(fre, FREE, UNKNOWN)).astype(np.uint8)
    origin = ((ix0 - px) * grid.resolution, (iy0 - py) * grid.resolution)
    return OccupancyImage(state, origin, float(resolution))


@dataclass(frozen=True)
class HoughTransform:
    """Accumulator[rho index, theta index]; rho = (index - half) * rho_step,
    theta = index * pi / n_theta. rho is measured from the map frame's
    origin, so that the offsets of two maps' lines relate to the
    translation between their frames; the rho axis is symmetric about 0."""

    accumulator: np.ndarray
    rho_step: float

    @property
    def n_theta(self) -> int:
        return self.accumulator.shape[1]

    @property
    def thetas(self) -> np.ndarray:
        return np.arange(self.n_theta) * (np.pi / self.n_theta)

    @property
    def spectrum(self) -> np.ndarray:
        """Hough spectrum HS(theta) = sum over rho of HT(rho, theta)^2,
        normalised to unit maximum (translation invariant)."""
        hs = np.einsum("rt,rt->t", self.accumulator, self.accumulator)
        m = hs.max()
        return hs / m if m > 0 else hs

    def profile(self, theta_index: int, smooth: float = 0.0) -> np.ndarray:
        p = self.accumulator[:, theta_index]
        return ndimage.gaussian_filter1d(p, smooth) if smooth > 0 else p.copy()

    def rotated(self, k: int) -> HoughTransform:
        """The transform of the same points rotated by k * pi / n_theta
        (k may exceed n_theta: a half turn flips the sign of every rho). A
        line with normal angle theta moves to theta + phi; past pi it
        reappears at theta + phi - pi with the opposite rho."""
        n = self.n_theta
        m = k % n
        half_turns = (k // n) % 2
        acc = np.empty_like(self.accumulator)
        acc[:, m:] = self.accumulator[:, : n - m]
        acc[:, :m] = self.accumulator[::-1, n - m :]
        if half_turns:
            acc = acc[::-1]
        return HoughTransform(np.ascontiguousarray(acc), self.rho_step)


def hough_transform(points: np.ndarray, n_theta: int, rho_step: float, rho_max: float) -> HoughTransform:
    """Hough transform of points (K, 2) over theta in [0, pi) (`n_theta`
    bins) and rho in [-rho_max, rho_max] (bins of `rho_step`). Each point
    votes once per theta, into the nearest rho bin."""
    thetas = np.arange(n_theta) * (np.pi / n_theta)
    half = int(np.ceil(rho_max / rho_step))
    n_rho = 2 * half + 1
    if not len(points):
        return HoughTransform(np.zeros((n_rho, n_theta)), rho_step)
    rho = points[:, 0:1] * np.cos(thetas) + points[:, 1:2] * np.sin(thetas)
    idx = np.rint(rho / rho_step).astype(np.int64) + half
    ok = (idx >= 0) & (idx < n_rho)
    flat = (idx * n_theta + np.arange(n_theta))[ok]
    acc = np.bincount(flat, minlength=n_rho * n_theta).reshape(n_rho, n_theta).astype(np.float64)
    return HoughTransform(acc, rho_step)


def circular_cross_correlation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """cc[k] = sum_j a[j] b[j - k] (indices mod len): peaks where b shifted
    by k bins lines up with a."""
    return np.real(np.fft.ifft(np.fft.fft(a) * np.conj(np.fft.fft(b))))


def circular_peaks(values: np.ndarray, count: int, min_separation: int = 1) -> np.ndarray:
    """Indices of the `count` highest local maxima of a circular signal, at
    least `min_separation` bins apart, best first."""
    n = len(values)
    size = 2 * min_separation + 1
    is_max = values >= ndimage.maximum_filter1d(values, size=min(size, n), mode="wrap")
    cand = np.flatnonzero(is_max)
    cand = cand[np.argsort(-values[cand], kind="stable")]
    chosen: list[int] = []
    for c in cand:
        if all(min(abs(c - d), n - abs(c - d)) >= min_separation for d in chosen):
            chosen.append(int(c))
        if len(chosen) == count:
            break
    return np.array(chosen, dtype=np.int64)


def parabolic_offset(y_minus: float, y0: float, y_plus: float) -> tuple[float, float]:
    """Sub-bin offset of a peak from three samples, and the curvature
    (second difference, negative at a maximum)."""
    curv = y_minus - 2.0 * y0 + y_plus
    if curv >= 0:
        return 0.0, curv
    return float(np.clip(0.5 * (y_minus - y_plus) / curv, -0.5, 0.5)), curv
