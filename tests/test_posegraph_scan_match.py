"""Scan matching for graph constraints, on scans ray-cast in small worlds."""

from __future__ import annotations

import numpy as np
import pytest

from mrslam.algorithms.posegraph.scan_match import Reference, ScanMatchParams, match, scan_points
from mrslam.core.se2 import between, compose, wrap
from mrslam.datasets.simulator.raycast import cast_scans

ANGLES = np.linspace(-np.pi / 2, np.pi / 2, 181)
SETTINGS = ScanMatchParams()


def _segments(polylines):
    segs = [(a[0], a[1], b[0], b[1]) for line in polylines for a, b in zip(line[:-1], line[1:], strict=True)]
    return np.ascontiguousarray(segs, dtype=np.float64)


ROOM = _segments([[(0, 0), (8, 0), (8, 5), (0, 5), (0, 0)], [(3, 2), (4.5, 2), (4.5, 3)], [(6, 4), (7, 3.5)]])
CIRCLES = np.array([[2.0, 4.0, 0.15], [6.5, 1.0, 0.2]])
NO_CIRCLES = np.zeros((0, 3))
CORRIDOR = _segments([[(-50, 0), (50, 0)], [(-50, 2), (50, 2)]])


def _points(pose, segs, circles=NO_CIRCLES, noise=0.0, seed=0):
    r = cast_scans(np.array([pose], dtype=float), ANGLES, 10.0, segs, circles, np.zeros((1, 0, 3)))[0]
    r = r + np.random.default_rng(seed).normal(scale=noise, size=r.shape)
    return scan_points(r, ANGLES, 0.0, 10.0, SETTINGS.usable_range)


def _error(truth, estimate):
    e = between(truth, estimate)
    return np.hypot(e[0], e[1]), abs(wrap(e[2]))


@pytest.fixture(scope="module")
def room_pair():
    a, b = np.array([1.5, 1.0, 0.6]), np.array([2.3, 1.4, 0.9])
    ref = Reference(_points(a, ROOM, CIRCLES, 0.01, 1), SETTINGS)
    return ref, _points(b, ROOM, CIRCLES, 0.01, 2), between(a, b)


def test_icp_refines_a_close_guess(room_pair):
    ref, query, truth = room_pair
    m = match(ref, query, compose(truth, [0.08, -0.05, 0.04]), SETTINGS)
    dxy, dth = _error(truth, m.pose)
    assert dxy < 0.01 and dth < 0.005
    assert m.inlier_ratio > 0.8 and m.worst_sigma() < 0.05


def test_correlative_search_recovers_a_far_guess(room_pair):
    ref, query, truth = room_pair
    m = match(ref, query, compose(truth, [0.7, -0.6, 0.3]), SETTINGS, window_xy=0.8, window_theta=0.35)
    dxy, dth = _error(truth, m.pose)
    assert dxy < 0.01 and dth < 0.005
    assert m.ambiguity < 0.8


def test_a_corridor_is_flagged_ambiguous_and_unconstrained_along_itself():
    a, b = np.array([0.0, 1.0, 0.0]), np.array([1.0, 1.0, 0.0])
    ref = Reference(_points(a, CORRIDOR), SETTINGS)
    m = match(ref, _points(b, CORRIDOR), compose(between(a, b), [0.3, 0.0, 0.0]), SETTINGS, 0.8, 0.1)
    assert m.ambiguity > 0.95
    assert m.worst_sigma() > 0.5
    # across the corridor and in heading it is still well determined
    assert np.sqrt(m.covariance[1, 1]) < 0.05 and np.sqrt(m.covariance[2, 2]) < 0.02
