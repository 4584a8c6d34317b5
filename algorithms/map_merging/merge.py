"""relativePose: the rigid transform between two occupancy maps, by Hough
spectra and Hough peak matching (Carpin 2008; Saeedi et al. 2014), with an
uncertainty and a verdict.

Given maps a and b, each in its own frame, find T = (x, y, theta) such that
a point p_b of b's frame lies at T (+) p_b in a's frame:
1. rotation candidates: local maxima of the circular cross-correlation of
   the two Hough spectra; each candidate phi also yields phi + pi, since
   the spectra are pi-periodic;
2. per rotation, translation candidates: along the strongest Hough
   directions n_k (peaks of the product of the two spectra; the x and y
   axes with `translation="projections"`, i.e. the X/Y projection method)
   the rho profiles of a and of rotated b are cross-correlated, and every
   correlation peak is an offset d_k = n_k . t. Each pair of offsets of the
   two leading directions gives a t; the pairs that put most of b's walls
   on a's walls (and fewest on a's free space) are kept and refined by the
   weighted least squares (sum w n n') t = sum w d n over the directions
   with an offset near the prediction;
3. every hypothesis is scored by the acceptance index
   omega = agree / (agree + disagree) over the cells known in both maps;
4. the best few distinct hypotheses are refined by point-to-line
   Gauss-Newton against a's walls and scored again;
5. success: omega of the best at least `acceptance_threshold`, enough
   occupied cells agreeing, and enough of them: the share of the walls in
   the overlap that the other map confirms within a cell (free-free
   agreements, which dominate any overlap and agree under many wrong
   transforms, left out) at least `min_wall_agreement`; and the consistency
   check between the best hypotheses: every distinct rival must disagree
   at least `rival_ratio` times as much as the best (1 - omega). Two
   different transforms that
   explain the maps about equally well mean the maps are ambiguous (e.g.
   symmetric, or a street of identical houses) or do not overlap at all.
   On success the best is refined once more on the maps' own, finer,
   lattice; a transform whose covariance (below) exceeds
   `max_sd_translation` or `max_sd_rotation` is no success either.

Covariance, i.e. delta^{ab} of the seed's Algorithm 1 (a *reconstruction*:
the seed names the uncertain transform but not how it is obtained):
- "alignment": the point-to-line information matrix at the final
  transform, sum J'J / sigma^2 with J = (n', n' dRp/dtheta) per matched
  cell, n a's wall normal there and sigma^2 the residual variance measured
  there; its inverse times `correlation_cells`, because neighbouring cells
  of one wall do not err independently. Its translation block is the
  notes' sigma^2 (sum w n n')^-1 with one normal per matched cell, and the
  rotation is estimated jointly with it. Plus the lattice's own limit: a
  wall is known to a cell, sd resolution / sqrt(12) across it, and the
  rotation to that over the spread of b's walls.
- "jackknife" (default): "alignment" plus the block-jackknife covariance of
  the same fit (the matched cells cut into `jackknife_block` squares, dealt
  into `jackknife_folds` folds, the fit repeated without each fold). The
  information matrix only sees how sharply the walls pin the transform;
  maps built by two filters are also bent differently, which shows up as
  different parts of the overlap preferring different transforms, and that
  is what the jackknife measures.
- "hough": the notes' reading taken literally: rotation variance from the
  width of the spectrum-correlation peak (curvature of its logarithm),
  offset variances from the widths of the rho-correlation peaks, combined
  as (sum n n' / sd_k^2)^-1 about the overlap and moved to b's origin with
  the rotation's lever arm. Peak widths say how blurred the spectra are,
  not how well a peak is located, so this one is far too wide (see the
  benchmark).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from scipy import signal

from mrslam.algorithms.rbpf import DenseGrid
from mrslam.core.se2 import between, wrap

from .alignment import AcceptanceIndex, Agreement, Fit, WallTarget
from .hough import (
    FREE,
    OCCUPIED,
    HoughTransform,
    OccupancyImage,
    circular_cross_correlation,
    circular_peaks,
    hough_transform,
    occupancy_image,
    parabolic_offset,
)

TRANSLATION_METHODS = ("hough_peaks", "projections")
COVARIANCE_METHODS = ("jackknife", "alignment", "hough")


@dataclass(frozen=True)
class MergeParams:
    resolution: float = 0.1  # merge lattice [m], a multiple of the maps'
    occupied_threshold: float = 0.0  # log-odds above: occupied
    free_threshold: float = -0.15  # log-odds below: free (see hough.occupancy_image)
    n_theta: int = 360  # Hough bins over [0, pi)
    rotation_candidates: int = 4  # spectrum-correlation peaks tried (x2 for phi + pi)
    translation: str = "hough_peaks"  # or "projections" (X/Y projections)
    directions: int = 6  # Hough directions used for the translation
    offset_candidates: int = 24  # rho-correlation peaks kept per direction
    translation_candidates: int = 12  # per rotation, scored by the acceptance index
    profile_smoothing: float = 1.0  # Gaussian sd [bins] of the rho profiles
    refine_best: int = 3  # distinct hypotheses refined before the verdict
    fine_refinement: bool = True  # on success, refine again on the maps' lattice
    # Verdict.
    acceptance_threshold: float = 0.9
    min_agreeing_occupied: int = 100  # occupied cells of b on occupied cells of a (10 m of wall)
    min_overlap_fraction: float = 0.15  # ... and this share of the smaller map's occupied cells
    min_wall_agreement: float = 0.45  # share of the overlap's walls the other map confirms
    rival_ratio: float = 2.0  # a distinct rival must disagree this many times more
    distinct_translation: float = 0.5  # [m]: hypotheses further apart are rivals
    distinct_rotation: float = 0.17  # [rad]
    max_sd_translation: float = 0.5  # [m]: a transform this uncertain is no merge
    max_sd_rotation: float = 0.09  # [rad] (5 degrees)
    # Uncertainty.
    covariance: str = "jackknife"  # or "alignment", "hough" (see the module docstring)
    jackknife_folds: int = 8
    jackknife_block: float = 2.0  # [m]
    correlation_cells: float = 10.0  # "alignment" (and the floor of "jackknife"): variance inflation
    min_sd: float = 0.25  # "hough": floor of each sd [merge cells]

    def __post_init__(self):
        if self.translation not in TRANSLATION_METHODS:
            raise ValueError(f"translation must be one of {TRANSLATION_METHODS}, got {self.translation!r}")
        if self.covariance not in COVARIANCE_METHODS:
            raise ValueError(f"covariance must be one of {COVARIANCE_METHODS}, got {self.covariance!r}")
        if not 0.0 < self.acceptance_threshold <= 1.0:
            raise ValueError(f"acceptance_threshold must be in (0, 1], got {self.acceptance_threshold}")
        if (
            self.n_theta < 8
            or self.directions < 2
            or min(self.rotation_candidates, self.offset_candidates, self.translation_candidates) < 1
        ):
            raise ValueError("need n_theta >= 8, directions >= 2 and at least one candidate of each kind")
        if self.rival_ratio < 1.0:
            raise ValueError(f"rival_ratio must be >= 1, got {self.rival_ratio}")


@dataclass
class Hypothesis:
    transform: np.ndarray  # (x, y, theta) of b's frame in a's frame
    score: Agreement | None = None
    rotation_sd: float = np.inf  # width of the spectrum-correlation peak [rad]
    offset_sd: np.ndarray = field(default_factory=lambda: np.zeros(0))  # rho-peak widths [m]
    normals: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    fit: Fit | None = None  # the wall fit that refined it, if any

    @property
    def acceptance(self) -> float:
        return self.score.acceptance if self.score else 0.0

    @property
    def agreeing_occupied(self) -> int:
        return self.score.agreeing_occupied if self.score else 0


@dataclass
class MergeResult:
    transform: np.ndarray  # (x, y, theta): p_a = transform (+) p_b
    covariance: np.ndarray  # (3, 3), order x, y, theta
    success: bool
    acceptance: float
    reason: str
    hypotheses: list[Hypothesis]  # scored, best first
    covariances: dict[str, np.ndarray] = field(default_factory=dict)  # every method's, for comparison
    verdict_acceptance: float = 0.0  # the best's omega when judged (before the fine polish)

    @property
    def best(self) -> Hypothesis | None:
        return self.hypotheses[0] if self.hypotheses else None


def relative_pose(
    map_a: DenseGrid, map_b: DenseGrid, params: MergeParams | None = None, carried: Sequence[np.ndarray] = ()
) -> MergeResult:
    """The transform of map b's frame into map a's frame, its covariance and
    whether it can be trusted (see the module docstring). `carried`: more
    transforms to score beside the search's own hypotheses (a caller's from
    earlier attempts on the same two frames, `carried_forward`); they go
    through the same refinement and verdict."""
    p = params or MergeParams()
    img_a = occupancy_image(map_a, p.resolution, p.occupied_threshold, p.free_threshold)
    img_b = occupancy_image(map_b, p.resolution, p.occupied_threshold, p.free_threshold)
    pts_a, pts_b = img_a.occupied_points(), img_b.occupied_points()
    if min(len(pts_a), len(pts_b)) < max(2 * p.directions, p.min_agreeing_occupied):
        return _failure(f"too few occupied cells ({len(pts_a)}, {len(pts_b)})")
    # Steps 1-2: hypotheses from the Hough transforms.
    hyps = _hypotheses(img_a, pts_a, pts_b, p) + [Hypothesis(np.array(c, float)) for c in carried]
    if not hyps:
        return _failure("no translation hypothesis")
    # Steps 3-4: acceptance index, refinement of the best few, again.
    need = _need(pts_a, pts_b, p)
    score = AcceptanceIndex(img_a, img_b)
    for h in hyps:
        h.score = score(h.transform)
    hyps = _dedupe(_rank(hyps, need), p)
    walls = WallTarget(img_a)
    for k, h in enumerate(hyps[: p.refine_best]):
        fit = walls.fit(pts_b, h.transform)
        if fit.matched >= 3 and _close(fit.transform, h.transform, 5 * p.resolution, 0.1):
            refined = replace(h, transform=fit.transform, score=score(fit.transform), fit=fit)
            if refined.acceptance >= h.acceptance - 0.01:
                hyps[k] = refined
    hyps = _dedupe(_rank(hyps, need), p)
    # Step 5: the verdict, the final polish on the maps' own lattice, and
    # the uncertainty (itself part of the verdict).
    success, reason = _verdict(hyps[0], hyps, need, p)
    judged = hyps[0].acceptance
    if success and p.fine_refinement and map_a.resolution < p.resolution:
        fine = _fine_fit(map_a, map_b, hyps[0].transform, p)
        if fine is not None:
            hyps[0] = replace(hyps[0], transform=fine.transform, score=score(fine.transform), fit=fine)
    best = hyps[0]
    fit = best.fit or walls.fit(pts_b, best.transform, iterations=1, radius_cells=1.0)
    floor = _lattice_floor(map_a.resolution, pts_b)
    covs = {"hough": _hough_covariance(best, pts_b, p), "alignment": _alignment_covariance(fit, p) + floor}
    covs["jackknife"] = covs["alignment"] + walls.jackknife(pts_b, best.transform, p.jackknife_folds, p.jackknife_block)
    cov = covs[p.covariance]
    sd = np.sqrt(np.diag(cov))
    if success and not (
        np.all(np.isfinite(sd)) and max(sd[0], sd[1]) <= p.max_sd_translation and sd[2] <= p.max_sd_rotation
    ):
        success, reason = False, f"too uncertain: sd {np.round(sd, 3).tolist()}"
    return MergeResult(
        transform=best.transform.copy(),
        covariance=cov,
        success=success,
        acceptance=best.acceptance,
        reason=reason,
        hypotheses=hyps,
        covariances=covs,
        verdict_acceptance=judged,
    )


@dataclass(frozen=True)
class Evidence:
    """What the maps say about one transform: its scores and whether they
    would pass the verdict's evidence checks (acceptance index, agreeing
    walls, their share), rivals aside."""

    transform: np.ndarray
    acceptance: float
    agreeing_occupied: int
    wall_agreement: float
    need: int
    sufficient: bool
    walls_confirmed: int = 0
    walls_contradicted: int = 0


def evidence_at(map_a: DenseGrid, map_b: DenseGrid, transform, params: MergeParams | None = None) -> Evidence:
    """The evidence for `transform` (e.g. the true one, to tell a missed
    merge from a refusal the maps justify): scored as given and after the
    wall fit started from it, the better of the two."""
    p = params or MergeParams()
    img_a = occupancy_image(map_a, p.resolution, p.occupied_threshold, p.free_threshold)
    img_b = occupancy_image(map_b, p.resolution, p.occupied_threshold, p.free_threshold)
    pts_a, pts_b = img_a.occupied_points(), img_b.occupied_points()
    transform = np.asarray(transform, float)
    if min(len(pts_a), len(pts_b)) == 0:
        return Evidence(transform, 0.0, 0, 0.0, p.min_agreeing_occupied, False)
    need = _need(pts_a, pts_b, p)
    score = AcceptanceIndex(img_a, img_b)
    candidates = [Hypothesis(transform=transform.copy(), score=score(transform))]
    fit = WallTarget(img_a).fit(pts_b, transform)
    if fit.matched >= 3:
        candidates.append(Hypothesis(transform=fit.transform, score=score(fit.transform)))
    best = _rank(candidates, need)[0]
    ok = _sufficient(best, need, p)[0]
    sc = best.score
    assert sc is not None  # every candidate was scored
    return Evidence(
        best.transform,
        best.acceptance,
        best.agreeing_occupied,
        sc.wall_agreement,
        need,
        ok,
        sc.walls_confirmed,
        sc.walls_contradicted,
    )


def recheck(map_a: DenseGrid, map_b: DenseGrid, transform, search: MergeResult, params: MergeParams) -> Evidence | None:
    """`transform` (a pending candidate's) scored on the current maps, as
    the verdict would score it: its evidence when that passes the evidence
    checks and no distinct hypothesis of this attempt's own `search`
    rivals it; None otherwise (docs/methods.md, "Merge safeguard")."""
    ev = evidence_at(map_a, map_b, transform, params)
    if not ev.sufficient:
        return None
    rival = next(iter(distinct(search.hypotheses, ev.transform, ev.need, params)), None)
    if rival is not None and rivals(ev.acceptance, rival.acceptance, params.rival_ratio):
        return None
    return ev


def _hypotheses(img_a: OccupancyImage, pts_a: np.ndarray, pts_b: np.ndarray, p: MergeParams) -> list[Hypothesis]:
    rho_max = float(max(np.hypot(*pts_a.T).max(), np.hypot(*pts_b.T).max())) + 2 * p.resolution
    ht_a = hough_transform(pts_a, p.n_theta, p.resolution, rho_max)
    ht_b = hough_transform(pts_b, p.n_theta, p.resolution, rho_max)
    overlap = OccupiedOverlap(img_a, pts_b)
    hyps: list[Hypothesis] = []
    for k, rot_sd in _rotation_candidates(ht_a, ht_b, p):
        hyps += _translation_hypotheses(ht_a, ht_b.rotated(k), k * np.pi / p.n_theta, rot_sd, overlap, p)
    return hyps


def carried_forward(result: MergeResult, count: int) -> list[np.ndarray]:
    """The transforms of `result`'s best `count` hypotheses, to carry into
    the next attempt on the same two frames (`relative_pose(carried=)`)."""
    return [h.transform.copy() for h in result.hypotheses[:count]]


def _failure(reason: str) -> MergeResult:
    return MergeResult(
        transform=np.zeros(3),
        covariance=np.diag([np.inf] * 3),
        success=False,
        acceptance=0.0,
        reason=reason,
        hypotheses=[],
    )


def _close(t, u, dist: float, angle: float) -> bool:
    return bool(np.hypot(t[0] - u[0], t[1] - u[1]) <= dist and abs(wrap(t[2] - u[2])) <= angle)


# ---------------------------------------------------------------- rotation


def _rotation_candidates(ht_a: HoughTransform, ht_b: HoughTransform, p: MergeParams):
    """(k, width [rad] of the correlation peak) for rotations phi = k pi /
    n_theta at the best spectrum-correlation peaks, k in [0, 2 n_theta)."""
    n = p.n_theta
    cc = circular_cross_correlation(ht_a.spectrum, ht_b.spectrum)
    step = np.pi / n
    out = []
    for k in circular_peaks(cc, p.rotation_candidates, max(int(round(np.radians(5.0) / step)), 1)):
        y = cc[[(k - 1) % n, k, (k + 1) % n]]
        width = _peak_width(np.log(np.maximum(y, 1e-12 * max(y.max(), 1e-300))), step)
        out += [(int(k), width), (int(k) + n, width)]
    return out


def _peak_width(log_y: np.ndarray, step: float) -> float:
    """sd of a Gaussian through three samples of its logarithm."""
    curv = log_y[0] - 2.0 * log_y[1] + log_y[2]
    return float(step / np.sqrt(-curv)) if curv < 0 else float(step * 3.0)


# ---------------------------------------------------------------- translation


@dataclass
class _Offsets:
    """Correlation of one direction's rho profiles: candidate offsets
    d = n . t [m], their heights and widths [m], and the curve itself."""

    normal: np.ndarray
    d: np.ndarray
    height: np.ndarray
    width: np.ndarray
    curve: np.ndarray
    lag0: int  # curve index of offset 0
    step: float

    def support(self, offsets: np.ndarray) -> np.ndarray:
        """Correlation at arbitrary offsets (linear interpolation)."""
        x = offsets / self.step + self.lag0
        return np.interp(x, np.arange(len(self.curve)), self.curve, left=0.0, right=0.0)


def _directions(ht_a: HoughTransform, ht_rb: HoughTransform, p: MergeParams) -> np.ndarray:
    n = ht_a.n_theta
    if p.translation == "projections":
        return np.array([0, n // 2])
    sep = max(int(round(np.radians(15.0) / (np.pi / n))), 1)
    return circular_peaks(ht_a.spectrum * ht_rb.spectrum, p.directions, sep)


def _offsets(ht_a: HoughTransform, ht_rb: HoughTransform, j: int, p: MergeParams) -> _Offsets:
    theta = ht_a.thetas[j]
    normal = np.array([np.cos(theta), np.sin(theta)])
    a = ht_a.profile(j, p.profile_smoothing)
    b = ht_rb.profile(j, p.profile_smoothing)
    norm = np.sqrt(np.dot(a, a) * np.dot(b, b))
    empty = np.zeros(0)
    if norm == 0:
        return _Offsets(normal, empty, empty, empty, np.zeros(1), 0, p.resolution)
    # Points of b rotated onto a lie at rho_a = rho_b + n . t: the lag of the
    # correlation peak is the offset in bins.
    c = signal.correlate(a, b, mode="full", method="fft") / norm
    lag0 = len(b) - 1
    peaks, props = signal.find_peaks(c, distance=max(int(round(0.3 / p.resolution)), 1), height=0.0)
    order = np.argsort(-props["peak_heights"])[: p.offset_candidates]
    d, h, w = [], [], []
    for k in peaks[order]:
        y = c[[max(k - 1, 0), k, min(k + 1, len(c) - 1)]]
        off, _ = parabolic_offset(*y)
        d.append((k - lag0 + off) * p.resolution)
        h.append(c[k])
        w.append(_peak_width(np.log(np.maximum(y, 1e-9)), p.resolution))
    return _Offsets(normal, np.array(d), np.array(h), np.array(w), c, lag0, p.resolution)


def _translation_hypotheses(
    ht_a: HoughTransform, ht_rb: HoughTransform, phi: float, rot_sd: float, overlap: OccupiedOverlap, p: MergeParams
) -> list[Hypothesis]:
    dirs = [_offsets(ht_a, ht_rb, j, p) for j in _directions(ht_a, ht_rb, p)]
    dirs = [o for o in dirs if len(o.d)]
    if len(dirs) < 2:
        return []
    # t is pinned by the strongest direction and the next one at least 30
    # degrees from parallel to it.
    first = dirs[0]
    second = next(
        (o for o in dirs[1:] if abs(first.normal[0] * o.normal[1] - first.normal[1] * o.normal[0]) > 0.5), None
    )
    if second is None:
        return []
    pair = np.array([first.normal, second.normal])
    d1, d2 = np.meshgrid(first.d, second.d, indexing="ij")
    ts = np.linalg.solve(pair, np.stack([d1.ravel(), d2.ravel()])).T  # (M^2, 2)
    # With partial overlap of repetitive buildings the right offset is often
    # not the highest correlation peak of a direction: every pair is
    # screened by where b's walls land in a, and the best go on.
    keep = np.argsort(-overlap(phi, ts), kind="stable")[: p.translation_candidates]
    out = []
    for t in ts[keep]:
        row_list, rhs_list, sd_list = [], [], []
        for o in dirs:
            pred = o.normal @ t
            i = int(np.argmin(np.abs(o.d - pred)))
            if abs(o.d[i] - pred) <= 2.0 * p.resolution:
                row_list.append(o.normal)
                rhs_list.append(o.d[i])
                sd_list.append(o.width[i])
        rows, rhs, sds = np.array(row_list), np.array(rhs_list), np.array(sd_list)
        if len(rows) >= 2:
            wts = 1.0 / np.maximum(sds, 1e-6) ** 2
            info = (rows * wts[:, None]).T @ rows
            if np.linalg.cond(info) < 1e6:
                t = np.linalg.solve(info, (rows * (wts * rhs)[:, None]).sum(axis=0))
        out.append(
            Hypothesis(transform=np.array([t[0], t[1], wrap(phi)]), rotation_sd=rot_sd, offset_sd=sds, normals=rows)
        )
    return out


class OccupiedOverlap:
    """Quick screen of many translations for one rotation: b's occupied
    cells that land on (or next to) an occupied cell of a, minus those that
    land on free cells of a."""

    def __init__(self, img_a: OccupancyImage, pts_b: np.ndarray, max_points: int = 1500):
        from scipy import ndimage

        occ = img_a.state == OCCUPIED
        self.value = np.where(ndimage.binary_dilation(occ), 1, np.where(img_a.state == FREE, -1, 0)).astype(np.int8)
        self.img = img_a
        # An even subsample ranks translations as well as all cells do.
        self.pts_b = pts_b[:: max(len(pts_b) // max_points, 1)]

    def __call__(self, phi: float, ts: np.ndarray) -> np.ndarray:
        c, s = np.cos(phi), np.sin(phi)
        rp = self.pts_b @ np.array([[c, s], [-s, c]])
        res, (ox, oy) = self.img.resolution, self.img.origin
        h, w = self.value.shape
        col = np.floor((rp[None, :, 0] + ts[:, None, 0] - ox) / res).astype(np.int32)
        row = np.floor((rp[None, :, 1] + ts[:, None, 1] - oy) / res).astype(np.int32)
        inside = (col >= 0) & (col < w) & (row >= 0) & (row < h)
        flat = np.where(inside, row * w + col, 0)
        v = np.take(self.value.ravel(), flat) * inside
        return v.sum(axis=1, dtype=np.int64)


# ---------------------------------------------------------------- verdict


def _need(pts_a: np.ndarray, pts_b: np.ndarray, p: MergeParams) -> int:
    """Agreeing occupied cells a hypothesis needs: `min_agreeing_occupied`
    and `min_overlap_fraction` of the smaller map's occupied cells."""
    return max(p.min_agreeing_occupied, int(np.ceil(p.min_overlap_fraction * min(len(pts_a), len(pts_b)))))


DISAGREEMENT_FLOOR = 0.005  # a perfect best would make any rival ratio vacuous


def rivals(best_acceptance: float, other_acceptance: float, ratio: float) -> bool:
    """Whether a distinct hypothesis explains the maps about as well as the
    best: it disagrees less than `ratio` times the best's disagreement."""
    return (1.0 - other_acceptance) < ratio * max(1.0 - best_acceptance, DISAGREEMENT_FLOOR)


def distinct(hyps: list[Hypothesis], transform, need: int, p: MergeParams) -> list[Hypothesis]:
    """The hypotheses with enough agreeing walls that are not `transform`
    (beyond `distinct_translation` or `distinct_rotation` of it)."""
    return [
        h
        for h in hyps
        if h.agreeing_occupied >= need
        and not _close(h.transform, transform, p.distinct_translation, p.distinct_rotation)
    ]


def _rank(hyps: list[Hypothesis], need: int) -> list[Hypothesis]:
    """Best first: hypotheses with less than `need` agreeing occupied cells
    go last, whatever their acceptance index (a sliver of overlap agrees
    easily, and could never be accepted)."""
    return sorted(hyps, key=lambda h: (h.agreeing_occupied >= need, h.acceptance), reverse=True)


def _dedupe(hyps: list[Hypothesis], p: MergeParams) -> list[Hypothesis]:
    """Drop hypotheses within a cell and a rotation bin of a better one."""
    out: list[Hypothesis] = []
    for h in hyps:
        if not any(_close(h.transform, g.transform, p.resolution, np.pi / p.n_theta) for g in out):
            out.append(h)
    return out


def _sufficient(best: Hypothesis, need: int, p: MergeParams) -> tuple[bool, str]:
    if best.acceptance < p.acceptance_threshold:
        return False, f"acceptance index {best.acceptance:.3f} below {p.acceptance_threshold}"
    if best.agreeing_occupied < need:
        return False, f"{best.agreeing_occupied} agreeing occupied cells, need {need}"
    assert best.score is not None  # else its acceptance would be 0
    if best.score.wall_agreement < p.min_wall_agreement:
        return False, (
            f"only {best.score.wall_agreement:.2f} of the walls in the overlap agree (need {p.min_wall_agreement})"
        )
    return True, ""


def _verdict(best: Hypothesis, hyps: list[Hypothesis], need: int, p: MergeParams) -> tuple[bool, str]:
    ok, reason = _sufficient(best, need, p)
    if not ok:
        return False, reason
    rival = next(iter(distinct(hyps[1:], best.transform, need, p)), None)
    if rival is not None and rivals(best.acceptance, rival.acceptance, p.rival_ratio):
        return False, (f"ambiguous: a distinct hypothesis scores {rival.acceptance:.3f} against {best.acceptance:.3f}")
    return True, f"acceptance index {best.acceptance:.3f}"


def _fine_fit(map_a: DenseGrid, map_b: DenseGrid, transform, p: MergeParams):
    res = map_a.resolution
    fa = occupancy_image(map_a, res, p.occupied_threshold, p.free_threshold)
    fb = occupancy_image(map_b, res, p.occupied_threshold, p.free_threshold)
    fit = WallTarget(fa).fit(fb.occupied_points(), transform, radius_cells=2.0 * p.resolution / res)
    if fit.matched < 3 or not _close(fit.transform, transform, p.resolution, 0.05):
        return None
    return fit


# ---------------------------------------------------------------- uncertainty


def _lattice_floor(resolution: float, pts_b: np.ndarray) -> np.ndarray:
    """What the maps' lattice itself leaves open: a wall is only known to
    within a cell, sd resolution / sqrt(12) across it, and the rotation to
    that over the spread of b's walls."""
    q = resolution / np.sqrt(12.0)
    spread = float(np.sqrt(np.mean(np.sum((pts_b - pts_b.mean(axis=0)) ** 2, axis=1))))
    return np.diag([q * q, q * q, (q / max(spread, 1.0)) ** 2])


def _alignment_covariance(fit, p: MergeParams) -> np.ndarray:
    if fit.matched < 3 or np.linalg.cond(fit.information) > 1e12:
        return np.diag([np.inf] * 3)
    return p.correlation_cells * np.linalg.inv(fit.information)


def _hough_covariance(h: Hypothesis, pts_b: np.ndarray, p: MergeParams) -> np.ndarray:
    floor = p.min_sd * p.resolution
    spread = float(np.sqrt(np.mean(np.sum((pts_b - pts_b.mean(axis=0)) ** 2, axis=1))))
    sd_rot = max(h.rotation_sd, floor / max(spread, 1.0))
    if len(h.normals) >= 2:
        sds = np.maximum(h.offset_sd, floor)
        info = (h.normals / sds[:, None] ** 2).T @ h.normals
        cov_t = np.linalg.inv(info) if np.linalg.cond(info) < 1e8 else np.diag([np.inf, np.inf])
    else:
        cov_t = np.diag([np.inf, np.inf])
    # The offsets pin the overlap, not b's origin: a rotation error about
    # the centroid c moves the origin by -J R c dtheta.
    c, s = np.cos(h.transform[2]), np.sin(h.transform[2])
    centroid = np.array([[c, -s], [s, c]]) @ pts_b.mean(axis=0)
    g = np.eye(3)
    g[:2, 2] = [centroid[1], -centroid[0]]
    inner = np.zeros((3, 3))
    inner[:2, :2] = cov_t
    inner[2, 2] = sd_rot**2
    return g @ inner @ g.T


def transform_error(estimate, truth) -> tuple[float, float]:
    """Translation [m] and |rotation| [rad] of `estimate` relative to `truth`."""
    e = between(np.asarray(truth, float), np.asarray(estimate, float))
    return float(np.hypot(e[0], e[1])), float(abs(e[2]))
