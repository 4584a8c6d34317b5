"""Robot-robot detections as factors, and the relative pose of two
clusters they imply.

A detection by robot i of robot j gives range r, bearing b and, where the
sensor measures it, j's heading relative to i's, h. Re-expressed between
the nodes they attach to (see `timeline`), it becomes
- with h: a BetweenFactorPose2 from i's node to j's, the polar noise of
  (r, b) mapped to x, y;
- without h: a BearingRangeFactorPose2 (range and bearing from i's node to
  j's position), which leaves j's heading free.

Two clusters that do not yet share a frame keep their detections pending.
One detection with h fixes their relative pose. Without h, each detection
places one point in both frames (j's position: from i's estimate and the
measurement in i's frame, from j's estimate in j's), and two or more such
points that are far enough apart fix it by rigid registration; RANSAC over
pairs of points keeps an odd wrong detection from deciding it.
"""

from __future__ import annotations

from dataclasses import dataclass

import gtsam
import numpy as np

from mrslam.core.se2 import compose, inverse

from .backend import diagonal, gaussian, robust
from .keys import pose_key
from .registration import fit_se2, residuals


@dataclass(frozen=True)
class EncounterNoise:
    range: float = 0.05
    bearing: float = 0.02
    heading: float = 0.05
    kernel: str | None = "huber"
    k: float = 1.345


@dataclass(frozen=True)
class MergeRule:
    min_points: int = 3
    min_spread: float = 1.0  # m: the points must span this much
    inlier: float = 0.3  # m: registration residual of an inlier
    window: float = 60.0  # s: older pending detections are not used
    ransac_trials: int = 200


@dataclass(eq=False)
class Encounter:
    t: float
    observer: int
    observer_node: int
    target: int
    target_node: int
    rel: np.ndarray  # target node in the observer node's frame (x, y, h or NaN)
    factor: object

    @property
    def has_heading(self) -> bool:
        return bool(np.isfinite(self.rel[2]))


def polar_covariance(r: float, b: float, noise: EncounterNoise) -> np.ndarray:
    c, s = np.cos(b), np.sin(b)
    J = np.array([[c, -r * s], [s, r * c]])
    return J @ np.diag([noise.range**2, noise.bearing**2]) @ J.T


def encounter(
    t: float,
    observer: int,
    observer_node: int,
    target: int,
    target_node: int,
    delta_observer,
    delta_target,
    r: float,
    b: float,
    h: float,
    noise: EncounterNoise,
) -> Encounter:
    """The factor of one detection. delta_* are each robot's pose at the
    detection time in the frame of its node (odometry)."""
    meas = np.array([r * np.cos(b), r * np.sin(b), h if np.isfinite(h) else 0.0])
    ko, kt = pose_key(observer, observer_node), pose_key(target, target_node)
    cov_xy = polar_covariance(r, b, noise)
    factor: gtsam.NonlinearFactor
    if np.isfinite(h):
        rel = compose(compose(delta_observer, meas), inverse(delta_target))
        cov = np.zeros((3, 3))
        cov[:2, :2] = cov_xy
        cov[2, 2] = noise.heading**2
        # BetweenFactorPose2 errors live in the frame of the measured pose
        c, s = np.cos(h), np.sin(h)
        R = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
        # the detection's own (r, b, h) noise is a few cm at most; the
        # rotations by the odometry deltas are left out of the covariance
        model = robust(gaussian(covariance=R @ cov @ R.T), noise.kernel, noise.k)
        factor = gtsam.BetweenFactorPose2(ko, kt, gtsam.Pose2(*rel), model)
    else:
        # j's position at the detection time, seen from i's node; where j
        # was at its node is unknown without j's heading, so j's offset
        # from its node (a merge_dt of motion at most) widens the noise
        p = compose(delta_observer, meas)
        rel = np.array([p[0], p[1], np.nan])
        rng = float(np.hypot(p[0], p[1]))
        off = float(np.hypot(delta_target[0], delta_target[1]))
        sigmas = [np.hypot(noise.bearing, off / max(rng, 1e-3)), np.hypot(noise.range, off)]
        model = robust(diagonal(sigmas), noise.kernel, noise.k)
        factor = gtsam.BearingRangeFactorPose2(ko, kt, gtsam.Rot2(float(np.arctan2(p[1], p[0]))), rng, model)
    return Encounter(
        t=t,
        observer=observer,
        observer_node=observer_node,
        target=target,
        target_node=target_node,
        rel=rel,
        factor=factor,
    )


def _points(e: Encounter, pose_a, pose_b, observer_in_a: bool) -> tuple[np.ndarray, np.ndarray]:
    """Target's position in frame A and in frame B."""
    obs, tgt = (pose_a, pose_b) if observer_in_a else (pose_b, pose_a)
    seen = compose(obs, np.array([e.rel[0], e.rel[1], 0.0]))[:2]
    return (seen, tgt[:2]) if observer_in_a else (tgt[:2], seen)


def relative_pose(
    pending: list[Encounter], in_a: set[int], pose_of, rule: MergeRule, rng: np.random.Generator
) -> np.ndarray | None:
    """Pose of cluster B's frame in cluster A's from the pending detections
    between them (`in_a`: robots of A; `pose_of(robot, node)` gives the
    current estimate in the robot's cluster frame), or None while they do
    not determine it."""
    if not pending:
        return None
    latest = max(e.t for e in pending)
    recent = [e for e in pending if e.t >= latest - rule.window]
    for e in sorted(recent, key=lambda e: -e.t):
        if e.has_heading:
            po, pt = pose_of(e.observer, e.observer_node), pose_of(e.target, e.target_node)
            # observer (+) rel = T (+) target, with T mapping the target's frame into the observer's
            T = compose(compose(po, e.rel), inverse(pt))
            return T if e.observer in in_a else inverse(T)
    a_pts, b_pts = [], []
    for e in recent:
        observer_in_a = e.observer in in_a
        pa = pose_of(e.observer if observer_in_a else e.target, e.observer_node if observer_in_a else e.target_node)
        pb = pose_of(e.target if observer_in_a else e.observer, e.target_node if observer_in_a else e.observer_node)
        a, b = _points(e, pa, pb, observer_in_a)
        a_pts.append(a)
        b_pts.append(b)
    if len(a_pts) < rule.min_points:
        return None
    A, B = np.array(a_pts), np.array(b_pts)
    best = None
    n = len(A)
    for _ in range(rule.ransac_trials):
        i, j = rng.choice(n, 2, replace=False)
        if np.hypot(*(B[i] - B[j])) < rule.min_spread / 2:
            continue
        T = fit_se2(B[[i, j]], A[[i, j]])
        inl = residuals(T, B, A) <= rule.inlier
        if best is None or inl.sum() > best.sum():
            best = inl
    if best is None or best.sum() < rule.min_points:
        return None
    if np.ptp(B[best], axis=0).max() < rule.min_spread:
        return None
    T = fit_se2(B[best], A[best])
    if np.sum(residuals(T, B[best], A[best]) <= rule.inlier) < rule.min_points:
        return None
    return T
