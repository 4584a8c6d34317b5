"""Checking and polishing one transform hypothesis between two occupancy
images: the acceptance index, point-to-line refinement against the other
map's walls, and the information matrix that refinement ends with.

Transforms are (x, y, theta) with p_a = T (+) p_b: a point of b's frame
lands at T (+) p_b in a's frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.spatial import cKDTree

from .hough import FREE, OCCUPIED, UNKNOWN, OccupancyImage


def pixel_affine(transform, origin_a, origin_b, resolution: float) -> np.ndarray:
    """2x3 affine taking b's pixel coordinates (col, row; centres at
    integers) to a's, for the metric transform p_a = T (+) p_b. Rows grow
    along +y, so the pixel axes are the metric axes and angles keep their
    sign."""
    x, y, th = (float(v) for v in transform)
    c, s = np.cos(th), np.sin(th)
    rot = np.array([[c, -s], [s, c]])
    half = 0.5 * resolution
    shift = (rot @ (np.asarray(origin_b) + half) + np.array([x, y]) - np.asarray(origin_a)) / resolution - 0.5
    return np.column_stack([rot, shift])


@dataclass
class Agreement:
    acceptance: float  # omega = agree / (agree + disagree)
    agree: int
    disagree: int
    agreeing_occupied: int  # occupied in both
    walls_confirmed: int = 0  # b's occupied cells within a cell of an occupied cell of a
    walls_contradicted: int = 0  # occupied cells on the other map's free cells, no wall near

    @property
    def wall_agreement(self) -> float:
        """Share of the walls in the overlap that the other map confirms
        (within one cell). Unlike omega it leaves out the free-free
        agreements, which are most of any overlap and agree under many
        wrong transforms, and it forgives the one-cell offsets of walls two
        filters drew independently."""
        total = self.walls_confirmed + self.walls_contradicted
        return self.walls_confirmed / total if total else 0.0


class AcceptanceIndex:
    """omega of hypotheses for a fixed pair of images: b's states warped
    onto a's lattice (nearest neighbour), compared where both are known.
    Agreement counts free-free and occupied-occupied cells (Birk and
    Carpin's definition)."""

    def __init__(self, img_a: OccupancyImage, img_b: OccupancyImage):
        self.a, self.b = img_a, img_b
        self.known_a = img_a.state != UNKNOWN
        self.occ_a = img_a.state == OCCUPIED
        self.free_a = img_a.state == FREE
        self.near_a = cv2.dilate(self.occ_a.astype(np.uint8), _CROSS).astype(bool)

    def warp_b(self, transform) -> np.ndarray:
        m = pixel_affine(transform, self.a.origin, self.b.origin, self.a.resolution)
        h, w = self.a.shape
        return cv2.warpAffine(
            self.b.state, m, (w, h), flags=cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT, borderValue=UNKNOWN
        )

    def __call__(self, transform) -> Agreement:
        wb = self.warp_b(transform)
        both = self.known_a & (wb != UNKNOWN)
        same = both & (wb == self.a.state)
        agree = int(np.count_nonzero(same))
        total = int(np.count_nonzero(both))
        occ = int(np.count_nonzero(same & self.occ_a))
        occ_b = wb == OCCUPIED
        near_b = cv2.dilate(occ_b.astype(np.uint8), _CROSS).astype(bool)
        confirmed = int(np.count_nonzero(occ_b & self.near_a & self.known_a))
        contradicted = int(
            np.count_nonzero(occ_b & self.free_a & ~self.near_a) + np.count_nonzero(self.occ_a & (wb == FREE) & ~near_b)
        )
        return Agreement(agree / total if total else 0.0, agree, total - agree, occ, confirmed, contradicted)


_CROSS = cv2.getStructuringElement(cv2.MORPH_RECT, (3, 3))


def wall_normals(img: OccupancyImage, scale: float = 1.5) -> np.ndarray:
    """Unit wall normal (K, 2) at each occupied cell of `img` (in the order
    of `img.occupied_points()`): the dominant eigenvector of the structure
    tensor of the blurred occupied cells."""
    f = cv2.GaussianBlur((img.state == OCCUPIED).astype(np.float32), (0, 0), 1.0)
    gx = cv2.Sobel(f, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(f, cv2.CV_32F, 0, 1, ksize=3)
    jxx = cv2.GaussianBlur(gx * gx, (0, 0), scale)
    jyy = cv2.GaussianBlur(gy * gy, (0, 0), scale)
    jxy = cv2.GaussianBlur(gx * gy, (0, 0), scale)
    rows, cols = np.nonzero(img.state == OCCUPIED)
    ang = 0.5 * np.arctan2(2.0 * jxy[rows, cols], jxx[rows, cols] - jyy[rows, cols])
    return np.column_stack([np.cos(ang), np.sin(ang)])


@dataclass
class Fit:
    transform: np.ndarray
    information: np.ndarray  # (3, 3) sum J'J / sigma^2 at the end, x, y, theta
    sigma2: float  # residual variance [m^2]
    matched: int
    converged: bool


class WallTarget:
    """Map a's occupied cells, their wall normals and a KD-tree over them,
    built once and used for every hypothesis."""

    def __init__(self, img_a: OccupancyImage):
        self.points = img_a.occupied_points()
        self.normals = wall_normals(img_a)
        self.tree = cKDTree(self.points) if len(self.points) else None
        self.resolution = img_a.resolution

    def fit(self, points_b: np.ndarray, transform, iterations: int = 20, radius_cells: float = 3.0) -> Fit:
        """Point-to-line Gauss-Newton from `transform`: each of b's occupied
        cells is matched to the nearest occupied cell of a within a radius
        that shrinks from `radius_cells` to one cell, and the transform
        moves to minimise the distances along a's wall normals there."""
        res = self.resolution
        t = np.asarray(transform, dtype=float).copy()
        info, sigma2, matched, converged = np.full((3, 3), 0.0), np.inf, 0, False
        if self.tree is None or len(points_b) < 3:
            return Fit(t, info, sigma2, 0, False)
        for it in range(iterations):
            radius = max(radius_cells * 0.75**it, 1.0) * res
            jac, r = self._linearise(points_b, t, radius)
            matched = len(r)
            if matched < 3:
                return Fit(t, info, sigma2, matched, False)
            h = jac.T @ jac
            step = np.linalg.lstsq(h + 1e-9 * np.eye(3), -jac.T @ r, rcond=None)[0]
            t = t + step
            if radius <= res * 1.0001 and abs(step[2]) < 1e-5 and np.hypot(step[0], step[1]) < 1e-4:
                converged = True
                break
        jac, r = self._linearise(points_b, t, res)
        matched = len(r)
        if matched >= 3:
            # A cell-quantised residual is never below a uniform cell's spread.
            sigma2 = max(float(np.mean(r**2)), res**2 / 12.0)
            info = jac.T @ jac / sigma2
        t[2] = (t[2] + np.pi) % (2 * np.pi) - np.pi
        return Fit(t, info, sigma2, matched, converged)

    def jackknife(
        self, points_b: np.ndarray, transform, folds: int = 8, block: float = 2.0, iterations: int = 4
    ) -> np.ndarray:
        """Block-jackknife covariance (3, 3) of `transform`: b's matched
        cells are cut into square blocks of `block` metres, dealt into
        `folds` folds, and the fit is repeated without each fold in turn.
        Blocks, not cells, are left out because the errors of neighbouring
        cells are correlated (a wall drawn a little off moves all its
        cells); how much the fits disagree then reflects how consistently
        the different parts of the two maps support one transform."""
        t = np.asarray(transform, dtype=float)
        _, r, m = self._linearise(points_b, t, 2.0 * self.resolution, with_mask=True)
        pts = points_b[m]
        if len(pts) < 3 * folds:
            return np.diag([np.inf] * 3)
        cell = np.floor(pts / block).astype(np.int64)
        _, block_id = np.unique(cell, axis=0, return_inverse=True)
        fold = np.random.default_rng(0).permutation(block_id.max() + 1)[block_id.ravel()] % folds
        fits = []
        for k in range(folds):
            keep = pts[fold != k]
            if len(keep) < 3:
                continue
            fits.append(self.fit(keep, t, iterations=iterations, radius_cells=1.5).transform)
        if len(fits) < 3:
            return np.diag([np.inf] * 3)
        f = np.array(fits)
        d = f - f.mean(axis=0)
        d[:, 2] = (d[:, 2] + np.pi) % (2 * np.pi) - np.pi
        k = len(fits)
        return (k - 1) / k * d.T @ d

    def _linearise(self, points_b: np.ndarray, t: np.ndarray, radius: float, with_mask: bool = False):
        c, s = np.cos(t[2]), np.sin(t[2])
        rp = points_b @ np.array([[c, s], [-s, c]])
        q = rp + t[:2]
        assert self.tree is not None  # callers return early for an empty map
        dist, idx = self.tree.query(q, distance_upper_bound=radius)
        m = np.isfinite(dist)
        n = self.normals[idx[m]]
        r = np.sum(n * (q[m] - self.points[idx[m]]), axis=1)
        dq = np.column_stack([-rp[m, 1], rp[m, 0]])  # d(R p)/dtheta
        jac = np.column_stack([n, np.sum(n * dq, axis=1)])
        return (jac, r, m) if with_mask else (jac, r)
