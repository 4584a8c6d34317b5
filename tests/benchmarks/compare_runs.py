"""Benchmark helper (not a test): two reproductions of the same seeds side
by side, per dataset and method, from their results folders.

    .venv/bin/python tests/benchmarks/compare_runs.py A/results B/results \
        [--metrics team_ape_rmse,ape_rmse,merge_trans_error.robot2]

Per (dataset, method, metric): the median over the seeds both ran of each
run's per-seed value (`eval/<dataset>/<method>/seed<k>.json`), and on how
many of those seeds B's is the lower; then each method's CPU (the run
records' `cpu_timing.total_s` less compilation, summed over its runs).
Used for "Endpoint maps by default" in RESULTS.md.
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path


def per_seed(results: Path, dataset: str, method: str, metric: str) -> dict[int, float]:
    out = {}
    for f in (results / "eval" / dataset / method).glob("seed*.json"):
        value = json.loads(f.read_text())["metrics"].get(metric)
        if isinstance(value, (int, float)):
            out[int(f.stem.removeprefix("seed"))] = float(value)
    return out


def method_cpu(results: Path) -> dict[tuple[str, str], tuple[float, int]]:
    out: dict[tuple[str, str], tuple[float, int]] = {}
    for f in sorted((results / "runs").glob("*/*/seed*/run.json")):
        cpu = json.loads(f.read_text()).get("cpu_timing") or {}
        if "total_s" not in cpu:
            continue
        key = (f.parts[-4], f.parts[-3])
        total, n = out.get(key, (0.0, 0))
        out[key] = (total + cpu["total_s"] - cpu.get("jit_compile_s", 0.0), n + 1)
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("a", type=Path, help="the first run's results folder")
    ap.add_argument("b", type=Path, help="the second run's results folder")
    ap.add_argument("--metrics", default="team_ape_rmse,ape_rmse,merge_trans_error.robot2")
    args = ap.parse_args(argv)
    for root in (args.a, args.b):
        if not (root / "eval").is_dir():
            raise SystemExit(f"{root}: no eval/ folder (want a reproduction's results folder)")
    print("| dataset | method | metric | seeds | median A | median B | B lower |\n|---|---|---|--:|--:|--:|--:|")
    for ds_dir in sorted((args.a / "eval").iterdir()):
        for m_dir in sorted(p for p in ds_dir.iterdir() if p.is_dir()):
            for metric in args.metrics.split(","):
                a = per_seed(args.a, ds_dir.name, m_dir.name, metric)
                b = per_seed(args.b, ds_dir.name, m_dir.name, metric)
                seeds = sorted(set(a) & set(b))
                if not seeds:
                    continue
                lower = sum(b[s] < a[s] for s in seeds)
                print(
                    f"| {ds_dir.name} | {m_dir.name} | {metric} | {len(seeds)} "
                    f"| {statistics.median(a[s] for s in seeds):.4f} | {statistics.median(b[s] for s in seeds):.4f} "
                    f"| {lower} of {len(seeds)} |"
                )
    ca, cb = method_cpu(args.a), method_cpu(args.b)
    print("\n| dataset | method | CPU s A (runs) | CPU s B (runs) |\n|---|---|--:|--:|")
    for key in sorted(set(ca) | set(cb)):
        cells = [f"{c[key][0]:.1f} ({c[key][1]})" if key in c else "-" for c in (ca, cb)]
        print(f"| {key[0]} | {key[1]} | {cells[0]} | {cells[1]} |")
    print(f"\nall methods: A {sum(v for v, _ in ca.values()):.0f} s, B {sum(v for v, _ in cb.values()):.0f} s")


if __name__ == "__main__":
    main()
