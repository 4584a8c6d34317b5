"""Endpoint-only particle maps (`RBPFParams.particle_maps: endpoints`) and
the full maps cast from a lineage when asked for (`rbpf/full_map.py`)."""

from __future__ import annotations

import numpy as np
import pytest

from mrslam.algorithms.hybrid import HybridParams, HybridSLAM
from mrslam.algorithms.rbpf import DenseGrid, ParticleFilter, RBPFParams, fuse_grids

from helpers.rbpf_world import room_run

N = 8


def _same_lattice(a: DenseGrid, b: DenseGrid) -> tuple[np.ndarray, np.ndarray]:
    za = DenseGrid(np.zeros_like(b.logodds), b.origin, b.resolution)
    zb = DenseGrid(np.zeros_like(a.logodds), a.origin, a.resolution)
    return fuse_grids(a, za).logodds, fuse_grids(b, zb).logodds


def _drive(pf: ParticleFilter, run, rng: np.random.Generator, steps: int, check=None) -> None:
    """The same map history for any filter: scans inserted at jittered
    poses per particle, and resamplings that make the particles share
    ancestors, with no scan matching in between."""
    for k in range(steps):
        jitter = rng.normal(0.0, [0.02, 0.02, 0.01], (pf.n, 3))
        pf.insert_scan(run.ranges[k], poses=run.truth[k] + jitter)
        if k % 8 == 7:  # all from one: the settled prefix moves on
            pf.select(np.full(pf.n, rng.integers(pf.n)))
        elif k % 4 == 3:
            pf.select(rng.integers(0, pf.n // 2, pf.n))
        if check is not None:
            check(k)


def test_a_full_map_cast_from_the_lineage_is_the_full_particle_map():
    run = room_run(seed=5)
    full = ParticleFilter(RBPFParams(particles=N), run.laser, seed=0)
    ends = ParticleFilter(RBPFParams(particles=N, particle_maps="endpoints"), run.laser, seed=0)
    _drive(full, run, np.random.default_rng(1), 30)
    # asked for between steps too, so that the settled map grows in pieces
    _drive(ends, run, np.random.default_rng(1), 30, check=lambda k: ends.map_of(k % N))
    for i in range(N):
        a, b = full.map_of(i), ends.map_of(i)
        assert np.array_equal(*_same_lattice(a, b)), i
        assert np.array_equal(*(np.unique(g.hits, return_counts=True)[1] for g in (a, b)))


def test_endpoint_particle_maps_hold_hits_only():
    run = room_run(seed=5)
    pf = ParticleFilter(RBPFParams(particles=N, particle_maps="endpoints", linear_update=0.3), run.laser, seed=2)
    for k in range(60):
        pf.step(run.odom[k], run.ranges[k], t=0.1 * k)
    own = pf.maps.dense(pf.best_particle())
    assert (own.logodds >= 0).all() and (own.logodds > 0).sum() > 100
    assert np.array_equal(own.logodds > 0, own.hits > 0)
    full = pf.map_of()
    assert (full.logodds < 0).sum() > 10 * (full.logodds > 0).sum()  # free space, cast on request
    with pytest.raises(ValueError, match="particle_maps: full"):
        pf.add_map(full)


def test_a_request_casts_only_what_the_last_map_or_the_shared_prefix_lacks():
    run = room_run(seed=5)
    pf = ParticleFilter(RBPFParams(particles=N, particle_maps="endpoints", linear_update=0.3), run.laser, seed=2)
    processed = sum(pf.step(run.odom[k], run.ranges[k], t=0.1 * k) for k in range(60))
    pf.map_of(3)
    assert pf.scans_cast_for_maps == processed  # from nothing: its whole ancestry
    pf.map_of(3)
    assert pf.scans_cast_for_maps == processed  # the same particle again: nothing
    pf.select(np.full(N, 3))  # every particle now descends from 3
    more = sum(pf.step(run.odom[k], run.ranges[k], t=0.1 * k) for k in range(60, 90))
    assert more > 2
    pf.map_of(5)
    assert pf.scans_cast_for_maps == processed + more  # a descendant of the last map's particle
    pf.map_of(6)  # now the scans all particles share sit in the settled map...
    before = pf.scans_cast_for_maps
    pf.map_of(7)  # ...so another particle costs its own scans since, not its whole ancestry
    assert pf.scans_cast_for_maps - before <= more < processed


def test_the_joint_map_carries_the_scans_a_robot_took_before_it_joined():
    run = room_run(step=0.15, seed=3)
    mu = np.array([0.0, 0.0, 0.0])  # both robots start at the same pose: their maps coincide
    maps = {}
    for kind in ("full", "endpoints"):
        # one matcher for both (free_check follows the maps otherwise): the maps are compared, not the matchers
        rbpf = RBPFParams(particles=6, linear_update=0.3, particle_maps=kind, free_check=True)
        slam = HybridSLAM({"robot1": run.laser, "robot2": run.laser}, HybridParams(rbpf=rbpf), seed=4)
        for k in range(40):
            slam.step("robot1", 0.1 * k, run.odom[k], run.ranges[k])
            slam.step("robot2", 0.1 * k, run.odom[k], run.ranges[k])
        slam.merge("robot2", mu, np.diag([1e-6, 1e-6, 1e-8]), 4.0, into="robot1")
        for k in range(40, 50):
            slam.step("robot1", 0.1 * k, run.odom[k], run.ranges[k])
        maps[kind] = slam.joint_map()
        if kind == "endpoints":
            own = slam.joint.map_of(slam.best())  # the joint lineage's scans only
    a, b = _same_lattice(maps["full"], maps["endpoints"])
    walls_a, walls_b = a > 0, b > 0
    assert (walls_a & walls_b).sum() > 0.8 * max(walls_a.sum(), walls_b.sum())
    # robot2's 40 readings before it joined are in the joint map (hit counts
    # saturate at 7 a cell, hence less than the 90 / 50 readings)
    assert maps["endpoints"].hits.sum() > 1.3 * own.hits.sum()


def test_the_kind_of_particle_map_is_checked():
    with pytest.raises(ValueError, match="particle_maps must be 'full' or 'endpoints'"):
        RBPFParams(particle_maps="hits")
