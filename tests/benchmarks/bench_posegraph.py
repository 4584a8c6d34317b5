"""Benchmark of the pose-graph reference (not a test): the GTSAM back end on
the g2o benchmark graphs, and method `posegraph` on the data sets.

    .venv/bin/python tests/benchmarks/bench_posegraph.py [--repeat N] [--data-root DIR]
        [--datasets intel mrclam6 vicon_lab landmark_field] [--solvers batch isam2]

g2o graphs: batch Levenberg-Marquardt from the file's vertices (best of N
runs), chi2 before and after, and for M3500 the RMS distance of the result
from the true node poses after SE(2) alignment; then the same graph solved
incrementally by iSAM2, one pose at a time (one run). Data sets: one run of
the method per solver (numba kernels compiled beforehand), its phase times,
and the team ATE against ground truth in the common frame (SE(2)-aligned,
every odometry time); "cpu s" is the process CPU time, the better figure
on a shared machine. Simulated data sets are generated into a temporary
folder first.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import gtsam
import numpy as np

from mrslam.algorithms.interface import without_ground_truth
from mrslam.algorithms.posegraph import method as posegraph_method
from mrslam.algorithms.posegraph.backend import chi2, graph_from_g2o, optimize_batch, poses_of, replay_incrementally
from mrslam.algorithms.posegraph.registration import ate_rmse, fit_se2, residuals
from mrslam.algorithms.posegraph.scan_match import Reference, ScanMatchParams, match
from mrslam.datasets import registry
from mrslam.datasets.convert import build
from mrslam.datasets.detections import interpolate_poses
from mrslam.datasets.g2o import read_g2o, read_node_poses
from mrslam.datasets.simulator import generate

REPO = Path(__file__).resolve().parents[2]
SIMULATED = ("vicon_lab", "landmark_field", "ap_hill")


def data_root(arg: str | None) -> Path:
    from mrslam.datasets import registry

    return registry.data_root_holding("posegraph", arg) or sys.exit(
        "no data root with posegraph/: set MRSLAM_DATA_ROOT or pass --data-root"
    )


def bench_g2o(root: Path, repeat: int) -> None:
    print("graph      poses edges  chi2 initial  chi2 final  LM its  LM s (best)  iSAM2 s  iSAM2 chi2  ATE m")
    for name, truth_file in (("manhattanOlson3500", "manhattanOlson3500_nodes_groundTruth.dat"), ("intel", None)):
        pg = read_g2o(root / "posegraph" / f"{name}.g2o")
        graph, initial, keys = graph_from_g2o(pg)
        times = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            result, report = optimize_batch(graph, initial)
            times.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        inc = replay_incrementally(graph, initial, keys)
        t_inc = time.perf_counter() - t0
        ate = "-"
        if truth_file:
            ate = f"{ate_rmse(poses_of(result, keys), read_node_poses(root / 'posegraph' / truth_file)):.3f}"
        print(
            f"{name[:10]:10s} {pg.n_vertices:5d} {pg.n_edges:5d} {chi2(graph, initial):13.1f} "
            f"{chi2(graph, result):11.2f} {report.iterations:7d} {min(times):12.3f} {t_inc:8.2f} "
            f"{chi2(graph, inc.estimate()):11.2f}  {ate}"
        )


def load(name: str, root: Path, tmp: Path):
    entry = registry.load_entry(name)
    if name in SIMULATED:
        generate(entry.folder, tmp / name)
        return build(entry, None, raw_dir=tmp / name)
    return build(entry, root)


def team_ate(ds, result) -> float:
    est, ref = [], []
    for r, traj in result.trajectories.items():
        gt, inside = interpolate_poses(ds.robots[r].ground_truth, traj.t)
        est.append(traj.pose[inside])
        ref.append(gt[inside])
    est, ref = np.vstack(est), np.vstack(ref)
    return float(np.sqrt(np.mean(residuals(fit_se2(est, ref), est, ref) ** 2)))


def warm_up() -> None:
    pts = np.random.default_rng(0).uniform(-3, 3, (200, 2))
    match(Reference(pts, ScanMatchParams()), pts, np.zeros(3), ScanMatchParams(), 0.2, 0.05)


def bench_datasets(root: Path, names: list[str], solvers: list[str]) -> None:
    warm_up()
    print(
        "dataset         solver robots joined  poses factors   wall s    cpu s  build s  optimize s  "
        "scan_matching s  mapping s  team ATE m"
    )
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            ds = load(name, root, Path(tmp))
            hidden = without_ground_truth(ds)
            for solver in solvers:
                t0, c0 = time.perf_counter(), time.process_time()
                res = posegraph_method.run(hidden, {"solver": solver}, seed=1)
                wall, cpu = time.perf_counter() - t0, time.process_time() - c0
                info = [n for n in res.notes if n.startswith("solver ")][0].split(", ")
                factors, poses = info[1].split()[0], info[2].split()[0]
                ph = res.phases
                print(
                    f"{name:15s} {solver:6s} {len(ds.robots):6d} {len(res.trajectories):6d} {poses:>6s} "
                    f"{factors:>7s} {wall:8.2f} {cpu:8.2f} {ph.get('build', 0):8.2f} "
                    f"{ph.get('optimize', 0):11.2f} {ph.get('scan_matching', 0):16.2f} "
                    f"{ph.get('mapping', 0):10.2f} {team_ate(ds, res):11.3f}",
                    flush=True,
                )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--data-root")
    ap.add_argument("--datasets", nargs="*", default=["intel", "mrclam6", "vicon_lab", "landmark_field"])
    ap.add_argument("--solvers", nargs="*", default=["batch", "isam2"])
    args = ap.parse_args()
    root = data_root(args.data_root)
    print(
        f"# {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
        f"gtsam {getattr(gtsam, '__version__', '4.3')}, numpy {np.__version__}, "
        f"load average {os.getloadavg()[0]:.1f}"
    )
    bench_g2o(root, args.repeat)
    if args.datasets:
        bench_datasets(root, args.datasets, args.solvers)


if __name__ == "__main__":
    main()
