"""A Gaussian through a nonlinear function, the way each filter does it:
the unscented filter by sigma points (`unscented.statistical_linearization`),
the EKF by the analytic Jacobian at the mean. Both return (mean of y, A, Q)
with Cov(y) = A Cov(a) A^T + Q and Cov(y, z) = A Cov(a, z); the EKF's Q is 0.
Used by the merge, whose functions are evaluated once per encounter."""

from __future__ import annotations

import numpy as np

from mrslam.algorithms.ukf.unscented import UTParams, statistical_linearization


def linearize(kind: str, f, jac, mean, cov, ut: UTParams, angles_out=()):
    mean = np.asarray(mean, dtype=float)
    if kind == "ukf":
        return statistical_linearization(f, mean, cov, ut, angles_out)
    y = np.asarray(f(mean[None, :]), dtype=float)[0]
    A = np.asarray(jac(mean), dtype=float)
    return y, A, np.zeros((len(y), len(y)))
