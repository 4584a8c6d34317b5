"""Multi-robot SLAM with known or unknown initial poses (the paper's two
cases), for either filter.

Known initial poses (`init: oracle`): one filter holds every robot from
the start, each at its given pose relative to robot 1; every robot's
odometry predicts its own pose, every measurement updates the shared map.

Unknown initial poses (`init: encounter`): the common map starts with
robot 1 alone; every other robot runs its own filter in its own odometry
frame. When a robot that is not yet in the common map and one that is
detect each other (`encounters`), their relative pose (`relative_pose`,
eq. 4-6) brings the newcomer's pose and map into the common filter
(`integration`); from then on it is one more robot of the common filter,
and its later encounters are ignored. Robots join one by one, through any
robot already merged. A robot that never meets one stays out.

All data are processed in time order (`events`); each robot's odometry
predicts it up to the next event (`slam_filter`).
"""

from __future__ import annotations

import itertools
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from mrslam.algorithms.interface import PhaseTimer
from mrslam.algorithms.ukf.encounters import Encounter, EncounterFinder
from mrslam.algorithms.ukf.events import DETECTION, LANDMARK, build_events, check_inputs, twist_of
from mrslam.algorithms.ukf.integration import integrate
from mrslam.algorithms.ukf.models import compose_jacobians
from mrslam.algorithms.ukf.params import SlamParams
from mrslam.algorithms.ukf.relative_pose import combine_ranges, relative_pose
from mrslam.algorithms.ukf.slam_filter import RobotTrack, SlamFilter
from mrslam.core.se2 import between, compose
from mrslam.core.streams import Dataset

# labels of landmarks whose data-set id is taken by another (nearest association)
SPARE_LABELS = 100_000


@dataclass
class Trajectory:
    """Poses in the common frame at odometry stamps; `in_filter` is False
    for a newcomer's poses from before its merge, mapped from its own frame
    by the merge's relative pose (their covariance then leaves out that
    relative pose's uncertainty)."""

    t: np.ndarray
    pose: np.ndarray
    cov: np.ndarray
    in_filter: np.ndarray


@dataclass
class MergeRecord:
    robot: str
    partner: str
    t: float
    start_in_common: np.ndarray
    cov: np.ndarray
    gap: float
    transformed: list[int]
    duplicates: list[int]
    heading: str  # what fixed the newcomer's heading: "bearings" (eq. 4-5) or "measured"


@dataclass
class LandmarkSnapshot:
    t: float
    ids: np.ndarray
    xy: np.ndarray
    sd: np.ndarray


@dataclass
class SlamRun:
    kind: str
    params: SlamParams
    trajectories: dict[str, Trajectory]
    merges: list[MergeRecord]
    snapshots: list[LandmarkSnapshot]
    origin: dict[int, str]
    unmerged: list[str]
    counts: Counter
    phases: dict[str, float]  # wall seconds
    phases_cpu: dict[str, float]  # CPU seconds
    predict_steps: int
    starts: dict[str, np.ndarray] = field(default_factory=dict)  # known initial poses, in the common frame
    skipped_encounters: dict[str, int] = field(default_factory=dict)

    @property
    def landmarks(self) -> LandmarkSnapshot:
        return self.snapshots[-1]


def output_stride(t: np.ndarray, rate: float) -> int:
    if rate <= 0 or len(t) < 2:
        return 1
    return max(1, int(round(1.0 / (rate * float(np.median(np.diff(t)))))))


