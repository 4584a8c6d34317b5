"""Benchmark of the multi-robot UKF SLAM and its EKF twin (not a test):
team APE, landmark RMSE, pose NEES, merge errors and timing, for known
(`oracle`) and unknown (`encounter`) initial poses on MRCLAM Dataset 6 and
the simulated `landmark_field`.

    .venv/bin/python tests/benchmarks/bench_ukf.py [--datasets mrclam6 landmark_field]
        [--methods ukf ekf] [--inits oracle encounter] [--set '{"range_sd": 0.2}'] [--repeat N]

Runs as the workflow's `run` stage does: the ground truth hidden, the true
initial poses passed only to `init: oracle`. The parameters are the
config entries' (`CONFIG` below, the same as suggested for
pipelines/config.yaml). Wall time is the best of `--repeat` runs after one
warm-up run (numba compilation excluded), the whole `run()` call.

NEES: for each pose the filter estimated in the common frame (robot 1's
start frame), e^T P^-1 e with e = estimate - truth (truth mapped into that
frame by robot 1's true start pose, no alignment); its mean over poses is 3
for a consistent filter. Poses mapped from a newcomer's own frame before
its merge are left out (their covariance lacks the merge's uncertainty).
The ground truth's own error (motion capture, ~1 mm and ~0.1 deg; the
simulator adds 1 mm and 0.1 deg) is added to P as REFERENCE_SD: without it
the first poses after a start known exactly score NEES in the thousands.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

from mrslam.algorithms.interface import without_ground_truth
from mrslam.algorithms.params import for_dataset, load
from mrslam.algorithms.ukf.method import to_method_result
from mrslam.algorithms.ukf.multi_robot import run_slam
from mrslam.algorithms.ukf.params import SlamParams
from mrslam.core.se2 import between, wrap
from mrslam.datasets import registry
from mrslam.datasets.convert import build
from mrslam.datasets.detections import interpolate_poses
from mrslam.datasets.ground_truth import true_start_pose
from mrslam.evaluation import map_metrics as mm
from mrslam.evaluation import trajectory_metrics as tm

REPO = Path(__file__).resolve().parents[2]
REFERENCE_SD = np.array([0.002, 0.002, np.radians(0.2)])

# The parameters suggested for pipelines/config.yaml (methods ukf, ekf,
# ukf_unknown, ekf_unknown share them; only `init` differs).
CONFIG = {
    "association": "known",
    "duplicates": "ignore",
    "per_dataset": {
        "mrclam6": {
            "trans_var_rate": 1e-4,
            "trans_var_dist": 5e-3,
            "rot_var_rate": 1.5e-3,
            "rot_var_dist": 1e-3,
            "rot_var_turn": 1e-3,
            "range_sd": 0.05,
            "range_sd_per_m": 0.05,
            "bearing_sd": 0.02,
        },
        "landmark_field": {
            "trans_var_rate": 1e-6,
            "trans_var_dist": 1e-4,
            "rot_var_rate": 1e-6,
            "rot_var_dist": 1e-4,
            "rot_var_turn": 1e-4,
            "range_sd": 0.05,
            "bearing_sd": 0.035,
        },
    },
}


def data_root() -> Path:
    from mrslam.datasets import registry

    return registry.data_root_holding("mrclam") or sys.exit("no data root with mrclam/: set MRSLAM_DATA_ROOT")


def load_dataset(name: str, tmp: Path):
    entry = registry.load_entry(name)
    if entry.simulated:
        from mrslam.datasets.simulator import generate

        generate(entry.folder, tmp / name / "raw")
        return build(entry, None, raw_dir=tmp / name / "raw")
    return build(entry, data_root())


def true_starts(ds) -> dict:
    return {r: true_start_pose(rs) for r, rs in ds.robots.items()}


def nees(run, ds, starts) -> tuple[float, dict]:
    first = ds.robot_names()[0]
    per, all_vals = {}, []
    for r, tr in run.trajectories.items():
        gt = ds.robots[r].ground_truth
        keep = tr.in_filter & (tr.t >= gt.t[0]) & (tr.t <= gt.t[-1])
        truth, _ = interpolate_poses(gt, tr.t[keep])
        truth = between(np.broadcast_to(starts[first], truth.shape), truth)
        e = tr.pose[keep] - truth
        e[:, 2] = wrap(e[:, 2])
        P = tr.cov[keep] + np.diag(REFERENCE_SD**2)
        ok = np.linalg.det(P) > 0
        vals = np.einsum("ni,ni->n", e[ok], np.linalg.solve(P[ok], e[ok][:, :, None])[:, :, 0])
        per[r] = float(np.mean(vals)) if len(vals) else float("nan")
        all_vals.append(vals)
    v = np.concatenate(all_vals) if all_vals else np.zeros(0)
    return (float(np.mean(v)) if len(v) else float("nan")), per


def transformed_landmark_claims(res, ds, alignment) -> dict:
    """The evaluator's two UKF claims, on this run: RMSE of the newcomer's
    transformed landmarks over robot 1's right after the first merge, and
    the transformed landmarks' RMSE at the end over right after the merge."""
    if not res.merges or len(res.landmark_history) < 2:
        return {}
    newcomer = res.merges[0].robot
    t_merge, snap = res.landmark_history[0]
    _, final = res.landmark_history[-1]
    mine = [i for i, o in res.landmark_origin.items() if o == newcomer]
    first = [i for i, o in res.landmark_origin.items() if o == ds.robot_names()[0]]

    def rmse(lmap, ids):
        sel = np.isin(lmap.landmark_id, ids)
        sub = type(lmap)(landmark_id=lmap.landmark_id[sel], xy=lmap.xy[sel], sd=lmap.sd[sel])
        return mm.landmark_rmse(sub, ds.landmark_map, alignment)[0]

    at_merge_new, at_merge_first = rmse(snap, mine), rmse(snap, first)
    return {
        "merge_ratio": at_merge_new / at_merge_first,
        "final_over_merge": rmse(final, mine) / at_merge_new,
        "transformed_at_merge": at_merge_new,
        "first_at_merge": at_merge_first,
    }


