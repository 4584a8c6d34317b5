"""Benchmark helper (not a test): a reproduction's verdicts as one
Markdown table, from its `report/claims.json`, for RESULTS.md.

    .venv/bin/python tests/benchmarks/claims_table.py results/report/claims.json [--datasets intel,csail]

One row per claim and evaluated dataset (a dataset the run did not
evaluate is left out), then each claim's overall verdict: measured value
and 95% interval, seeds (and those not comparable), failures counted per
method, the measure where no method fails, the distribution-free check and
the verdict.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def _num(x) -> str:
    return "-" if x is None else f"{x:.4g}"


def _failures(row: dict) -> str:
    parts = []
    for method, o in (row.get("outcomes") or {}).items():
        for kind, label in (("gross_wrong_merge", "gross wrong merge"), ("robot_left_out", "robot left out")):
            n = o.get(kind, {}).get("n", 0)
            if n:
                parts.append(f"{method}: {label} {n}/{o['runs']}")
    return "; ".join(parts) or "none"


def _clean(row: dict) -> str:
    c = row.get("clean")
    if not c:
        return "-"
    if not c.get("n_seeds"):
        return "no such seed"
    return f"{_num(c['measured'])} [{_num(c['ci95_low'])}, {_num(c['ci95_high'])}] n={c['n_seeds']} {c['verdict']}"


def _free(row: dict) -> str:
    f = row.get("distribution_free")
    if not f:
        return "-"
    return f"{_num(f['estimate'])} [{_num(f['ci95_low'])}, {_num(f['ci95_high'])}] {f['verdict']}"


def table(claims: list[dict], datasets: set[str] | None = None) -> list[str]:
    out = [
        "| claim | dataset | measured [95% CI] | seeds | failures | where none fails | distribution-free | verdict |",
        "|---|---|---|---:|---|---|---|---|",
    ]
    for claim in claims:
        for row in claim["datasets"]:
            if row.get("n_seeds", 0) == 0 or (datasets and row["dataset"] not in datasets):
                continue
            nc = row.get("not_comparable") or {}
            seeds = f"{row['n_seeds']}" + (f" (+{nc['n']} n/c)" if nc.get("n") else "")
            measured = f"{_num(row['measured'])} [{_num(row['ci95_low'])}, {_num(row['ci95_high'])}]"
            out.append(
                f"| {claim['id']} | {row['dataset']} | {measured} | {seeds} | {_failures(row)} | {_clean(row)} "
                f"| {_free(row)} | **{row['verdict']}** |"
            )
    out += ["", "| claim | overall verdict | why |", "|---|---|---|"]
    out += [f"| {c['id']} | **{c['overall']['verdict']}** | {c['overall'].get('reason', '')} |" for c in claims]
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("claims", type=Path, help="a reproduction's report/claims.json")
    p.add_argument("--datasets", help="comma-separated: only these datasets' rows")
    args = p.parse_args(argv)
    claims = json.loads(args.claims.read_text())
    print("\n".join(table(claims, set(args.datasets.split(",")) if args.datasets else None)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
