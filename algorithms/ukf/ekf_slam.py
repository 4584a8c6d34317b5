"""The EKF twin's three block steps (numba): the same models and the same
block structure as `ukf_slam`, linearised with the analytic Jacobians of
`models` at the mean instead of sigma points. Same signatures, so the
filter swaps one for the other and nothing else changes."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from mrslam.algorithms.ukf.models import (
    inverse_observe,
    inverse_observe_jacobians,
    motion,
    motion_jacobians,
    motion_noise,
    observe,
    observe_jacobian,
)


@nb.njit(cache=True)
def _finite(a):
    for v in a.flat:
        if not math.isfinite(v):
            return False
    return True


@nb.njit(cache=True)
def motion_step(pose, P, v, w, dt, q, ut, mean, A, cov):  # ut unused: the same signature as the UKF
    var_s, var_phi = motion_noise(v, w, dt, q)
    mean[0], mean[1], mean[2] = motion(pose[0], pose[1], pose[2], v * dt, w * dt)
    G = np.empty((3, 2))
    motion_jacobians(pose[2], v * dt, w * dt, A, G)
    for a in range(3):
        for b in range(3):
            s = var_s * G[a, 0] * G[b, 0] + var_phi * G[a, 1] * G[b, 1]
            for i in range(3):
                for j in range(3):
                    s += A[a, i] * P[i, j] * A[b, j]
            cov[a, b] = s
    return _finite(mean) and _finite(cov)


@nb.njit(cache=True)
def landmark_init(pose, P, r, b, var_r, var_b, ut, mean, A, cov):
    mean[0], mean[1] = inverse_observe(pose[0], pose[1], pose[2], r, b)
    Gz = np.empty((2, 2))
    inverse_observe_jacobians(pose[2], r, b, A, Gz)
    for a in range(2):
        for c in range(2):
            s = var_r * Gz[a, 0] * Gz[c, 0] + var_b * Gz[a, 1] * Gz[c, 1]
            for i in range(3):
                for j in range(3):
                    s += A[a, i] * P[i, j] * A[c, j]
            cov[a, c] = s
    return _finite(mean) and _finite(cov)


@nb.njit(cache=True)
def observation(a, P, var_r, var_b, ut, zhat, H, S):
    zhat[0], zhat[1] = observe(a[0], a[1], a[2], a[3], a[4])
    observe_jacobian(a[0], a[1], a[2], a[3], a[4], H)
    for u in range(2):
        for v in range(2):
            s = 0.0
            for i in range(5):
                for j in range(5):
                    s += H[u, i] * P[i, j] * H[v, j]
            S[u, v] = s
    S[0, 0] += var_r
    S[1, 1] += var_b
    return _finite(zhat) and _finite(S) and _finite(H)
