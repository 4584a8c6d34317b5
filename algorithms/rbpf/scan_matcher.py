"""GMapping's scan matcher, for every particle against its own map.

A beam endpoint is explained by the nearest occupied cell within `kernel`
cells whose neighbour one cell back towards the sensor is not occupied (so
a wall seen from its far side does not count, nor a cell deep inside a
thick wall); the distance d is measured
to the mean of the endpoints that made the cell occupied. Then

    score      = sum over explained beams of exp(-d^2 / score_sigma)
    likelihood = sum over beams of -d^2 / likelihood_sigma, or
                 null_likelihood / likelihood_sigma for an unexplained beam

(the exponent scales are GMapping's, which divides by sigma, not 2 sigma^2).
The pose is refined by hill climbing on the score: try +-x, +-y, +-theta
by the current step, move to the best, and halve the steps after a round
without gain; stop after `refinements` halvings once nothing improves.
Particles are independent and run in parallel; each one is written by one
thread only, so results do not depend on the thread count.

Four shortcuts change no bit of the result (`tests/test_rbpf_scan_matcher.py`
compares with the plain climb, `scan_likelihood._evaluate` pose by pose): a candidate pose
is given up once its score could not beat the best even if every
remaining beam added the most a beam can, 1; each beam remembers the
explaining points of the endpoint cells it fell in (`_ENTRIES`, enough for
every cell of the 3x3 block around its endpoint), since the climb's steps
are mostly smaller than a cell, so an endpoint landing in a remembered
cell reads no map; a candidate's exps are only taken when it may win, for
its score is first bounded from above by chords of exp (`_KNOTS`), which
rule out almost every losing candidate, and most lose; and a pose tried
before in the climb is not tried again, since it scored at most the best
then. Measured in tests/benchmarks/RESULTS.md ("Engine").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from .grid import CH_HITS, CH_LO, HITS_SHIFT, LO_SCALE, MEAN_BITS, MEAN_MASK, MEAN_STEPS, TiledMaps, slot_at

_SECTOR = math.sin(math.pi / 8)  # beam direction components below it round to 0
# A candidate whose score provably stays below the best by more than this
# is given up early (far above the rounding of a sum of a few hundred terms).
_SLACK = 1e-6
# Entries of a beam's cache: (ix + 5 iy) mod 16 differs between the cells
# of any 3x3 block, so the cells a round's moves and small turns reach
# around an endpoint never evict each other.
_ENTRIES = 16
_KNOTS = 1024  # chords of the bound on exp(-d^2 / score_sigma)
_NOTHING_PENDING = np.empty(0, np.int32)


@nb.njit(cache=True, inline="always")
def _awaits(pending, slot):
    """Whether the tile in `slot` still awaits a deferred fill; `pending` is
    empty when nothing does, which keeps the common case to one test."""
    return pending.shape[0] != 0 and pending[slot] >= 0


@nb.njit(cache=True)
def _rotate(th, r, cos_a, sin_a, beams):
    """The scan's beams seen at heading th: per beam the endpoint offset from
    the sensor (beams[0], beams[1]) and the step towards the sensor
    (beams[2], beams[3]). The neighbour towards the sensor is taken by the
    beam's direction rounded to one of 8: a fixed step back from the
    endpoint can slide along a wall that lies on a cell boundary and land on
    the wall itself."""
    c = math.cos(th)
    s = math.sin(th)
    for b in range(r.shape[0]):
        ca = c * cos_a[b] - s * sin_a[b]
        sa = s * cos_a[b] + c * sin_a[b]
        beams[0, b] = r[b] * ca
        beams[1, b] = r[b] * sa
        beams[2, b] = -1.0 if ca > _SECTOR else (1.0 if ca < -_SECTOR else 0.0)
        beams[3, b] = -1.0 if sa > _SECTOR else (1.0 if sa < -_SECTOR else 0.0)


@nb.njit(cache=True, inline="always")
def _explaining(
    cells,
    tables,
    p,
    tx0,
    ty0,
    shift,
    res,
    ix,
    iy,
    fx,
    fy,
    occ,
    kernel,
    margin,
    size,
    mask,
    free_check,
    same_surface2,
    use_mean,
    pending,
    wanted,
    missed,
    points,
):
    """Write into `points` the points that can explain an endpoint in cell
    (ix, iy) of particle p's map, whose step back towards the sensor is
    (fx, fy): the occupied cells within `kernel`, at the mean of their
    endpoints, that pass the free check; returns how many."""
    lx0 = ix & mask
    ly0 = iy & mask
    one_tile = margin <= lx0 < size - margin and margin <= ly0 < size - margin
    tile = slot_at(tables, p, tx0, ty0, shift, ix, iy) if one_tile else -1
    if tile >= 0 and _awaits(pending, tile):
        wanted[tile] = 1
        missed[p] = 1
    found = 0
    if one_tile and tile < 0:
        return found
    for dy in range(-kernel, kernel + 1):
        cy = iy + dy
        for dx in range(-kernel, kernel + 1):
            cx = ix + dx
            slot = tile if one_tile else slot_at(tables, p, tx0, ty0, shift, cx, cy)
            if slot < 0:
                continue
            if not one_tile and _awaits(pending, slot):  # one tile: tested above
                wanted[slot] = 1
                missed[p] = 1
            lx = cx & mask
            ly = cy & mask
            if cells[slot, ly, lx, CH_LO] <= occ:
                continue
            packed = cells[slot, ly, lx, CH_HITS]
            if use_mean and (packed >> HITS_SHIFT) > 0:
                mx = (cx + (((packed >> MEAN_BITS) & MEAN_MASK) + 0.5) / MEAN_STEPS) * res
                my = (cy + ((packed & MEAN_MASK) + 0.5) / MEAN_STEPS) * res
            else:
                mx = (cx + 0.5) * res
                my = (cy + 0.5) * res
            if free_check:
                bx = cx + fx
                by = cy + fy
                fslot = tile if one_tile else slot_at(tables, p, tx0, ty0, shift, bx, by)
                if not one_tile and fslot >= 0 and _awaits(pending, fslot):
                    wanted[fslot] = 1
                    missed[p] = 1
                if fslot >= 0 and cells[fslot, by & mask, bx & mask, CH_LO] > occ:
                    # Occupied in front: another surface, unless its endpoints
                    # lie right next to this cell's (one wall smeared over
                    # two cells, as when it runs along a cell boundary).
                    bp = cells[fslot, by & mask, bx & mask, CH_HITS]
                    if use_mean and (bp >> HITS_SHIFT) > 0:
                        ex = (bx + (((bp >> MEAN_BITS) & MEAN_MASK) + 0.5) / MEAN_STEPS) * res - mx
                        ey = (by + ((bp & MEAN_MASK) + 0.5) / MEAN_STEPS) * res - my
                    else:
                        ex = (bx + 0.5) * res - mx
                        ey = (by + 0.5) * res - my
                    if ex * ex + ey * ey > same_surface2:
                        continue
            points[found, 0] = mx
            points[found, 1] = my
            found += 1
    return found


@nb.njit(cache=True)
def _new_cache(n_beams, kernel):
    """An empty cache of each beam's neighbourhoods for `_distances`: per
    beam and entry the key (endpoint cell; its row and step back) and the
    points that can explain an endpoint in that cell."""
    keys = np.full((n_beams, _ENTRIES, 2), np.iinfo(np.int64).min, np.int64)
    count = np.zeros((n_beams, _ENTRIES), np.int64)
    points = np.empty((n_beams, _ENTRIES, (2 * kernel + 1) ** 2, 2))
    return keys, count, points


@nb.njit(cache=True)
def _distances(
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
    pending,
    wanted,
    missed,
    cache,
    bounds,
    beat,
    dist,
):
    """Per beam of `beams` (from `_rotate`) seen from (x, y), the least d^2
    to a point that can explain its endpoint in particle p's map (inf if
    none), into `dist`; returns the chords' bound on the score, or -inf
    once that bound shows the score cannot exceed `beat` (`dist` is then
    incomplete). A tile whose deferred fill is still pending
    (pending[slot] >= 0) is not read correctly: it is marked in `wanted`
    and the particle in `missed`, for the caller to fill the tiles and
    match the particle again. `cache` (from `_new_cache`) holds the
    neighbourhoods read before in this map."""
    size = 1 << shift
    mask = size - 1
    inv = 1.0 / res
    keys, count, points = cache
    margin = kernel + 1
    n = beams.shape[1]
    above = 0.0
    for b in range(n):
        if above + (n - b) < beat:  # each beam adds at most 1
            return -np.inf
        hx = x + beams[0, b]
        hy = y + beams[1, b]
        ix = int(math.floor(hx * inv))
        iy = int(math.floor(hy * inv))
        fx = int(beams[2, b])
        fy = int(beams[3, b])
        e = (ix + 5 * iy) & (_ENTRIES - 1)
        row = iy * 16 + (fx + 1) * 3 + fy + 1
        if keys[b, e, 0] != ix or keys[b, e, 1] != row:
            keys[b, e, 0] = ix
            keys[b, e, 1] = row
            count[b, e] = _explaining(
                cells,
                tables,
                p,
                tx0,
                ty0,
                shift,
                res,
                ix,
                iy,
                fx,
                fy,
                occ,
                kernel,
                margin,
                size,
                mask,
                free_check,
                same_surface2,
                use_mean,
                pending,
                wanted,
                missed,
                points[b, e],
            )
        best = np.inf
        for j in range(count[b, e]):
            d2 = (hx - points[b, e, j, 0]) * (hx - points[b, e, j, 0]) + (hy - points[b, e, j, 1]) * (
                hy - points[b, e, j, 1]
            )
            if d2 < best:
                best = d2
        dist[b] = best
        if best < np.inf:
            above += _above(bounds, best)
    return -np.inf if above < beat else above


@nb.njit(cache=True)
def _exp_bounds(kernel, res, score_sigma):
    """exp(-d2 / score_sigma) at evenly spaced d2 over the squared distances
    an explaining point can have (below 2 ((kernel + 1) res)^2), and the
    slopes between, for `_above`."""
    top = 2.0 * ((kernel + 1) * res) ** 2
    knots = np.empty(_KNOTS + 1)
    value = np.empty(_KNOTS + 1)
    slope = np.empty(_KNOTS)
    for j in range(_KNOTS + 1):
        knots[j] = top * j / _KNOTS
        value[j] = math.exp(-knots[j] / score_sigma)
    for j in range(_KNOTS):
        slope[j] = (value[j + 1] - value[j]) / (knots[j + 1] - knots[j])
    return knots, value, slope, _KNOTS / top


@nb.njit(cache=True, inline="always")
def _above(bounds, d2):
    """An upper bound on exp(-d2 / score_sigma): the chord between the
    knots around d2 lies above the convex curve."""
    knots, value, slope, scale = bounds
    j = int(d2 * scale)
    if j >= _KNOTS:  # beyond the last knot (by rounding): the curve only falls
        return value[_KNOTS]
    return value[j] + (d2 - knots[j]) * slope[j]


@nb.njit(cache=True)
def _score(dist, score_sigma):
    """`scan_likelihood._evaluate`'s score from the distances of `_distances` (the same
    terms in the same order)."""
    score = 0.0
    for b in range(dist.shape[0]):
        if dist[b] < np.inf:
            score += math.exp(-dist[b] / score_sigma)
    return score


@nb.njit(cache=True)
def _log_likelihood(dist, likelihood_sigma, null_likelihood):
    """`scan_likelihood._evaluate`'s log-likelihood from the distances of `_distances`."""
    lik = 0.0
    no_hit = null_likelihood / likelihood_sigma
    for b in range(dist.shape[0]):
        if dist[b] < np.inf:
            lik -= dist[b] / likelihood_sigma
        else:
            lik += no_hit
    return lik


