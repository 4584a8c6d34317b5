"""Particle regeneration (the seed's Algorithm 1): robot b's particles,
carried into robot a's frame through the uncertain transform
delta^{ab} = N(mu, Sigma).

For each particle i of b, with pose x_i in b's frame:
    mean       f(mu, x_i) = mu (+) x_i
    covariance F_i Sigma F_i',  F_i = d f / d mu at (mu, x_i)
and ceil(n / n_b) poses are drawn from that Gaussian; each keeps the
particle's weight and map. So n_b * ceil(n / n_b) particles come out (n
when n_b divides n); the batch update draws n of them.

How the map follows (`lup(m, mu, Sigma)`: the seed leaves it open) is a
named option:
- "mean": the map is moved by mu; Sigma only spreads the poses. One map
  per particle of b, shared by its samples. (Default.) Given b's tile pool,
  the move is left to the fusion, which reads b's tiles straight into a's
  (`tiles.transfer`: the same grid as the engine's `transform_grid(m, mu)`,
  never built as a dense grid).
- "blur": moved by mu, then the log-odds are smoothed by a Gaussian whose
  sd is the displacement Sigma causes, averaged over the map (translation
  sd plus rotation sd times the RMS distance of the map's cells from b's
  origin): the expected map under the uncertain transform, evidence
  spread where it is uncertain.
- "sample": each sample's map is moved by the transform that sample
  implies, delta_j = x_j (+) x_i^-1, so that pose and map agree exactly; one
  map per sample, i.e. n warps instead of n_b.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from mrslam.algorithms.rbpf import DenseGrid, TiledMaps
from mrslam.core.se2 import compose, inverse, wrap

from .grids import blur_grid, warp_grid

LUP_OPTIONS = ("mean", "blur", "sample")


@dataclass
class RegeneratedParticles:
    """S^b after regeneration, in a's frame. Sample k descends from particle
    parents[k] of b; its map is maps[map_index[k]]; deltas[k] is the
    transform its pose and map were carried by (mu unless lup="sample")."""

    poses: np.ndarray  # (m, 3)
    parents: np.ndarray  # (m,)
    deltas: np.ndarray  # (m, 3)
    log_weights: np.ndarray  # (m,)
    cumulative: np.ndarray  # (m,)
    maps: list[DenseGrid]
    map_index: np.ndarray  # (m,)
    # lup "mean" with b's tile pool: parent k's map is pool's particle
    # parents[k], to be moved by `pool_transform` when fused.
    pool: TiledMaps | None = None
    pool_transform: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.poses)


def transform_jacobian(mu, poses: np.ndarray) -> np.ndarray:
    """F_i = d(mu (+) x_i) / d mu, (N, 3, 3)."""
    c, s = np.cos(mu[2]), np.sin(mu[2])
    x, y = poses[:, 0], poses[:, 1]
    f = np.zeros((len(poses), 3, 3))
    f[:, 0, 0] = f[:, 1, 1] = f[:, 2, 2] = 1.0
    f[:, 0, 2] = -s * x - c * y
    f[:, 1, 2] = c * x - s * y
    return f


def _sqrt_psd(sigma: np.ndarray) -> np.ndarray:
    """L with L L' = sigma for a symmetric PSD sigma (possibly singular)."""
    vals, vecs = np.linalg.eigh(0.5 * (sigma + sigma.T))
    return vecs * np.sqrt(np.clip(vals, 0.0, None))


def sample_poses(poses: np.ndarray, mu, sigma, per_particle: int, rng: np.random.Generator):
    """Lines 7-9 and 11-12 of Algorithm 1: for every pose, `per_particle`
    draws from N(mu (+) x, F Sigma F'). Returns (samples (N * k, 3),
    parent index per sample). F L is a square root of F Sigma F', so each
    draw is mu (+) x + F L z."""
    mu = np.asarray(mu, dtype=float)
    mean = compose(mu, poses)
    root = transform_jacobian(mu, poses) @ _sqrt_psd(np.asarray(sigma, dtype=float))  # (N, 3, 3)
    parents = np.repeat(np.arange(len(poses)), per_particle)
    z = rng.standard_normal((len(parents), 3))
    out = mean[parents] + np.einsum("kij,kj->ki", root[parents], z)
    out[:, 2] = wrap(out[:, 2])
    return out, parents


def displacement_sd(sigma: np.ndarray, grid: DenseGrid) -> float:
    """Isotropic sd [m] of where the map's known cells land under Sigma:
    per axis, half the translation variance plus the rotation variance
    times the mean squared distance of the cells from b's origin."""
    known = grid.logodds != 0
    if not known.any():
        return 0.0
    xs, ys = grid.cell_centres()
    rows, cols = np.nonzero(known)
    r2 = float(np.mean(xs[cols] ** 2 + ys[rows] ** 2))
    return float(np.sqrt(max(0.5 * (sigma[0, 0] + sigma[1, 1]) + sigma[2, 2] * r2, 0.0)))


def regenerate(
    poses: np.ndarray,
    log_weights: np.ndarray,
    cumulative: np.ndarray,
    n: int,
    mu,
    sigma,
    rng: np.random.Generator,
    map_of: Callable[[int], DenseGrid] | None = None,
    map_groups: np.ndarray | None = None,
    lup: str = "mean",
    pool: TiledMaps | None = None,
) -> RegeneratedParticles:
    """Algorithm 1 on b's particles (poses in b's frame, their log-weights
    and lineage log-likelihoods) for a target of n particles. Maps: from
    `pool` (b's tile pool, particle i's map is its particle i) with lup
    "mean"; else `map_of(i)` gives particle i's map in b's frame, and
    particles with the same `map_groups` label share a map, moved once."""
    if lup not in LUP_OPTIONS:
        raise ValueError(f"lup must be one of {LUP_OPTIONS}, got {lup!r}")
    poses = np.asarray(poses, dtype=float)
    nb_ = len(poses)
    mu = np.asarray(mu, dtype=float)
    sigma = np.asarray(sigma, dtype=float)
    per = -(-int(n) // nb_)
    samples, parents = sample_poses(poses, mu, sigma, per, rng)
    if lup == "sample":
        deltas = compose(samples, inverse(poses[parents]))
    else:
        deltas = np.broadcast_to(mu, samples.shape).copy()
    out = RegeneratedParticles(
        poses=samples,
        parents=parents,
        deltas=deltas,
        log_weights=np.asarray(log_weights, float)[parents],
        cumulative=np.asarray(cumulative, float)[parents],
        maps=[],
        map_index=np.zeros(len(samples), np.int64),
    )
    if lup == "mean" and pool is not None:
        out.pool, out.pool_transform = pool, mu.copy()
        return out
    if map_of is None and pool is not None:
        map_of = pool.dense
    if map_of is None:
        return out
    groups = np.arange(nb_) if map_groups is None else np.asarray(map_groups)
    if lup == "sample":
        source: dict = {}
        for k, i in enumerate(parents):
            if groups[i] not in source:
                source[groups[i]] = map_of(int(i))
            out.maps.append(warp_grid(source[groups[i]], deltas[k]))
        out.map_index = np.arange(len(samples))
        return out
    slot = {}
    for i in range(nb_):
        if groups[i] in slot:
            continue
        src = map_of(int(i))
        moved = warp_grid(src, mu)
        if lup == "blur":
            moved = blur_grid(moved, displacement_sd(sigma, src))
        slot[groups[i]] = len(out.maps)
        out.maps.append(moved)
    out.map_index = np.array([slot[groups[i]] for i in parents], dtype=np.int64)
    return out
