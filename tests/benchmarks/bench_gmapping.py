"""Benchmark (not a test): this repository's grid RBPF engine against
GMapping built from source, on exactly the same noisy inputs.

    .venv/bin/python tests/benchmarks/bench_gmapping.py --gmapping DIR \
        [--runs intel:10-29,fr079:10-19,csail:10-19] [--maps endpoints,full] \
        [--params '{"particle_maps": "endpoints"}'] [--data-root DIR]

DIR is a checkout of openslam_gmapping (github.com/ros-perception/
openslam_gmapping; it never enters this repository). Its scan matcher,
motion model and particle filter are compiled with g++ -O3 into
`gmapping/driver.cpp` (ours), which runs GridSlamProcessor as the ROS
wrapper slam_gmapping sets it up; the build lands in
results/bench/gmapping/ and is reused while the sources are unchanged.

Protocol (`bench_rbpf.py`'s): per (log, seed) the corrected log's laser
poses are the reference, the odometry is `simulate_odometry` of them with
every a = 0.05 and that seed; both engines get the same scans with the same
noisy poses (GMapping through the CARMEN log `bench_rbpf.py --write-log`
writes), 30 particles, one thread, `RBPFParams` mapped onto GMapping's
parameters (`MAPPING`, printed with the table). The engines alternate seed
by seed (even seeds this engine first), each run a fresh process.
ATE: RMSE of the best particle's path at its processed scans against the
reference at the same scans, after SE(2) alignment (evo). Loop CPU: the
process CPU time of the scan loop. Memory: the process's peak RSS, and
what the filter adds: the peak resident size while it runs (VmHWM, reset
just before it starts) less the resident size then (the log read and, for
this engine, the kernels loaded).

--reuse-gmapping takes GMapping's result for an input it has already run
with the same build and parameters from results/bench/gmapping/runs/
(GMapping is deterministic given its seed): for trying settings of this
engine quickly. Its CPU ratios are then not side by side; tables for
RESULTS.md are made without it.

--draws K changes both engines' random draws and nothing else: each
filter is seeded with the input's seed plus K (the noisy inputs stay those
of the seed). Two runs with different K show how far a median moves when
only the filters' luck changes.

--maps chooses GMapping's particle maps: "endpoints" (generateMap off, as
slam_gmapping runs it), "full" (every beam's free cells too, GMapping's
command-line default), or both.
"""

from __future__ import annotations

import argparse
import gzip
import hashlib
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_rbpf

REPO = bench_rbpf.REPO
BUILD = REPO / "results" / "bench" / "gmapping"
DRIVER = Path(__file__).resolve().parent / "gmapping" / "driver.cpp"
SOURCES = [
    "utils/stat.cpp",
    "utils/movement.cpp",
    "sensor/sensor_base/sensor.cpp",
    "sensor/sensor_base/sensorreading.cpp",
    "sensor/sensor_odometry/odometrysensor.cpp",
    "sensor/sensor_odometry/odometryreading.cpp",
    "sensor/sensor_range/rangesensor.cpp",
    "sensor/sensor_range/rangereading.cpp",
    "scanmatcher/smmap.cpp",
    "scanmatcher/scanmatcher.cpp",
    "scanmatcher/eig3.cpp",
    "gridfastslam/gridslamprocessor.cpp",
    "gridfastslam/gridslamprocessor_tree.cpp",
    "gridfastslam/motionmodel.cpp",
]
# CMake's generate_export_header output, empty on Linux.
EXPORTS = [
    "utils",
    "sensor/sensor_base",
    "sensor/sensor_odometry",
    "sensor/sensor_range",
    "log",
    "configfile",
    "scanmatcher",
    "gridfastslam",
]

