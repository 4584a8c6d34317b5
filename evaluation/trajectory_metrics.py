"""Trajectory metrics, computed with evo's library (association, Umeyama
alignment, APE and RPE); this module only arranges the multi-robot cases.

- Per-robot APE: each robot aligned to its ground truth on its own.
- Team APE: ONE SE(2) alignment shared by all robots, estimated from every
  robot's associated positions together. A method that got the relative
  poses between robots wrong scores badly here even when each robot's own
  trajectory is fine.
- RPE per metre travelled and per fixed number of frames.
- Relative-pose error at merge: the estimated pose of a robot's start frame
  in the common frame, compared with the true one.

Alignments are SE(2): evo's Umeyama on the x, y coordinates, applied as a
rotation about z (3-D Umeyama on planar data can flip the plane).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
from evo.core import filters, geometry, lie_algebra, metrics, sync
from evo.core.trajectory import PoseTrajectory3D

from mrslam.core.se2 import between, compose, wrap
from mrslam.core.streams import Poses

MAX_TIME_DIFF = 0.02  # s; estimates are stamped at sensor times, so matches are exact or near
# evo builds a 4x4 matrix per pose in Python; trajectories at odometry or
# Vicon rate (60k poses) are evaluated at this many evenly spaced associated
# poses, which leaves RMSE figures unchanged to well under a millimetre.
MAX_POSES = 4000


class EvaluationError(Exception):
    pass


def to_evo(poses: Poses) -> PoseTrajectory3D:
    x, y, th = poses.pose.T
    xyz = np.column_stack([x, y, np.zeros_like(x)])
    quat = np.column_stack([np.cos(th / 2), np.zeros_like(x), np.zeros_like(x), np.sin(th / 2)])  # wxyz
    return PoseTrajectory3D(positions_xyz=xyz, orientations_quat_wxyz=quat, timestamps=poses.t.copy())


def associate(ref: Poses, est: Poses, max_diff: float = MAX_TIME_DIFF):
    """evo's timestamp association; a clear error when nothing matches."""
    for what, poses in (("estimate", est), ("ground truth", ref)):
        if len(poses.t) == 0:
            raise EvaluationError(f"the {what} has no poses")
    try:
        r, e = sync.associate_trajectories(to_evo(ref), to_evo(est), max_diff=max_diff)
    except sync.SyncException as exc:
        raise EvaluationError(
            f"no estimate timestamps within {max_diff} s of the ground truth "
            f"(estimate {est.t[0]:.3f}..{est.t[-1]:.3f} s, ground truth {ref.t[0]:.3f}..{ref.t[-1]:.3f} s): {exc}"
        ) from None
    if r.num_poses > MAX_POSES:
        ids = np.unique(np.linspace(0, r.num_poses - 1, MAX_POSES).round().astype(int))
        r.reduce_to_ids(ids)
        e.reduce_to_ids(ids)
    return r, e


def check_usable(pair) -> None:
    """EvaluationError unless an associated (reference, estimate) pair can
    be aligned: two poses or more, every one finite."""
    r, e = pair
    if r.num_poses < 2:
        raise EvaluationError("fewer than 2 associated poses: cannot align")
    for what, traj in (("estimate", e), ("ground truth", r)):
        bad = ~np.isfinite(np.column_stack([traj.positions_xyz, traj.orientations_quat_wxyz])).all(axis=1)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise EvaluationError(f"the {what} pose at t={traj.timestamps[k]:.3f} s is not finite: cannot align")


@dataclass
class Alignment:
    rotation: float
    translation: np.ndarray

    def se3(self) -> np.ndarray:
        c, s = np.cos(self.rotation), np.sin(self.rotation)
        r = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        return lie_algebra.se3(r, np.array([*self.translation, 0.0]))

    def apply(self, pose: np.ndarray) -> np.ndarray:
        return compose(np.array([*self.translation, self.rotation]), pose)


def se2_alignment(est_xy: np.ndarray, ref_xy: np.ndarray) -> Alignment:
    if len(est_xy) < 2:
        raise EvaluationError("fewer than 2 associated poses: cannot align")
    r, t, _ = geometry.umeyama_alignment(est_xy.T, ref_xy.T, False)
    return Alignment(rotation=float(np.arctan2(r[1, 0], r[0, 0])), translation=np.asarray(t, dtype=float))


