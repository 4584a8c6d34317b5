"""Map storage is shared between particles until one of them writes."""

from __future__ import annotations

import numpy as np

from mrslam.algorithms.rbpf import ParticleFilter, RBPFParams

from helpers.rbpf_world import corridor_run, room_run

N = 16


def mapped_filter(steps: int = 40, n: int = N) -> tuple[ParticleFilter, object]:
    run = room_run(seed=3)
    pf = ParticleFilter(RBPFParams(particles=n, linear_update=0.3), run.laser, seed=1)
    for k in range(steps):
        pf.step(run.odom[k], run.ranges[k], t=k)
    return pf, run


def test_particles_share_one_map_after_the_first_scan():
    run = room_run(seed=3)
    pf = ParticleFilter(RBPFParams(particles=N), run.laser)
    pf.step(run.odom[0], run.ranges[0])
    assert len(pf.maps.unique_slots()) == len(pf.particle(0).map.slots())
    assert pf.maps.unique_bytes() * N == pf.maps.unshared_bytes()


def test_writing_one_particle_map_after_resampling_leaves_its_siblings_unchanged():
    pf, run = mapped_filter()
    pf.select(np.zeros(N, dtype=int))  # all copies of particle 0
    before = [pf.map_of(i, crop=False).logodds.copy() for i in range(N)]
    slots_before = pf.particle(1).map.slots().copy()
    assert np.array_equal(pf.particle(0).map.slots(), slots_before)
    pf.insert_scan(run.ranges[60], particles=[0], poses=run.truth[60])
    after0 = pf.map_of(0, crop=False).logodds
    assert not np.array_equal(after0, before[0])
    for i in range(1, N):
        assert np.array_equal(pf.map_of(i, crop=False).logodds, before[i])
    assert np.array_equal(pf.particle(1).map.slots(), slots_before)
    # only the tiles the scan touched were copied
    shared = np.intersect1d(pf.particle(0).map.slots(), slots_before)
    assert 0 < len(shared) < len(slots_before)


def test_resampling_copies_no_tiles_and_memory_grows_far_less_than_n_grids():
    run = corridor_run(seed=2)
    pf = ParticleFilter(RBPFParams(particles=N, linear_update=0.3, usable_range=8.0), run.laser, seed=1)
    for k in range(200):  # 20 m down the corridor
        pf.step(run.odom[k], run.ranges[k], t=k)
    pf.select(np.zeros(N, dtype=int))
    grid = pf.maps.unique_bytes()
    assert grid == len(pf.particle(0).map.slots()) * pf.maps.tile_bytes  # resampling copies nothing
    for k in range(200, 230):
        pf.step(run.odom[k], run.ranges[k], t=k)
    held = pf.maps.unique_bytes()
    # Each particle has copied only the tiles its scans touched since (about
    # 0.43 of its grid here, where a scan sees 16 m of the 40 m corridor).
    assert held - grid < 0.6 * N * grid, (held, grid)
    assert pf.maps.unshared_bytes() > 1.8 * held


def test_tiles_no_longer_referenced_are_recycled():
    pf, run = mapped_filter()
    used = pf.maps.slots_used
    for _ in range(3):
        pf.select(np.zeros(N, dtype=int))
        pf.insert_scan(run.ranges[60], poses=np.tile(run.truth[60], (N, 1)))
    assert len(pf.maps.free_slots()) > 0  # free slots are kept for reuse
    assert pf.maps.slots_used - used < 3 * N * len(pf.particle(0).map.slots())
    live = pf.maps.tables[pf.maps.tables >= 0]
    counts = np.bincount(live, minlength=pf.maps.capacity)
    assert np.array_equal(counts[:used], pf.maps.refcount[:used])
