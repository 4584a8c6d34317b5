"""The filters' steps: UKF and EKF against each other where the problem is
linear-Gaussian, the shared models' Jacobians, and the covariance staying
positive definite (or failing loudly) over a long noisy run."""

from __future__ import annotations

import numpy as np
import pytest

from mrslam.algorithms.interface import without_ground_truth
from mrslam.algorithms.params import load
from mrslam.algorithms.ukf import ekf_slam, ukf_slam
from mrslam.algorithms.ukf.models import (
    inverse_observe,
    inverse_observe_jacobians,
    motion,
    motion_jacobians,
    observe,
    observe_jacobian,
)
from mrslam.algorithms.ukf.multi_robot import run_slam
from mrslam.algorithms.ukf.params import SlamParams
from mrslam.algorithms.ukf.slam_filter import FilterError, RobotTrack, SlamFilter
from mrslam.algorithms.ukf.unscented import UTParams

UT = UTParams().as_array()


def _numeric(f, x, h=1e-6):
    cols = []
    for e in np.eye(len(x)):
        cols.append((np.array(f(*(x + h * e))) - np.array(f(*(x - h * e)))) / (2 * h))
    return np.column_stack(cols)


def test_model_jacobians_match_finite_differences():
    pose, s, phi = np.array([0.3, -1.2, 2.9]), 0.4, 0.7
    F, G = np.empty((3, 3)), np.empty((3, 2))
    motion_jacobians(pose[2], s, phi, F, G)
    assert np.allclose(F, _numeric(lambda x, y, t: motion(x, y, t, s, phi), pose), atol=1e-7)
    assert np.allclose(G, _numeric(lambda a, b: motion(*pose, a, b), np.array([s, phi])), atol=1e-7)
    a = np.array([0.3, -1.2, 2.9, 2.0, 1.5])
    H = np.empty((2, 5))
    observe_jacobian(*a, H)
    assert np.allclose(H, _numeric(observe, a), atol=1e-7)
    Gx, Gz = np.empty((2, 3)), np.empty((2, 2))
    inverse_observe_jacobians(pose[2], 2.0, 0.4, Gx, Gz)
    assert np.allclose(Gx, _numeric(lambda x, y, t: inverse_observe(x, y, t, 2.0, 0.4), pose), atol=1e-7)
    assert np.allclose(Gz, _numeric(lambda r, b: inverse_observe(*pose, r, b), np.array([2.0, 0.4])), atol=1e-7)


def test_ukf_and_ekf_agree_on_a_linear_gaussian_step():
    # straight driving with the heading known exactly and no turn noise:
    # the motion is linear in (x, y, travelled distance), so the unscented
    # transform is exact and both filters must give the same Gaussian
    pose = np.array([1.0, 2.0, 0.3])
    P = np.diag([0.04, 0.09, 0.0])
    P[0, 1] = P[1, 0] = 0.01
    q = np.array([0.0, 0.01, 0.0, 0.0, 0.0])  # only distance noise
    out = {}
    for name, step in (("ukf", ukf_slam.motion_step), ("ekf", ekf_slam.motion_step)):
        mean, A, cov = np.empty(3), np.empty((3, 3)), np.empty((3, 3))
        assert step(pose, P, 0.5, 0.0, 0.1, q, UT, mean, A, cov)
        out[name] = (mean, A, cov)
    (mu, Au, cu), (me, Ae, ce) = out["ukf"], out["ekf"]
    assert np.allclose(mu, me, atol=1e-12) and np.allclose(cu, ce, atol=1e-12)
    # the linearisations agree where P has variance (the heading has none:
    # sigma points say nothing about it, and nothing is correlated with it)
    assert np.allclose(Au @ P, Ae @ P, atol=1e-12)


def _toy_run(kind, sd):
    """One robot on a circle seeing three landmarks, exact data, filter
    noise of size `sd`."""
    p = SlamParams(
        range_sd=sd,
        bearing_sd=sd,
        trans_var_rate=sd**2,
        trans_var_dist=sd**2,
        rot_var_rate=sd**2,
        rot_var_dist=sd**2,
        rot_var_turn=sd**2,
    )
    f = SlamFilter(kind, p)
    t = np.arange(0.0, 20.0, 0.05)
    twist = np.tile([0.5, 0.2], (len(t), 1))
    f.add_robot(RobotTrack("robot1", t, twist, stride=4), np.zeros(3), np.zeros((3, 3)))
    from mrslam.datasets.mrclam import integrate_odometry

    truth = integrate_odometry(t, twist)
    for k in range(0, len(t), 4):
        f.predict_all(t[k])
        for key, m in ((6, (2.0, 1.0)), (7, (-1.0, 3.0)), (8, (1.0, 4.0))):
            f.observe("robot1", key, *observe(*truth[k], *m), t[k])
    f.finish()
    return f


def test_ukf_and_ekf_agree_when_the_noise_makes_the_problem_locally_linear():
    # with small covariances every model is linear over the spread of the
    # sigma points: the filters differ by O(sd^2) only
    u, e = _toy_run("ukf", 1e-4), _toy_run("ekf", 1e-4)
    assert np.allclose(u.state.mean(), e.state.mean(), atol=1e-6)
    assert np.allclose(u.state.cov(), e.state.cov(), rtol=1e-3, atol=1e-12)


