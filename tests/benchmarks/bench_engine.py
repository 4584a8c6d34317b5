"""The particle-filter engine of this tree against an earlier commit's, side
by side in one run, with identical outputs required.

    .venv/bin/python tests/benchmarks/bench_engine.py --base d4d9795
        [--dataset ap_hill] [--methods hybrid_literal howard rbpf]
        [--seeds 1 2] [--out /tmp/bench_engine]

The base commit is unpacked (`git archive`) next to the results and
imported in place of this tree through PYTHONPATH; both use this tree's
.venv. The dataset's MCAP files come from this tree's workflow (its simulate
and convert rules). Every (method, seed) runs once per version, the two
alternating, each a fresh process with one numba thread; a first untimed
run of each version fills its numba cache. Printed per run: the method's
own CPU time (`cpu_timing.total_s` of run.json: the filter, without start-up
or compilation) and the process's CPU time, then per method the ratios
base / this tree. The estimate MCAP, the maps and every field of run.json
but the timing, memory and machine records must be identical; so must the
notes, after replacing their measured durations and the count of lazily
fused tiles read (a candidate pose given up early reads fewer of them).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import yaml

REPO = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
UNTIMED = ("cpu_timing", "timing", "memory", "machine", "notes")


def prepare(dataset: str, seeds: list[int], out: Path) -> dict[int, Path]:
    """The dataset's MCAP of each seed's realisation, made by the workflow."""
    results = out / "results"
    mcaps = {s: results / "mcap" / dataset / f"r{s}.mcap" for s in seeds}
    if all(p.exists() for p in mcaps.values()):
        return mcaps
    cfg = yaml.safe_load((REPO / "pipelines" / "config.yaml").read_text())
    cfg |= {"results": str(results), "datasets": [dataset], "seeds": seeds, "claim_seeds": seeds}
    path = out / "config.yaml"
    path.write_text(yaml.safe_dump(cfg))
    done = subprocess.run(
        [
            str(BIN / "snakemake"),
            "--cores",
            "2",
            "--quiet",
            "rules",
            "--configfile",
            str(path),
            "--replace-workflow-config",
            "--",
            *map(str, mcaps.values()),
        ],
        cwd=REPO,
        capture_output=True,
        text=True,
    )
    if done.returncode:
        sys.exit(f"error: converting {dataset} failed:\n{done.stderr[-3000:]}")
    return mcaps


def unpack(rev: str, out: Path) -> Path:
    """The tree of `rev` as an importable `mrslam` under out/base/."""
    root = out / "base"
    tree = root / "mrslam"
    if not tree.exists():
        tree.mkdir(parents=True)
        archive = subprocess.run(["git", "archive", rev], cwd=REPO, capture_output=True)
        if archive.returncode:
            sys.exit(f"error: git archive {rev}: {archive.stderr.decode().strip()}")
        subprocess.run(["tar", "-x", "-C", str(tree)], input=archive.stdout, check=True)
    return root


def method_config(name: str) -> dict:
    from mrslam.pipelines.catalogue import configured_methods

    cfg = configured_methods(REPO / "pipelines" / "config.yaml")
    if name not in cfg:
        sys.exit(f"error: --methods: no method {name!r} in pipelines/config.yaml")
    return cfg[name]


def run(version: str, path: Path | None, method: str, seed: int, mcap: Path, out_dir: Path) -> dict:
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    if path is not None:
        env["PYTHONPATH"] = str(path)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "mrslam.pipelines.cli",
            "run",
            "--method",
            method,
            "--method-config",
            json.dumps(method_config(method)),
            "--seed",
            str(seed),
            "--mcap",
            str(mcap),
            "--out-dir",
            str(out_dir),
        ],
        cwd="/",
        env=env,
        capture_output=True,
        text=True,
    )
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode:
        sys.exit(f"error: {version} {method} seed {seed} failed:\n{done.stderr[-3000:]}")
    record = json.loads((out_dir / "run.json").read_text())
    return {
        "wall": wall,
        "cpu": after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime,
        "own": record["cpu_timing"]["total_s"],
    }


def _notes(record: dict) -> list[str]:
    durations = re.compile(r"\d+\.\d+ s\b")
    lazily_read = re.compile(r"\d+ computed on first read \([^)]*\), \d+ never read")
    return [lazily_read.sub("N read", durations.sub("T s", n)) for n in record.get("notes", [])]


def same(a: Path, b: Path) -> str | None:
    """None if the two run folders hold the same results, else what differs."""
    if (a / "estimate.mcap").read_bytes() != (b / "estimate.mcap").read_bytes():
        return "estimate.mcap"
    ma, mb = np.load(a / "maps.npz"), np.load(b / "maps.npz")
    if sorted(ma.files) != sorted(mb.files) or not all(np.array_equal(ma[k], mb[k]) for k in ma.files):
        return "maps.npz"
    ja, jb = (json.loads((p / "run.json").read_text()) for p in (a, b))
    if _notes(ja) != _notes(jb):
        return "run.json notes"
    keep = lambda j: {k: v for k, v in j.items() if k not in UNTIMED}  # noqa: E731
    return None if keep(ja) == keep(jb) else "run.json"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", required=True, help="the commit to compare with")
    ap.add_argument("--dataset", default="ap_hill")
    ap.add_argument("--methods", nargs="+", default=["hybrid_literal", "howard", "rbpf"])
    ap.add_argument("--seeds", nargs="+", type=int, default=[1, 2])
    ap.add_argument("--out", type=Path, default=Path("/tmp/bench_engine"))
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    mcaps = prepare(args.dataset, args.seeds, args.out)
    versions = {"base": unpack(args.base, args.out), "this": None}
    print(f"{args.dataset}, base {args.base} against this tree; one numba thread a run", flush=True)
    for version, path in versions.items():  # fill each version's numba cache
        run(version, path, args.methods[0], args.seeds[0], mcaps[args.seeds[0]], args.out / "warm" / version)
    rows: dict[str, dict[str, list[dict]]] = {m: {"base": [], "this": []} for m in args.methods}
    for method in args.methods:
        for seed in args.seeds:
            dirs = {}
            for version, path in versions.items():
                dirs[version] = args.out / version / method / f"seed_{seed}"
                r = run(version, path, method, seed, mcaps[seed], dirs[version])
                rows[method][version].append(r)
                print(
                    f"  {method} seed {seed} {version}: own {r['own']:.2f} s CPU, process {r['cpu']:.2f} s CPU, "
                    f"{r['wall']:.2f} s wall",
                    flush=True,
                )
            differs = same(dirs["base"], dirs["this"])
            if differs:
                sys.exit(f"error: {method} seed {seed}: {differs} differs between the versions")
    print("per method, base / this tree (sums over the seeds; outputs identical):")
    for method, by in rows.items():
        tot = {v: {k: sum(r[k] for r in rs) for k in ("own", "cpu", "wall")} for v, rs in by.items()}
        print(
            f"  {method}: own CPU {tot['base']['own']:.1f} / {tot['this']['own']:.1f} s = "
            f"{tot['base']['own'] / tot['this']['own']:.2f}x; process CPU {tot['base']['cpu']:.1f} / "
            f"{tot['this']['cpu']:.1f} s = {tot['base']['cpu'] / tot['this']['cpu']:.2f}x"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
