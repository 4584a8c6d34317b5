"""Planar rigid-body helpers on (x, y, theta) arrays, vectorised over rows."""

from __future__ import annotations

import numpy as np


def wrap(a):
    """Angles to [-pi, pi); the second step catches the modulo rounding a
    tiny negative angle up to exactly pi."""
    w = np.mod(np.asarray(a, dtype=np.float64) + np.pi, 2.0 * np.pi) - np.pi
    return np.where(w >= np.pi, w - 2.0 * np.pi, w)


def compose(a, b):
    """a (+) b: pose b expressed in frame a, mapped to a's parent frame."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    return np.stack(
        [
            a[..., 0] + c * b[..., 0] - s * b[..., 1],
            a[..., 1] + s * b[..., 0] + c * b[..., 1],
            wrap(a[..., 2] + b[..., 2]),
        ],
        axis=-1,
    )


def inverse(a):
    a = np.asarray(a, dtype=float)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    return np.stack(
        [
            -c * a[..., 0] - s * a[..., 1],
            s * a[..., 0] - c * a[..., 1],
            wrap(-a[..., 2]),
        ],
        axis=-1,
    )


def between(a, b):
    """(-a) (+) b: pose b seen from pose a."""
    return compose(inverse(a), b)


def integrate(start, increments):
    """Chain relative increments (N, 3) from `start`; returns (N + 1, 3)."""
    out = np.empty((len(increments) + 1, 3))
    out[0] = start
    for k, inc in enumerate(increments):
        out[k + 1] = compose(out[k], inc)
    return out
