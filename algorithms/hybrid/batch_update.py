"""Batch update (the seed's Algorithm 2): the joint posterior of robots a
and b at the moment their relative pose is found, from a's particles and
b's regenerated ones.

    S^a <- populate(S^a, n)
    for i = 1..n: a random particle of S^a and a random one of S^b;
        map   m^ab = fuse(m^a, m^b)   (log-odds sum, b's map already in a's frame)
        weight w^ab = w^a w^b
    normalise

Pairing (named option `pairing`, the seed's "rand"):
- "permutation" (default): S^a populated to n (its n particles in a
  random order; if it had fewer, the rest drawn by weight) and n distinct
  particles of S^b drawn at random, paired in order. Every particle of a
  survives once, which keeps a's diversity.
- "independent": both drawn with replacement, uniformly.

Weights are kept as log-weights on the engine's scale: the product w^a w^b
is the sum of log-weights, and the engine normalises (with its tempering)
whenever it needs weights.

The joint filter is robot a's filter itself: the pairing is a `select` of
its particles, b becomes a new robot slot with the paired poses, and b's
maps are added particle by particle into a's tile pool (the engine's
`pool_transfer.transfer` straight from b's pool, or `pool_add.add_grids`
for maps already moved).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mrslam.algorithms.rbpf import LaserGeometry, low_variance_indices, normalized_weights
from mrslam.algorithms.rbpf.pool_add import add_grids
from mrslam.algorithms.rbpf.pool_transfer import transfer

from .regeneration import RegeneratedParticles
from .tracked import TrackedFilter

PAIRING_OPTIONS = ("permutation", "independent")
FUSION_OPTIONS = ("lazy", "eager")


@dataclass
class BatchResult:
    pairs_a: np.ndarray  # (n,) particle of S^a in joint particle i
    pairs_b: np.ndarray  # (n,) sample of S^b in joint particle i
    weights: np.ndarray  # (n,) normalised joint weights
    slot: int  # b's robot slot in the joint filter
    tiles_computed: int  # distinct fused tiles (lup "mean"; deferred: to be computed on first read), else 0


def populate(weights: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """Indices of n particles of a set with normalised `weights`: all of
    them (in random order) if there are at least n (the first n of a random
    order), plus low-variance draws for the missing ones."""
    m = len(weights)
    order = rng.permutation(m)
    if m >= n:
        return order[:n]
    extra = low_variance_indices(weights, rng, n - m)
    return rng.permutation(np.concatenate([order, extra]))


def pair(
    weights_a: np.ndarray, m_b: int, n: int, rng: np.random.Generator, pairing: str = "permutation"
) -> tuple[np.ndarray, np.ndarray]:
    """(indices into S^a, indices into S^b) of the n joint particles."""
    if pairing == "permutation":
        ia = populate(weights_a, n, rng)
        ib = rng.choice(m_b, size=n, replace=m_b < n)
    elif pairing == "independent":
        ia = rng.integers(0, len(weights_a), n)
        ib = rng.integers(0, m_b, n)
    else:
        raise ValueError(f"pairing must be one of {PAIRING_OPTIONS}, got {pairing!r}")
    return ia.astype(np.intp), ib.astype(np.intp)


def joint_weights(log_weights_a: np.ndarray, log_weights_b: np.ndarray, gain: float = 1.0) -> np.ndarray:
    """Normalised w^a w^b from log-weights (the engine's tempering `gain`
    applies to the sum, i.e. to each factor)."""
    return normalized_weights(np.asarray(log_weights_a) + np.asarray(log_weights_b), gain)


def batch_update(
    joint: TrackedFilter,
    regen: RegeneratedParticles,
    laser_b: LaserGeometry,
    name_b: str,
    rng: np.random.Generator,
    pairing: str = "permutation",
    last_odom_b: np.ndarray | None = None,
    defer: bool = False,
) -> BatchResult:
    """Algorithm 2 in place on `joint` (a's filter, or the joint filter a
    third robot joins). Afterwards every particle holds b's pose, the fused
    map and the product weight; `joint.carried` records, per particle, b's
    parent particle and the transform it was carried by."""
    n = joint.n
    ia, ib = pair(joint.weights(), len(regen), n, rng, pairing)
    joint.select(ia)
    slot = joint.add_robot(laser_b, regen.poses[ib])
    # b continues from its last odometry reading, not from a fresh start.
    joint.robots[slot].last_odom = None if last_odom_b is None else np.asarray(last_odom_b, float).copy()
    joint.log_weights = joint.log_weights + regen.log_weights[ib]
    joint.cumulative = joint.cumulative + regen.cumulative[ib]
    p = joint.params
    computed = 0
    if regen.pool is not None:
        computed = transfer(
            joint.maps, regen.pool, np.arange(n), regen.parents[ib], regen.pool_transform, p.l_min, p.l_max, defer=defer
        )
    elif regen.maps:
        add_grids(joint.maps, regen.maps, regen.map_index[ib], p.l_min, p.l_max)
    joint.carried[f"{name_b}.parent"] = regen.parents[ib].copy()
    joint.carried[f"{name_b}.delta"] = regen.deltas[ib].copy()
    return BatchResult(pairs_a=ia, pairs_b=ib, weights=joint.weights(), slot=slot, tiles_computed=computed)