def run_slam(ds: Dataset, params: SlamParams, kind: str, initial_poses: dict | None = None) -> SlamRun:
    timer = PhaseTimer()
    names = ds.robot_names()
    encounter = params.init == "encounter"
    with timer.phase("setup"):
        check_inputs(ds)
        events = build_events(ds, with_detections=encounter)
        tracks = {
            r: RobotTrack(
                r,
                ds.robots[r].odom.t,
                twist_of(r, ds.robots[r].odom),
                output_stride(ds.robots[r].odom.t, params.output_rate),
            )
            for r in names
        }
    common, filter_of, merged, starts = _start_filters(names, tracks, params, kind, initial_poses)
    retired: Counter[str] = Counter()
    finder = None
    if encounter:
        finder = EncounterFinder(ds, params.pair_window, params.detection_range_var, params.range_agreement)
    merges: list[MergeRecord] = []
    snapshots: list[LandmarkSnapshot] = []
    counts: Counter[str] = Counter()

    for ev in events:
        if ev.kind == LANDMARK:
            tr = tracks[ev.robot]
            if ev.t < tr.t[0]:
                counts["before_odometry"] += 1
                continue
            f = filter_of[ev.robot]
            lm = ds.robots[ev.robot].landmarks
            assert lm is not None  # a landmark event is a row of them
            with timer.phase("predict"):
                f.predict_all(ev.t)
            with timer.phase("update"):
                f.observe(
                    ev.robot, int(lm.landmark_id[ev.row]), float(lm.range[ev.row]), float(lm.bearing[ev.row]), ev.t
                )
        elif ev.kind == DETECTION and finder is not None:
            enc = finder.pair(ev.robot, ev.row, merged)
            if enc is None:
                continue
            local = filter_of[enc.newcomer]
            if ev.t < tracks[enc.newcomer].t[0] or ev.t < tracks[enc.robot].t[0]:
                continue
            with timer.phase("predict"):
                common.predict_all(ev.t)
                local.predict_all(ev.t)
            with timer.phase("integration"):
                record = _merge(common, local, enc, params)
            merges.append(record)
            retired.update(local.counts)
            filter_of[enc.newcomer] = common
            merged.add(enc.newcomer)
            snapshots.append(_snapshot(common, ev.t))

    with timer.phase("predict"):
        for f in {id(f): f for f in filter_of.values()}.values():
            f.finish()
    t_end = max(float(tr.t[-1]) for tr in tracks.values())
    common.check(t_end)
    snapshots.append(_snapshot(common, t_end))
    for f in {id(f): f for f in filter_of.values()}.values():
        if f is not common:
            retired.update(f.counts)
    counts.update(common.counts)
    counts.update(retired)
    unmerged = [r for r in names if r not in merged]
    trajectories = {r: _trajectory(tracks[r], params) for r in names if r in merged}
    skipped = {"range_disagreement": finder.rejected_ranges} if finder is not None else {}
    return SlamRun(
        kind=kind,
        params=params,
        trajectories=trajectories,
        merges=merges,
        snapshots=snapshots,
        origin=_origin(common),
        unmerged=unmerged,
        counts=counts,
        phases=dict(timer.totals),
        phases_cpu=dict(timer.cpu),
        predict_steps=sum(tr.k for tr in tracks.values()),
        starts=starts,
        skipped_encounters=skipped,
    )


def _start_filters(names, tracks, params: SlamParams, kind: str, initial_poses):
    """The common filter, the filter each robot starts in, the robots in the
    common frame, and (known initial poses) each start in that frame."""
    keys = itertools.count(1_000_000)  # landmark keys, unique across filters
    common = SlamFilter(kind, params, keys)
    first = names[0]
    filter_of: dict[str, SlamFilter] = {}
    starts: dict[str, np.ndarray] = {}
    if params.init == "encounter":
        for r in names:
            f = common if r == first else SlamFilter(kind, params, keys)
            f.add_robot(tracks[r], np.zeros(3), np.zeros((3, 3)))
            filter_of[r] = f
        return common, filter_of, {first}, starts
    if initial_poses is None or any(r not in initial_poses for r in names):
        raise ValueError("init: oracle needs params['initial_poses'] for every robot (the runner passes them)")
    cov0 = np.diag(np.square(params.initial_pose_sd))
    for r in names:
        starts[r] = between(np.asarray(initial_poses[first], float), np.asarray(initial_poses[r], float))
        common.add_robot(tracks[r], starts[r], cov0)
        filter_of[r] = common
    return common, filter_of, set(names), starts


