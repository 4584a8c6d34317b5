"""Two robots' filters in the synthetic room, for the hybrid's batch update
and lazy fusion tests, and the tile pool's bookkeeping check."""

from __future__ import annotations

import numpy as np

from mrslam.algorithms.hybrid import TrackedFilter
from mrslam.algorithms.rbpf import RBPFParams

from helpers.rbpf_world import room_run

# Full particle maps: the pool tests count the tiles dense maps share.
PARAMS = RBPFParams(particles=6, linear_update=0.3, angular_update=0.3, particle_maps="full")
MU = np.array([0.8, -0.4, 2.4])  # robot b's start frame in robot a's


def room_filter(seed: int, steps: int = 40) -> TrackedFilter:
    """A tracked filter with PARAMS after `steps` readings of a room run."""
    run = room_run(step=0.15, seed=seed)
    f = TrackedFilter(PARAMS, run.laser, seed=seed)
    for k in range(steps):
        f.step(run.odom[k], run.ranges[k], t=0.1 * k)
    return f


def assert_pool_consistent(maps) -> None:
    """Every slot's reference count is the number of table entries naming
    it plus the holds of deferred fills on it, and no free slot is
    referenced, held or awaiting a fill."""
    used = maps.slots_used
    live = maps.tables[maps.tables >= 0]
    assert np.array_equal(np.bincount(live, minlength=used)[:used] + maps.holds[:used], maps.refcount[:used])
    free = maps.free_slots()
    assert len(set(free.tolist())) == len(free) and not np.isin(free, live).any()
    assert not maps.holds[free].any() and np.all(maps.pending[free] < 0)