@pytest.mark.parametrize("kind", ["ukf", "ekf"])
def test_covariance_stays_positive_definite_over_a_long_noisy_run(kind):
    from helpers.landmark_world import two_robots

    ds = two_robots(duration=600.0, noise=(0.05, 0.02, 0.02), seed=3)
    p = load(
        SlamParams,
        {
            "init": "encounter",
            "range_sd": 0.05,
            "bearing_sd": 0.02,
            "trans_var_rate": 1e-3,
            "rot_var_rate": 1e-3,
            "psd_check_every": 1,
        },
    )
    run = run_slam(without_ground_truth(ds), p, kind)
    # checked after every update: never indefinite, never repaired, and the
    # recorded pose covariances are positive definite after the start
    assert run.counts["psd_repairs"] == 0 and run.counts["updates"] > 10_000
    for tr in run.trajectories.values():
        later = tr.t > tr.t[0] + 1.0
        assert np.all(np.linalg.eigvalsh(tr.cov[later]) > 0)


def test_an_indefinite_covariance_is_a_clear_error_not_nan():
    f = SlamFilter("ukf", SlamParams())
    t = np.arange(0.0, 1.0, 0.1)
    f.add_robot(
        RobotTrack("robot1", t, np.tile([0.5, 0.1], (len(t), 1)), stride=1), np.zeros(3), np.diag([0.01, 0.01, 0.01])
    )
    f.state.P[0, 0] = -1.0
    with pytest.raises(FilterError, match="prediction of robot1 at t=0.000 s"):
        f.predict_to("robot1", 0.5)


def _full_ut(f, mean, cov, alpha, beta, angles):
    """The textbook scaled unscented transform over every dimension (no
    reduction), with the Cholesky factor of `cov` as it is ordered."""
    n = len(mean)
    lam = alpha**2 * n - n
    L = np.linalg.cholesky(cov)
    g = np.sqrt(n + lam)
    pts = np.vstack([mean, mean + g * L.T, mean - g * L.T])
    wm = np.full(2 * n + 1, 0.5 / (n + lam))
    wc = wm.copy()
    wm[0] = lam / (n + lam)
    wc[0] = wm[0] + 1 - alpha**2 + beta
    Y = np.array([f(p) for p in pts])
    dev0 = Y - Y[0]
    dev0[:, angles] = (dev0[:, angles] + np.pi) % (2 * np.pi) - np.pi
    y = Y[0] + wm @ dev0
    dev = Y - y
    dev[:, angles] = (dev[:, angles] + np.pi) % (2 * np.pi) - np.pi
    return y, pts - mean, dev, wc


def test_reduced_steps_equal_the_full_augmented_ukf():
    # the claim of the package docstring, checked: one prediction and one
    # update on a 9-state map equal the unscented filter over the whole
    # augmented state (pose, landmarks, noise), with the touched block first
    # in the Cholesky factor and the scaling that keeps the spread
    from mrslam.algorithms.ukf.models import motion_noise

    f = _toy_run("ukf", 0.05)
    s = f.state
    n = s.n
    x0, P0 = s.mean().copy(), s.cov().copy()
    tr = f.robots["robot1"]
    # (1) prediction over a fresh odometry interval
    tr.t = np.append(tr.t, tr.t[-1] + 0.1)
    tr.twist = np.vstack([tr.twist[:-1], [0.4, 0.3], [0.0, 0.0]])
    var_s, var_p = motion_noise(0.4, 0.3, 0.1, f.motion_q)
    order = np.r_[0:3, n : n + 2, 3:n]  # pose, motion noise, landmarks
    aug = np.zeros((n + 2, n + 2))
    aug[:n, :n] = P0
    aug[n, n], aug[n + 1, n + 1] = var_s, var_p
    mean = np.concatenate([x0, [0.0, 0.0]])[order]
    cov = aug[np.ix_(order, order)]

    def step(a):
        out = np.concatenate([np.array(motion(a[0], a[1], a[2], 0.04 + a[3], 0.03 + a[4])), a[5:]])
        return out

    na = 5
    alpha_f = np.sqrt(na / (n + 2))
    y, da, dy, wc = _full_ut(step, mean, cov, alpha_f, 2.0 - 1.0 + alpha_f**2, [2])
    P_full = (wc[:, None] * dy).T @ dy
    f.predict_to("robot1", float(tr.t[-1]))
    assert np.allclose(s.mean(), y, atol=1e-12)
    assert np.allclose(s.cov(), P_full, atol=1e-12)

    # (2) an update of landmark 7 (state 5:7)
    x1, P1 = s.mean().copy(), s.cov().copy()
    im = f.landmarks[7]
    r, b = np.array(observe(*x1[0:3], *x1[im : im + 2])) + [0.03, -0.02]
    var_r, var_b = f.params.range_var(r), f.bearing_var
    rest = [i for i in range(n) if i not in (0, 1, 2, im, im + 1)]
    order = np.r_[0:3, im : im + 2, n : n + 2, rest]
    aug = np.zeros((n + 2, n + 2))
    aug[:n, :n] = P1
    aug[n, n], aug[n + 1, n + 1] = var_r, var_b
    mean = np.concatenate([x1, [0.0, 0.0]])[order]
    cov = aug[np.ix_(order, order)]

    def meas(a):
        return np.array(observe(a[0], a[1], a[2], a[3], a[4])) + a[5:7]

    alpha_f = np.sqrt(7 / (n + 2))
    zhat, da, dz, wc = _full_ut(meas, mean, cov, alpha_f, 2.0 - 1.0 + alpha_f**2, [1])
    S = (wc[:, None] * dz).T @ dz
    back = np.argsort(order)
    Pxz = ((wc[:, None] * da).T @ dz)[back][:n]
    K = Pxz @ np.linalg.inv(S)
    nu = np.array([r - zhat[0], (b - zhat[1] + np.pi) % (2 * np.pi) - np.pi])
    x_full = x1 + K @ nu
    P_full = P1 - K @ S @ K.T
    assert f.observe("robot1", 7, r, b, float(tr.t[-1])) == "updated"
    assert np.allclose(s.mean(), x_full, atol=1e-12)
    assert np.allclose(s.cov(), P_full, atol=1e-12)
