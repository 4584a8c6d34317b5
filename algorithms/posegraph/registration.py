"""Closed-form rigid registration of planar point sets."""

from __future__ import annotations

import numpy as np


def fit_se2(src, dst, weights=None) -> np.ndarray:
    """The pose T = (x, y, theta) minimising sum w |T (+) src_n - dst_n|^2
    (Kabsch / Umeyama without scale) for (N, 2) point arrays, N >= 2."""
    src = np.asarray(src, dtype=float)[:, :2]
    dst = np.asarray(dst, dtype=float)[:, :2]
    w = np.ones(len(src)) if weights is None else np.asarray(weights, dtype=float)
    w = w / w.sum()
    ms, md = w @ src, w @ dst
    a, b = src - ms, dst - md
    # cross-covariance terms of the 2-D Procrustes problem
    sxx = np.sum(w * (a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1]))
    sxy = np.sum(w * (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]))
    th = np.arctan2(sxy, sxx)
    c, s = np.cos(th), np.sin(th)
    t = md - np.array([c * ms[0] - s * ms[1], s * ms[0] + c * ms[1]])
    return np.array([t[0], t[1], th])


def residuals(T, src, dst) -> np.ndarray:
    src = np.asarray(src, dtype=float)[:, :2]
    c, s = np.cos(T[2]), np.sin(T[2])
    moved = np.column_stack([T[0] + c * src[:, 0] - s * src[:, 1], T[1] + s * src[:, 0] + c * src[:, 1]])
    return np.hypot(*(moved - np.asarray(dst, dtype=float)[:, :2]).T)


def ate_rmse(estimate, reference) -> float:
    """RMS position error after the best rigid alignment of the estimate
    onto the reference (rows matched one to one)."""
    T = fit_se2(estimate, reference)
    return float(np.sqrt(np.mean(residuals(T, estimate, reference) ** 2)))
