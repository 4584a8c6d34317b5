"""Summarise Snakemake benchmark files per rule: the figures behind the
`threads:` / `resources:` of the rules in pipelines/*.smk.

    .venv/bin/python tests/cluster/bench_summary.py results/ci /tmp/measure [--by-dataset]

Reads `<results>/benchmarks/**/*.tsv` (columns s, max_rss, ..., cpu_time;
rule = the stage, the first path component under benchmarks/: a chunk of
seeds per job for run and evaluate, of realisations for simulate and
convert, except recorded data with one realisation; `summary.tsv` and
`report.tsv` are their own rules) and prints, per rule (and with
--by-dataset per rule and dataset), the number of jobs, the maximum and
median wall time `s`, the maximum `max_rss` (MB) and the maximum
`cpu_time` (user + system CPU seconds: the work, less sensitive than `s`
to other load on the machine) and the maximum `cpu_time / s` (the cores a
job kept busy on average).
"""

from __future__ import annotations

import argparse
import csv
import statistics
import sys
from collections import defaultdict
from pathlib import Path

RULE_OF_FILE = {"summary.tsv": "conversion_summary", "report.tsv": "report"}
# the stages' chunk rules (run_seeds_1_5, ...) by stage
RULE_OF_DIR = {"simulate": "simulate chunks", "convert": "convert", "run": "run chunks", "evaluate": "evaluate chunks"}


def _num(v: str) -> float:
    try:
        return float(v)
    except ValueError:
        return float("nan")


def read(root: Path):
    """Yield (rule, dataset or '', row) for every benchmark file under root."""
    bench = root / "benchmarks"
    for p in sorted(bench.rglob("*.tsv")):
        rel = p.relative_to(bench)
        if len(rel.parts) == 1:
            rule, dataset = RULE_OF_FILE.get(rel.name, rel.stem), ""
        else:
            rule = RULE_OF_DIR.get(rel.parts[0], rel.parts[0])
            dataset = rel.parts[1] if len(rel.parts) > 2 else rel.stem
        with open(p, newline="") as f:
            for row in csv.DictReader(f, delimiter="\t"):
                yield rule, dataset, {k: _num(v) for k, v in row.items() if k != "h:m:s"}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", nargs="+", type=Path, help="results folders (each with benchmarks/)")
    ap.add_argument("--by-dataset", action="store_true")
    args = ap.parse_args(argv)
    groups: dict = defaultdict(list)
    for root in args.results:
        if not (root / "benchmarks").is_dir():
            print(f"no benchmarks/ in {root}", file=sys.stderr)
            return 2
        for rule, dataset, row in read(root):
            groups[(rule, dataset if args.by_dataset else "")].append(row)
    print(
        f"{'rule':<20} {'dataset':<15} {'jobs':>5} {'max s':>8} {'median s':>9} {'max_rss MB':>11} "
        f"{'max cpu s':>9} {'max cpu/s':>9}"
    )
    for (rule, dataset), rows in sorted(groups.items()):
        s = [r["s"] for r in rows]
        rss = max(r.get("max_rss", float("nan")) for r in rows)
        cpu = max(r.get("cpu_time", float("nan")) for r in rows)
        load = max((r.get("cpu_time", 0.0) / r["s"]) if r["s"] > 0 else 0.0 for r in rows)
        print(
            f"{rule:<20} {dataset or '-':<15} {len(rows):>5} {max(s):>8.2f} {statistics.median(s):>9.2f} "
            f"{rss:>11.1f} {cpu:>9.2f} {load:>9.2f}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
