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
from mrslam.algorithms.rbpf import DenseGrid
from mrslam.core.se2 import compose, inverse

RES = 0.05


def _box(cx, cy, w, h):
    x0, x1, y0, y1 = cx - w / 2, cx + w / 2, cy - h / 2, cy + h / 2
    return [(x0, y0, x1, y0), (x1, y0, x1, y1), (x1, y1, x0, y1), (x0, y1, x0, y0)]


# An office floor with no symmetry: outer walls with a notch, rooms of
# different sizes, a diagonal wall and some furniture.
OFFICE = np.array(
    [
        (0, 0, 16, 0),
        (16, 0, 16, 9),
        (16, 9, 11, 9),
        (11, 9, 11, 12),
        (11, 12, 0, 12),
        (0, 12, 0, 0),
        (4, 0, 4, 3.5),
        (4, 5, 4, 8),
        (0, 8, 2.5, 8),
        (3.5, 8, 7, 8),
        (7, 8, 7, 12),
        (9, 0, 9, 2.5),
        (9, 3.8, 9, 6),
        (9, 6, 13, 6),
        (14.2, 6, 16, 6),
        (11, 9, 13.5, 7.3),
        (5.5, 3.5, 7.5, 5.5),
    ]
    + _box(12.5, 2.5, 1.2, 0.8)
    + _box(2, 10.5, 0.6, 1.4)
    + _box(6.3, 1.2, 0.5, 0.5)
    + _box(14.5, 8, 0.8, 0.5),
    dtype=float,
)
# A different building: a long hall with bays on one side.
HALL = np.array(
    [(0, 0, 24, 0), (24, 0, 24, 5), (24, 5, 0, 5), (0, 5, 0, 0)]
    + [seg for k in range(5) for seg in [(3 + 4.5 * k, 5, 3 + 4.5 * k, 3.2)]]
    + _box(20, 1.5, 1.0, 1.0),
    dtype=float,
)


def synthetic_map(
    walls: np.ndarray,
    frame,
    centre,
    radius: float,
    rng: np.random.Generator,
    noise: float = 0.01,
    extent=(-2.0, -2.0, 26.0, 14.0),
) -> DenseGrid:
    """Log-odds grid, in the frame whose pose in the world is `frame`, of
    what a robot sees within `radius` of `centre` (world): wall cells
    occupied, the other cells inside the building free, plus `noise` (a
    share of the known cells flipped at random)."""
    frame = np.asarray(frame, float)
    x0, y0, x1, y1 = extent
    corners = compose(inverse(frame), np.array([[x0, y0, 0], [x1, y0, 0], [x0, y1, 0], [x1, y1, 0]]))[:, :2]
    lo = np.floor(corners.min(axis=0) / RES).astype(int)
    hi = np.ceil(corners.max(axis=0) / RES).astype(int)
    shape = (hi[1] - lo[1], hi[0] - lo[0])
    cx = (lo[0] + np.arange(shape[1]) + 0.5) * RES
    cy = (lo[1] + np.arange(shape[0]) + 0.5) * RES
    gx, gy = np.meshgrid(cx, cy)
    world = compose(frame, np.stack([gx, gy, np.zeros_like(gx)], axis=-1))
    wx, wy = world[..., 0], world[..., 1]
    inside = np.zeros(shape, bool)
    xs, ys = walls[:, [0, 2]], walls[:, [1, 3]]
    inside |= (wx > xs.min()) & (wx < xs.max()) & (wy > ys.min()) & (wy < ys.max())
    seen = inside & (np.hypot(wx - centre[0], wy - centre[1]) < radius)
    wall = np.zeros(shape, bool)
    for xa, ya, xb, yb in walls:
        d = _segment_distance(wx, wy, xa, ya, xb, yb)
        wall |= d < 0.6 * RES
    lo_odds = np.where(seen, np.where(wall, 2.0, -1.0), 0.0)
    flip = seen & (rng.random(shape) < noise)
    lo_odds[flip] = -lo_odds[flip]
    return DenseGrid(lo_odds.astype(np.float32), (lo[0] * RES, lo[1] * RES), RES)


def _segment_distance(px, py, xa, ya, xb, yb):
    dx, dy = xb - xa, yb - ya
    t = np.clip(((px - xa) * dx + (py - ya) * dy) / (dx * dx + dy * dy), 0.0, 1.0)
    return np.hypot(px - xa - t * dx, py - ya - t * dy)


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