def _ape_rmse(ref: PoseTrajectory3D, est: PoseTrajectory3D) -> float:
    ape = metrics.APE(metrics.PoseRelation.translation_part)
    ape.process_data((ref, est))
    return float(ape.get_statistic(metrics.StatisticsType.rmse))


def ape_per_robot(pair) -> float:
    """APE RMSE of one associated (reference, estimate) pair, aligned on its own."""
    r, e = copy.deepcopy(pair)
    al = se2_alignment(e.positions_xyz[:, :2], r.positions_xyz[:, :2])
    e.transform(al.se3())
    return _ape_rmse(r, e)


def ape_team(pairs: dict) -> tuple[float, dict[str, float], Alignment]:
    """Team APE RMSE over all robots' associated pairs with one shared
    alignment, and each robot's APE RMSE under that same alignment."""
    pairs = copy.deepcopy(pairs)
    est_xy = np.concatenate([e.positions_xyz[:, :2] for _, e in pairs.values()])
    ref_xy = np.concatenate([r.positions_xyz[:, :2] for r, _ in pairs.values()])
    al = se2_alignment(est_xy, ref_xy)
    per = {}
    sq, n = 0.0, 0
    for name, (r, e) in pairs.items():
        e.transform(al.se3())
        per[name] = _ape_rmse(r, e)
        sq += per[name] ** 2 * r.num_poses
        n += r.num_poses
    return float(np.sqrt(sq / n)), per, al


def ape_team_rmse(pairs: dict) -> float:
    """The team APE RMSE of `ape_team` from the associated positions alone:
    the same SE(2) alignment (evo's Umeyama), applied to the positions as one
    matrix product instead of a 4x4 matrix per pose, and evo's translation
    error (the distance between the positions); equal to `ape_team`'s to
    rounding. The evaluation computes it for every subset of robots
    (`metric_registry`), where the per-pose matrices cost most."""
    est_xy = np.concatenate([e.positions_xyz[:, :2] for _, e in pairs.values()])
    ref_xy = np.concatenate([r.positions_xyz[:, :2] for r, _ in pairs.values()])
    al = se2_alignment(est_xy, ref_xy)
    c, s = np.cos(al.rotation), np.sin(al.rotation)
    moved = est_xy @ np.array([[c, s], [-s, c]]) + al.translation
    return float(np.sqrt(np.mean(np.sum((moved - ref_xy) ** 2, axis=1))))


def rpe(pair, delta: float, unit: str) -> float:
    """RPE translation RMSE for steps of `delta` metres ("m") or frames ("frames")."""
    r, e = pair
    u = metrics.Unit.meters if unit == "m" else metrics.Unit.frames
    m = metrics.RPE(metrics.PoseRelation.translation_part, delta=delta, delta_unit=u, all_pairs=False)
    try:
        m.process_data((r, e))
    except (metrics.MetricsException, filters.FilterException) as exc:  # the latter: a trajectory too short
        raise EvaluationError(f"RPE over {delta} {unit}: {exc}") from None
    return float(m.get_statistic(metrics.StatisticsType.rmse))


def merge_error(
    true_start_first: np.ndarray,
    true_start_r: np.ndarray,
    est_start_in_common: np.ndarray,
    est_first_start_in_common: np.ndarray,
) -> tuple[float, float]:
    """Translation and rotation error of the relative pose first robot ->
    robot r that a method estimated when it merged them (start frames)."""
    true_rel = between(true_start_first, true_start_r)
    est_rel = between(est_first_start_in_common, est_start_in_common)
    err = between(true_rel, est_rel)
    return float(np.hypot(err[0], err[1])), float(abs(wrap(err[2])))


def merge_errors(merges, true_starts: dict, origin: str | None) -> dict[str, tuple[float, float]]:
    """Per robot of `merges` (dicts with robot, start_in_common, via):
    translation and rotation error of its start frame relative to robot
    `origin`'s, the robot whose start frame the method's common frame is.
    Left out: oracle merges (the truth was given), robots without a true
    start, and everything when `origin` is unknown or has no true start."""
    if origin is None or true_starts.get(origin) is None:
        return {}
    out = {}
    for m in merges:
        r = m["robot"]
        if m["via"] == "oracle" or r == origin or true_starts.get(r) is None:
            continue
        out[r] = merge_error(true_starts[origin], true_starts[r], np.asarray(m["start_in_common"], float), np.zeros(3))
    return out
