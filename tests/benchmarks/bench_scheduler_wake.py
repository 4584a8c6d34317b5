"""Snakemake's own CPU with and without the one pending wake-up
(pipelines/scheduler_wake.py), side by side in one run.

    .venv/bin/python tests/benchmarks/bench_scheduler_wake.py [--jobs 200] [--seconds 1] [--inputs 5]

A throw-away workflow of `--jobs` jobs that each sleep `--seconds` and read
`--inputs` small files (so that the scheduler has inputs to check, as the
reproduction's chunks do), run on 2 cores with the Makefile's scheduler
flags, once as upstream Snakemake schedules it and once patched, in turns.
Prints the Snakemake process's own CPU (its threads, not the jobs) and the
wall time of each, and their ratios.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]

SNAKEFILE = """
import resource, atexit, sys
if config.get("wake") == "patched":
    from mrslam.pipelines import scheduler_wake
    scheduler_wake.install()

def _own_cpu():
    r = resource.getrusage(resource.RUSAGE_SELF)
    sys.stderr.write(f"OWN-CPU {{r.ru_utime + r.ru_stime:.3f}}\\n")

atexit.register(_own_cpu)

rule all:
    input: expand("out/{{i}}.txt", i=range({jobs}))

rule job:
    input: expand("in/{{k}}.txt", k=range({inputs}))
    output: "out/{{i}}.txt"
    shell: "sleep {seconds} && touch {{output}}"
"""


def run_once(folder: Path, wake: str) -> tuple[float, float]:
    """(Snakemake's own CPU s, wall s) of one run of the workflow in `folder`."""
    subprocess.run(["rm", "-rf", str(folder / "out"), str(folder / ".snakemake")], check=True)
    cmd = [
        sys.executable, "-m", "snakemake", "--cores", "2", "--quiet", "rules", "--scheduler", "greedy",
        "--scheduler-subsample", "16", "--config", f"wake={wake}",
    ]  # fmt: skip
    t0 = time.perf_counter()
    done = subprocess.run(cmd, cwd=folder, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        sys.exit(f"error: the {wake} run failed: {done.stderr.strip().splitlines()[-1:]}")
    lines = [ln for ln in done.stderr.splitlines() if ln.startswith("OWN-CPU ")]
    if not lines:
        sys.exit(f"error: the {wake} run printed no OWN-CPU line")
    return float(lines[-1].split()[1]), wall


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=200)
    ap.add_argument("--seconds", type=float, default=1.0)
    ap.add_argument("--inputs", type=int, default=5)
    ap.add_argument("--rounds", type=int, default=1, help="pairs of runs, in turns")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="bench_wake_") as tmp:
        folder = Path(tmp)
        (folder / "in").mkdir()
        for k in range(args.inputs):
            (folder / "in" / f"{k}.txt").write_text("x\n")
        (folder / "Snakefile").write_text(SNAKEFILE.format(jobs=args.jobs, inputs=args.inputs, seconds=args.seconds))
        rows: dict[str, list[tuple[float, float]]] = {"upstream": [], "patched": []}
        for _ in range(args.rounds):
            for wake in rows:
                rows[wake].append(run_once(folder, wake))
                cpu, wall = rows[wake][-1]
                print(f"{wake:<9} own CPU {cpu:8.2f} s   wall {wall:7.1f} s", flush=True)
    mean = {w: tuple(sum(x) / len(x) for x in zip(*r, strict=True)) for w, r in rows.items()}
    print(
        f"{args.jobs} jobs of {args.seconds:g} s, {args.inputs} inputs each: own CPU upstream/patched "
        f"{mean['upstream'][0] / mean['patched'][0]:.1f}x, wall {mean['upstream'][1] / mean['patched'][1]:.2f}x"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
