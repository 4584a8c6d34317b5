"""Map merging (relativePose): Hough spectra, rotation and translation
recovery on synthetic maps with a known transform, and refusal on maps
that do not overlap."""

from __future__ import annotations

import numpy as np
import pytest

from mrslam.algorithms.map_merging import MergeParams, hough_transform, relative_pose, transform_error
from mrslam.algorithms.map_merging.alignment import AcceptanceIndex
from mrslam.algorithms.map_merging.hough import circular_cross_correlation, occupancy_image
from mrslam.algorithms.params import load

from helpers.synthetic_maps import HALL, OFFICE, synthetic_map


@pytest.fixture(scope="module")
def map_a():
    return synthetic_map(OFFICE, (0.0, 0.0, 0.0), centre=(6.0, 5.0), radius=8.0, rng=np.random.default_rng(0))


ANGLES = np.radians([10.0, 55.0, 100.0, 145.0, 190.0, 235.0, 280.0, 325.0])


@pytest.mark.parametrize("theta", ANGLES, ids=[f"{np.degrees(a):.0f}deg" for a in ANGLES])
def test_recovers_a_known_transform_over_the_full_circle(map_a, theta):
    rng = np.random.default_rng(int(np.degrees(theta)))
    frame_b = np.array([rng.uniform(3, 12), rng.uniform(2, 9), theta])
    # b sees the east part of the floor, a the west: they share about half.
    map_b = synthetic_map(OFFICE, frame_b, centre=(11.0, 6.0), radius=7.0, rng=rng)
    truth = frame_b  # b's frame in a's (a's frame is the world)
    res = relative_pose(map_a, map_b)
    trans, rot = transform_error(res.transform, truth)
    assert res.success, res.reason
    assert trans < 0.08 and rot < np.radians(0.8), (trans, np.degrees(rot))
    assert np.all(np.isfinite(res.covariance)) and np.all(np.linalg.eigvalsh(res.covariance) > 0)


def test_the_x_y_projection_method_also_recovers_it(map_a):
    rng = np.random.default_rng(5)
    frame_b = np.array([4.0, 3.0, np.radians(200.0)])
    map_b = synthetic_map(OFFICE, frame_b, centre=(9.0, 6.0), radius=7.0, rng=rng)
    res = relative_pose(map_a, map_b, MergeParams(translation="projections"))
    trans, rot = transform_error(res.transform, frame_b)
    assert res.success and trans < 0.08 and rot < np.radians(0.8)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_refuses_maps_of_different_buildings(map_a, seed):
    rng = np.random.default_rng(100 + seed)
    frame = (rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-np.pi, np.pi))
    other = synthetic_map(HALL, frame, centre=(12.0, 2.5), radius=10.0, rng=rng)
    res = relative_pose(map_a, other)
    assert not res.success, res.reason


def test_refuses_maps_that_share_nothing(map_a):
    """Two far corners of the same floor, with no cell seen by both."""
    rng = np.random.default_rng(7)
    west = synthetic_map(OFFICE, (0.0, 0.0, 0.0), centre=(2.0, 2.0), radius=3.0, rng=rng)
    east = synthetic_map(OFFICE, (1.0, 2.0, 1.0), centre=(14.5, 10.0), radius=3.0, rng=rng)
    assert not relative_pose(west, east).success


def test_acceptance_index_is_one_for_a_map_against_itself(map_a):
    img = occupancy_image(map_a, 0.1)
    agree = AcceptanceIndex(img, img)((0.0, 0.0, 0.0))
    assert agree.acceptance == 1.0 and agree.disagree == 0
    shifted = AcceptanceIndex(img, img)((0.3, -0.2, 0.05))
    assert shifted.acceptance < 0.95


def test_hough_spectrum_ignores_translation_and_shifts_with_rotation():
    rng = np.random.default_rng(3)
    pts = np.vstack(
        [
            np.column_stack([np.linspace(0, 5, 200), np.full(200, 1.0)]),
            np.column_stack([np.full(150, 4.0), np.linspace(-2, 2, 150)]),
            rng.uniform(-3, 3, (40, 2)),
        ]
    )
    n = 180
    hs = hough_transform(pts, n, 0.05, 12.0).spectrum
    moved = hough_transform(pts + np.array([2.3, -1.7]), n, 0.05, 12.0).spectrum
    assert np.corrcoef(hs, moved)[0, 1] > 0.99
    k = 40  # 40 degrees
    phi = k * np.pi / n
    c, s = np.cos(phi), np.sin(phi)
    ht = hough_transform(pts, n, 0.05, 12.0)
    rotated = hough_transform(pts @ np.array([[c, s], [-s, c]]), n, 0.05, 12.0)
    assert np.argmax(circular_cross_correlation(rotated.spectrum, hs)) == k
    # Rolling the accumulator is the transform of the rotated points (up to rho rounding).
    assert np.corrcoef(ht.rotated(k).accumulator.ravel(), rotated.accumulator.ravel())[0, 1] > 0.95
    half = ht.rotated(k + n).accumulator
    assert np.array_equal(half, ht.rotated(k).accumulator[::-1])


def test_unknown_merge_parameters_are_rejected():
    with pytest.raises(ValueError, match="acceptence"):
        load(MergeParams, {"acceptence_threshold": 0.9})
    with pytest.raises(ValueError, match="translation"):
        MergeParams(translation="phase")


def test_a_carried_hypothesis_is_scored_refined_and_judged(map_a):
    """relativePose(carried=): a transform from an earlier attempt competes
    with the search's own hypotheses. With a search too narrow to find the
    truth, the truth carried in (0.25 m and 1.5 degrees off) is refined to
    it and wins; carried nothing, the same search fails."""
    rng = np.random.default_rng(0)
    frame_b = np.array([rng.uniform(3, 12), rng.uniform(2, 9), rng.uniform(0, 2 * np.pi)])
    map_b = synthetic_map(OFFICE, frame_b, centre=(11.0, 6.0), radius=7.0, rng=rng)
    narrow = MergeParams(rotation_candidates=1, translation_candidates=1, offset_candidates=1, rival_ratio=1.0)
    alone = relative_pose(map_a, map_b, narrow)
    assert not alone.success and transform_error(alone.transform, frame_b)[0] > 1.0
    carried = relative_pose(map_a, map_b, narrow, [frame_b + np.array([0.2, -0.15, np.radians(1.5)])])
    trans, rot = transform_error(carried.transform, frame_b)
    assert carried.success, carried.reason
    assert trans < 0.08 and rot < np.radians(0.8)
    assert len(carried.hypotheses) == len(alone.hypotheses) + 1
