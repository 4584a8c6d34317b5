"""The scan matcher and ray casting kernels alone, on inputs saved from a
real run, this tree against an earlier commit's, side by side.

    .venv/bin/python tests/benchmarks/bench_kernels.py --base d4d9795 [--out /tmp/bench_kernels]

Saves once (under --out) the inputs of three `match_scan` and three
`integrate_scan` calls of a Howard run on ap_hill, realisation 1 (the
whole tile pool at scans 60, 150 and 250), then in one fresh process per
version (the base unpacked and imported as `bench_engine.py` does) times
each kernel on each input, best of 5, one numba thread, and prints the
sums and the ratios. The matcher's output and a digest of every
particle's map after ray casting must be identical between the versions.
"""

from __future__ import annotations

import argparse
import glob
import hashlib
import json
import os
import pickle
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_engine import method_config, prepare, unpack

SCANS = (60, 150, 250)


def capture(mcap: Path, out: Path) -> None:
    """Run howard on `mcap`, saving the kernels' inputs at SCANS (child)."""
    import mrslam.algorithms.rbpf.filter as F
    import mrslam.algorithms.rbpf.raycast as R
    from mrslam.pipelines.cli import main

    calls = {"match": 0, "integrate": 0}

    def snap(kind, maps, extra):
        calls[kind] += 1
        if calls[kind] in SCANS:
            state = {k: getattr(maps, k).copy() for k in ("cells", "tables", "refcount", "free", "counters")}
            state |= {"tile_origin": np.array(maps.tile_origin), "shift": maps.shift, "resolution": maps.resolution}
            with open(out / f"{kind}_{calls[kind]}.pkl", "wb") as f:
                pickle.dump(state | extra, f, protocol=5)

    match, integrate = F.match_scan, R.integrate_scan  # the filter casts through raycast.cast_scan

    def match_and_save(maps, poses, ranges, cos_a, sin_a, params):
        snap(
            "match",
            maps,
            {
                "poses": poses.copy(),
                "ranges": ranges.copy(),
                "cos_a": cos_a.copy(),
                "sin_a": sin_a.copy(),
                "params": params,
            },
        )
        return match(maps, poses, ranges, cos_a, sin_a, params)

    def integrate_and_save(maps, poses, ranges, cos_a, sin_a, **kw):
        snap(
            "integrate",
            maps,
            {"poses": np.array(poses), "ranges": ranges.copy(), "cos_a": cos_a.copy(), "sin_a": sin_a.copy(), "kw": kw},
        )
        return integrate(maps, poses, ranges, cos_a, sin_a, **kw)

    F.match_scan, R.integrate_scan = match_and_save, integrate_and_save
    main(
        [
            "run",
            "--method",
            "howard",
            "--method-config",
            json.dumps(method_config("howard")),
            "--seed",
            "1",
            "--mcap",
            str(mcap),
            "--out-dir",
            str(out / "run"),
        ]
    )


