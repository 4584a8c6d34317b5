"""Batch update (Algorithm 2): pairing, joint weights, and the fused maps
(log-odds sum after alignment) written into the joint filter's tile pool."""

from __future__ import annotations

import numpy as np
import pytest

from mrslam.algorithms.hybrid import batch_update, joint_weights, pair, regenerate
from mrslam.algorithms.rbpf import DenseGrid, fuse_grids, normalized_weights, transform_grid
from mrslam.algorithms.rbpf.pool_add import add_grids
from mrslam.algorithms.rbpf.pool_transfer import transfer

from helpers.hybrid_room import MU, PARAMS, assert_pool_consistent, room_filter

SIGMA = np.diag([0.01, 0.01, 0.001])


def _same_lattice(a: DenseGrid, b: DenseGrid) -> tuple[np.ndarray, np.ndarray]:
    """Both grids' log-odds over the union of their extents."""
    za = DenseGrid(np.zeros_like(b.logodds), b.origin, b.resolution)
    zb = DenseGrid(np.zeros_like(a.logodds), a.origin, a.resolution)
    return fuse_grids(a, za).logodds, fuse_grids(b, zb).logodds


@pytest.fixture(scope="module")
def merged():
    fa, fb = room_filter(1), room_filter(2)
    a_maps = [fa.maps.dense(i) for i in range(fa.n)]
    b_maps = [fb.maps.dense(i) for i in range(fb.n)]
    lw_a = fa.log_weights.copy()
    rng = np.random.default_rng(0)
    regen = regenerate(fb.poses(0), fb.log_weights, fb.cumulative, fa.n, MU, SIGMA, rng, pool=fb.maps)
    out = batch_update(fa, regen, fb.robots[0].laser, "robot2", rng, last_odom_b=fb.robots[0].last_odom)
    return fa, fb, a_maps, b_maps, lw_a, regen, out


def test_weights_are_normalised_products(merged):
    fa, _, _, _, lw_a, regen, out = merged
    assert out.weights.sum() == pytest.approx(1.0) and np.all(out.weights >= 0)
    gain = 1.0 / (PARAMS.obs_gain * fa.n)
    expected = joint_weights(lw_a[out.pairs_a], regen.log_weights[out.pairs_b], gain)
    assert np.allclose(out.weights, expected)
    assert np.allclose(fa.weights(), expected)


def test_every_particle_holds_both_poses(merged):
    fa, fb, _, _, _, regen, out = merged
    assert len(fa.robots) == 2 and out.slot == 1
    assert np.array_equal(fa.poses(1), regen.poses[out.pairs_b])
    assert np.array_equal(fa.robots[1].last_odom, fb.robots[0].last_odom)
    assert sorted(out.pairs_a) == list(range(fa.n))  # each of a's particles once
    assert out.tiles_computed > 0  # b's maps were fused tile by tile


def test_fused_map_is_the_aligned_log_odds_sum(merged):
    fa, _, a_maps, b_maps, _, regen, out = merged
    for i in range(fa.n):
        parent = regen.parents[out.pairs_b[i]]
        expected = fuse_grids(a_maps[out.pairs_a[i]], transform_grid(b_maps[parent], MU), PARAMS.l_min, PARAMS.l_max)
        got, want = _same_lattice(fa.maps.dense(i), expected)
        assert np.allclose(got, want, atol=1e-5)


def test_resampling_carries_the_merge_bookkeeping(merged):
    fa, *_ = merged
    parents = fa.carried["robot2.parent"].copy()
    idx = np.array([3, 3, 0, 1, 5, 5])
    fa.select(idx)
    assert np.array_equal(fa.carried["robot2.parent"], parents[idx])
    assert fa.carried["robot2.delta"].shape == (fa.n, 3)


def test_dense_path_equals_tile_transfer():
    """add_grids with maps moved beforehand, and transfer reading
    the source pool directly, write the same grids."""
    fa1, fa2, fb = room_filter(3, 25), room_filter(3, 25), room_filter(4, 25)
    src = np.array([5, 4, 3, 2, 1, 0])
    moved = [transform_grid(fb.maps.dense(int(j)), MU) for j in src]
    add_grids(fa1.maps, moved, np.arange(6), PARAMS.l_min, PARAMS.l_max)
    transfer(fa2.maps, fb.maps, np.arange(6), src, MU, PARAMS.l_min, PARAMS.l_max)
    for i in range(6):
        a, b = _same_lattice(fa1.maps.dense(i), fa2.maps.dense(i))
        assert np.allclose(a, b, atol=1e-5)


def test_maps_of_untouched_particles_stay_as_they_were():
    f = room_filter(5, 25)
    before = [f.maps.dense(i) for i in range(f.n)]
    g = DenseGrid(np.full((10, 10), 0.5, np.float32), (1.0, 1.0), PARAMS.resolution)
    add_grids(f.maps, [g], np.array([0, -1, -1, 0, -1, -1]), PARAMS.l_min, PARAMS.l_max)
    for i in (1, 2, 4, 5):
        a, b = _same_lattice(f.maps.dense(i), before[i])
        assert np.array_equal(a, b)
    a, b = _same_lattice(f.maps.dense(0), fuse_grids(before[0], g))
    assert np.allclose(a, b, atol=1e-5)


def test_pairing_options():
    rng = np.random.default_rng(0)
    w = normalized_weights(rng.normal(size=8))
    ia, ib = pair(w, 10, 8, rng)
    assert sorted(ia) == list(range(8)) and len(set(ib)) == 8 and ib.max() < 10
    ia, ib = pair(w[:5], 10, 8, rng)  # populate: 5 particles to 8
    assert len(ia) == 8 and set(range(5)) <= set(ia)
    ia, ib = pair(w, 3, 8, rng, "independent")
    assert len(ia) == len(ib) == 8 and ib.max() < 3
    with pytest.raises(ValueError, match="pairing"):
        pair(w, 3, 8, rng, "greedy")


def test_transfer_shares_equal_fused_tiles_and_keeps_copy_on_write():
    """Particles reading the same source tiles get one shared fused tile
    (fewer tiles computed than particles x tiles), the pool's reference
    counts stay exact, and a later write into one particle's map leaves its
    siblings' maps as they were."""
    fa, fb = room_filter(6, 25), room_filter(7, 25)
    src = np.array([0, 0, 1, 1, 2, 2])  # pairs read identical maps
    moved = [transform_grid(fb.maps.dense(int(j)), MU) for j in src]
    expected = [fuse_grids(fa.maps.dense(i), moved[i], PARAMS.l_min, PARAMS.l_max) for i in range(6)]
    held_b = int(np.count_nonzero(fb.maps.tables[src] >= 0))
    computed = transfer(fa.maps, fb.maps, np.arange(6), src, MU, PARAMS.l_min, PARAMS.l_max)
    assert 0 < computed < held_b
    assert_pool_consistent(fa.maps)
    for i in range(6):
        got, want = _same_lattice(fa.maps.dense(i), expected[i])
        assert np.allclose(got, want, atol=1e-5)
    before = [fa.maps.dense(i) for i in range(6)]
    g = DenseGrid(np.full((40, 40), 0.7, np.float32), (-1.0, -1.0), PARAMS.resolution)
    add_grids(fa.maps, [g], np.array([0, -1, -1, -1, -1, -1]), PARAMS.l_min, PARAMS.l_max)
    assert_pool_consistent(fa.maps)
    for i in range(1, 6):
        a, b = _same_lattice(fa.maps.dense(i), before[i])
        assert np.array_equal(a, b)
