"""Particle regeneration (Algorithm 1): count, the distribution of the
regenerated poses, and how the maps follow."""

from __future__ import annotations

import numpy as np
import pytest

from mrslam.algorithms.hybrid import regenerate, sample_poses, transform_jacobian, warp_grid
from mrslam.algorithms.hybrid.regeneration import displacement_sd
from mrslam.algorithms.rbpf import DenseGrid, transform_grid
from mrslam.core.se2 import compose, wrap

MU = np.array([2.0, -1.0, 0.7])
SIGMA = np.array([[0.04, 0.01, 0.002], [0.01, 0.09, -0.003], [0.002, -0.003, 0.0025]])


def _poses(n, rng):
    return np.column_stack([rng.uniform(-4, 4, n), rng.uniform(-3, 3, n), rng.uniform(-np.pi, np.pi, n)])


@pytest.mark.parametrize("n_b, n, expected", [(30, 30, 30), (10, 30, 30), (7, 30, 35), (30, 20, 30)])
def test_regeneration_yields_ceil_n_over_nb_samples_per_particle(n_b, n, expected):
    rng = np.random.default_rng(0)
    out = regenerate(_poses(n_b, rng), rng.normal(size=n_b), rng.normal(size=n_b), n, MU, SIGMA, rng)
    assert len(out) == expected
    counts = np.bincount(out.parents, minlength=n_b)
    assert np.all(counts == -(-n // n_b))


def test_weights_and_lineage_scores_follow_the_parent():
    rng = np.random.default_rng(1)
    lw, cum = rng.normal(size=6), rng.normal(size=6)
    out = regenerate(_poses(6, rng), lw, cum, 12, MU, SIGMA, rng)
    assert np.array_equal(out.log_weights, lw[out.parents])
    assert np.array_equal(out.cumulative, cum[out.parents])


def test_jacobian_matches_finite_differences():
    x = np.array([[3.0, -2.0, 0.4]])
    f = transform_jacobian(MU, x)[0]
    eps = 1e-6
    num = np.zeros((3, 3))
    for k in range(3):
        d = np.zeros(3)
        d[k] = eps
        diff = compose(MU + d, x)[0] - compose(MU - d, x)[0]
        diff[2] = wrap(diff[2])
        num[:, k] = diff / (2 * eps)
    assert np.allclose(f, num, atol=1e-6)


def test_sample_mean_and_covariance_match_f_sigma_f_transposed():
    """One particle far from b's origin, so that the rotation part of Sigma
    matters: the samples' mean is mu (+) x and their covariance F Sigma F'."""
    x = np.array([[4.0, 3.0, -2.5]])
    rng = np.random.default_rng(2)
    k = 40000
    samples, parents = sample_poses(x, MU, SIGMA, k, rng)
    assert len(samples) == k and np.all(parents == 0)
    mean = compose(MU, x)[0]
    d = samples - mean
    d[:, 2] = wrap(d[:, 2])
    f = transform_jacobian(MU, x)[0]
    expected = f @ SIGMA @ f.T
    cov = d.T @ d / k
    # Sampling error of a covariance estimate: entry (i, j) has sd
    # sqrt((S_ii S_jj + S_ij^2) / k); allow 4 of them.
    sd = np.sqrt((np.outer(np.diag(expected), np.diag(expected)) + expected**2) / k)
    assert np.all(np.abs(cov - expected) < 4 * sd), (cov, expected)
    assert np.all(np.abs(d.mean(axis=0)) < 4 * np.sqrt(np.diag(expected) / k))


def test_a_degenerate_covariance_gives_exact_transformed_poses():
    rng = np.random.default_rng(3)
    x = _poses(5, rng)
    samples, parents = sample_poses(x, MU, np.zeros((3, 3)), 2, rng)
    assert np.allclose(samples, compose(MU, x[parents]))


def _grid(rng):
    lo = np.where(rng.random((40, 60)) < 0.1, 0.9, -0.4).astype(np.float32)
    lo[:5] = 0.0
    return DenseGrid(lo, (-1.0, 0.5), 0.05, hits=(lo > 0).astype(np.int32), mean=np.full((40, 60, 2), 0.5, np.float32))


def test_mean_lup_moves_each_map_by_mu_and_shares_it_between_samples():
    rng = np.random.default_rng(4)
    grids = [_grid(rng) for _ in range(3)]
    out = regenerate(_poses(3, rng), np.zeros(3), np.zeros(3), 6, MU, SIGMA, rng, map_of=lambda i: grids[i])
    assert len(out.maps) == 3
    for k in range(len(out)):
        moved = out.maps[out.map_index[k]]
        assert np.array_equal(moved.logodds, warp_grid(grids[out.parents[k]], MU).logodds)
    assert np.allclose(out.deltas, MU)


def test_warp_grid_agrees_with_the_engines_transform_grid():
    rng = np.random.default_rng(5)
    g = _grid(rng)
    mine, engine = warp_grid(g, MU), transform_grid(g, MU)
    assert mine.origin == pytest.approx(engine.origin) and mine.shape == engine.shape
    # Both take the cell under the mapped centre; they may part only on exact ties.
    assert np.mean(mine.logodds != engine.logodds) < 1e-3


def test_sample_lup_moves_each_map_by_its_own_transform():
    rng = np.random.default_rng(6)
    grids = [_grid(rng) for _ in range(2)]
    x = _poses(2, rng)
    out = regenerate(x, np.zeros(2), np.zeros(2), 4, MU, SIGMA, rng, map_of=lambda i: grids[i], lup="sample")
    assert len(out.maps) == 4
    assert np.allclose(compose(out.deltas, x[out.parents]), out.poses)
    for k in range(4):
        assert np.array_equal(out.maps[k].logodds, warp_grid(grids[out.parents[k]], out.deltas[k]).logodds)


def test_blur_lup_spreads_evidence_by_the_uncertainty_without_creating_any():
    rng = np.random.default_rng(7)
    grid = _grid(rng)
    sharp = regenerate(_poses(1, rng), [0.0], [0.0], 1, MU, SIGMA, rng, map_of=lambda i: grid)
    blurred = regenerate(_poses(1, rng), [0.0], [0.0], 1, MU, SIGMA, rng, map_of=lambda i: grid, lup="blur")
    a, b = sharp.maps[0].logodds, blurred.maps[0].logodds
    assert displacement_sd(SIGMA, grid) > 0.2
    assert abs(a.sum() - b.sum()) < 0.02 * np.abs(a).sum()
    assert b.max() < a.max()


def test_unknown_lup_is_rejected():
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="lup"):
        regenerate(_poses(2, rng), np.zeros(2), np.zeros(2), 2, MU, SIGMA, rng, lup="nearest")