@nb.njit(cache=True, inline="always")
def _seen(tried, ntried, x, y, th):
    for i in range(ntried):
        if tried[i, 0] == x and tried[i, 1] == y and tried[i, 2] == th:
            return True
    return False


@nb.njit(cache=True, inline="always")
def _note(tried, ntried, x, y, th):
    tried[ntried, 0] = x
    tried[ntried, 1] = y
    tried[ntried, 2] = th
    return ntried + 1


@nb.njit(cache=True, inline="always")
def _wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@nb.njit(cache=True)
def _climb(
    cells,
    tables,
    p,
    tx0,
    ty0,
    shift,
    res,
    x0,
    y0,
    th0,
    r,
    cos_a,
    sin_a,
    occ,
    kernel,
    free_check,
    same_surface2,
    use_mean,
    score_sigma,
    linear_step,
    angular_step,
    refinements,
    max_rounds,
    pending,
    wanted,
    missed,
    cache,
    bounds,
    dist,
):
    """GMapping's ScanMatcher::optimize: best pose and its score (given up
    once the particle has read a pending tile: it is matched again)."""
    x, y, th = x0, y0, th0
    # The beams at the current heading, and at a candidate's when it turns.
    here = np.empty((4, r.shape[0]))
    turned = np.empty((4, r.shape[0]))
    _rotate(th, r, cos_a, sin_a, here)
    _distances(
        cells,
        tables,
        p,
        tx0,
        ty0,
        shift,
        res,
        x,
        y,
        here,
        occ,
        kernel,
        free_check,
        same_surface2,
        use_mean,
        pending,
        wanted,
        missed,
        cache,
        bounds,
        -np.inf,
        dist,
    )
    current = _score(dist, score_sigma)
    best = -1.0
    ld = linear_step
    ad = angular_step
    halvings = 0
    rounds = 0
    # The move back to where the last round came from, at the same step,
    # returns to a pose known to score lower: it is not evaluated again.
    undo = -1
    # Nor is any pose tried before: it scored at most `current` then, and
    # `current` only grows.
    tried = np.empty((6 * max_rounds + 1, 3))
    ntried = _note(tried, 0, x, y, th)
    while True:
        if best >= current:
            halvings += 1
            ld *= 0.5
            ad *= 0.5
            undo = -1
        best = current
        bx, by, bth = x, y, th
        taken = -1
        for move in range(6):
            if move == undo:
                continue
            cx, cy, cth = x, y, th
            if move == 0:
                cx += ld
            elif move == 1:
                cx -= ld
            elif move == 2:
                cy -= ld
            elif move == 3:
                cy += ld
            elif move == 4:
                cth += ad
            else:
                cth -= ad
            if _seen(tried, ntried, cx, cy, cth):
                continue
            ntried = _note(tried, ntried, cx, cy, cth)
            beams = here
            if move >= 4:
                _rotate(cth, r, cos_a, sin_a, turned)
                beams = turned
            beat = current - _SLACK
            above = _distances(
                cells,
                tables,
                p,
                tx0,
                ty0,
                shift,
                res,
                cx,
                cy,
                beams,
                occ,
                kernel,
                free_check,
                same_surface2,
                use_mean,
                pending,
                wanted,
                missed,
                cache,
                bounds,
                beat,
                dist,
            )
            # The exps only for a candidate the bound cannot rule out.
            if above >= beat:
                sc = _score(dist, score_sigma)
                if sc > current:
                    current = sc
                    bx, by, bth = cx, cy, cth
                    taken = move
        if taken >= 4:
            _rotate(bth, r, cos_a, sin_a, here)
        x, y, th = bx, by, bth
        undo = taken ^ 1 if taken >= 0 else -1
        rounds += 1
        if not (current > best or halvings < refinements) or rounds >= max_rounds or missed[p]:
            break
    return x, y, _wrap(th), best, rounds


