"""The fast paths of map merging give what the plain formulations give:
the agreement counts and the overlap screen in one pass each, the coarse
images by block extremes, the de-duplication over the kept hypotheses at
once, and a map read once through a `MapView` for several pairs. Each
reference below is the formulation the fast path replaced."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from scipy import ndimage

from mrslam.algorithms.map_merging import MergeParams, relative_pose
from mrslam.algorithms.map_merging.alignment import _CROSS, AcceptanceIndex
from mrslam.algorithms.map_merging.hough import FREE, OCCUPIED, UNKNOWN, OccupancyImage, occupancy_image
from mrslam.algorithms.map_merging.merge import Hypothesis, OccupiedOverlap, _close, _dedupe
from mrslam.algorithms.map_merging.views import MapView
from mrslam.algorithms.rbpf import DenseGrid

from helpers.synthetic_maps import OFFICE, synthetic_map


def random_image(rng, shape=(37, 53), origin=(-1.3, 0.7)) -> OccupancyImage:
    return OccupancyImage(
        rng.choice([UNKNOWN, FREE, OCCUPIED], size=shape, p=[0.4, 0.4, 0.2]).astype(np.uint8), origin, 0.1
    )


def reference_agreement(index: AcceptanceIndex, transform) -> tuple:
    wb = index.warp_b(transform)
    both = index.known_a & (wb != UNKNOWN)
    same = both & (wb == index.a.state)
    occ_b = wb == OCCUPIED
    near_b = cv2.dilate(occ_b.astype(np.uint8), _CROSS).astype(bool)
    contradicted = np.count_nonzero(occ_b & index.free_a & ~index.near_a) + np.count_nonzero(
        index.occ_a & (wb == FREE) & ~near_b
    )
    return (
        int(np.count_nonzero(same)),
        int(np.count_nonzero(both) - np.count_nonzero(same)),
        int(np.count_nonzero(same & index.occ_a)),
        int(np.count_nonzero(occ_b & index.near_a & index.known_a)),
        int(contradicted),
    )


@pytest.mark.parametrize("seed", range(5))
def test_the_agreement_counts_are_those_of_the_image_operations(seed):
    rng = np.random.default_rng(seed)
    index = AcceptanceIndex(random_image(rng), random_image(rng, (29, 41), (0.2, -0.4)))
    for transform in rng.uniform([-1.0, -1.0, -np.pi], [1.0, 1.0, np.pi], size=(20, 3)):
        got = index(transform)
        assert (got.agree, got.disagree, got.agreeing_occupied, got.walls_confirmed, got.walls_contradicted) == (
            reference_agreement(index, transform)
        )


@pytest.mark.parametrize("seed", range(5))
def test_the_overlap_screen_sums_are_those_of_the_gathered_cells(seed):
    rng = np.random.default_rng(seed)
    img = random_image(rng)
    occ = img.state == OCCUPIED
    screen = np.where(ndimage.binary_dilation(occ), 1, np.where(img.state == FREE, -1, 0)).astype(np.int8)
    pts_b = rng.uniform(-3.0, 6.0, size=(400, 2))
    overlap = OccupiedOverlap(img, pts_b, screen)
    ts = rng.uniform(-2.0, 2.0, size=(30, 2))
    phi = float(rng.uniform(-np.pi, np.pi))
    c, s = np.cos(phi), np.sin(phi)
    rp = overlap.pts_b @ np.array([[c, s], [-s, c]])
    (ox, oy), res, (h, w) = img.origin, img.resolution, screen.shape
    col = np.floor((rp[None, :, 0] + ts[:, None, 0] - ox) / res).astype(np.int32)
    row = np.floor((rp[None, :, 1] + ts[:, None, 1] - oy) / res).astype(np.int32)
    inside = (col >= 0) & (col < w) & (row >= 0) & (row < h)
    expected = (np.take(screen.ravel(), np.where(inside, row * w + col, 0)) * inside).sum(axis=1, dtype=np.int64)
    assert np.array_equal(overlap(phi, ts), expected)


@pytest.mark.parametrize("factor", [1, 2, 3])
def test_coarse_images_are_those_of_any_fine_cell(factor):
    rng = np.random.default_rng(factor)
    logodds = rng.normal(0.0, 0.4, size=(45, 61)).astype(np.float32)
    logodds[rng.random(logodds.shape) < 0.3] = 0.0
    grid = DenseGrid(logodds, (-1.05, 2.15), 0.05)
    img = occupancy_image(grid, 0.05 * factor)
    # the reference: pad as occupancy_image does, then any fine cell over the thresholds
    ix0, iy0 = grid.cell_offset(grid.resolution)
    px, py = ix0 % factor, iy0 % factor
    H, W = -(-(45 + py) // factor) * factor, -(-(61 + px) // factor) * factor
    lo = np.zeros((H, W), np.float32)
    lo[py : py + 45, px : px + 61] = logodds
    blocks = lo.reshape(H // factor, factor, W // factor, factor)
    occ, fre = (blocks > 0.0).any(axis=(1, 3)), (blocks < -0.15).any(axis=(1, 3))
    assert np.array_equal(img.state, np.where(occ, OCCUPIED, np.where(fre, FREE, UNKNOWN)).astype(np.uint8))


def test_dedupe_keeps_what_the_pairwise_rule_keeps():
    rng = np.random.default_rng(3)
    p = MergeParams()
    base = rng.uniform([-2, -2, -np.pi], [2, 2, np.pi], size=(40, 3))
    near = base[rng.integers(0, 40, 200)] + rng.normal(0, [0.05, 0.05, 0.006], size=(200, 3))
    near[:, 2] = np.where(near[:, 2] > np.pi, near[:, 2] - 2 * np.pi, near[:, 2])
    hyps = [Hypothesis(transform=t) for t in np.concatenate([base, near])]
    expected: list[Hypothesis] = []
    for h in hyps:
        if not any(_close(h.transform, g.transform, p.resolution, np.pi / p.n_theta) for g in expected):
            expected.append(h)
    assert 40 < len(expected) < len(hyps)
    assert [id(h) for h in _dedupe(hyps, p)] == [id(h) for h in expected]


def test_a_map_read_through_a_view_gives_the_same_result_in_every_pair():
    rng = np.random.default_rng(7)
    maps = [
        synthetic_map(OFFICE, frame, centre=centre, radius=7.0, rng=rng)
        for frame, centre in [((0, 0, 0), (6.0, 5.0)), ((4.0, 2.0, 0.6), (11.0, 6.0)), ((8.0, 3.0, -0.4), (14.0, 6.0))]
    ]
    views = [MapView(m) for m in maps]
    for i, j in [(0, 1), (0, 2), (1, 2), (0, 1)]:
        fresh, viewed = relative_pose(maps[i], maps[j]), relative_pose(views[i], views[j])
        assert (fresh.success, fresh.reason, fresh.acceptance) == (viewed.success, viewed.reason, viewed.acceptance)
        assert np.array_equal(fresh.transform, viewed.transform)
        assert np.array_equal(fresh.covariance, viewed.covariance)
        assert [h.transform.tolist() for h in fresh.hypotheses] == [h.transform.tolist() for h in viewed.hypotheses]
