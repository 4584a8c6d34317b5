"""The unscented filter's three block steps (numba).

Each step draws sigma points over the states it touches plus the noise
that enters it (the paper's augmented state, eq. 1-3) and returns what the
joint-Gaussian algebra in `joint_gaussian` needs to apply it to the whole
state: a mean, the statistical linearisation A (see `unscented`) and a
covariance. Dimensions of the sigma-point sets:

- motion of one robot: pose (3) + motion noise (2)           -> 11 points
- new landmark:        pose (3) + measurement noise (2)      -> 11 points
- observation:         pose (3) + landmark (2) + noise (2)   -> 15 points

Returned flags are False when a covariance block is indefinite or a result
is not finite; the caller turns that into an error that says where.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from mrslam.algorithms.ukf.models import inverse_observe, motion, motion_noise, observe, wrap_angle
from mrslam.algorithms.ukf.unscented import lower_pinv, sd_cholesky, ut_weights


@nb.njit(cache=True)
def _finite(a):
    for v in a.flat:
        if not math.isfinite(v):
            return False
    return True


@nb.njit(cache=True)
def _sigma_points(mean, L, noise_sd, gamma, X):
    """Rows of X: the mean (with zero noise), then +- gamma along each
    column of L (the state block), then +- gamma along each noise axis."""
    k = mean.shape[0]
    m = noise_sd.shape[0]
    for i in range(X.shape[0]):
        for j in range(k):
            X[i, j] = mean[j]
        for j in range(m):
            X[i, k + j] = 0.0
    for c in range(k):
        for j in range(k):
            X[1 + 2 * c, j] += gamma * L[j, c]
            X[2 + 2 * c, j] -= gamma * L[j, c]
    for d in range(m):
        X[1 + 2 * (k + d), k + d] = gamma * noise_sd[d]
        X[2 + 2 * (k + d), k + d] = -gamma * noise_sd[d]


@nb.njit(cache=True)
def motion_step(pose, P, v, w, dt, q, ut, mean, A, cov):
    """One odometry interval of one robot: pose (3), P its 3x3 covariance."""
    var_s, var_phi = motion_noise(v, w, dt, q)
    gamma, _, wc0, wi = ut_weights(5, ut)
    L = np.empty((3, 3))
    if not sd_cholesky(P, L):
        return False
    X = np.empty((11, 5))
    _sigma_points(pose, L, np.array([math.sqrt(var_s), math.sqrt(var_phi)]), gamma, X)
    Y = np.empty((11, 3))
    for i in range(11):
        Y[i, 0], Y[i, 1], Y[i, 2] = motion(X[i, 0], X[i, 1], X[i, 2], v * dt + X[i, 3], w * dt + X[i, 4])
    _moments(Y, 2, wc0, wi, mean, cov)
    Linv = np.empty((3, 3))
    lower_pinv(L, Linv)
    _linearisation(Y, mean, 3, 2, gamma, Linv, A)
    return _finite(mean) and _finite(cov)


@nb.njit(cache=True)
def landmark_init(pose, P, r, b, var_r, var_b, ut, mean, A, cov):
    """A new landmark from its first observation (r, b) by a robot at pose."""
    gamma, _, wc0, wi = ut_weights(5, ut)
    L = np.empty((3, 3))
    if not sd_cholesky(P, L):
        return False
    X = np.empty((11, 5))
    _sigma_points(pose, L, np.array([math.sqrt(var_r), math.sqrt(var_b)]), gamma, X)
    Y = np.empty((11, 2))
    for i in range(11):
        Y[i, 0], Y[i, 1] = inverse_observe(X[i, 0], X[i, 1], X[i, 2], r + X[i, 3], b + X[i, 4])
    _moments(Y, -1, wc0, wi, mean, cov)
    Linv = np.empty((3, 3))
    lower_pinv(L, Linv)
    _linearisation(Y, mean, 3, -1, gamma, Linv, A)
    return _finite(mean) and _finite(cov)


@nb.njit(cache=True)
def observation(a, P, var_r, var_b, ut, zhat, H, S):
    """Predicted (range, bearing), its covariance S (noise included) and the
    statistical linearisation H (2x5) for a = (robot pose, landmark)."""
    gamma, _, wc0, wi = ut_weights(7, ut)
    L = np.empty((5, 5))
    if not sd_cholesky(P, L):
        return False
    X = np.empty((15, 7))
    _sigma_points(a, L, np.array([math.sqrt(var_r), math.sqrt(var_b)]), gamma, X)
    Y = np.empty((15, 2))
    for i in range(15):
        r, b = observe(X[i, 0], X[i, 1], X[i, 2], X[i, 3], X[i, 4])
        Y[i, 0] = r + X[i, 5]  # additive noise
        Y[i, 1] = b + X[i, 6]
    _moments(Y, 1, wc0, wi, zhat, S)
    Linv = np.empty((5, 5))
    lower_pinv(L, Linv)
    _linearisation(Y, zhat, 5, 1, gamma, Linv, H)
    return _finite(zhat) and _finite(S) and _finite(H)


@nb.njit(cache=True)
def _moments(Y, angle, wc0, wi, mean, cov):
    """Weighted mean and covariance of the rows of Y; column `angle` (or -1)
    is an angle, averaged as offsets from the central point. The central
    mean weight is implied: all weights sum to 1."""
    n, m = Y.shape
    for j in range(m):
        s = 0.0
        for i in range(1, n):
            d = Y[i, j] - Y[0, j]
            if j == angle:
                d = wrap_angle(d)
            s += wi * d
        mean[j] = Y[0, j] + s  # the weights sum to 1
    if angle >= 0:
        mean[angle] = wrap_angle(mean[angle])
    dev = np.empty(m)
    for a in range(m):
        for b in range(m):
            cov[a, b] = 0.0
    for i in range(n):
        w = wc0 if i == 0 else wi
        for j in range(m):
            d = Y[i, j] - mean[j]
            dev[j] = wrap_angle(d) if j == angle else d
        for a in range(m):
            for b in range(a, m):
                cov[a, b] += w * dev[a] * dev[b]
    for a in range(m):
        for b in range(a):
            cov[a, b] = cov[b, a]


@nb.njit(cache=True)
def _linearisation(Y, mean, k, angle, gamma, Linv, A):
    """A = (1 / 2 gamma) D L^+ over the first k sigma-point pairs, D the
    difference of each pair's deviations from the mean, taken exactly as the
    covariance takes them (angles wrapped before differencing): that keeps
    the residual covariance >= 0 even when a pair straddles +-pi."""
    m = Y.shape[1]
    for j in range(m):
        for c in range(k):
            s = 0.0
            for e in range(c, k):  # Linv is lower triangular
                dp = Y[1 + 2 * e, j] - mean[j]
                dm = Y[2 + 2 * e, j] - mean[j]
                if j == angle:
                    dp = wrap_angle(dp)
                    dm = wrap_angle(dm)
                s += (dp - dm) * Linv[e, c]
            A[j, c] = s / (2.0 * gamma)