def evaluate(kind: str, ds, init: str, overrides: dict, repeat: int) -> dict:
    params = CONFIG | {"init": init} | overrides
    starts = true_starts(ds)
    if init == "oracle":
        params = params | {"initial_poses": starts}
    hidden = without_ground_truth(ds)
    p = load(SlamParams, for_dataset(params, ds.name))

    def once():
        run = run_slam(hidden, p, kind, params.get("initial_poses"))
        return run, to_method_result(run, hidden)

    once()
    walls = []
    for _ in range(max(repeat, 1)):
        t0 = time.perf_counter()
        run, res = once()
        walls.append(time.perf_counter() - t0)
    refs = {r: ds.robots[r].ground_truth for r in res.trajectories}
    pairs = {r: tm.associate(refs[r], res.trajectories[r]) for r in res.trajectories}
    team, per, al = tm.ape_team(pairs) if len(pairs) > 1 else (float("nan"), {}, None)
    if al is None:
        r, e = pairs[ds.robot_names()[0]]
        al = tm.se2_alignment(e.positions_xyz[:, :2], r.positions_xyz[:, :2])
    lm_rmse, n_lm = mm.landmark_rmse(res.landmarks, ds.landmark_map, al)
    nees_all, nees_per = nees(run, ds, starts)
    merge_err = tm.merge_errors(
        [
            {"robot": m.robot, "start_in_common": m.start_in_common, "via": m.via}
            for m in res.merges
            if m.via == "encounter"
        ],
        starts,
        res.frame_origin,
    )
    upd = max(run.counts["updates"], 1)
    return {
        "dataset": ds.name,
        "method": kind,
        "init": init,
        "robots": len(res.trajectories),
        "team_ape": team,
        "landmark_rmse": lm_rmse,
        "landmarks": n_lm,
        "nees": nees_all,
        "nees_per": nees_per,
        "merge_err": merge_err,
        "claims": transformed_landmark_claims(res, ds, al),
        "wall": min(walls),
        "predict_us": 1e6 * run.phases.get("predict", 0.0) / max(run.predict_steps, 1),
        "update_us": 1e6 * run.phases.get("update", 0.0) / upd,
        "steps": run.predict_steps,
        "updates": int(run.counts["updates"]),
        "integration_s": run.phases.get("integration", 0.0),
        "rejected": int(run.counts["rejected"]),
        "unmerged": run.unmerged,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--datasets", nargs="+", default=["mrclam6", "landmark_field"])
    ap.add_argument("--methods", nargs="+", default=["ukf", "ekf"])
    ap.add_argument("--inits", nargs="+", default=["oracle", "encounter"])
    ap.add_argument("--set", default="{}", help="JSON of parameter overrides")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--json", action="store_true", help="also print every result as JSON")
    args = ap.parse_args()
    overrides = json.loads(args.set)
    print(f"# {platform.machine()}, {os.cpu_count()} CPUs, numba {numba.__version__}, numpy {np.__version__}")
    print(
        "| dataset | method | init | robots | team APE m | landmark RMSE m | NEES (3) | merge err m / deg "
        "| wall s | predict us/step | update us | integration s |"
    )
    print("|---|---|---|---:|---:|---:|---:|---|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.datasets:
            ds = load_dataset(name, Path(tmp))
            for kind in args.methods:
                for init in args.inits:
                    r = evaluate(kind, ds, init, overrides, args.repeat)
                    merges = ", ".join(f"{k[5:]}: {t:.2f}/{np.degrees(a):.1f}" for k, (t, a) in r["merge_err"].items())
                    print(
                        f"| {name} | {kind} | {init} | {r['robots']} | {r['team_ape']:.3f} | "
                        f"{r['landmark_rmse']:.3f} ({r['landmarks']}) | {r['nees']:.1f} | {merges or '-'} | "
                        f"{r['wall']:.2f} | {r['predict_us']:.2f} | {r['update_us']:.1f} | "
                        f"{r['integration_s']:.3f} |",
                        flush=True,
                    )
                    if args.json:
                        print(json.dumps(r, default=float))


if __name__ == "__main__":
    main()