def _merge(common: SlamFilter, local: SlamFilter, enc: Encounter, params: SlamParams) -> MergeRecord:
    var_b = params.detection_bearing_var
    rho, var_rho = combine_ranges(
        enc.r_ij, enc.r_ji, params.detection_range_var(enc.r_ij), params.detection_range_var(enc.r_ji)
    )
    measured = params.encounter_heading == "measured" and np.isfinite(enc.h_ij)
    third, var_third = (enc.h_ij, params.detection_heading_sd**2) if measured else (enc.b_ji, var_b)
    Z = np.array([rho, enc.b_ij, third])
    R = np.diag([var_rho, var_b, var_third])
    pose_i, P_i = common.pose(enc.robot)
    pose_j, P_j = local.pose(enc.newcomer)
    rel = relative_pose(common.kind, pose_i, P_i, pose_j, P_j, Z, R, params.ut, measured_heading=measured)
    result = integrate(common, local, enc.robot, enc.newcomer, rel, params.duplicates)
    common.check(enc.t)
    return MergeRecord(
        robot=enc.newcomer,
        partner=enc.robot,
        t=enc.t,
        start_in_common=rel.T,
        cov=rel.cov,
        gap=enc.gap,
        transformed=result.transformed,
        duplicates=[k for k, _ in result.duplicates],
        heading="measured" if measured else "bearings",
    )


def _trajectory(tr: RobotTrack, params: SlamParams) -> Trajectory:
    n = tr.count
    t, pose, cov = tr.rec_t[:n].copy(), tr.rec_pose[:n].copy(), tr.rec_cov[:n].copy()
    in_filter = np.ones(n, dtype=bool)
    m = tr.local_until
    if m and tr.start_in_common is not None:
        T = tr.start_in_common
        pose[:m] = compose(np.broadcast_to(T, (m, 3)), pose[:m])
        _, Jb = compose_jacobians(T, np.zeros(3))
        cov[:m] = Jb @ cov[:m] @ Jb.T
        in_filter[:m] = False
        if params.pre_merge_trajectory == "drop":
            keep = np.arange(n) >= m
            t, pose, cov, in_filter = t[keep], pose[keep], cov[keep], in_filter[keep]
    return Trajectory(t=t, pose=pose, cov=cov, in_filter=in_filter)


def landmark_labels(f: SlamFilter) -> dict[int, int]:
    """Key -> id reported for each landmark: the key itself with known ids;
    with nearest association, the data-set id most of its observations
    carried (for evaluation only: the association never reads it), or a
    spare label when another landmark already has that id."""
    if f.params.association == "known":
        return {k: k for k in f.landmarks}
    votes = sorted(
        ((c.most_common(1)[0][1], k, c.most_common(1)[0][0]) for k, c in f.seen_ids.items() if k in f.landmarks and c),
        reverse=True,
    )
    labels, taken = {}, set()
    spare = itertools.count(SPARE_LABELS)
    for _, key, label in votes:
        if label in taken:
            label = next(spare)
        labels[key] = label
        taken.add(label)
    for key in f.landmarks:
        labels.setdefault(key, next(spare))
    return labels


def _snapshot(f: SlamFilter, t: float) -> LandmarkSnapshot:
    keys, xy, sd = f.landmark_table()
    labels = landmark_labels(f)
    ids = np.array([labels[k] for k in keys], dtype=np.int64)
    return LandmarkSnapshot(t=float(t), ids=ids, xy=xy, sd=sd)


def _origin(f: SlamFilter) -> dict[int, str]:
    labels = landmark_labels(f)
    return {int(labels[k]): f.origin[k] for k in f.landmarks}