@nb.njit(cache=True, parallel=True)
def _match_all(
    cells,
    tables,
    tx0,
    ty0,
    shift,
    res,
    poses,
    r,
    cos_a,
    sin_a,
    occ,
    kernel,
    free_check,
    same_surface2,
    use_mean,
    score_sigma,
    likelihood_sigma,
    null_likelihood,
    linear_step,
    angular_step,
    refinements,
    max_rounds,
    min_score,
    out,
    which,
    pending,
    wanted,
    missed,
):
    bounds = _exp_bounds(kernel, res, score_sigma)
    for i in nb.prange(which.shape[0]):
        p = which[i]
        cache = _new_cache(r.shape[0], kernel)
        dist = np.empty(r.shape[0])
        x, y, th, sc, rounds = _climb(
            cells,
            tables,
            p,
            tx0,
            ty0,
            shift,
            res,
            poses[p, 0],
            poses[p, 1],
            poses[p, 2],
            r,
            cos_a,
            sin_a,
            occ,
            kernel,
            free_check,
            same_surface2,
            use_mean,
            score_sigma,
            linear_step,
            angular_step,
            refinements,
            max_rounds,
            pending,
            wanted,
            missed,
            cache,
            bounds,
            dist,
        )
        matched = sc > min_score
        if not matched:
            x, y, th = poses[p, 0], poses[p, 1], poses[p, 2]
        beams = np.empty((4, r.shape[0]))
        _rotate(th, r, cos_a, sin_a, beams)
        _distances(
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
            pending,
            wanted,
            missed,
            cache,
            bounds,
            -np.inf,
            dist,
        )
        lik = _log_likelihood(dist, likelihood_sigma, null_likelihood)
        out[p, 0] = x
        out[p, 1] = y
        out[p, 2] = th
        out[p, 3] = sc
        out[p, 4] = lik
        out[p, 5] = 1.0 if matched else 0.0
        out[p, 6] = rounds


