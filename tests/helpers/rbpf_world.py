"""A small synthetic room for the RBPF tests: walls, a drive around a
central block, exact ray-cast scans and noisy odometry, and the checks the
tests make of maps and trajectories in it (`tests/test_rbpf_world.py`
checks the room itself)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from mrslam.algorithms.rbpf import LaserGeometry
from mrslam.core.motion_model import OdometryNoise, simulate_odometry
from mrslam.core.se2 import wrap
from mrslam.core.streams import Dataset, Odometry, Poses, RobotStreams, Scans


def _box(cx, cy, w, h):
    x0, x1, y0, y1 = cx - w / 2, cx + w / 2, cy - h / 2, cy + h / 2
    return [(x0, y0, x1, y0), (x1, y0, x1, y1), (x1, y1, x0, y1), (x0, y1, x0, y0)]


# Outer walls, a block the robot drives around, and a few bumps that keep
# the long walls from looking the same everywhere.
SEGMENTS = np.array(
    _box(3.0, 2.0, 9.0, 7.0)
    + _box(3.0, 2.0, 2.0, 1.5)
    + _box(1.5, -1.3, 0.4, 0.4)
    + _box(7.3, 2.5, 0.4, 0.8)
    + _box(4.0, 5.3, 0.6, 0.4)
    + _box(-1.3, 4.0, 0.4, 1.0)
    + [(5.0, 5.5, 6.0, 4.8)],
    dtype=float,
)
# A 40 m corridor with a door niche every 4 m: scans see a small part of it.
CORRIDOR = np.array(
    [(-2.0, -1.0, 40.0, -1.0), (-2.0, 1.0, 40.0, 1.0), (-2.0, -1.0, -2.0, 1.0), (40.0, -1.0, 40.0, 1.0)]
    + [seg for k in range(10) for seg in _box(4.0 * k + 1.0, 1.25, 0.8, 0.5)],
    dtype=float,
)
ANGLES = np.radians(np.linspace(-90.0, 90.0, 181))
RANGE_MAX = 8.0


def cast(
    poses: np.ndarray, angles: np.ndarray = ANGLES, segments: np.ndarray = SEGMENTS, range_max: float = RANGE_MAX
) -> np.ndarray:
    """Exact ranges (K, B) from poses (K, 3); +inf where nothing is within range."""
    a = poses[:, 2:3] + angles[None, :]
    dx, dy = np.cos(a)[..., None], np.sin(a)[..., None]
    ox, oy = poses[:, 0, None, None], poses[:, 1, None, None]
    x1, y1, x2, y2 = (segments[:, k] for k in range(4))
    ex, ey = x2 - x1, y2 - y1
    denom = dx * ey - dy * ex
    with np.errstate(divide="ignore", invalid="ignore"):
        wx, wy = x1 - ox, y1 - oy
        t = (wx * ey - wy * ex) / denom
        u = (wx * dy - wy * dx) / denom
    t = np.where((np.abs(denom) > 1e-12) & (t > 0) & (u >= 0) & (u <= 1), t, np.inf)
    r = t.min(axis=-1)
    return np.where(r < range_max, r, np.inf)


def loop_path(step: float = 0.1, laps: float = 1.0) -> np.ndarray:
    """Poses every `step` m around the central block, starting at the origin
    heading +x: a 6 x 4 m rectangle with rounded corners, counter-clockwise."""
    pts = []
    corner_r = 0.6
    legs = [((0.0, 0.0), (6.0, 0.0)), ((6.0, 0.0), (6.0, 4.0)), ((6.0, 4.0), (0.0, 4.0)), ((0.0, 4.0), (0.0, 0.0))]
    for (ax, ay), (bx, by) in legs:
        n = max(int(np.hypot(bx - ax, by - ay) / 0.01), 1)
        s = np.linspace(0, 1, n, endpoint=False)
        pts.append(np.column_stack([ax + s * (bx - ax), ay + s * (by - ay)]))
    pts = np.vstack(pts)
    # Round the corners: average the dense polyline over +-corner_r of arc.
    k = int(corner_r / 0.01)
    pad = np.vstack([pts[-k:], pts, pts[:k]])
    kernel = np.ones(2 * k + 1) / (2 * k + 1)
    smooth = np.column_stack([np.convolve(pad[:, i], kernel, mode="valid") for i in range(2)])
    # Start where the smoothed path crosses x = 0 on the bottom leg, at the origin.
    seg = np.hypot(*np.diff(smooth, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    total = s[-1] * laps
    q = np.arange(0.0, total, step) % s[-1]
    xy = np.column_stack([np.interp(q, s, smooth[:, 0]), np.interp(q, s, smooth[:, 1])])
    xy -= xy[0]
    heading = np.unwrap(np.arctan2(*np.gradient(xy, axis=0)[:, ::-1].T))
    return np.column_stack([xy, wrap(heading - heading[0])])


@dataclass
class RoomRun:
    truth: np.ndarray  # (K, 3)
    odom: np.ndarray  # (K, 3)
    ranges: np.ndarray  # (K, B)
    laser: LaserGeometry


def room_run(
    step: float = 0.1,
    laps: float = 1.0,
    noise: float = 0.05,
    range_sigma: float = 0.01,
    seed: int = 0,
    truth: np.ndarray | None = None,
    segments: np.ndarray = SEGMENTS,
) -> RoomRun:
    rng = np.random.default_rng(seed)
    truth = loop_path(step, laps) if truth is None else truth
    odom = simulate_odometry(truth, OdometryNoise(noise, noise, noise, noise), rng)
    ranges = cast(truth, segments=segments)
    ranges = np.where(np.isfinite(ranges), ranges + range_sigma * rng.standard_normal(ranges.shape), ranges)
    return RoomRun(
        truth=truth,
        odom=odom,
        ranges=ranges.astype(np.float32),
        laser=LaserGeometry(ANGLES, range_min=0.0, range_max=RANGE_MAX),
    )


def corridor_run(length: float = 30.0, step: float = 0.1, seed: int = 0) -> RoomRun:
    """Straight down the corridor from the origin."""
    x = np.arange(0.0, length, step)
    return room_run(seed=seed, truth=np.column_stack([x, np.zeros_like(x), np.zeros_like(x)]), segments=CORRIDOR)


def room_dataset(robots: int = 1, step: float = 0.1, seed: int = 0) -> Dataset:
    out = {}
    for k in range(1, robots + 1):
        run = room_run(step=step, seed=seed + k)
        t = np.arange(len(run.truth)) * 0.1
        scans = Scans(
            t=t,
            ranges=np.where(np.isfinite(run.ranges), run.ranges, np.inf),
            angle_min=float(ANGLES[0]),
            angle_increment=float(ANGLES[1] - ANGLES[0]),
            range_min=0.0,
            range_max=RANGE_MAX,
        )
        out[f"robot{k}"] = RobotStreams(
            name=f"robot{k}",
            scans=scans,
            odom=Odometry(t=t, pose=run.odom, twist=np.full((len(t), 2), np.nan)),
            ground_truth=Poses(t=t, pose=run.truth),
        )
    return Dataset(name="room", robots=out)


def wall_cells(resolution: float, origin, shape) -> np.ndarray:
    """Boolean grid (rows along +y) of the cells the walls pass through."""
    grid = np.zeros(shape, bool)
    for x1, y1, x2, y2 in SEGMENTS:
        n = int(np.hypot(x2 - x1, y2 - y1) / (resolution / 4)) + 2
        xs, ys = np.linspace(x1, x2, n), np.linspace(y1, y2, n)
        col = np.floor((xs - origin[0]) / resolution).astype(int)
        row = np.floor((ys - origin[1]) / resolution).astype(int)
        ok = (row >= 0) & (row < shape[0]) & (col >= 0) & (col < shape[1])
        grid[row[ok], col[ok]] = True
    return grid


def precision_recall(
    occupied: np.ndarray, origin, resolution: float, seen_walls: np.ndarray, tolerance: int = 1
) -> tuple[float, float]:
    """Precision: share of occupied cells within `tolerance` cells of a wall.
    Recall: share of seen wall cells (`seen_walls`, same lattice) within
    `tolerance` cells of an occupied one."""
    walls = wall_cells(resolution, origin, occupied.shape)
    grow = lambda g: ndimage.binary_dilation(g, iterations=tolerance)  # noqa: E731
    precision = float((occupied & grow(walls)).sum() / max(occupied.sum(), 1))
    recall = float((seen_walls & grow(occupied)).sum() / max(seen_walls.sum(), 1))
    return precision, recall


def seen_wall_cells(run: RoomRun, resolution: float, origin, shape) -> np.ndarray:
    """Cells that hold an exact endpoint of some beam."""
    exact = cast(run.truth)
    a = run.truth[:, 2:3] + ANGLES
    ok = np.isfinite(exact)
    xs = (run.truth[:, 0:1] + exact * np.cos(a))[ok]
    ys = (run.truth[:, 1:2] + exact * np.sin(a))[ok]
    col = np.floor((xs - origin[0]) / resolution).astype(int)
    row = np.floor((ys - origin[1]) / resolution).astype(int)
    grid = np.zeros(shape, bool)
    inside = (row >= 0) & (row < shape[0]) & (col >= 0) & (col < shape[1])
    grid[row[inside], col[inside]] = True
    return grid


def aligned_ate(est: np.ndarray, ref: np.ndarray) -> float:
    """Translation RMSE after the best rigid 2-D alignment (Umeyama)."""
    a, b = est[:, :2], ref[:, :2]
    ma, mb = a.mean(0), b.mean(0)
    u, _, vt = np.linalg.svd((a - ma).T @ (b - mb))
    d = np.diag([1.0, np.sign(np.linalg.det(vt.T @ u.T))])
    rot = vt.T @ d @ u.T
    return float(np.sqrt(np.mean(np.sum(((a - ma) @ rot.T + mb - b) ** 2, axis=1))))
