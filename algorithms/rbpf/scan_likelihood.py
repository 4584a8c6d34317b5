"""The scan's score and log-likelihood at fixed poses: the plain definition
of `scan_matcher`'s terms (every beam's neighbourhood read afresh), which
the matcher's shortcuts must reproduce bit for bit
(`tests/test_rbpf_scan_matcher.py`)."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .grid import LO_SCALE, TiledMaps
from .scan_matcher import _NOTHING_PENDING, _explaining, _rotate


@nb.njit(cache=True)
def _evaluate(
    cells,
    tables,
    p,
    tx0,
    ty0,
    shift,
    res,
    x,
    y,
    beams,
    occ,
    kernel,
    free_check,
    same_surface2,
    use_mean,
    score_sigma,
    likelihood_sigma,
    null_likelihood,
):
    """(score, log-likelihood) of particle p's map for the scan `beams`
    (from `_rotate`) seen from (x, y), each beam's neighbourhood read
    afresh: the plain definition the climb's shortcuts must reproduce (for
    a map without pending tiles)."""
    size = 1 << shift
    mask = size - 1
    inv = 1.0 / res
    points = np.empty(((2 * kernel + 1) ** 2, 2))
    wanted, missed = np.zeros(0, np.uint8), np.zeros(p + 1, np.uint8)
    score = 0.0
    lik = 0.0
    no_hit = null_likelihood / likelihood_sigma
    for b in range(beams.shape[1]):
        hx = x + beams[0, b]
        hy = y + beams[1, b]
        ix = int(math.floor(hx * inv))
        iy = int(math.floor(hy * inv))
        count = _explaining(
            cells,
            tables,
            p,
            tx0,
            ty0,
            shift,
            res,
            ix,
            iy,
            int(beams[2, b]),
            int(beams[3, b]),
            occ,
            kernel,
            kernel + 1,
            size,
            mask,
            free_check,
            same_surface2,
            use_mean,
            _NOTHING_PENDING,
            wanted,
            missed,
            points,
        )
        best = np.inf
        for j in range(count):
            d2 = (hx - points[j, 0]) * (hx - points[j, 0]) + (hy - points[j, 1]) * (hy - points[j, 1])
            if d2 < best:
                best = d2
        if best < np.inf:
            score += math.exp(-best / score_sigma)
            lik -= best / likelihood_sigma
        else:
            lik += no_hit
    return score, lik


def scan_likelihood(
    maps: TiledMaps, poses: np.ndarray, ranges: np.ndarray, cos_a: np.ndarray, sin_a: np.ndarray, params
) -> tuple[np.ndarray, np.ndarray]:
    """(score, log-likelihood) of the scan at fixed poses, without matching."""
    out = np.empty((len(poses), 2))
    occ = int(round(params.occupied_threshold * LO_SCALE))
    r = np.ascontiguousarray(ranges, dtype=np.float64)
    maps.materialise_all()
    cos_a, sin_a = np.ascontiguousarray(cos_a, dtype=np.float64), np.ascontiguousarray(sin_a, dtype=np.float64)
    beams = np.empty((4, len(r)))
    for p, (x, y, th) in enumerate(np.asarray(poses, dtype=np.float64)):
        _rotate(float(th), r, cos_a, sin_a, beams)
        out[p] = _evaluate(
            maps.cells,
            maps.tables,
            p,
            int(maps.tile_origin[0]),
            int(maps.tile_origin[1]),
            maps.shift,
            maps.resolution,
            x,
            y,
            beams,
            occ,
            int(params.kernel),
            bool(params.free_check),
            float(params.same_surface) ** 2,
            bool(params.use_cell_mean),
            float(params.score_sigma),
            float(params.likelihood_sigma),
            float(params.null_likelihood),
        )
    return out[:, 0], out[:, 1]
