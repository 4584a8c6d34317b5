"""Sigma points and the unscented transform (scaled form, Julier 2002).

For an n-dimensional Gaussian (mean, P = L L^T) the 2n + 1 sigma points are
mean and mean +- gamma L[:, c], gamma = alpha sqrt(n + kappa), with weights

    Wm0 = lambda / (n + lambda),  Wc0 = Wm0 + 1 - alpha^2 + beta,
    Wi  = 1 / (2 (n + lambda)),   lambda = alpha^2 (n + kappa) - n.

Besides the mean and covariance of y = f(a) we return the statistical
linearisation of f: A = P_ya P_aa^+ and the residual Q = P_yy - A P_aa A^T.
The cross-covariance of y with any variable z correlated with a (and
independent of whatever else went into the sigma points) is then A P_az,
which is exactly what an unscented transform over the joint [a, z] gives
when L is the leading block of the joint Cholesky factor: along the columns
of L only the a-part moves, along the others f does not change. This is what
lets the SLAM filter draw sigma points over the few states a step touches
and still carry every cross-covariance of the full augmented state.

With the +-gamma L[:, c] pairs, P_ya = (1 / 2 gamma) D L^T where D[:, c] is
f(a + gamma L_c) - f(a - gamma L_c); so A = (1 / 2 gamma) D L^+. When all
covariance weights are >= 0 the residual Q is positive semi-definite
(each pair contributes at least its symmetric part), so a step never makes
the joint covariance indefinite; `ut_weights` refuses weights that could.
For angles D must be the difference of the two wrapped deviations from the
mean, exactly those the covariance sums, not the wrapped difference: the
two differ by 2 pi when a pair straddles +-pi, and then Q would not be.

Covariances may be singular (a start pose known exactly): `sd_cholesky`
factors positive semi-definite matrices, giving a zero column for every
direction without variance, and `lower_pinv` inverts the factor on its range.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from mrslam.core.se2 import wrap

# A pivot below this share of its diagonal entry is a direction without
# variance; one below minus this share is an indefinite matrix.
ZERO_PIVOT = 1e-11
NEGATIVE_PIVOT = 1e-7


class CovarianceError(ArithmeticError):
    """A covariance that should be positive semi-definite is not."""


@dataclass(frozen=True)
class UTParams:
    alpha: float = 1.0
    beta: float = 2.0
    kappa: float = 0.0

    def as_array(self) -> np.ndarray:
        return np.array([self.alpha, self.beta, self.kappa])


@nb.njit(cache=True)
def ut_weights(n, ut):
    """(gamma, Wm0, Wc0, Wi) for dimension n; ut = (alpha, beta, kappa)."""
    alpha, beta, kappa = ut[0], ut[1], ut[2]
    c = alpha * alpha * (n + kappa)
    lam = c - n
    return math.sqrt(c), lam / c, lam / c + 1.0 - alpha * alpha + beta, 0.5 / c


def check_ut_params(ut: UTParams, dims=(3, 5, 7, 9, 10)) -> None:
    """Reject scalings whose weights could make a covariance indefinite."""
    arr = ut.as_array()
    for n in dims:
        if not n + ut.kappa > 0 or not ut.alpha > 0:
            raise ValueError(f"unscented transform: need alpha > 0 and n + kappa > 0 (n={n}, {ut})")
        _, _, wc0, _ = ut_weights(n, arr)
        if wc0 < 0:
            raise ValueError(
                f"unscented transform: central covariance weight {wc0:.3g} < 0 for n={n} "
                f"({ut}); it can make the covariance indefinite; raise beta or kappa"
            )


@nb.njit(cache=True)
def sd_cholesky(A, L):
    """Lower factor L of a positive semi-definite A (L L^T = A), in place;
    returns False when A is indefinite beyond round-off."""
    n = A.shape[0]
    for j in range(n):
        for i in range(n):
            L[i, j] = 0.0
    for j in range(n):
        d = A[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        scale = abs(A[j, j])
        if d <= ZERO_PIVOT * scale or d <= 0.0:
            if d < -NEGATIVE_PIVOT * scale - 1e-300 or A[j, j] < 0.0:
                return False
            continue
        ljj = math.sqrt(d)
        L[j, j] = ljj
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / ljj
    return True


@nb.njit(cache=True)
def lower_pinv(L, out):
    """Inverse of lower-triangular L on its range: zero pivots give zero rows."""
    n = L.shape[0]
    for c in range(n):
        for i in range(n):
            if L[i, i] == 0.0:
                out[i, c] = 0.0
                continue
            s = 1.0 if i == c else 0.0
            for k in range(i):
                s -= L[i, k] * out[k, c]
            out[i, c] = s / L[i, i]


# ---------------------------------------------------------------------------
# numpy form, for the rare steps (the merge): any f, vectorised over rows


def sigma_points(mean: np.ndarray, cov: np.ndarray, ut: UTParams):
    """Points (2n + 1, n), the factor L and the weights."""
    n = len(mean)
    L = np.zeros((n, n))
    if not sd_cholesky(np.ascontiguousarray(cov, dtype=float), L):
        raise CovarianceError(
            f"sigma points: covariance is not positive semi-definite "
            f"(min eigenvalue {np.linalg.eigvalsh(cov).min():.3g})"
        )
    gamma, wm0, wc0, wi = ut_weights(n, ut.as_array())
    pts = np.empty((2 * n + 1, n))
    pts[0] = mean
    pts[1::2] = mean + gamma * L.T
    pts[2::2] = mean - gamma * L.T
    wm = np.full(2 * n + 1, wi)
    wc = wm.copy()
    wm[0], wc[0] = wm0, wc0
    return pts, L, gamma, wm, wc


def statistical_linearization(f, mean, cov, ut: UTParams, angles_out=()):
    """Mean of y = f(a), its statistical linearisation A and residual Q
    (so Cov(y) = A cov A^T + Q), for a ~ N(mean, cov). `f` maps rows (N, n)
    to rows (N, m); `angles_out` lists output columns that are angles."""
    pts, L, gamma, wm, wc = sigma_points(np.asarray(mean, float), np.asarray(cov, float), ut)
    Y = np.asarray(f(pts), dtype=float)
    ang = list(angles_out)
    dev0 = Y - Y[0]
    dev0[:, ang] = wrap(dev0[:, ang])
    y = Y[0] + wm @ dev0
    if ang:
        y[ang] = wrap(y[ang])
    dev = Y - y
    dev[:, ang] = wrap(dev[:, ang])
    Pyy = (wc[:, None] * dev).T @ dev
    D = dev[1::2] - dev[2::2]  # angles wrapped before differencing, as in Pyy
    Linv = np.zeros_like(L)
    lower_pinv(L, Linv)
    A = (D.T @ Linv) / (2.0 * gamma)
    Q = Pyy - A @ cov @ A.T
    Q = 0.5 * (Q + Q.T)
    return y, A, Q
