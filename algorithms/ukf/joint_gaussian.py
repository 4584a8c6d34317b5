"""The joint Gaussian over every robot pose and landmark of one filter, and
the three ways a step changes it. A step touches a few states a (a robot
pose, or a pose and a landmark) and arrives linearised, y = A a + noise,
whether from sigma points (UKF) or Jacobians (EKF):

- replace: a robot's pose moves (prediction); its rows become A P[a, :],
  the other states are not touched (the motion is linear in them: identity);
- append: a new landmark computed from a pose joins the state;
- update: a measurement with cross-covariance P[:, a] H^T and innovation
  covariance S, applied as P - P_xz S^-1 P_xz^T, computed symmetric.

All three cost O(n) or O(n^2) in the state size n, against O(n^3) for
sigma points over the whole state, and give the same result (see
`unscented`). Storage grows by doubling, so appending a landmark does not
copy the matrix each time.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from mrslam.algorithms.ukf.models import wrap_angle
from mrslam.algorithms.ukf.unscented import CovarianceError, sd_cholesky

# Repair threshold of `check_psd`: eigenvalues below -REPAIR_TOL * (largest
# variance) are an error, those between that and 0 round-off, clipped.
REPAIR_TOL = 1e-6


class JointState:
    def __init__(self, capacity: int = 32):
        self.x = np.zeros(capacity)
        self.P = np.zeros((capacity, capacity))
        self.n = 0
        self.heading_index = np.zeros(0, dtype=np.int64)  # robot headings, wrapped after updates

    def reserve(self, extra: int) -> None:
        need = self.n + extra
        cap = len(self.x)
        if need <= cap:
            return
        while cap < need:
            cap *= 2
        x = np.zeros(cap)
        P = np.zeros((cap, cap))
        x[: self.n] = self.x[: self.n]
        P[: self.n, : self.n] = self.P[: self.n, : self.n]
        self.x, self.P = x, P

    def add_block(self, mean: np.ndarray, cov: np.ndarray, heading: int | None = None) -> int:
        """A block independent of the rest; returns its start index."""
        d = len(mean)
        self.reserve(d)
        i = self.n
        self.x[i : i + d] = mean
        self.P[i : i + d, :] = 0.0
        self.P[:, i : i + d] = 0.0
        self.P[i : i + d, i : i + d] = cov
        self.n += d
        if heading is not None:
            self.heading_index = np.append(self.heading_index, i + heading)
        return i

    def set(self, x: np.ndarray, P: np.ndarray, headings) -> None:
        """Replace the whole state (the merge builds a new one)."""
        n = len(x)
        self.n = 0
        self.reserve(n)
        self.x[:n] = x
        self.P[:n, :n] = P
        self.n = n
        self.heading_index = np.asarray(headings, dtype=np.int64)

    def mean(self) -> np.ndarray:
        return self.x[: self.n]

    def cov(self) -> np.ndarray:
        return self.P[: self.n, : self.n]

    def check_psd(self) -> int:
        """Symmetrise; clip round-off negative eigenvalues (returns 1 when it
        did, 0 otherwise); raise CovarianceError when the matrix is clearly
        indefinite or not finite."""
        n = self.n
        if n == 0:
            return 0
        P = self.P[:n, :n]
        if not np.all(np.isfinite(P)):
            raise CovarianceError("joint covariance has non-finite entries")
        P[:] = 0.5 * (P + P.T)
        # a semi-definite Cholesky decides in O(n^3 / 3) without LAPACK,
        # whose threads crawl on a loaded machine; eigh only to repair
        if sd_cholesky(P, np.empty_like(P)):
            return 0
        w, V = np.linalg.eigh(P)
        scale = max(float(np.max(np.diag(P))), 1e-300)
        if w[0] >= 0.0:
            return 0
        if w[0] < -REPAIR_TOL * scale:
            raise CovarianceError(
                f"joint covariance is indefinite: eigenvalue {w[0]:.3g} against largest variance {scale:.3g}"
            )
        P[:] = (V * np.maximum(w, 0.0)) @ V.T
        P[:] = 0.5 * (P + P.T)
        return 1


@nb.njit(cache=True)
def replace_block(x, P, n, i0, mean, A, cov):
    """Block [i0, i0 + d) := A block + noise, with mean and covariance given."""
    d = mean.shape[0]
    tmp = np.empty(d)
    for j in range(n):
        if i0 <= j < i0 + d:
            continue
        for a in range(d):
            s = 0.0
            for b in range(d):
                s += A[a, b] * P[i0 + b, j]
            tmp[a] = s
        for a in range(d):
            P[i0 + a, j] = tmp[a]
            P[j, i0 + a] = tmp[a]
    for a in range(d):
        x[i0 + a] = mean[a]
        for b in range(d):
            P[i0 + a, i0 + b] = 0.5 * (cov[a, b] + cov[b, a])


@nb.njit(cache=True)
def append_block(x, P, n, i0, mean, A, cov):
    """New block at n := A (block [i0, i0 + k)) + noise; returns the new n."""
    d = mean.shape[0]
    k = A.shape[1]
    for j in range(n):
        for a in range(d):
            s = 0.0
            for b in range(k):
                s += A[a, b] * P[i0 + b, j]
            P[n + a, j] = s
            P[j, n + a] = s
    for a in range(d):
        x[n + a] = mean[a]
        for b in range(d):
            P[n + a, n + b] = 0.5 * (cov[a, b] + cov[b, a])
    return n + d


@nb.njit(cache=True)
def kalman_update(x, P, n, idx, H, S, nu, headings):
    """Measurement update: P_xz = P[:, idx] H^T, K = P_xz S^-1. Returns
    False (state untouched) when S is not positive definite."""
    m = H.shape[0]
    k = idx.shape[0]
    det = S[0, 0] * S[1, 1] - S[0, 1] * S[1, 0]
    if m != 2 or not det > 0.0 or not S[0, 0] > 0.0:
        return False
    Si = np.empty((2, 2))
    Si[0, 0] = S[1, 1] / det
    Si[1, 1] = S[0, 0] / det
    Si[0, 1] = -0.5 * (S[0, 1] + S[1, 0]) / det
    Si[1, 0] = Si[0, 1]
    Pxz = np.zeros((n, 2))
    for i in range(n):
        for u in range(2):
            s = 0.0
            for c in range(k):
                s += P[i, idx[c]] * H[u, c]
            Pxz[i, u] = s
    K = np.empty((n, 2))
    for i in range(n):
        K[i, 0] = Pxz[i, 0] * Si[0, 0] + Pxz[i, 1] * Si[1, 0]
        K[i, 1] = Pxz[i, 0] * Si[0, 1] + Pxz[i, 1] * Si[1, 1]
    for i in range(n):
        x[i] += K[i, 0] * nu[0] + K[i, 1] * nu[1]
    for i in range(n):
        for j in range(i, n):
            d = K[i, 0] * Pxz[j, 0] + K[i, 1] * Pxz[j, 1]
            v = P[i, j] - d
            P[i, j] = v
            P[j, i] = v
    for h in headings:
        x[h] = wrap_angle(x[h])
    return True