def replay(folder: Path) -> dict:
    """Time each saved input on the imported tree's kernels (child)."""
    from mrslam.algorithms.rbpf import raycast, scan_matcher
    from mrslam.algorithms.rbpf.grid import LO_SCALE

    q = lambda v: int(round(v * LO_SCALE))  # noqa: E731
    times, digest = {}, hashlib.sha256()
    for path in sorted(glob.glob(str(folder / "match_*.pkl"))):
        d = pickle.load(open(path, "rb"))
        p, n = d["params"], len(d["poses"])
        best = np.inf
        for _ in range(5):
            out = np.empty((n, 7))
            t = time.perf_counter()
            scan_matcher._match_all(
                d["cells"],
                d["tables"],
                int(d["tile_origin"][0]),
                int(d["tile_origin"][1]),
                d["shift"],
                d["resolution"],
                np.ascontiguousarray(d["poses"]),
                np.ascontiguousarray(d["ranges"], dtype=float),
                np.ascontiguousarray(d["cos_a"]),
                np.ascontiguousarray(d["sin_a"]),
                q(p.occupied_threshold),
                int(p.kernel),
                bool(p.free_check),
                float(p.same_surface) ** 2,
                bool(p.use_cell_mean),
                float(p.score_sigma),
                float(p.likelihood_sigma),
                float(p.null_likelihood),
                float(p.linear_step),
                float(p.angular_step),
                int(p.refinements),
                int(p.max_rounds),
                float(p.min_score),
                out,
                np.arange(n),
                np.empty(0, np.int32),
                np.zeros(0, np.uint8),
                np.zeros(n, np.uint8),
            )
            best = min(best, time.perf_counter() - t)
        times[Path(path).stem] = best
        digest.update(out.tobytes())
    for path in sorted(glob.glob(str(folder / "integrate_*.pkl"))):
        d = pickle.load(open(path, "rb"))
        kw, poses = d["kw"], np.ascontiguousarray(d["poses"])
        best = np.inf
        for _ in range(5):
            pool = {k: d[k].copy() for k in ("cells", "refcount", "free", "counters", "tables")}
            t = time.perf_counter()
            raycast._integrate(
                pool["cells"],
                pool["refcount"],
                pool["free"],
                pool["counters"],
                pool["tables"],
                int(d["tile_origin"][0]),
                int(d["tile_origin"][1]),
                d["shift"],
                d["resolution"],
                np.arange(len(poses)),
                poses,
                np.ascontiguousarray(d["ranges"], dtype=float),
                d["cos_a"],
                d["sin_a"],
                float(kw["usable_range"]),
                float(kw["range_min"]),
                float(kw["range_max"]),
                bool(kw["clear_no_return"]),
                q(kw["l_free"]),
                q(kw["l_occ"]),
                q(kw["l_min"]),
                q(kw["l_max"]),
                0,
                bool(kw.get("endpoints_only", False)),
            )
            best = min(best, time.perf_counter() - t)
        times[Path(path).stem] = best
        for row in pool["tables"]:  # each particle's tiles, whatever slots they landed in
            digest.update((row >= 0).tobytes())
            digest.update(pool["cells"][row[row >= 0]].tobytes())
    return {"times": times, "digest": digest.hexdigest()}


def child(version_path: Path | None, *args: str) -> str:
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    if version_path is not None:
        env["PYTHONPATH"] = str(version_path)
    done = subprocess.run([sys.executable, __file__, *args], cwd="/", env=env, capture_output=True, text=True)
    if done.returncode:
        sys.exit(f"error: {' '.join(args[:1])} failed:\n{done.stderr[-3000:]}")
    return done.stdout


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", help="the commit to compare with")
    ap.add_argument("--out", type=Path, default=Path("/tmp/bench_kernels"))
    ap.add_argument("--capture", type=Path, help=argparse.SUPPRESS)
    ap.add_argument("--replay", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.capture:
        capture(args.capture, args.out)
        return 0
    if args.replay:
        print(json.dumps(replay(args.replay)))
        return 0
    if not args.base:
        ap.error("--base is required")
    args.out.mkdir(parents=True, exist_ok=True)
    inputs = args.out / "inputs"
    if not list(inputs.glob("*.pkl")):
        inputs.mkdir(exist_ok=True)
        mcap = prepare("ap_hill", [1], args.out)[1]
        child(None, "--capture", str(mcap), "--out", str(inputs))
    versions = {"base": unpack(args.base, args.out), "this": None}
    got = {v: json.loads(child(path, "--replay", str(inputs))) for v, path in versions.items()}
    if got["base"]["digest"] != got["this"]["digest"]:
        sys.exit("error: the kernels' outputs differ between the versions")
    for kernel in ("match", "integrate"):
        sums = {v: sum(s for k, s in g["times"].items() if k.startswith(kernel)) * 1e3 for v, g in got.items()}
        print(
            f"{kernel}: base {sums['base']:.1f} ms, this tree {sums['this']:.1f} ms, "
            f"{sums['base'] / sums['this']:.2f}x (three scans, best of 5 each; outputs identical)"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
