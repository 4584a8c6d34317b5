"""Same seed, same result; whatever the thread count."""

from __future__ import annotations

import numba
import numpy as np

from mrslam.algorithms.rbpf import ParticleFilter, RBPFParams

from helpers.rbpf_world import room_run

RUN = room_run(seed=5)


def trajectory(seed, steps=120, threads=None):
    old = numba.get_num_threads()
    if threads:
        numba.set_num_threads(threads)
    try:
        pf = ParticleFilter(RBPFParams(particles=8, linear_update=0.3), RUN.laser, seed=seed)
        for k in range(steps):
            pf.step(RUN.odom[k], RUN.ranges[k], t=float(k))
        return pf.trajectory()[1], pf.map_of().logodds
    finally:
        numba.set_num_threads(old)


def test_same_seed_gives_identical_trajectories_and_maps():
    (a, ma), (b, mb) = trajectory(7), trajectory(7)
    assert np.array_equal(a, b)
    assert np.array_equal(ma, mb)


def test_another_seed_gives_another_trajectory():
    assert not np.array_equal(trajectory(7)[0], trajectory(8)[0])


def test_result_does_not_depend_on_the_thread_count():
    one = trajectory(7, threads=1)[0]
    many = trajectory(7, threads=numba.config.NUMBA_NUM_THREADS)[0]
    assert np.array_equal(one, many)
