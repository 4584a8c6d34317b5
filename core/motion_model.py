"""The odometry motion model (Thrun, Burgard, Fox, Probabilistic Robotics,
sec. 5.4) as used to corrupt reference motion with realistic noise.

Each step between two poses is decomposed into rot1 (turn towards the
goal), trans (drive) and rot2 (final turn); each part is corrupted with
zero-mean Gaussian noise of standard deviation

    sd_rot1  = a1 |rot1| + a2 trans
    sd_trans = a3 trans  + a4 (|rot1| + |rot2|)
    sd_rot2  = a1 |rot2| + a2 trans

These are standard deviations, not variances, matching the protocol the
GMapping comparison used. Two details keep the noise physical:
- rot1 is 0 when trans < `min_trans` (a robot turning in place has no
  heading towards a goal, and atan2 of a tiny vector is pure noise);
- rotation magnitudes that size the noise are folded to min(|r|, pi - |r|),
  so that a small step backwards (rot1 ~ pi) is not treated as a half turn.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .se2 import between, integrate, wrap


@dataclass(frozen=True)
class OdometryNoise:
    a1: float = 0.05
    a2: float = 0.05
    a3: float = 0.05
    a4: float = 0.05
    min_trans: float = 0.01


def decompose(p0, p1, min_trans: float = 0.01) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(rot1, trans, rot2) of each step p0[k] -> p1[k] (arrays (N, 3))."""
    p0 = np.asarray(p0, dtype=float)
    p1 = np.asarray(p1, dtype=float)
    d = p1[:, :2] - p0[:, :2]
    trans = np.hypot(d[:, 0], d[:, 1])
    heading = np.arctan2(d[:, 1], d[:, 0])
    rot1 = np.where(trans < min_trans, 0.0, wrap(heading - p0[:, 2]))
    rot2 = wrap(p1[:, 2] - p0[:, 2] - rot1)
    return rot1, trans, rot2


def recompose(rot1, trans, rot2):
    """Relative increments (N, 3), in the frame of the starting pose."""
    return np.column_stack([trans * np.cos(rot1), trans * np.sin(rot1), wrap(rot1 + rot2)])


def _fold(r):
    r = np.abs(r)
    return np.minimum(r, np.pi - r)


def step_sigmas(rot1, trans, rot2, noise: OdometryNoise):
    """Standard deviations of (rot1, trans, rot2) for the given true steps."""
    r1, r2 = _fold(rot1), _fold(rot2)
    sd_r1 = noise.a1 * r1 + noise.a2 * trans
    sd_t = noise.a3 * trans + noise.a4 * (r1 + r2)
    sd_r2 = noise.a1 * r2 + noise.a2 * trans
    return sd_r1, sd_t, sd_r2


def corrupt_steps(rot1, trans, rot2, noise: OdometryNoise, rng: np.random.Generator):
    """Noisy (rot1, trans, rot2); draws 3 normals per step in a fixed order
    so a given seed yields the same noise whatever the caller does later."""
    sd_r1, sd_t, sd_r2 = step_sigmas(rot1, trans, rot2, noise)
    z = rng.standard_normal((len(trans), 3))
    return rot1 + sd_r1 * z[:, 0], trans + sd_t * z[:, 1], rot2 + sd_r2 * z[:, 2]


def simulate_odometry(reference, noise: OdometryNoise, rng: np.random.Generator):
    """Noisy odometry poses (N, 3) for a reference trajectory (N, 3), starting
    at (0, 0, 0) in the robot's own odom frame."""
    reference = np.asarray(reference, dtype=float)
    if len(reference) == 0:
        return np.zeros((0, 3))
    rot1, trans, rot2 = decompose(reference[:-1], reference[1:], noise.min_trans)
    noisy = recompose(*corrupt_steps(rot1, trans, rot2, noise, rng))
    return integrate(np.zeros(3), noisy)


def reference_increments(reference):
    """Exact relative increments between consecutive reference poses."""
    reference = np.asarray(reference, dtype=float)
    return between(reference[:-1], reference[1:])