@dataclass
class MatchResult:
    """Per particle: the pose (matched where the score exceeds
    `min_score`, else the input pose), the matching score, the scan
    log-likelihood at that pose, whether matching succeeded, and the
    hill-climbing rounds it took."""

    poses: np.ndarray
    score: np.ndarray
    log_likelihood: np.ndarray
    matched: np.ndarray
    rounds: np.ndarray


def match_scan(
    maps: TiledMaps, poses: np.ndarray, ranges: np.ndarray, cos_a: np.ndarray, sin_a: np.ndarray, params
) -> MatchResult:
    """Refine poses[p] (N, 3) of every particle against its own map with the
    beams (ranges, cos, sin of their angles) that end on something.
    Particles that read tiles still awaiting a deferred fill are matched
    again once those are filled (matching is per particle, so the result is
    what it would have been with every fill done beforehand)."""
    out = np.empty((len(poses), 7))
    occ = int(round(params.occupied_threshold * LO_SCALE))
    poses = np.ascontiguousarray(poses, dtype=np.float64)
    which = np.arange(len(poses))
    pending = maps.pending if maps.has_pending() else _NOTHING_PENDING
    while len(which):
        wanted = np.zeros(maps.capacity if len(pending) else 0, np.uint8)
        missed = np.zeros(len(poses), np.uint8)
        _match_all(
            maps.cells,
            maps.tables,
            int(maps.tile_origin[0]),
            int(maps.tile_origin[1]),
            maps.shift,
            maps.resolution,
            poses,
            np.ascontiguousarray(ranges, dtype=np.float64),
            np.ascontiguousarray(cos_a),
            np.ascontiguousarray(sin_a),
            occ,
            int(params.kernel),
            bool(params.free_check),
            float(params.same_surface) ** 2,
            bool(params.use_cell_mean),
            float(params.score_sigma),
            float(params.likelihood_sigma),
            float(params.null_likelihood),
            float(params.linear_step),
            float(params.angular_step),
            int(params.refinements),
            int(params.max_rounds),
            float(params.min_score),
            out,
            which,
            pending,
            wanted,
            missed,
        )
        which = np.flatnonzero(missed)
        if len(which):
            maps.materialise(np.flatnonzero(wanted))
    return MatchResult(
        poses=out[:, :3].copy(),
        score=out[:, 3].copy(),
        log_likelihood=out[:, 4].copy(),
        matched=out[:, 5] > 0.5,
        rounds=out[:, 6].astype(np.int64),
    )
