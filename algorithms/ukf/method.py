"""Methods `ukf` and `ekf` (one adapter, `filter: ukf | ekf`): multi-robot
SLAM with the unscented Kalman filter of Dong, Lee, Han, "Multi-robot SLAM
based on Enhanced UKF", and its EKF twin (same models, state layout, data
association and merge; analytic Jacobians instead of sigma points), so
that a comparison shows what the unscented transform buys.

`init: oracle` is the paper's known-initial-poses case (the runner passes
the true start poses in `params["initial_poses"]`; the result is labelled
oracle-initialised); `init: encounter` the unknown-initial-poses case,
merging robots when they meet. Other parameters: `ukf.params.SlamParams`.

The result as the evaluator wants it (`interface.MethodResult`): poses in
the common frame, merges, landmark snapshots and their origin, timed
phases, and notes that say what was left out and why.
"""

from __future__ import annotations

import numpy as np

from mrslam.algorithms.interface import Merge, MethodDeclaration, MethodResult
from mrslam.algorithms.params import for_dataset, load
from mrslam.core.streams import Dataset, LandmarkMap, Poses

from .multi_robot import SlamRun, run_slam
from .params import SlamParams

REFORMULATION = (
    "sigma points span only the states a step touches plus its noise (robot pose + motion noise; "
    "pose + landmark + measurement noise); cross-covariances follow from the statistical linearisation, "
    "which equals the full augmented-state UKF with a block-ordered matrix square root"
)


def parse_params(params) -> SlamParams:
    return load(SlamParams, params)


def run(dataset: Dataset, params: dict, seed: int) -> MethodResult:
    del seed  # deterministic
    p = load(SlamParams, for_dataset(params, dataset.name))
    return to_method_result(run_slam(dataset, p, p.filter, params.get("initial_poses")), dataset)


def to_method_result(run: SlamRun, dataset: Dataset) -> MethodResult:
    p = run.params
    trajectories = {r: Poses(t=tr.t, pose=tr.pose) for r, tr in run.trajectories.items()}
    if p.init == "oracle":
        first = dataset.robot_names()[0]
        merges = [
            Merge(robot=r, t=float(dataset.robots[r].odom.t[0]), start_in_common=run.starts[r], via="oracle")
            for r in dataset.robot_names()
            if r != first
        ]
        labels = ["oracle-initialised"]
    else:
        merges = [
            Merge(robot=m.robot, t=m.t, start_in_common=np.asarray(m.start_in_common, float), via="encounter")
            for m in run.merges
        ]
        labels = []
    history = [(s.t, LandmarkMap(landmark_id=s.ids, xy=s.xy, sd=s.sd)) for s in run.snapshots]
    final = history[-1][1]
    return MethodResult(
        trajectories=trajectories,
        frame="common",
        merges=merges,
        landmarks=final,
        frame_origin=dataset.robot_names()[0],
        landmark_history=history,
        landmark_origin=dict(run.origin),
        phases=dict(run.phases),
        phases_cpu=dict(run.phases_cpu),
        labels=labels,
        notes=notes(run),
    )


def notes(run: SlamRun) -> list[str]:
    p, c = run.params, run.counts
    out = [
        f"{run.kind}: {REFORMULATION}"
        if run.kind == "ukf"
        else "ekf: same models and block structure as ukf, analytic Jacobians at the mean"
    ]
    steps = max(run.predict_steps, 1)
    upd = max(int(c["updates"]), 1)
    out.append(
        f"predict: {run.predict_steps} odometry intervals, "
        f"{1e6 * run.phases.get('predict', 0.0) / steps:.2f} us each; update: {int(c['updates'])} "
        f"measurements, {1e6 * run.phases.get('update', 0.0) / upd:.1f} us each; "
        f"{int(c['landmarks_initialised'])} landmarks initialised"
    )
    if c["rejected"]:
        out.append(f"{int(c['rejected'])} measurements beyond the outlier gate ({p.outlier_gate}) were not used")
    if c["ambiguous"]:
        out.append(f"{int(c['ambiguous'])} measurements between the association and new-landmark gates were dropped")
    if c["before_odometry"]:
        out.append(f"{int(c['before_odometry'])} measurements before their robot's first odometry stamp were skipped")
    if c["psd_repairs"]:
        out.append(f"covariance repaired {int(c['psd_repairs'])} time(s) (round-off negative eigenvalues clipped to 0)")
    if p.association == "nearest":
        out.append(
            "nearest association: each landmark is reported under the data-set id most of its "
            f"observations carried (evaluation only); ids from {100_000} are spare labels for clashes"
        )
    for m in run.merges:
        x, y, th = m.start_in_common
        sx, sy, sth = np.sqrt(np.maximum(np.diag(m.cov), 0.0))
        out.append(
            f"merge {m.robot} via {m.partner} at t={m.t:.3f} s (detections {m.gap:.3f} s apart, heading from "
            f"{m.heading}): start frame ({x:.3f} +- {sx:.3f}, {y:.3f} +- {sy:.3f}) m, "
            f"{np.degrees(th):.2f} +- {np.degrees(sth):.2f} deg; {len(m.transformed)} landmarks transformed, "
            f"{len(m.duplicates)} duplicates {p.duplicates}d"
        )
    if run.skipped_encounters.get("range_disagreement"):
        out.append(f"{run.skipped_encounters['range_disagreement']} detection pairs skipped: the two ranges disagreed")
    if run.unmerged:
        out.append(f"never met a merged robot, so left out of the trajectories and the map: {', '.join(run.unmerged)}")
    if p.init == "encounter" and p.pre_merge_trajectory == "transform" and run.merges:
        out.append(
            "newcomers' poses before their merge are their own filter's estimates mapped by the merge's relative pose"
        )
    return out


METHOD = MethodDeclaration("ukf", parse_params, run, requires=("landmarks",), oracle_inputs=("initial_poses",))
