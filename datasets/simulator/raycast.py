"""Exact ray and line-of-sight tests against segments and circles (numba).

Brute force over all primitives: the worlds here have tens to a few
hundred segments, for which a spatial index costs more than it saves.
Scans are cast in parallel over scans; each output cell is written by one
thread only, so results do not depend on the thread count.

A ray that starts inside a circle ignores that circle: this is how a laser
mounted inside its own robot's body, or a line of sight ending on a pole
landmark, is kept from hitting itself.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

_EPS = 1e-12


@nb.njit(cache=True, inline="always")
def _ray_segments(ox, oy, dx, dy, best, segs):
    for k in range(segs.shape[0]):
        x1 = segs[k, 0]
        y1 = segs[k, 1]
        ex = segs[k, 2] - x1
        ey = segs[k, 3] - y1
        denom = dx * ey - dy * ex
        if abs(denom) < _EPS:
            continue
        wx = x1 - ox
        wy = y1 - oy
        t = (wx * ey - wy * ex) / denom
        if t <= 0.0 or t >= best:
            continue
        u = (wx * dy - wy * dx) / denom
        if 0.0 <= u <= 1.0:
            best = t
    return best


@nb.njit(cache=True, inline="always")
def _ray_circles(ox, oy, dx, dy, best, circles):
    for k in range(circles.shape[0]):
        fx = ox - circles[k, 0]
        fy = oy - circles[k, 1]
        r = circles[k, 2]
        c = fx * fx + fy * fy - r * r
        if c <= 0.0:
            continue
        b = fx * dx + fy * dy
        if b >= 0.0:
            continue
        disc = b * b - c
        if disc < 0.0:
            continue
        t = -b - math.sqrt(disc)
        if 0.0 < t < best:
            best = t
    return best


@nb.njit(cache=True)
def cast_ray(ox, oy, angle, max_range, segs, circles):
    """Distance to the first hit along one ray, or +inf beyond `max_range`."""
    dx = math.cos(angle)
    dy = math.sin(angle)
    best = _ray_segments(ox, oy, dx, dy, max_range, segs)
    best = _ray_circles(ox, oy, dx, dy, best, circles)
    return best if best < max_range else math.inf


@nb.njit(cache=True, parallel=True)
def cast_scans(poses, angles, max_range, segs, circles, moving):
    """True ranges (K, B) for scans from `poses` (K, 3) at beam `angles`
    (B,) relative to the heading. `moving` (K, R, 3) holds circles that
    exist only for one scan (the other robots' bodies at that instant)."""
    n_scans = poses.shape[0]
    n_beams = angles.shape[0]
    out = np.empty((n_scans, n_beams), dtype=np.float64)
    for i in nb.prange(n_scans):
        ox = poses[i, 0]
        oy = poses[i, 1]
        for j in range(n_beams):
            a = poses[i, 2] + angles[j]
            dx = math.cos(a)
            dy = math.sin(a)
            best = _ray_segments(ox, oy, dx, dy, max_range, segs)
            best = _ray_circles(ox, oy, dx, dy, best, circles)
            best = _ray_circles(ox, oy, dx, dy, best, moving[i])
            out[i, j] = best if best < max_range else math.inf
    return out


@nb.njit(cache=True, parallel=True)
def lines_clear(a, b, segs, circles):
    """For each pair of points a[i] -> b[i] (N, 2): True when no segment
    and no circle lies between them. A circle containing either end does
    not count (the target pole itself, or the observer's own body)."""
    n = a.shape[0]
    out = np.empty(n, dtype=np.bool_)
    for i in nb.prange(n):
        ox = a[i, 0]
        oy = a[i, 1]
        vx = b[i, 0] - ox
        vy = b[i, 1] - oy
        dist = math.sqrt(vx * vx + vy * vy)
        if dist < _EPS:
            out[i] = True
            continue
        dx = vx / dist
        dy = vy / dist
        hit = _ray_segments(ox, oy, dx, dy, dist, segs) < dist
        if not hit:
            for k in range(circles.shape[0]):
                cx = circles[k, 0]
                cy = circles[k, 1]
                r2 = circles[k, 2] * circles[k, 2]
                if (b[i, 0] - cx) ** 2 + (b[i, 1] - cy) ** 2 <= r2:
                    continue
                if _ray_circles(ox, oy, dx, dy, dist, circles[k : k + 1]) < dist:
                    hit = True
                    break
        out[i] = not hit
    return out


def warm_up() -> None:
    """Compile (or load from cache) every kernel once."""
    segs = np.array([[1.0, -1.0, 1.0, 1.0]])
    circ = np.array([[3.0, 0.0, 0.1]])
    cast_ray(0.0, 0.0, 0.0, 5.0, segs, circ)
    cast_scans(np.zeros((1, 3)), np.zeros(1), 5.0, segs, circ, np.zeros((1, 0, 3)))
    lines_clear(np.zeros((1, 2)), np.ones((1, 2)), segs, circ)
