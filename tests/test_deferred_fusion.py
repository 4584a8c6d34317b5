"""Lazy fusion: the batch update's fused tiles computed when first read
(`pool_transfer.DeferredFills`) give the same maps, poses and weights as
computing them all in the batch update, and tiles whose particles die
first are never computed."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from mrslam.algorithms.hybrid import HybridParams, HybridSLAM
from mrslam.algorithms.interface import PhaseTimer
from mrslam.algorithms.rbpf import RBPFParams
from mrslam.algorithms.rbpf.pool_transfer import transfer

from helpers.hybrid_room import MU, PARAMS, assert_pool_consistent, room_filter
from helpers.rbpf_world import room_run

COV = np.diag([1e-4, 1e-4, 1e-6])


def _pair():
    fa, fb = room_filter(3, 25), room_filter(4, 25)
    return fa, copy.deepcopy(fa), fb


def test_deferred_transfer_reads_as_the_eager_one():
    eager, lazy, fb = _pair()
    src = np.array([5, 4, 3, 2, 1, 0])
    n_eager = transfer(eager.maps, fb.maps, np.arange(6), src, MU, PARAMS.l_min, PARAMS.l_max)
    n_lazy = transfer(lazy.maps, fb.maps, np.arange(6), src, MU, PARAMS.l_min, PARAMS.l_max, defer=True)
    assert n_lazy == n_eager > 0
    deferred = lazy.maps.deferred
    assert deferred.open == n_lazy and deferred.filled == 0 and lazy.maps.has_pending()
    assert_pool_consistent(lazy.maps)
    for i in range(6):
        a, b = eager.maps.dense(i), lazy.maps.dense(i)  # reading a map fills its tiles
        assert a.origin == b.origin and np.array_equal(a.logodds, b.logodds) and np.array_equal(a.hits, b.hits)
    assert deferred.open == 0 and deferred.filled == n_lazy and not lazy.maps.holds.any()
    assert_pool_consistent(lazy.maps)


def test_tiles_whose_particles_die_are_never_computed():
    eager, lazy, fb = _pair()
    src = np.array([0, 1, 2, 3, 4, 5])
    n = transfer(lazy.maps, fb.maps, np.arange(6), src, MU, PARAMS.l_min, PARAMS.l_max, defer=True)
    transfer(eager.maps, fb.maps, np.arange(6), src, MU, PARAMS.l_min, PARAMS.l_max)
    lazy.select(np.full(6, 2))  # resampling keeps particle 2 only
    deferred = lazy.maps.deferred
    assert deferred.dropped > 0 and deferred.filled == 0 and deferred.open == n - deferred.dropped
    assert_pool_consistent(lazy.maps)
    a, b = eager.maps.dense(2), lazy.maps.dense(0)
    assert np.array_equal(a.logodds, b.logodds)
    assert deferred.open == 0 and deferred.filled + deferred.dropped == n
    assert_pool_consistent(lazy.maps)


def test_an_eager_transfer_after_a_deferred_one_reads_filled_tiles():
    """A later join reads the tiles of the earlier one: pending ones are
    filled first, whether the later join is deferred too or not."""
    runs = {}
    for later in ("eager", "lazy"):
        eager, lazy, fb = _pair()
        fc = room_filter(5, 25)
        src = np.array([1, 1, 0, 3, 2, 5])
        transfer(eager.maps, fb.maps, np.arange(6), src, MU, PARAMS.l_min, PARAMS.l_max)
        transfer(lazy.maps, fb.maps, np.arange(6), src, MU, PARAMS.l_min, PARAMS.l_max, defer=True)
        second = np.array([0.3, 1.1, -0.7])
        transfer(eager.maps, fc.maps, np.arange(6), src[::-1], second, PARAMS.l_min, PARAMS.l_max)
        transfer(lazy.maps, fc.maps, np.arange(6), src[::-1], second, PARAMS.l_min, PARAMS.l_max, defer=later == "lazy")
        assert_pool_consistent(lazy.maps)
        runs[later] = [(eager.maps.dense(i), lazy.maps.dense(i)) for i in range(6)]
        assert_pool_consistent(lazy.maps)
    for pairs in runs.values():
        for a, b in pairs:
            assert a.origin == b.origin and np.array_equal(a.logodds, b.logodds)


def _joint_run(fusion: str, steps: int = 30, lazy_scans: int = 10):
    """Two robots of the room world, merged at scan 12 with their true
    relative pose, then 30 more scans each through the joint filter."""
    runs = [room_run(step=0.3, seed=k) for k in (0, 1)]
    params = HybridParams(rbpf=RBPFParams(particles=8), fusion=fusion, lazy_scans=lazy_scans)
    timer = PhaseTimer()
    slam = HybridSLAM({"robot1": runs[0].laser, "robot2": runs[1].laser}, params, seed=0, timer=timer)
    for k in range(12 + steps):
        if k == 12:
            slam.merge("robot2", np.zeros(3), COV, 0.1 * k, into="robot1")
        for j, r in enumerate(runs):
            slam.step(f"robot{j + 1}", 0.1 * k, r.odom[k], r.ranges[k])
    return slam, timer


@pytest.fixture(scope="module")
def eager_run():
    return _joint_run("eager")[0]


@pytest.mark.parametrize("lazy_scans", [10, 1000])
def test_the_joint_filter_runs_the_same_with_lazy_and_eager_fusion(eager_run, lazy_scans):
    """Until the rest is filled (after `lazy_scans` joint scans, or never
    within this run), tiles are filled as the scans read them."""
    eager = eager_run
    lazy, timer = _joint_run("lazy", lazy_scans=lazy_scans)
    deferred = lazy.joint.maps.deferred
    assert (lazy.lazy_left == 0) == (lazy_scans == 10)  # filled the rest, or never
    assert deferred.dropped > 0
    for slot in range(2):
        assert np.array_equal(eager.joint.poses(slot), lazy.joint.poses(slot))
    assert np.array_equal(eager.joint.log_weights, lazy.joint.log_weights)
    assert deferred.filled > 0 and "deferred_fusion" in timer.totals and "deferred_fusion" in timer.cpu
    assert timer.deferred == {"deferred_fusion": "integration"}  # the batch update's work, completed
    for i in range(lazy.joint.n):
        a, b = eager.joint.maps.dense(i), lazy.joint.maps.dense(i)
        assert a.origin == b.origin and np.array_equal(a.logodds, b.logodds)
    assert deferred.open == 0
    assert_pool_consistent(lazy.joint.maps)


def test_fusion_options_are_checked():
    with pytest.raises(ValueError, match="fusion"):
        HybridParams(fusion="later")
    with pytest.raises(ValueError, match="lazy_scans"):
        HybridParams(lazy_scans=-1)


def test_carved_phase_is_taken_out_of_the_phase_around_it(monkeypatch):
    from mrslam.algorithms import interface

    now = [0.0]
    monkeypatch.setattr(interface.time, "perf_counter", lambda: now[0])
    monkeypatch.setattr(interface, "compile_seconds", lambda: 0.0)
    timer = PhaseTimer()
    with timer.phase("outer"):
        now[0] += 2.0
        with timer.phase("inner", carve=True):
            now[0] += 5.0
        with timer.phase("plain"):  # an ordinary nested phase stays in the outer one
            now[0] += 1.0
    assert timer.totals == {"inner": 5.0, "plain": 1.0, "outer": 3.0}
