"""Weights from log-weights, the effective sample size, and low-variance
(systematic) resampling."""

from __future__ import annotations

import numpy as np


def normalized_weights(log_weights, gain: float = 1.0) -> np.ndarray:
    """exp(gain * log_weights), normalised to sum 1 (stable for any scale)."""
    lw = gain * np.asarray(log_weights, dtype=float)
    w = np.exp(lw - lw.max())
    return w / w.sum()


def neff(weights) -> float:
    """Effective sample size 1 / sum(w^2) of normalised weights."""
    w = np.asarray(weights, dtype=float)
    return float(1.0 / np.dot(w, w))


def low_variance_indices(weights, rng: np.random.Generator, n: int | None = None) -> np.ndarray:
    """Indices of the `n` (default len(weights)) drawn particles: one uniform
    offset, then equally spaced pointers into the cumulative weights (Thrun
    et al., Probabilistic Robotics, table 4.4). Particle i is drawn
    floor(n w_i) or ceil(n w_i) times, and the result is sorted."""
    w = np.asarray(weights, dtype=float)
    n = len(w) if n is None else int(n)
    cum = np.cumsum(w)
    cum /= cum[-1]
    pointers = (rng.random() + np.arange(n)) / n
    return np.minimum(np.searchsorted(cum, pointers, side="right"), len(w) - 1)
