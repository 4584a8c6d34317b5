"""A chunk of seeds per job against a job per seed, side by side in one run.

    .venv/bin/python tests/benchmarks/bench_chunks.py [--datasets vicon_lab landmark_field]
        [--seeds 5] [--chunk 5] [--out /tmp/bench_chunks]

Runs the default configuration's methods on the given simulated datasets
(seeds 1..N, each on its own data realisation, no claim seeds beyond them)
twice into fresh results folders, once with `chunk_seeds` 1 and once with
`--chunk`, alternating nothing else, and prints for each the jobs, the wall
time and the CPU time of the whole Snakemake process tree (getrusage of the
waited children), then the ratios. The per-seed outputs of both runs are
compared byte for byte (estimate MCAP, maps) and on every non-timing
metric, so that the speed-up is known to change nothing.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import yaml

REPO = Path(__file__).resolve().parents[2]
TIMING = ("time.", "cpu_time.", "memory.")


def run(cfg: dict, results: Path, chunk: int) -> dict:
    path = results.with_suffix(".yaml")
    path.write_text(yaml.safe_dump(cfg | {"results": str(results), "chunk_seeds": chunk}))
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    out = subprocess.run(
        [
            str(Path(sys.executable).parent / "snakemake"),
            "--cores",
            "2",
            "--quiet",
            "rules",
            "--configfile",
            str(path),
            "--replace-workflow-config",
        ],
        cwd=REPO,
        capture_output=True,
        text=True,
    )
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if out.returncode:
        sys.exit(f"error: the run with chunk_seeds {chunk} failed:\n{out.stderr[-3000:]}")
    jobs = len(list((results / "benchmarks").rglob("*.tsv")))
    return {"jobs": jobs, "wall": wall, "cpu": after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime}


def same_outputs(a: Path, b: Path) -> int:
    """Compare every per-seed output of the two results folders; the count."""
    n = 0
    for est in sorted((a / "runs").rglob("estimate.mcap")):
        rel = est.parent.relative_to(a)
        other = b / rel
        assert est.read_bytes() == (other / "estimate.mcap").read_bytes(), rel
        ma, mb = np.load(est.parent / "maps.npz"), np.load(other / "maps.npz")
        assert sorted(ma.files) == sorted(mb.files) and all(np.array_equal(ma[k], mb[k]) for k in ma.files), rel
        n += 1
    for ev in sorted((a / "eval").rglob("*.json")):
        x, y = (json.loads(p.read_text()) for p in (ev, b / ev.relative_to(a)))
        keep = lambda m: {k: v for k, v in m.items() if not k.startswith(TIMING)}  # noqa: E731
        assert keep(x["metrics"]) == keep(y["metrics"]), ev.relative_to(a)
    return n


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--datasets", nargs="+", default=["vicon_lab", "landmark_field"])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--chunk", type=int, default=5)
    ap.add_argument("--out", type=Path, default=Path("/tmp/bench_chunks"))
    args = ap.parse_args(argv)
    cfg = yaml.safe_load((REPO / "pipelines" / "config.yaml").read_text())
    seeds = list(range(1, args.seeds + 1))
    cfg |= {
        "datasets": args.datasets,
        "seeds": seeds,
        "claim_seeds": seeds,
        "data_root": None,
        "sensitivity_results": str(args.out / "none"),
    }
    args.out.mkdir(parents=True, exist_ok=True)
    rows = {}
    for chunk in (1, args.chunk):
        results = args.out / f"chunk{chunk}"
        if results.exists():
            sys.exit(f"error: {results} exists; remove it or choose --out")
        rows[chunk] = run(cfg, results, chunk)
        print(
            f"chunk_seeds {chunk}: {rows[chunk]['jobs']} jobs, {rows[chunk]['wall']:.1f} s wall, "
            f"{rows[chunk]['cpu']:.1f} s CPU",
            flush=True,
        )
    n = same_outputs(args.out / "chunk1", args.out / f"chunk{args.chunk}")
    one, many = rows[1], rows[args.chunk]
    print(
        f"ratio (a job per seed / chunks of {args.chunk}): wall {one['wall'] / many['wall']:.2f}, "
        f"CPU {one['cpu'] / many['cpu']:.2f}; {n} runs identical (estimates, maps, non-timing metrics)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
