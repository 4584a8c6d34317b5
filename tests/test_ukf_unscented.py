"""The unscented transform: against Monte Carlo on the merge's relative
pose (eq. 4-6), exactness on linear functions, and the factorisation of
singular covariances."""

from __future__ import annotations

import numpy as np
import pytest

from mrslam.algorithms.ukf.linearize import linearize
from mrslam.algorithms.ukf.relative_pose import relative_pose, start_frame, start_frame_jacobian
from mrslam.algorithms.ukf.unscented import (
    UTParams,
    check_ut_params,
    lower_pinv,
    sd_cholesky,
    statistical_linearization,
)

# an encounter like landmark_field's: robots 2.5 m apart, newcomer ~11 m
# from its start, heading sd ~3-6 deg on both sides, bearing sd 2 deg
POSE_I, P_I = np.array([9.6, 9.1, 0.1]), np.diag([0.03, 0.02, 0.05]) ** 2
POSE_J, P_J = np.array([10.5, -3.0, -0.2]), np.diag([0.05, 0.08, 0.1]) ** 2
Z = np.array([2.5, 0.05, -0.1])  # rho, bearing i->j, bearing j->i
R = np.diag([0.05 / np.sqrt(2), np.radians(2.0), np.radians(2.0)]) ** 2


def monte_carlo(n=400_000, seed=1):
    rng = np.random.default_rng(seed)
    mean = np.concatenate([POSE_I, POSE_J, Z])
    cov = np.zeros((9, 9))
    cov[0:3, 0:3], cov[3:6, 3:6], cov[6:9, 6:9] = P_I, P_J, R
    a = rng.multivariate_normal(mean, cov, size=n)
    T = start_frame(a)
    T[:, 2] = np.unwrap(T[:, 2])
    return T.mean(axis=0), np.cov(T.T)


def test_relative_pose_matches_monte_carlo():
    rel = relative_pose("ukf", POSE_I, P_I, POSE_J, P_J, Z, R, UTParams())
    mc_mean, mc_cov = monte_carlo()
    sd = np.sqrt(np.diag(mc_cov))
    # mean within 2 % of the spread (Monte Carlo standard error: 0.16 %)
    assert np.all(np.abs(rel.T - mc_mean) < 0.02 * sd)
    # covariance within 3 % (Frobenius, relative); the UT is exact to second order
    assert np.linalg.norm(rel.cov - mc_cov) / np.linalg.norm(mc_cov) < 0.03
    # what the UKF buys: the linearised (EKF) mean misses the curvature of
    # the rotation by a third of a standard deviation (measured 0.31 sd in x)
    lin = relative_pose("ekf", POSE_I, P_I, POSE_J, P_J, Z, R, UTParams())
    assert abs(lin.T[0] - mc_mean[0]) > 0.2 * sd[0]
    assert np.linalg.norm(lin.cov - mc_cov) > np.linalg.norm(rel.cov - mc_cov)


def test_start_frame_jacobian_matches_finite_differences():
    a = np.concatenate([POSE_I, POSE_J, Z])
    J = start_frame_jacobian(a)
    h = 1e-6
    num = np.column_stack(
        [(start_frame((a + h * e)[None])[0] - start_frame((a - h * e)[None])[0]) / (2 * h) for e in np.eye(9)]
    )
    assert np.allclose(J, num, atol=1e-7)


def test_unscented_and_first_order_agree_exactly_on_a_linear_map():
    rng = np.random.default_rng(0)
    A = rng.normal(size=(2, 4))
    b = rng.normal(size=2)
    M = rng.normal(size=(4, 4))
    cov = M @ M.T
    mean = rng.normal(size=4)
    f = lambda a: a @ A.T + b  # noqa: E731
    y_u, A_u, Q_u = linearize("ukf", f, lambda a: A, mean, cov, UTParams())
    y_e, A_e, Q_e = linearize("ekf", f, lambda a: A, mean, cov, UTParams())
    assert np.allclose(y_u, y_e) and np.allclose(A_u, A) and np.allclose(A_e, A)
    assert np.allclose(Q_u, 0.0, atol=1e-12) and np.all(Q_e == 0.0)


def test_a_singular_covariance_gives_a_linearisation_on_its_range():
    # the first coordinate is known exactly (a start pose): no NaN, and
    # the regression still reproduces the cross-covariance with the rest
    cov = np.diag([0.0, 0.04, 0.01])
    cov[1, 2] = cov[2, 1] = 0.015
    f = lambda a: np.column_stack([np.sin(a[:, 1]) + a[:, 0], a[:, 2] ** 2])  # noqa: E731
    y, A, Q = statistical_linearization(f, np.array([1.0, 0.3, 0.5]), cov, UTParams())
    assert np.all(np.isfinite(A)) and np.all(np.linalg.eigvalsh(Q) > -1e-12)
    L = np.zeros((3, 3))
    assert sd_cholesky(cov, L) and L[0, 0] == 0.0 and np.allclose(L @ L.T, cov)
    Li = np.zeros((3, 3))
    lower_pinv(L, Li)
    assert np.allclose(L @ Li @ L, L)


def test_an_indefinite_matrix_is_not_factored():
    L = np.zeros((2, 2))
    assert not sd_cholesky(np.array([[1.0, 2.0], [2.0, 1.0]]), L)


def test_scalings_that_could_break_positive_definiteness_are_refused():
    with pytest.raises(ValueError, match="central covariance weight"):
        check_ut_params(UTParams(alpha=1e-3, beta=0.0, kappa=0.0))
    check_ut_params(UTParams(alpha=1.0, beta=2.0, kappa=0.0))