# Every RBPFParams field: the GMapping parameter it sets, or why none.
MAPPING = [
    ("particles", "particles", ""),
    ("resample_threshold", "resampleThreshold", ""),
    ("obs_gain", "ogain", ""),
    ("linear_update", "linearUpdate", ""),
    ("angular_update", "angularUpdate", ""),
    ("trans_per_trans", "srr", ""),
    ("trans_per_rot", "str", "GMapping's code scales the translation noise by |dtheta| with str"),
    ("rot_per_trans", "srt", "and the heading noise by the distance with srt: the names are swapped"),
    ("rot_per_rot", "stt", ""),
    ("sideways_ratio", "-", "GMapping's motion model fixes sxy = 0.3 srr, the default here"),
    ("linear_step", "lstep", ""),
    ("angular_step", "astep", ""),
    ("refinements", "iterations", ""),
    ("max_rounds", "-", "GMapping has no cap on hill-climbing rounds"),
    ("kernel", "kernelSize", ""),
    ("score_sigma", "sigma", ""),
    ("likelihood_sigma", "lsigma", ""),
    ("null_likelihood", "-", "GMapping's m_nullLikelihood is fixed at -0.5, the default here"),
    ("min_score", "minimumScore", ""),
    ("beam_skip", "lskip", ""),
    ("free_check", "-", "GMapping's free-cell test looks about 100 m away and never fires: off here on endpoint maps"),
    ("same_surface", "-", "no equivalent"),
    ("use_cell_mean", "-", "GMapping always matches against the cell's mean endpoint"),
    ("resolution", "delta", ""),
    ("tile_size", "-", "GMapping's patches are its own (2^5 cells)"),
    ("usable_range", "maxUrange", ""),
    ("clear_no_return", "-", "GMapping skips beams with no return"),
    ("l_occ, l_free, l_min, l_max", "-", "GMapping counts hits and visits, no log-odds"),
    ("occupied_threshold", "-", "GMapping's matcher: above 0.1 hits per visit, the same test (l_occ = 9 |l_free|)"),
    ("particle_maps", "generateMap", "--maps sets GMapping's; --params this engine's"),
    ("best_by", "-", "GMapping's best particle is the one of highest accumulated weight, as 'cumulative'"),
]
# slam_gmapping's defaults for what RBPFParams has no field for.
SAMPLING = {"llsamplerange": 0.01, "llsamplestep": 0.01, "lasamplerange": 0.005, "lasamplestep": 0.005}


# ---------------------------------------------------------------- the GMapping build


def build_driver(source: Path) -> Path:
    """The driver linked with GMapping's sources, rebuilt when they change."""
    missing = [s for s in SOURCES if not (source / s).is_file()]
    if missing:
        sys.exit(f"--gmapping {source}: not an openslam_gmapping checkout (no {missing[0]})")
    digest = hashlib.sha256(DRIVER.read_bytes())
    for s in SOURCES:
        digest.update((source / s).read_bytes())
    exe = BUILD / f"driver-{digest.hexdigest()[:12]}"
    if exe.exists():
        return exe
    include = BUILD / "include"
    for lib in EXPORTS:
        macro = lib.rsplit("/", 1)[-1].upper() + "_EXPORT"
        header = include / "gmapping" / lib / f"{lib.rsplit('/', 1)[-1]}_export.h"
        header.parent.mkdir(parents=True, exist_ok=True)
        header.write_text(f"#pragma once\n#define {macro}\n")
    if shutil.which("g++") is None:
        sys.exit("building the GMapping driver needs g++ (apt-get install g++)")
    cmd = ["g++", "-O3", "-std=c++14", "-w", "-I", str(source / "include"), "-I", str(include)]
    cmd += [str(source / s) for s in SOURCES] + [str(DRIVER), "-o", str(exe) + ".tmp"]
    print(f"building GMapping's driver: {' '.join(cmd[:6])} ... ({len(SOURCES)} sources)", file=sys.stderr)
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode:
        sys.exit(f"building the GMapping driver failed:\n{out.stderr[-3000:]}")
    os.replace(str(exe) + ".tmp", exe)
    return exe


def gmapping_args(params, angle_min: float, increment: float, range_max: float, maps: str, seed: int) -> list[str]:
    values = {
        "particles": params.particles,
        "resample_threshold": params.resample_threshold,
        "ogain": params.obs_gain,
        "linear_update": params.linear_update,
        "angular_update": params.angular_update,
        "srr": params.trans_per_trans,
        "srt": params.rot_per_trans,  # see MAPPING
        "str": params.trans_per_rot,
        "stt": params.rot_per_rot,
        "lstep": params.linear_step,
        "astep": params.angular_step,
        "iterations": params.refinements,
        "kernel": params.kernel,
        "sigma": params.score_sigma,
        "lsigma": params.likelihood_sigma,
        "min_score": params.min_score,
        "lskip": params.beam_skip,
        "delta": params.resolution,
        "max_urange": params.usable_range,
        "max_range": range_max,
        "angle_min": angle_min,
        "angle_increment": increment,
        "generate_map": 1 if maps == "full" else 0,
        "seed": seed,
    } | SAMPLING
    return [f"{k}={v!r}" for k, v in values.items()]


