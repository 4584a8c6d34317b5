"""The hooks the multi-robot methods use: dense maps, moving a map into
another frame, and fusing maps."""

from __future__ import annotations

import numpy as np
import pytest

from mrslam.algorithms.rbpf import DenseGrid, ParticleFilter, RBPFParams, fuse_grids, transform_grid
from mrslam.core.se2 import inverse

from helpers.rbpf_world import room_run

RES = 0.05

FULL = "full"  # the dense-grid hooks (add_map) work on full particle maps


def grid_with(cells: dict[tuple[int, int], float], origin=(0.0, 0.0), shape=(10, 10)) -> DenseGrid:
    lo = np.zeros(shape, np.float32)
    for (ix, iy), v in cells.items():
        lo[iy, ix] = v
    return DenseGrid(lo, origin, RES)


def value_at(grid: DenseGrid, x: float, y: float) -> float:
    col = int(np.floor((x - grid.origin[0]) / grid.resolution))
    row = int(np.floor((y - grid.origin[1]) / grid.resolution))
    return float(grid.logodds[row, col])


def test_transform_moves_a_cell_where_the_transform_says():
    g = grid_with({(3, 1): 2.0})  # centre (0.175, 0.075)
    t = (1.0, 2.0, np.pi / 2)  # rotate +90 deg, then shift
    moved = transform_grid(g, t)
    # (0.175, 0.075) -> (1 - 0.075, 2 + 0.175)
    assert value_at(moved, 0.925, 2.175) == pytest.approx(2.0)
    assert np.count_nonzero(moved.logodds) == 1
    assert moved.cell_offset(RES) is not None  # lies on the lattice of the new frame


def test_transform_and_back_is_the_identity_for_quarter_turns():
    rng = np.random.default_rng(0)
    g = DenseGrid(rng.normal(size=(7, 9)).astype(np.float32), (0.1, -0.2), RES)
    t = np.array([0.35, -1.2, np.pi / 2])
    back = transform_grid(transform_grid(g, t), inverse(t))
    fused = fuse_grids(back, DenseGrid(-g.logodds, g.origin, RES))
    assert np.allclose(fused.logodds, 0.0, atol=1e-6)


def test_fusion_adds_log_odds_over_the_union_of_the_extents():
    a = grid_with({(1, 1): 0.9, (2, 2): -0.4}, origin=(0.0, 0.0), shape=(4, 4))
    b = grid_with({(0, 0): 0.9, (3, 3): 1.0}, origin=(0.05, 0.05), shape=(4, 4))  # b's (0,0) = a's (1,1)
    f = fuse_grids(a, b)
    assert f.shape == (5, 5) and f.origin == pytest.approx((0.0, 0.0))
    assert f.logodds[1, 1] == pytest.approx(1.8)
    assert f.logodds[2, 2] == pytest.approx(-0.4)
    assert f.logodds[4, 4] == pytest.approx(1.0)


def test_fusion_rejects_grids_off_the_lattice():
    a = grid_with({(1, 1): 1.0})
    with pytest.raises(ValueError, match="lattice"):
        fuse_grids(a, DenseGrid(a.logodds, (0.01, 0.0), RES))


def test_a_particle_map_round_trips_through_a_dense_grid():
    run = room_run()
    pf = ParticleFilter(RBPFParams(particles=2, particle_maps=FULL), run.laser)
    pf.step(run.odom[0], run.ranges[0])
    g = pf.maps.dense(0)
    other = ParticleFilter(RBPFParams(particles=3, particle_maps=FULL), run.laser)
    other.add_map(g)
    for i in range(3):
        h = other.maps.dense(i)
        assert h.origin == g.origin and np.array_equal(h.logodds, g.logodds)
        assert np.array_equal(h.hits, g.hits)
        assert np.allclose(h.mean[g.hits > 0], g.mean[g.hits > 0])


def test_adding_a_map_keeps_shared_tiles_shared():
    run = room_run()
    pf = ParticleFilter(RBPFParams(particles=5, particle_maps=FULL), run.laser)
    pf.step(run.odom[0], run.ranges[0])
    slots = len(pf.maps.unique_slots())
    extra = transform_grid(pf.maps.dense(0), (0.3, 0.2, 0.4))
    pf.add_map(extra)
    assert len(np.unique([tuple(pf.particle(i).map.slots()) for i in range(5)], axis=0)) == 1
    assert len(pf.maps.unique_slots()) >= slots
    fused = pf.maps.dense(0)
    expect = fuse_grids(room_first_map(), extra, pf.params.l_min, pf.params.l_max)
    assert np.allclose(crop_like(expect, fused), fused.logodds, atol=1e-3)


def room_first_map() -> DenseGrid:
    run = room_run()
    pf = ParticleFilter(RBPFParams(particles=1, particle_maps=FULL), run.laser)
    pf.step(run.odom[0], run.ranges[0])
    return pf.maps.dense(0)


def crop_like(g: DenseGrid, like: DenseGrid) -> np.ndarray:
    ox, oy = g.cell_offset(RES)
    lx, ly = like.cell_offset(RES)
    h, w = like.shape
    return g.logodds[ly - oy : ly - oy + h, lx - ox : lx - ox + w]


def test_a_region_of_the_map_equals_the_same_cells_of_the_whole_map():
    run = room_run()
    pf = ParticleFilter(RBPFParams(particles=1, particle_maps=FULL), run.laser)
    pf.step(run.odom[0], run.ranges[0])
    whole = pf.maps.dense(0, crop=False)
    part = pf.maps.dense(0, crop=False, region=(1.0, -1.0, 2.5, 0.5))
    assert part.shape[0] < whole.shape[0] and part.shape[1] < whole.shape[1]
    assert part.origin[0] <= 1.0 and part.origin[1] <= -1.0
    assert part.origin[0] + part.shape[1] * RES > 2.5 and part.origin[1] + part.shape[0] * RES > 0.5
    assert np.array_equal(crop_like(whole, part), part.logodds)
