"""The tile pool's memory: grows in place (an anonymous mapping) or by
numpy's resize, with the same content either way."""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest

from mrslam.algorithms.rbpf import ParticleFilter, RBPFParams, TiledMaps, tile_memory
from mrslam.algorithms.rbpf.tile_memory import GrowingRows

from helpers.rbpf_world import room_run


@pytest.fixture(params=[True, False], ids=["mapped", "numpy"])
def kind(request, monkeypatch):
    monkeypatch.setattr(tile_memory, "MAPPED", request.param)
    return request.param


def test_growing_keeps_the_rows_and_adds_zero_rows(kind):
    rows = GrowingRows(3, (4, 4, 2), np.int16)
    assert rows.mapped is kind
    assert rows.array.shape == (3, 4, 4, 2) and not rows.array.any()
    rows.array[:] = np.arange(3 * 32, dtype=np.int16).reshape(3, 4, 4, 2)
    before = rows.array.copy()
    grown = rows.grow(5000)
    assert grown is rows.array and grown.shape == (5000, 4, 4, 2)
    np.testing.assert_array_equal(grown[:3], before)
    assert not grown[3:].any()
    assert rows.grow(10) is grown  # never shrinks
    grown[4999] = 7  # every row writable
    assert grown[4999].all()


def test_a_mapped_pool_past_its_reservation_moves_to_a_larger_one(monkeypatch):
    monkeypatch.setattr(tile_memory, "MAPPED", True)
    rows = GrowingRows(2, (8,), np.int32, reserved_bytes=64)  # one page
    rows.array[:] = [[1] * 8, [2] * 8]
    big = rows.grow(1000)  # 32 KB: past the page
    assert rows.mapped and big.shape == (1000, 8)
    assert big[0, 0] == 1 and big[1, 7] == 2 and not big[2:].any()


def test_copies_and_pickles_carry_the_rows(kind):
    rows = GrowingRows(4, (2, 2), np.int16)
    rows.array[2] = [[1, -2], [3, -4]]
    for other in (copy.deepcopy(rows), pickle.loads(pickle.dumps(rows))):
        np.testing.assert_array_equal(other.array, rows.array)
        other.array[2, 0, 0] = 9
        assert rows.array[2, 0, 0] == 1  # a copy, not a view
        other.grow(100)
        assert other.array[2, 1, 1] == -4


def test_the_filter_maps_the_same_either_way(monkeypatch):
    """Same scans, same seed: identical maps whichever memory the pool uses,
    also across growth (a small initial pool that must grow many times)."""
    maps = {}
    for mapped in (True, False):
        monkeypatch.setattr(tile_memory, "MAPPED", mapped)
        run = room_run()
        pf = ParticleFilter(RBPFParams(particles=5), run.laser, seed=3)
        pf.maps = TiledMaps(pf.n, pf.params.resolution, pf.params.tile_size, capacity=1)
        for odom, ranges in zip(run.odom[:80], run.ranges[:80], strict=True):
            pf.step(odom, ranges)
        assert pf.maps.capacity > 1
        maps[mapped] = [pf.map_of(p).logodds for p in range(pf.n)]
    for a, b in zip(maps[True], maps[False], strict=True):
        np.testing.assert_array_equal(a, b)
