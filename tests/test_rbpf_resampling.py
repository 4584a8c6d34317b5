"""Weights, Neff and low-variance resampling."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mrslam.algorithms.rbpf import (
    LaserGeometry,
    ParticleFilter,
    RBPFParams,
    low_variance_indices,
    neff,
    normalized_weights,
)


def test_low_variance_resampling_of_known_weights_gives_the_expected_counts():
    for seed in range(50):
        idx = low_variance_indices([0.5, 0.25, 0.25], np.random.default_rng(seed), n=4)
        assert np.bincount(idx, minlength=3).tolist() == [2, 1, 1]


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.floats(0.0, 1.0), min_size=1, max_size=40).filter(lambda w: sum(w) > 1e-6), st.integers(0, 2**32 - 1)
)
def test_each_particle_is_drawn_floor_or_ceil_of_n_times_its_weight(weights, seed):
    w = np.array(weights) / np.sum(weights)
    n = len(w)
    counts = np.bincount(low_variance_indices(w, np.random.default_rng(seed)), minlength=n)
    assert counts.sum() == n
    assert np.all(counts >= np.floor(n * w - 1e-9)) and np.all(counts <= np.ceil(n * w + 1e-9))


def test_neff_is_n_for_equal_weights_and_one_for_a_single_heavy_particle():
    assert neff(np.full(8, 1 / 8)) == pytest.approx(8)
    assert neff(np.eye(8)[3]) == pytest.approx(1)


def test_normalised_weights_sum_to_one_even_for_huge_log_weights():
    w = normalized_weights([-1e6, -1e6 + 2.0, -1e6 + 1.0], gain=1.0)
    assert w.sum() == pytest.approx(1.0)
    assert np.argmax(w) == 1


def filter_with_weights(log_weights):
    pf = ParticleFilter(
        RBPFParams(particles=len(log_weights), obs_gain=1.0 / len(log_weights)),
        LaserGeometry(np.array([0.0]), range_max=10.0),
    )
    pf.step((0, 0, 0), np.array([1.0]))
    pf.log_weights = np.array(log_weights, float)
    pf.cumulative = np.array(log_weights, float)
    for k, slot_pose in enumerate(pf.robots[0].poses):
        slot_pose[0] = k  # tell the particles apart by x
    return pf


def test_resampling_keeps_the_particle_count_and_resets_to_equal_weights():
    pf = filter_with_weights([0.0, -50.0, -50.0, -50.0, -50.0, -50.0])
    assert pf.resample()  # Neff ~ 1 < 0.5 * 6
    assert pf.n == 6 and len(pf.poses()) == 6 and pf.maps.n == 6
    assert np.all(pf.poses()[:, 0] == 0)  # all drawn from the heavy particle
    assert pf.weights() == pytest.approx(np.full(6, 1 / 6))
    assert pf.weights().sum() == pytest.approx(1.0)


def test_no_resampling_while_neff_is_high():
    pf = filter_with_weights([0.0, -0.1, 0.0, -0.2])
    assert not pf.resample()
    assert pf.poses()[:, 0].tolist() == [0, 1, 2, 3]
    assert pf.resample(force=True)
    assert pf.n == 4


def test_resampling_carries_each_lineage_log_likelihood():
    pf = filter_with_weights([0.0, -50.0, -50.0])
    pf.resample(force=True)
    assert np.all(pf.cumulative == 0.0)
    assert pf.best_particle() in range(3)