def run_gmapping(exe: Path, log_gz: Path, reference: np.ndarray, times: np.ndarray, args: list[str]) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "input.log"
        log.write_bytes(gzip.decompress(log_gz.read_bytes()))
        out = Path(tmp) / "path.txt"
        run = subprocess.run(
            [str(exe), str(log), str(out), *args], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
        )
        if run.returncode:
            sys.exit(f"GMapping driver failed on {log_gz}: {run.stderr.strip().splitlines()[-1:]}")
        lines = out.read_text().splitlines()
    stats = dict(kv.split("=") for kv in lines[-1].split()[1:])
    path = np.array([[float(v) for v in ln.split()] for ln in lines[:-1]])
    rows = np.searchsorted(times, path[:, 0] - 1e-7)
    if not np.allclose(times[rows], path[:, 0], atol=1e-6):
        sys.exit("GMapping's path has times that are not the log's")
    return {
        "ate_m": bench_rbpf.ate(path[:, 1:], reference[rows]),
        "cpu_s": float(stats["loop_cpu_s"]),
        "peak_rss_mb": float(stats["peak_rss_mb"]),
        "rss_before_mb": float(stats["rss_ready_mb"]),
        "filter_peak_mb": float(stats["filter_peak_mb"]),
        "processed": int(stats["processed"]),
    }


# ---------------------------------------------------------------- the table


def parse_runs(text: str) -> list[tuple[str, list[int]]]:
    plan = []
    for part in text.split(","):
        name, _, seeds = part.partition(":")
        if name not in bench_rbpf.LOGS or not seeds:
            sys.exit(f"--runs: want log:first-last with log one of {sorted(bench_rbpf.LOGS)}, got {part!r}")
        lo, _, hi = seeds.partition("-")
        plan.append((name, list(range(int(lo), int(hi or lo) + 1))))
    return plan


def noisy_times(name: str, root: Path) -> tuple[np.ndarray, np.ndarray, tuple]:
    from mrslam.datasets.carmen import flaser_geometry

    fl, _, params = bench_rbpf.load(root / "radish" / bench_rbpf.LOGS[name])
    t = np.array(fl.t, dtype=float)
    for k in range(1, len(t)):  # as bench_rbpf.write_noisy_log writes them
        t[k] = max(t[k], t[k - 1] + 1e-3)
    return fl.laser_pose, t, flaser_geometry(fl.ranges.shape[1], params)


def row_text(name, seed, ours, gms) -> str:
    cells = [f"{name}", f"{seed}", f"{ours['ate_m']:.3f}"] + [f"{g['ate_m']:.3f}" for g in gms.values()]
    cells += [f"{ours['cpu_s']:.1f}"] + [f"{g['cpu_s']:.1f}" for g in gms.values()]
    cells += [f"{g['cpu_s'] / ours['cpu_s']:.2f}" for g in gms.values()]
    cells += [f"{ours['filter_peak_mb'] - ours['rss_before_mb']:.0f} / {ours['peak_rss_mb']:.0f}"]
    cells += [f"{g['filter_peak_mb'] - g['rss_before_mb']:.0f} / {g['peak_rss_mb']:.0f}" for g in gms.values()]
    return "| " + " | ".join(cells) + " |"


