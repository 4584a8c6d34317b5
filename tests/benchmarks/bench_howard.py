"""Benchmark of the method `howard` (not a test): integration time, total
time and team APE over a few seeds, 30 particles (RBPFParams defaults);
with `hybrid` among the variants, also the hybrid method's integration
against Howard's, run by run.

    .venv/bin/python tests/benchmarks/bench_howard.py [--datasets vicon_lab,ap_hill,intel,csail,fr079]
        [--variants howard,howard_known] [--seeds 1,2,3] [--data-root DIR] [--json FILE]
    .venv/bin/python tests/benchmarks/bench_howard.py --variants hybrid,hybrid_eager,howard   # side by side

Protocol:
- data: each data set built once by the registry (simulated ones generated
  from their scenario and seed; RADISH splits from the data root) and
  written to a canonical MCAP; every run reads that MCAP, hides the ground
  truth and passes the oracle inputs exactly as the `run` stage does;
- variants: howard (init: encounter, the defaults: exact encounter,
  interleave causal_first, acausal queue drained at the encounter),
  howard_known (init: oracle), howard_end (interleave: end), howard_rr
  (acausal_per_step: 1), howard_noise (encounter_noise: true); hybrid
  (the hybrid method, config defaults: lazy fusion), hybrid_eager (fusion:
  eager);
- side by side (`hybrid` and `howard` both given, `hybrid_eager` too if
  given): for each data set the runs alternate hybrid, (hybrid_eager,)
  howard, hybrid ... over the seeds, so that all see the same machine
  state, and the table gives each seed's ratio of Howard's integration to
  the hybrid's (each method's own integration phase in its own run: the
  hybrid's at its map merges, Howard's at its encounters, as the hybrid
  paper compares them), also with the hybrid's deferred fusion (the fused
  tiles computed later, when first read) added to its integration;
- each run is a fresh process; the numba kernels are loaded from the cache
  and run once on a toy scan before the clock starts; "total" is the wall
  time of `howard_method.run`, "integration" its phase of that name (all
  work spent on the acausal queues), CPU the process time of the run (all
  threads);
- team APE: `ape_team` over the robots of the result (one SE(2) alignment
  for all), as the evaluate stage computes it; merge error: the relative
  pose frame origin (robot1) -> newcomer of each Merge against the truth
  (`merge_errors`, as the evaluate stage).
The machine's load average is recorded: on a shared 2-CPU machine it moves
the wall-clock figures more than anything else.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
DATASETS = ("vicon_lab", "ap_hill", "intel", "csail", "fr079")
VARIANTS = {
    "howard": {"init": "encounter"},
    "howard_known": {"init": "oracle"},
    "howard_end": {"init": "encounter", "interleave": "end"},
    "howard_rr": {"init": "encounter", "acausal_per_step": 1},
    "howard_noise": {"init": "encounter", "encounter_noise": True},
    "hybrid": {},
    "hybrid_eager": {"fusion": "eager"},
}


def data_root(arg: str | None) -> Path | None:
    from mrslam.datasets import registry

    return registry.data_root_holding("radish", arg)


def build_mcap(name: str, root: Path | None, cache: Path) -> Path:
    from mrslam.datasets import registry
    from mrslam.datasets.convert import build
    from mrslam.datasets.mcap_io import write_dataset
    from mrslam.datasets.simulator import generate

    out = cache / f"{name}.mcap"
    if out.exists():
        return out
    entry = registry.load_entry(name)
    if entry.simulated:
        generate(entry.folder, cache / name / "raw")
        ds = build(entry, None, raw_dir=cache / name / "raw")
    else:
        if root is None:
            raise SystemExit(f"{name}: no data root with radish/ (set MRSLAM_DATA_ROOT or --data-root)")
        ds = build(entry, root)
    write_dataset(out, ds)
    return out


# ---------------------------------------------------------------- one run (child process)


def warm_up(ds) -> None:
    from mrslam.algorithms.rbpf import LaserGeometry, ParticleFilter, RBPFParams

    laser = LaserGeometry.from_scans(next(iter(ds.robots.values())).scans)
    pf = ParticleFilter(RBPFParams(particles=2), laser, seed=0)
    for k in range(3):
        pf.step((0.6 * k, 0.0, 0.0), np.full(laser.n_beams, 2.0))


def run_one(mcap: Path, variant: str, seed: int) -> dict:
    from mrslam.algorithms.howard import method as howard_method
    from mrslam.algorithms.hybrid import method as hybrid_method
    from mrslam.algorithms.interface import without_ground_truth
    from mrslam.datasets.ground_truth import true_start_pose
    from mrslam.datasets.mcap_io import read_dataset
    from mrslam.evaluation.trajectory_metrics import ape_per_robot, ape_team, associate, merge_errors
    from mrslam.pipelines.run_stage import oracle_inputs

    ds = read_dataset(mcap)
    params = dict(VARIANTS[variant])
    method = hybrid_method if variant.startswith("hybrid") else howard_method
    params |= oracle_inputs(method.METHOD, ds, method.parse_params(params))
    hidden = without_ground_truth(ds)
    warm_up(ds)
    load0 = os.getloadavg()[0]
    t0, c0 = time.perf_counter(), time.process_time()
    res = method.run(hidden, params, seed)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    pairs = {r: associate(ds.robots[r].ground_truth, p) for r, p in res.trajectories.items()}
    team = ape_team(pairs)[0] if res.frame == "common" and len(pairs) > 1 else None
    start = {r: true_start_pose(rs) for r, rs in ds.robots.items()}
    errors = merge_errors(
        [{"robot": m.robot, "start_in_common": m.start_in_common, "via": m.via} for m in res.merges],
        start,
        res.frame_origin,
    )
    merges = {
        m.robot: dict(zip(("trans_m", "rot_rad"), errors[m.robot], strict=True), t=m.t)
        for m in res.merges
        if m.robot in errors
    }
    return {
        "dataset": ds.name,
        "variant": variant,
        "seed": seed,
        "frame": res.frame,
        "robots": sorted(res.trajectories),
        "total_s": wall,
        "cpu_s": cpu,
        "integration_s": res.phases.get("integration", 0.0),
        "deferred_fusion_s": res.phases.get("deferred_fusion", 0.0),
        "phases_s": res.phases,
        "team_ape_m": team,
        "ape_m": {r: ape_per_robot(p) for r, p in pairs.items()},
        "merges": merges,
        "notes": res.notes,
        "load_start": load0,
        "load_end": os.getloadavg()[0],
    }


# ---------------------------------------------------------------- the table (parent process)


def child(mcap: Path, variant: str, seed: int) -> dict:
    cmd = [sys.executable, __file__, "--one", str(mcap), variant, str(seed)]
    out = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO)
    if out.returncode:
        sys.exit(f"run {mcap.stem} {variant} seed={seed} failed:\n{out.stderr}")
    row = json.loads(out.stdout.strip().splitlines()[-1])
    team = "n/a" if row["team_ape_m"] is None else f"{row['team_ape_m']:.3f} m"
    print(
        f"  {row['dataset']:9s} {variant:12s} seed={seed}: integration {row['integration_s']:.2f} s, "
        f"total {row['total_s']:.1f} s, team APE {team}, load {row['load_start']:.1f}",
        file=sys.stderr,
        flush=True,
    )
    return row


def _med_range(vals, fmt):
    vals = [v for v in vals if v is not None]
    if not vals:
        return "n/a"
    return f"{fmt.format(statistics.median(vals))} ({fmt.format(min(vals))}-{fmt.format(max(vals))})"


def markdown(groups: list[list[dict]]) -> str:
    lines = [
        "| data set | variant | seeds | integration s | total s | CPU s | team APE m | merge error m / rad "
        "| robots in result | load |",
        "|---|---|---|--:|--:|--:|--:|--:|---|--:|",
    ]
    for rows in groups:
        r0 = rows[0]
        merged = sorted({k for r in rows for k in r["merges"]})

        def med(k, key):
            return statistics.median(r["merges"][k][key] for r in rows if k in r["merges"])  # noqa: B023 -- called within this iteration only

        merr = "; ".join(f"{k}: {med(k, 'trans_m'):.2f} / {med(k, 'rot_rad'):.3f}" for k in merged) or "-"
        lines.append(
            f"| {r0['dataset']} | {r0['variant']} | {','.join(str(r['seed']) for r in rows)} "
            f"| {_med_range([r['integration_s'] for r in rows], '{:.2f}')} "
            f"| {_med_range([r['total_s'] for r in rows], '{:.1f}')} "
            f"| {statistics.median(r['cpu_s'] for r in rows):.1f} "
            f"| {_med_range([r['team_ape_m'] for r in rows], '{:.3f}')} | {merr} "
            f"| {', '.join(r0['robots'])} ({r0['frame']}) | {statistics.median(r['load_start'] for r in rows):.1f} |"
        )
    return "\n".join(lines)


def _team_ape(r: dict) -> str:
    return "n/a" if r["team_ape_m"] is None else f"{r['team_ape_m']:.3f}"


def ratio_table(rows: list[dict]) -> str:
    """Per data set and seed: the hybrid's integration (and, with lazy
    fusion, the fused tiles it computed later, on first read), Howard's, and
    Howard / hybrid on the integration alone and with the deferred part
    added; the eager-fusion hybrid beside them when it ran."""
    by = {(r["dataset"], r["seed"], r["variant"]): r for r in rows}
    eager = any(r["variant"] == "hybrid_eager" for r in rows)
    head = [
        "data set",
        "seed",
        "hybrid integration s",
        "deferred fusion s",
        "Howard integration s",
        "Howard / hybrid",
        "Howard / (hybrid + deferred)",
    ]
    if eager:
        head += ["eager hybrid integration s", "Howard / eager", "total s lazy / eager"]
    head += ["hybrid team APE m", "Howard team APE m", "load"]
    lines = ["| " + " | ".join(head) + " |", "|---|" + "--:|" * (len(head) - 1)]
    ratios: dict[str, list[float]] = {}
    with_deferred: dict[str, list[float]] = {}
    for (name, seed, v), h in by.items():
        w = by.get((name, seed, "howard"))
        if v != "hybrid" or w is None:
            continue
        both = h["integration_s"] + h["deferred_fusion_s"]
        ratio = w["integration_s"] / h["integration_s"] if h["integration_s"] > 0 else float("nan")
        ratio2 = w["integration_s"] / both if both > 0 else float("nan")
        ratios.setdefault(name, []).append(ratio)
        with_deferred.setdefault(name, []).append(ratio2)
        cells = [
            name,
            str(seed),
            f"{h['integration_s']:.3f}",
            f"{h['deferred_fusion_s']:.3f}",
            f"{w['integration_s']:.2f}",
            f"{ratio:.0f}",
            f"{ratio2:.0f}",
        ]
        if eager:
            e = by.get((name, seed, "hybrid_eager"))
            cells += (
                ["n/a"] * 3
                if e is None
                else [
                    f"{e['integration_s']:.3f}",
                    f"{w['integration_s'] / e['integration_s']:.0f}",
                    f"{h['total_s']:.1f} / {e['total_s']:.1f}",
                ]
            )
        cells += [_team_ape(h), _team_ape(w), f"{max(h['load_start'], w['load_start']):.1f}"]
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    lines.append(
        "Median Howard / hybrid per data set: "
        + ", ".join(f"{k} {statistics.median(v):.0f}" for k, v in ratios.items())
    )
    lines.append(
        "... with the deferred fusion added to the hybrid's integration: "
        + ", ".join(f"{k} {statistics.median(v):.0f}" for k, v in with_deferred.items())
    )
    return "\n".join(lines)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--datasets", default=",".join(DATASETS))
    ap.add_argument("--variants", default="howard,howard_known")
    ap.add_argument("--seeds", default="1,2,3")
    ap.add_argument("--data-root", help="folder holding radish/ (default: MRSLAM_DATA_ROOT, else data/)")
    ap.add_argument("--cache", type=Path, help="folder for the built MCAPs (default: a temporary one)")
    ap.add_argument("--json", type=Path, help="also write every run's record here")
    ap.add_argument("--one", nargs=3, metavar=("MCAP", "VARIANT", "SEED"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one:
        mcap, variant, seed = args.one
        print(json.dumps(run_one(Path(mcap), variant, int(seed))))
        return
    import numba

    print(
        f"machine: {platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}, "
        f"numpy {np.__version__}, numba {numba.__version__} ({numba.config.NUMBA_NUM_THREADS} threads)",
        file=sys.stderr,
    )
    variants = args.variants.split(",")
    unknown = sorted(set(variants) - set(VARIANTS))
    if unknown:
        sys.exit(f"unknown variant(s) {unknown}; known: {sorted(VARIANTS)}")
    seeds = [int(s) for s in args.seeds.split(",")]
    root = data_root(args.data_root)
    with tempfile.TemporaryDirectory() as tmp:
        cache = args.cache or Path(tmp)
        cache.mkdir(parents=True, exist_ok=True)
        groups, rows = [], []
        for name in args.datasets.split(","):
            mcap = build_mcap(name, root, cache)
            side_by_side = "hybrid" in variants and "howard" in variants
            alternated = ("hybrid", "hybrid_eager", "howard") if side_by_side else ()
            if side_by_side:
                pair = {v: [] for v in alternated if v in variants}
                for s in seeds:
                    for v in pair:
                        pair[v].append(child(mcap, v, s))
                done = list(pair.values())
            else:
                done = []
            for v in variants:
                if v in alternated:
                    continue
                done.append([child(mcap, v, s) for s in seeds])
            groups += done
            rows += [r for runs in done for r in runs]
    print(markdown(groups))
    if any(r["variant"] == "hybrid" for r in rows):
        print()
        print(ratio_table(rows))
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
