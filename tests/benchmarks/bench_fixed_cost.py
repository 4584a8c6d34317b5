"""Fixed cost per job of a finished run, by stage: the CPU a job spends
outside the work it exists for (docs/workflow.md, "Chunks of seeds").

    .venv/bin/python tests/benchmarks/bench_fixed_cost.py results [--by-rule]

Reads the chunk logs (`<results>/logs/<stage>/<dataset>/[<method>/]seeds_<a>_<b>.log`,
whose last line `chunk of N: X s CPU, P s of it before and between the calls`
the chunk runner writes with the children's CPU from wait4) and, for the
runs, each seed's `run.json`. Work and fixed cost:

- run: the work is the method's own CPU (`cpu_timing.total_s` plus the numba
  compilation `timing.jit_compile_s`); everything else in the job is fixed:
  interpreter start, imports, reading the MCAP, hiding the ground truth,
  writing the estimate and maps, forking.
- simulate, convert, evaluate: the work is the calls' CPU (their own input
  reading included); the fixed cost is the job process's own: interpreter
  start, imports, inputs shared by the chunk's calls, forking.

Prints jobs, CPU in all, fixed CPU and its share of the stage's CPU.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from collections import defaultdict
from pathlib import Path

from mrslam.pipelines.chunk import read_summary


def chunk_logs(results: Path):
    """(stage, log path, calls, total CPU, parent CPU) of every chunk log."""
    for log in sorted((results / "logs").rglob("seeds_*.log")):
        summary = read_summary(log)
        if summary is not None:
            yield (log.relative_to(results / "logs").parts[0], log, *summary)


def run_work(results: Path, log: Path) -> float:
    """The methods' own CPU in the run chunk of `log`."""
    rel = log.relative_to(results / "logs" / "run")
    dataset, method = rel.parts[0], rel.parts[1]
    folder = results / "runs" / dataset / method
    text = log.read_text(errors="replace")
    seeds = [int(s) for s in re.findall(r"seed (\d+): done in", text)]
    work = 0.0
    for seed in seeds:
        info = json.loads((folder / f"seed{seed}" / "run.json").read_text())
        # an imported (external) run has no method CPU of its own: all of it is fixed
        if info.get("status") == "ok" and "cpu_timing" in info:
            work += info["cpu_timing"]["total_s"] + info["timing"].get("jit_compile_s", 0.0)
    return work


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", type=Path)
    args = ap.parse_args(argv)
    if not (args.results / "logs").is_dir():
        print(f"error: {args.results}: no logs/ folder (not a finished run?)", file=sys.stderr)
        return 2
    rows = defaultdict(lambda: [0, 0, 0.0, 0.0])
    for stage, log, calls, total, parent in chunk_logs(args.results):
        fixed = total - run_work(args.results, log) if stage == "run" else parent
        row = rows[stage]
        row[0] += 1
        row[1] += calls
        row[2] += total
        row[3] += fixed
    if not rows:
        print(f"error: {args.results}: no chunk logs", file=sys.stderr)
        return 2
    print(f"{'stage':<10} {'jobs':>5} {'calls':>6} {'CPU s':>9} {'fixed s':>9} {'fixed %':>8} {'fixed s/job':>12}")
    for stage in ("simulate", "convert", "run", "evaluate"):
        if stage in rows:
            jobs, calls, total, fixed = rows[stage]
            print(
                f"{stage:<10} {jobs:>5} {calls:>6} {total:>9.1f} {fixed:>9.1f} {100 * fixed / total:>7.1f}% "
                f"{fixed / jobs:>12.2f}"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