def summary(name: str, label: str, runs: list[dict], ours: list[dict] | None) -> str:
    ate = [r["ate_m"] for r in runs]
    cpu = [r["cpu_s"] for r in runs]
    added = [r["filter_peak_mb"] - r["rss_before_mb"] for r in runs]
    over = [str(r["seed"]) for r in runs if r["ate_m"] > 0.5]
    ratio = ""
    if ours is not None:
        q = [r["cpu_s"] / o["cpu_s"] for r, o in zip(runs, ours, strict=True)]
        ratio = f"{statistics.median(q):.2f} ({min(q):.2f}-{max(q):.2f})"
    return (
        f"| {name} | {label} | {statistics.median(ate):.3f} ({min(ate):.3f}-{max(ate):.3f}) "
        f"| {len(over)}{' (' + ', '.join(over) + ')' if over else ''} | {statistics.median(cpu):.1f} | {ratio} "
        f"| {statistics.median(added):.0f} | {max(r['peak_rss_mb'] for r in runs):.0f} |"
    )


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--gmapping", type=Path, required=True, help="an openslam_gmapping checkout")
    ap.add_argument("--runs", default="intel:10-29,fr079:10-19,csail:10-19", help="log:first-last seeds, ...")
    ap.add_argument("--maps", default="endpoints", help="GMapping's particle maps: endpoints, full or both")
    ap.add_argument("--params", help="this engine's RBPFParams other than the defaults, as JSON")
    ap.add_argument("--particles", type=int, default=30)
    ap.add_argument("--reuse-gmapping", action="store_true", help="GMapping's earlier result where there is one")
    ap.add_argument("--draws", type=int, default=0, help="seed both filters' random draws with the seed plus this")
    ap.add_argument("--data-root", help="folder holding radish/ (default: MRSLAM_DATA_ROOT, else data/)")
    args = ap.parse_args(argv)
    maps = args.maps.split(",")
    if not maps or not set(maps) <= {"endpoints", "full"}:
        sys.exit(f"--maps: endpoints, full or both, got {args.maps!r}")
    plan = parse_runs(args.runs)
    root = bench_rbpf.data_root(args.data_root)
    exe = build_driver(args.gmapping.resolve())
    from mrslam.algorithms.rbpf.method import parse_params

    extra = json.loads(args.params) if args.params else {}
    params = parse_params({"particles": args.particles} | extra)
    os.environ["NUMBA_NUM_THREADS"] = "1"
    logs = BUILD / "logs"
    child_args = argparse.Namespace(
        root=root, write_log=logs, params=json.dumps(extra) if extra else None, draws=args.draws
    )

    header = (
        "| log | seed | ATE m (this) | "
        + " | ".join(f"ATE m (GMapping {m})" for m in maps)
        + " | loop CPU s (this) | "
        + " | ".join(f"loop CPU s (GMapping {m})" for m in maps)
        + " | "
        + " | ".join(f"CPU GMapping {m} / this" for m in maps)
        + " | MB added / peak (this) | "
        + " | ".join(f"MB added / peak (GMapping {m})" for m in maps)
        + " |"
    )
    print(header)
    print("|" + "---|" * (header.count("|") - 1))
    results: dict[str, list] = {}
    for name, seeds in plan:
        reference, times, (angle_min, increment, range_max) = noisy_times(name, root)
        for seed in seeds:
            order = ["this", *maps] if seed % 2 == 0 else [*maps, "this"]
            got: dict[str, dict] = {}
            log_gz = logs / f"{name}-noisy-seed{seed}.log.gz"
            if "this" != order[0] and not log_gz.exists():
                order = ["this", *maps]  # the log is written by this engine's run
            for who in order:
                if who == "this":
                    got[who] = bench_rbpf.child(name, args.particles, seed, child_args) | {"seed": seed}
                else:
                    a = gmapping_args(params, angle_min, increment, range_max, who, seed + args.draws)
                    key = hashlib.sha256(f"{exe.name} {name} {seed} {' '.join(a)}".encode()).hexdigest()[:16]
                    cached = BUILD / "runs" / f"{name}-seed{seed}-{who}-{key}.json"
                    if args.reuse_gmapping and cached.exists():
                        got[who] = json.loads(cached.read_text())
                    else:
                        got[who] = run_gmapping(exe, log_gz, reference, times, a) | {"seed": seed}
                        cached.parent.mkdir(parents=True, exist_ok=True)
                        cached.write_text(json.dumps(got[who]))
            results.setdefault(name, []).append(got)
            print(row_text(name, seed, got["this"], {m: got[m] for m in maps}), flush=True)

    print(
        "\n| log, seeds | engine | median ATE m (range) | ATE > 0.5 m | loop CPU s (median) "
        "| GMapping / this, loop CPU per seed (median, range) | MB the filter adds (median) | peak RSS MB |"
    )
    print("|---|---|---|---|--:|---|--:|--:|")
    for name, rows in results.items():
        seeds = f"{rows[0]['this']['seed']}-{rows[-1]['this']['seed']}"
        ours = [r["this"] for r in rows]
        print(summary(f"{name}, {seeds}", "this engine", ours, None))
        for m in maps:
            print(summary(f"{name}, {seeds}", f"GMapping, {m}", [r[m] for r in rows], ours))
    print("\nParameter mapping (RBPFParams -> GMapping):\n")
    print("| RBPFParams | GMapping | note |\n|---|---|---|")
    for field, gm, note in MAPPING:
        print(f"| {field} | {gm} | {note} |")
    print(f"\nGMapping's sampling steps (slam_gmapping defaults): {SAMPLING}; map box -100..100 m, grown as needed")


if __name__ == "__main__":
    main()
