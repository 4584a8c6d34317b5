"""Benchmark of the grid RBPF (not a test): each RADISH corrected log run as
ONE robot with simulated odometry noise, against the reference trajectory.

    .venv/bin/python tests/benchmarks/bench_rbpf.py [--seeds-30 10,11,...,29]
        [--seeds-other 10,11,12] [--only intel] [--write-log DIR] [--data-root DIR]
        [--params '{"clear_no_return": false}']
    .venv/bin/python tests/benchmarks/bench_rbpf.py --only intel --particles 30 --seeds-30 10,11,12,13 \
        --pools mapped,numpy            # the tile pool's memory, side by side

The default seeds (10 and up) were not used while choosing the defaults of
`RBPFParams` (seeds 0-9 were).

Protocol (the one the GMapping anchor was measured on):
- reference: the FLASER laser poses of the corrected log;
- odometry: `motion_model.simulate_odometry(reference, OdometryNoise(),
  np.random.default_rng(seed))`, i.e. each reference step decomposed into
  rot1, trans, rot2 and corrupted with sd_rot = 0.05 |rot| + 0.05 trans,
  sd_trans = 0.05 trans + 0.05 (|rot1| + |rot2|) (rot1 = 0 below 1 cm,
  rotations folded to min(|r|, pi - |r|));
- filter: `ParticleFilter(RBPFParams(particles=N), laser, seed=seed)` with
  every other parameter at its default; it sees each scan with the noisy
  odometry pose of its time;
- ATE: RMSE of the best particle's trajectory (its ancestry, at the
  processed scans) against the reference at the same scans, after SE(3)
  Umeyama alignment without scale (evo; the data are planar, so this is the
  SE(2) alignment); the odometry ATE is over all scans.

Every run is a fresh process, so that its peak RSS (ru_maxrss: interpreter,
numpy, numba/LLVM and the log included) is its own; the kernels are loaded
from numba's cache and run once on a toy scan before the clock starts.
Scans/s is processed scans per wall second of the filter loop. The machine
load average is recorded, since on a shared 2-CPU machine it moves the
wall-clock figures more than anything else.

--pools mapped,numpy runs every chosen (log, particles, seed) once with
each kind of tile pool memory (`rbpf/tile_memory.py`: an anonymous mapping
grown in place, or numpy's resize), alternating, and prints the paired
ratios of scans/s and peak RSS; the maps are the same either way (the ATE
column shows it).

--write-log DIR writes, for each (log, seed), the exact noisy input as a
CARMEN log (FLASER with the noisy odometry in both pose fields, plus ODOM
lines; times made strictly increasing where the original repeats them), for
running another implementation on the same data.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
LOGS = {"intel": "intel-corrected.log.gz", "fr079": "freiburg-079-corrected.log.gz", "csail": "csail-corrected.log.gz"}


def data_root(arg: str | None) -> Path:
    from mrslam.datasets import registry

    return registry.data_root_holding("radish", arg) or sys.exit(
        "no data root with radish/: set MRSLAM_DATA_ROOT or pass --data-root"
    )


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def status_mb(key: str) -> float:
    """A size from /proc/self/status (VmRSS: resident now, VmHWM: its peak)."""
    with open("/proc/self/status") as f:
        kb = next(int(line.split()[1]) for line in f if line.startswith(key + ":"))
    return kb / 1024.0


def reset_peak() -> None:
    """Start VmHWM afresh (Linux 4.0+), so that the filter's own peak can be
    read, not that of reading the log before it."""
    with open("/proc/self/clear_refs", "w") as f:
        f.write("5")


# ---------------------------------------------------------------- one run (child process)


def load(path: Path):
    from mrslam.algorithms.rbpf import LaserGeometry
    from mrslam.datasets.carmen import flaser_geometry, read_carmen

    log = read_carmen(path, time_order="keep")
    fl = log.flaser
    angle_min, inc, range_max = flaser_geometry(fl.ranges.shape[1], log.params)
    laser = LaserGeometry(angle_min + inc * np.arange(fl.ranges.shape[1]), range_min=0.0, range_max=range_max)
    return fl, laser, log.params


def noisy_odometry(reference: np.ndarray, seed: int) -> np.ndarray:
    from mrslam.core.motion_model import OdometryNoise, simulate_odometry

    return simulate_odometry(reference, OdometryNoise(), np.random.default_rng(seed))


def ate(est: np.ndarray, ref: np.ndarray) -> float:
    from evo.core import metrics
    from evo.core.trajectory import PoseTrajectory3D

    def traj(p):
        xyz = np.column_stack([p[:, 0], p[:, 1], np.zeros(len(p))])
        quat = np.column_stack([np.cos(p[:, 2] / 2), np.zeros(len(p)), np.zeros(len(p)), np.sin(p[:, 2] / 2)])
        return PoseTrajectory3D(
            positions_xyz=xyz, orientations_quat_wxyz=quat, timestamps=np.arange(len(p), dtype=float)
        )

    e, r = traj(est), traj(ref)
    e.align(r, correct_scale=False)
    ape = metrics.APE(metrics.PoseRelation.translation_part)
    ape.process_data((r, e))
    return float(ape.get_statistic(metrics.StatisticsType.rmse))


def warm_up(laser) -> None:
    from mrslam.algorithms.rbpf import ParticleFilter, RBPFParams

    pf = ParticleFilter(RBPFParams(particles=2), laser, seed=0)
    ranges = np.full(laser.n_beams, 2.0)
    for k in range(3):
        pf.step((0.6 * k, 0.0, 0.0), ranges)


def write_noisy_log(path: Path, fl, odom: np.ndarray, params: dict, source: str, seed: int) -> None:
    from mrslam.datasets.carmen import CarmenLaser, CarmenOdometry
    from mrslam.datasets.carmen_writer import write_carmen

    t = np.array(fl.t, dtype=float)
    for k in range(1, len(t)):  # CARMEN wants strictly increasing times
        t[k] = max(t[k], t[k - 1] + 1e-3)
    # The original PARAM lines (laser range and the like) come along.
    params = {k: v for k, v in params.items() if v and not any(c.isspace() for c in k + v)}
    write_carmen(
        path,
        params=params,
        odom=CarmenOdometry(t=t, pose=odom),
        flaser=CarmenLaser(t=t, ranges=fl.ranges, laser_pose=odom, odom_pose=odom),
        comments=[
            f"{source} with simulated odometry: motion_model.simulate_odometry, "
            f"OdometryNoise() defaults, np.random.default_rng({seed})",
            "times made strictly increasing (+1 ms where the original repeats)",
        ],
    )


def run_one(
    name: str,
    particles: int,
    seed: int,
    root: Path,
    write_log: Path | None,
    extra: dict | None = None,
    pool: str = "mapped",
    draws: int = 0,
) -> dict:
    import numba

    from mrslam.algorithms.interface import PhaseTimer
    from mrslam.algorithms.rbpf import ParticleFilter, tile_memory
    from mrslam.algorithms.rbpf.method import parse_params

    tile_memory.MAPPED = pool == "mapped"

    fl, laser, params = load(root / "radish" / LOGS[name])
    reference = fl.laser_pose
    odom = noisy_odometry(reference, seed)
    if write_log is not None:
        write_log.mkdir(parents=True, exist_ok=True)
        write_noisy_log(write_log / f"{name}-noisy-seed{seed}.log.gz", fl, odom, params, LOGS[name], seed)
    warm_up(laser)
    rss_ready = peak_rss_mb()
    reset_peak()
    rss_before = status_mb("VmRSS")
    timer = PhaseTimer()
    pf = ParticleFilter(
        parse_params({"particles": particles} | dict(extra or {})), laser, seed=seed + draws, timer=timer
    )
    load0 = os.getloadavg()[0]
    t0, c0 = time.perf_counter(), time.process_time()
    for k in range(len(reference)):
        pf.step(odom[k], fl.ranges[k], t=float(k))
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    filter_peak = status_mb("VmHWM")
    t, est = pf.trajectory()
    rows = t.astype(int)
    # every particle's ATE: equal values mean the set descends from one ancestor
    per_particle = [ate(e, reference[tt.astype(int)]) for tt, e in (pf.trajectory(0, i) for i in range(pf.n))]
    return {
        "log": name,
        "particles": particles,
        "seed": seed,
        "scans": len(reference),
        "processed": len(rows),
        "wall_s": wall,
        "cpu_s": cpu,
        "scans_per_s": len(rows) / wall,
        "peak_rss_mb": peak_rss_mb(),
        "rss_ready_mb": rss_ready,
        "rss_before_mb": rss_before,
        "filter_peak_mb": filter_peak,
        "map_tiles_mb": pf.maps.unique_bytes() / 1e6,
        "map_unshared_mb": pf.maps.unshared_bytes() / 1e6,
        "ate_m": ate(est, reference[rows]),
        "odom_ate_m": ate(odom, reference),
        "resamplings": pf.resamplings,
        "phases_s": timer.totals,
        "ate_particles_m": [min(per_particle), max(per_particle)],
        "load_start": load0,
        "load_end": os.getloadavg()[0],
        "threads": numba.get_num_threads(),
        "pool": pool,
    }


# ---------------------------------------------------------------- the table (parent process)


def child(name: str, particles: int, seed: int, args, pool: str = "mapped") -> dict:
    cmd = [
        sys.executable,
        __file__,
        "--one",
        name,
        str(particles),
        str(seed),
        "--data-root",
        str(args.root),
        "--pools",
        pool,
    ]
    if args.write_log:
        cmd += ["--write-log", str(args.write_log)]
    if args.params:
        cmd += ["--params", args.params]
    if getattr(args, "draws", 0):
        cmd += ["--draws", str(args.draws)]
    out = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO)
    if out.returncode:
        sys.exit(f"run {name} N={particles} seed={seed} failed:\n{out.stderr}")
    row = json.loads(out.stdout.strip().splitlines()[-1])
    print(
        f"  {name:6s} N={particles:3d} seed={seed}: {row['processed']} scans, {row['scans_per_s']:.1f} scans/s, "
        f"ATE {row['ate_m']:.3f} m, peak RSS {row['peak_rss_mb']:.0f} MB, load {row['load_start']:.1f}, "
        f"pool {pool}",
        file=sys.stderr,
        flush=True,
    )
    return row


def median_ci(values, level: float = 0.95, draws: int = 20000) -> tuple[float, float]:
    """Bootstrap percentile interval of the median (fixed generator: the
    same runs give the same interval)."""
    v = np.asarray(values, float)
    meds = np.median(np.random.default_rng(0).choice(v, (draws, len(v))), axis=1)
    return tuple(float(x) for x in np.percentile(meds, [50 * (1 - level), 50 * (1 + level)]))


def summarise(rows: list[dict]) -> dict:
    def med(key):
        return statistics.median(r[key] for r in rows)

    def rng(key):
        return min(r[key] for r in rows), max(r[key] for r in rows)

    return {
        "log": rows[0]["log"],
        "particles": rows[0]["particles"],
        "seeds": [r["seed"] for r in rows],
        "processed": med("processed"),
        "scans_per_s": med("scans_per_s"),
        "sps_range": rng("scans_per_s"),
        "cpu_per_scan_ms": statistics.median(1e3 * r["cpu_s"] / r["processed"] for r in rows),
        "peak_rss_mb": max(r["peak_rss_mb"] for r in rows),
        "rss_ready_mb": med("rss_ready_mb"),
        "map_tiles_mb": med("map_tiles_mb"),
        "map_unshared_mb": med("map_unshared_mb"),
        "ate_m": med("ate_m"),
        "ate_range": rng("ate_m"),
        "ate_median_ci": median_ci([r["ate_m"] for r in rows]),
        "odom_ate_m": med("odom_ate_m"),
        "load": med("load_start"),
    }


def markdown(summaries: list[dict]) -> str:
    lines = [
        "| log | particles | seeds | scans processed | scans/s (median, range) | CPU ms/scan "
        "| peak RSS MB (ready) | map tiles MB (unshared) | ATE m median (range) | median 95% CI "
        "| odometry ATE m | load |",
        "|---|--:|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|",
    ]
    for s in summaries:
        lines.append(
            f"| {s['log']} | {s['particles']} | {','.join(map(str, s['seeds']))} | {s['processed']:.0f} "
            f"| {s['scans_per_s']:.1f} ({s['sps_range'][0]:.1f}-{s['sps_range'][1]:.1f}) "
            f"| {s['cpu_per_scan_ms']:.0f} | {s['peak_rss_mb']:.0f} ({s['rss_ready_mb']:.0f}) "
            f"| {s['map_tiles_mb']:.1f} ({s['map_unshared_mb']:.0f}) "
            f"| {s['ate_m']:.3f} ({s['ate_range'][0]:.3f}-{s['ate_range'][1]:.3f}) "
            f"| {s['ate_median_ci'][0]:.3f}-{s['ate_median_ci'][1]:.3f} "
            f"| {s['odom_ate_m']:.2f} | {s['load']:.1f} |"
        )
    return "\n".join(lines)


def compare_pools(plan, pools, args) -> None:
    """Each (log, particles, seed) once per pool kind, alternating; paired
    ratios (second kind over first) of scans/s and peak RSS."""
    print(
        f"| log | particles | seed | scans/s {pools[0]} | scans/s {pools[1]} | {pools[1]} / {pools[0]} "
        f"| peak RSS MB {pools[0]} / {pools[1]} | ATE m {pools[0]} / {pools[1]} | load |"
    )
    print("|---|--:|--:|--:|--:|--:|--:|--:|--:|")
    speed, rss = [], []
    for name, n, seeds in plan:
        for seed in seeds:
            a, b = (child(name, n, seed, args, pool) for pool in pools)
            speed.append(b["scans_per_s"] / a["scans_per_s"])
            rss.append(b["peak_rss_mb"] / a["peak_rss_mb"])
            print(
                f"| {name} | {n} | {seed} | {a['scans_per_s']:.1f} | {b['scans_per_s']:.1f} | {speed[-1]:.2f} "
                f"| {a['peak_rss_mb']:.0f} / {b['peak_rss_mb']:.0f} | {a['ate_m']:.3f} / {b['ate_m']:.3f} "
                f"| {a['load_start']:.1f} |",
                flush=True,
            )
    print(
        f"\nscans/s {pools[1]} / {pools[0]}: median {np.median(speed):.2f} "
        f"(range {min(speed):.2f}-{max(speed):.2f}); "
        f"peak RSS {pools[1]} / {pools[0]}: median {np.median(rss):.2f} (range {min(rss):.2f}-{max(rss):.2f})"
    )


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--seeds-30",
        default=",".join(map(str, range(10, 30))),
        help="seeds of the 30-particle Intel runs (default 10-29)",
    )
    ap.add_argument("--seeds-other", default="10,11,12", help="seeds of every other configuration")
    ap.add_argument("--only", choices=sorted(LOGS), help="one log only")
    ap.add_argument("--particles", type=int, choices=(10, 30, 100), help="one particle count only")
    ap.add_argument("--write-log", type=Path, help="write each noisy input as a CARMEN log into this folder")
    ap.add_argument("--data-root", help="folder holding radish/ (default: MRSLAM_DATA_ROOT, else data/)")
    ap.add_argument("--params", help="RBPFParams other than the defaults, as JSON (e.g. for a sweep)")
    ap.add_argument(
        "--pools",
        default="mapped",
        help="tile pool memory: mapped or numpy; both (mapped,numpy) to compare them side by side",
    )
    ap.add_argument(
        "--draws",
        type=int,
        default=0,
        help="the filter's random seed is the input's seed plus this (the inputs stay those of the seed)",
    )
    ap.add_argument("--one", nargs=3, metavar=("LOG", "PARTICLES", "SEED"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    args.root = data_root(args.data_root)
    pools = args.pools.split(",")
    if not pools or not set(pools) <= {"mapped", "numpy"} or len(set(pools)) != len(pools):
        sys.exit(f"--pools: mapped, numpy or both, got {args.pools!r}")
    if args.one:
        name, n, seed = args.one
        print(
            json.dumps(
                run_one(
                    name,
                    int(n),
                    int(seed),
                    args.root,
                    args.write_log,
                    json.loads(args.params) if args.params else None,
                    pools[0],
                    args.draws,
                )
            )
        )
        return
    seeds30 = [int(s) for s in args.seeds_30.split(",")]
    other = [int(s) for s in args.seeds_other.split(",")]
    plan = [
        ("intel", 30, seeds30),
        ("intel", 10, other),
        ("intel", 100, other),
        ("fr079", 30, other),
        ("csail", 30, other),
    ]
    plan = [p for p in plan if args.only in (None, p[0]) and args.particles in (None, p[1])]
    import numba

    print(
        f"machine: {platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}, "
        f"numpy {np.__version__}, numba {numba.__version__} ({numba.config.NUMBA_NUM_THREADS} threads)",
        file=sys.stderr,
    )
    if len(pools) == 2:
        compare_pools(plan, pools, args)
        return
    summaries, rows = [], []
    for name, n, seeds in plan:
        runs = [child(name, n, s, args, pools[0]) for s in seeds]
        rows += runs
        summaries.append(summarise(runs))
    print(markdown(summaries))
    print("\nper run:\n")
    print(
        "| log | particles | seed | processed | scans/s | ATE m | ATE of all particles m | peak RSS MB "
        "| resamplings | load |"
    )
    print("|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|")
    for r in rows:
        print(
            f"| {r['log']} | {r['particles']} | {r['seed']} | {r['processed']} | {r['scans_per_s']:.1f} "
            f"| {r['ate_m']:.3f} | {r['ate_particles_m'][0]:.3f}-{r['ate_particles_m'][1]:.3f} "
            f"| {r['peak_rss_mb']:.0f} | {r['resamplings']} | {r['load_start']:.1f} |"
        )


if __name__ == "__main__":
    main()
