"""Laser scan matching for graph constraints: correlative search, then
point-to-line ICP, then a verdict.

The GMapping matcher under `algorithms/rbpf/` refines a pose against a
particle's tiled occupancy map by hill climbing; a pose graph needs
something else: matching one scan against a few others (a local map) from a
guess that may be a metre off, a covariance for the factor, and a score to
accept or reject a loop closure. Hence:

1. `correlative`: exhaustive search over a window of (x, y, theta) on a
   likelihood field of the reference points (exp(-d^2 / 2 sigma^2), d from
   scipy's Euclidean distance transform), as in Olson's real-time
   correlative scan matching, for a guess a local method would not recover
   from;
2. `icp`: Gauss-Newton point-to-line ICP on a scipy cKDTree, whose
   linearisation also gives the covariance sigma^2 (J^T J)^-1 in GTSAM's
   tangent convention (perturbation on the right);
3. the verdict: the fraction of query points within `inlier_distance` of a
   reference point, and the worst-constrained direction of the covariance
   (a corridor constrains nothing along itself).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np
from scipy.ndimage import distance_transform_edt
from scipy.spatial import cKDTree

from mrslam.core.se2 import compose, wrap


@dataclass(frozen=True)
class ScanMatchParams:
    usable_range: float = 20.0
    voxel: float = 0.05  # m: point clouds thinned to one point per cell
    # the correlative search only has to land in ICP's basin (~0.15 m,
    # ~0.05 rad), so it runs on a coarse field
    search_resolution: float = 0.1  # m: likelihood field cell and translation step
    search_sigma: float = 0.15  # m
    angle_step: float = 0.02  # rad
    ambiguity_radius: float = 0.4  # m: rivals of the best search pose are this far from it
    max_search_points: int = 250  # query points used by the correlative search
    icp_iterations: int = 30
    icp_max_distance: float = 0.3  # m: correspondences farther away are ignored
    inlier_distance: float = 0.1  # m
    normal_neighbours: int = 6
    point_sigma: float = 0.03  # m: per-point residual, sizes the covariance
    # independent floor on the factor's standard deviations (x, y, theta):
    # ICP's own covariance ignores that neighbouring residuals are correlated
    sigma_floor: tuple[float, float, float] = (0.02, 0.02, 0.005)
    min_points: int = 30


@dataclass
class Match:
    pose: np.ndarray  # query frame in the reference frame
    covariance: np.ndarray  # (3, 3), GTSAM tangent convention
    inlier_ratio: float
    n_points: int
    rmse: float
    search_score: float = np.nan
    ambiguity: float = np.nan

    def worst_sigma(self) -> float:
        """Largest translational standard deviation (m)."""
        return float(np.sqrt(np.linalg.eigvalsh(self.covariance[:2, :2]).max()))


def scan_points(ranges, angles, range_min: float, range_max: float, usable_range: float) -> np.ndarray:
    """Beam endpoints (N, 2) in the sensor frame, of the beams that hit something."""
    r = np.asarray(ranges, dtype=float)
    ok = np.isfinite(r) & (r > range_min) & (r < min(range_max, usable_range))
    return np.column_stack([r[ok] * np.cos(angles[ok]), r[ok] * np.sin(angles[ok])])


def transform(points: np.ndarray, pose) -> np.ndarray:
    c, s = np.cos(pose[2]), np.sin(pose[2])
    return np.column_stack(
        [pose[0] + c * points[:, 0] - s * points[:, 1], pose[1] + s * points[:, 0] + c * points[:, 1]]
    )


def thin(points: np.ndarray, cell: float) -> np.ndarray:
    """One point (the first) per `cell`-sized square."""
    if len(points) == 0:
        return points
    _, first = np.unique(np.floor(points / cell).astype(np.int64), axis=0, return_index=True)
    return points[np.sort(first)]


class Reference:
    """Reference points with what matching against them needs: a k-d tree,
    line normals, and (built on first use) the likelihood field."""

    def __init__(self, points: np.ndarray, settings: ScanMatchParams):
        self.s = settings
        self.points = thin(np.asarray(points, dtype=float).reshape(-1, 2), settings.voxel)
        self.tree = cKDTree(self.points) if len(self.points) else None
        self.normals = self._normals()
        self._field = None

    def __len__(self) -> int:
        return len(self.points)

    def _normals(self) -> np.ndarray:
        k = min(self.s.normal_neighbours, len(self.points))
        if k < 3:
            return np.zeros((len(self.points), 2))
        assert self.tree is not None  # there are points
        _, idx = self.tree.query(self.points, k=k)
        nb = self.points[idx] - self.points[idx].mean(axis=1, keepdims=True)
        sxx, syy = np.sum(nb[..., 0] ** 2, axis=1), np.sum(nb[..., 1] ** 2, axis=1)
        sxy = np.sum(nb[..., 0] * nb[..., 1], axis=1)
        # the neighbourhood's principal direction, closed form for 2 x 2;
        # the normal is perpendicular to it
        phi = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)
        return np.column_stack([-np.sin(phi), np.cos(phi)])

    def field(self):
        """(likelihood grid, origin, resolution), covering the points and
        3 sigma around them (farther, the field is 0)."""
        if self._field is None:
            res = self.s.search_resolution
            margin = 3.0 * self.s.search_sigma
            lo = self.points.min(axis=0) - margin
            shape = np.ceil((self.points.max(axis=0) + margin - lo) / res).astype(int) + 1
            occ = np.ones(shape[::-1], dtype=bool)
            ij = np.floor((self.points - lo) / res).astype(int)
            occ[ij[:, 1], ij[:, 0]] = False
            d = distance_transform_edt(occ) * res
            grid = np.exp(-0.5 * (d / self.s.search_sigma) ** 2).astype(np.float32)
            self._field = (grid, lo, res)
        return self._field


def correlative(
    ref: Reference, query: np.ndarray, guess, window_xy: float, window_theta: float, settings: ScanMatchParams
) -> tuple[np.ndarray, float, float]:
    """Best pose of the query in the reference frame within +-window_xy
    (m) and +-window_theta (rad) of `guess`, its score (mean field value
    of the query points, 1 = every point on a reference point), and the
    ambiguity: the best score at least `ambiguity_radius` away from it,
    over its score (near 1 in a corridor or a repetitive place)."""
    q = query
    if len(q) > settings.max_search_points:
        q = q[np.linspace(0, len(q) - 1, settings.max_search_points).astype(int)]
    grid, lo, res = ref.field()
    k = int(np.ceil(window_xy / res))
    offs = np.arange(-k, k + 1)
    n_th = max(int(np.ceil(window_theta / settings.angle_step)), 0)
    thetas = guess[2] + settings.angle_step * np.arange(-n_th, n_th + 1)
    scores = _score_volume(
        grid,
        np.ascontiguousarray(q[:, 0]),
        np.ascontiguousarray(q[:, 1]),
        thetas,
        float(guess[0] - lo[0]),
        float(guess[1] - lo[1]),
        float(res),
        k,
    )
    a = np.unravel_index(np.argmax(scores), scores.shape)
    best = float(scores[a])
    dy, dx = offs[a[1]] * res, offs[a[2]] * res
    pose = np.array([guess[0] + dx, guess[1] + dy, wrap(thetas[a[0]])])
    far = np.hypot(offs[None, :, None] * res - dy, offs[None, None, :] * res - dx) >= settings.ambiguity_radius
    far = np.broadcast_to(far, scores.shape)
    rival = float(scores[far].max()) if far.any() else 0.0
    return pose, best, rival / best if best > 0 else 1.0


@nb.njit(cache=True)
def _score_volume(grid, qx, qy, thetas, x0, y0, res, k):
    """Mean field value of the points (qx, qy) at every (theta, dy, dx) of
    the window, the pose (x0, y0) given relative to the grid's origin;
    lookups off the grid read 0."""
    h, w = grid.shape
    n = len(qx)
    out = np.zeros((len(thetas), 2 * k + 1, 2 * k + 1), dtype=np.float32)
    for t in range(len(thetas)):
        c = math.cos(thetas[t])
        s = math.sin(thetas[t])
        for i in range(n):
            ix = int(math.floor((x0 + c * qx[i] - s * qy[i]) / res))
            iy = int(math.floor((y0 + s * qx[i] + c * qy[i]) / res))
            for dy in range(-k, k + 1):
                y = iy + dy
                if y < 0 or y >= h:
                    continue
                for dx in range(-k, k + 1):
                    x = ix + dx
                    if 0 <= x < w:
                        out[t, dy + k, dx + k] += grid[y, x]
    return out / max(n, 1)


def icp(ref: Reference, query: np.ndarray, guess, settings: ScanMatchParams) -> Match | None:
    """Point-to-line ICP of `query` (sensor-frame points) onto `ref` from
    `guess`; None when too few correspondences remain."""
    assert ref.tree is not None, "matching against an empty reference"
    T = np.asarray(guess, dtype=float).copy()
    q = query
    for _ in range(settings.icp_iterations):
        p = transform(q, T)
        d, idx = ref.tree.query(p, distance_upper_bound=settings.icp_max_distance)
        ok = np.isfinite(d)
        if ok.sum() < settings.min_points:
            return None
        A, r = _linearise(T, q[ok], p[ok], ref.points[idx[ok]], ref.normals[idx[ok]])
        # Huber weights on the point-to-line residuals
        w = np.minimum(1.0, settings.inlier_distance / np.maximum(np.abs(r), 1e-12))
        H = A.T @ (w[:, None] * A)
        xi = -np.linalg.solve(H + 1e-9 * np.eye(3), A.T @ (w * r))
        T = compose(T, xi)
        if np.abs(xi[:2]).max() < 1e-3 and abs(xi[2]) < 1e-3:
            break
    p = transform(q, T)
    d, idx = ref.tree.query(p, distance_upper_bound=settings.icp_max_distance)
    inl = d <= settings.inlier_distance
    if inl.sum() < settings.min_points:
        return None
    A, r = _linearise(T, q[inl], p[inl], ref.points[idx[inl]], ref.normals[idx[inl]])
    # not a pseudo-inverse: a direction the points do not constrain (along
    # a corridor) must come out with a huge variance, not none
    cov = settings.point_sigma**2 * np.linalg.inv(A.T @ A + 1e-6 * np.eye(3)) + np.diag(np.square(settings.sigma_floor))
    return Match(
        pose=T,
        covariance=cov,
        inlier_ratio=float(inl.mean()),
        n_points=len(q),
        rmse=float(np.sqrt(np.mean(d[inl] ** 2))),
    )


def _linearise(T, q, p, m, n):
    """Point-to-line residuals n . (p - m) and their Jacobian with respect
    to a perturbation xi of T on the right: p = T (+) (xi (+) q)."""
    c, s = np.cos(T[2]), np.sin(T[2])
    r = np.sum(n * (p - m), axis=1)
    # d p / d xi = R [I | (-q_y, q_x)]
    nrx = n[:, 0] * c + n[:, 1] * s
    nry = -n[:, 0] * s + n[:, 1] * c
    A = np.column_stack([nrx, nry, -nrx * q[:, 1] + nry * q[:, 0]])
    return A, r


def match(
    ref: Reference,
    query: np.ndarray,
    guess,
    settings: ScanMatchParams,
    window_xy: float = 0.0,
    window_theta: float = 0.0,
) -> Match | None:
    """Correlative search over the window (if any), then ICP."""
    if len(ref) < settings.min_points or len(query) < settings.min_points:
        return None
    guess = np.asarray(guess, dtype=float)
    score = ambiguity = np.nan
    if window_xy > 0 or window_theta > 0:
        guess, score, ambiguity = correlative(ref, query, guess, window_xy, window_theta, settings)
    m = icp(ref, query, guess, settings)
    if m is not None:
        m.search_score, m.ambiguity = score, ambiguity
    return m
