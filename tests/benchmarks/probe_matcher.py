"""The scan matcher of this engine against GMapping's, question for question
(a benchmark-side probe, not a test; issue 32 of the engine's accuracy).

Both engines get the same map (the endpoints of a corrected RADISH log's
scans registered at its reference poses, as slam_gmapping keeps particle
maps) and are asked, for later scans at perturbed poses: the score and the
scan log-likelihood at the pose given, and the pose their hill climb
returns with its score and likelihood. GMapping's answers come from
`gmapping/matcher_probe.cpp` linked with its scan matcher (an
openslam_gmapping checkout, as for bench_gmapping.py). GMapping's cells are
centred on multiples of the resolution (world2map rounds), this engine's
start at them (floor): this engine sees the scene shifted by half a cell,
which moves every distance by nothing and lines the two lattices up.

    .venv/bin/python tests/benchmarks/probe_matcher.py --gmapping DIR [--log intel] [--params JSON]

Prints per probe the two answers, then the largest differences.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_rbpf

HERE = Path(__file__).resolve().parent
PROBE = HERE / "gmapping" / "matcher_probe.cpp"
MATCHER_SOURCES = ["utils/stat.cpp", "scanmatcher/smmap.cpp", "scanmatcher/scanmatcher.cpp", "scanmatcher/eig3.cpp"]


def build(source: Path, out: Path) -> Path:
    import bench_gmapping

    include = out / "include"
    for lib in bench_gmapping.EXPORTS:
        name = lib.rsplit("/", 1)[-1]
        header = include / "gmapping" / lib / f"{name}_export.h"
        header.parent.mkdir(parents=True, exist_ok=True)
        header.write_text(f"#pragma once\n#define {name.upper()}_EXPORT\n")
    exe = out / "matcher_probe"
    cmd = ["g++", "-O3", "-std=c++14", "-w", "-I", str(source / "include"), "-I", str(include)]
    subprocess.run([*cmd, *(str(source / s) for s in MATCHER_SOURCES), str(PROBE), "-o", str(exe)], check=True)
    return exe


def scenario(fl, params, count: int, registered: int, seed: int):
    """(kind, pose, ranges) records: the scans the filter would process
    (linear/angular update), the first `registered` registered at their
    reference poses, then each next one probed at a perturbed pose and then
    registered, `count` in all."""
    poses = fl.laser_pose  # the reference (bench_rbpf.py)
    keep, last = [0], poses[0]
    for i in range(1, len(poses)):
        d = poses[i] - last
        if (
            np.hypot(d[0], d[1]) >= params.linear_update
            or abs(np.arctan2(np.sin(d[2]), np.cos(d[2]))) >= params.angular_update
        ):
            keep.append(i)
            last = poses[i]
    rng = np.random.default_rng(seed)
    out = []
    for k, i in enumerate(keep[:count]):
        if k >= registered:
            noise = rng.normal(0.0, [0.05, 0.05, 0.03])
            out.append(("probe", poses[i] + noise, fl.ranges[i]))
        out.append(("register", poses[i], fl.ranges[i]))
    return out


def gmapping_answers(exe: Path, laser, params, records, box: float) -> np.ndarray:
    with tempfile.NamedTemporaryFile("w", suffix=".txt", delete=False) as f:
        f.write(
            f"params {params.resolution} {-box} {-box} {box} {box} {params.usable_range} {laser.range_max} "
            f"{params.score_sigma} {params.kernel} {params.linear_step} {params.angular_step} "
            f"{params.refinements} {params.likelihood_sigma} {params.beam_skip}\n"
        )
        f.write(f"angles {laser.n_beams} " + " ".join(repr(float(a)) for a in laser.angles) + "\n")
        for kind, pose, r in records:
            f.write(f"{kind} " + " ".join(repr(float(v)) for v in (*pose, *r)) + "\n")
    out = subprocess.run([str(exe), f.name], capture_output=True, text=True, check=True).stdout
    return np.array([[float(v) for v in line.split()] for line in out.splitlines()])


def engine_answers(laser, params, records) -> np.ndarray:
    from mrslam.algorithms.rbpf.grid import TiledMaps
    from mrslam.algorithms.rbpf.raycast import cast_scan
    from mrslam.algorithms.rbpf.scan_likelihood import scan_likelihood
    from mrslam.algorithms.rbpf.scan_matcher import match_scan

    half = np.array([params.resolution / 2, params.resolution / 2, 0.0])
    maps = TiledMaps(1, params.resolution, params.tile_size)
    rows = []
    for kind, pose, r in records:
        at = (pose + half)[None, :]
        r = laser.check(r)
        if kind == "register":
            cast_scan(maps, params, laser, at, r, endpoints_only=True)
            continue
        b = laser.matching_beams(r, params.usable_range, params.beam_skip)
        score, ll = scan_likelihood(maps, at, r[b], laser.cos[b], laser.sin[b], params)
        m = match_scan(maps, at, r[b], laser.cos[b], laser.sin[b], params)
        best = m.poses[0] - half
        rows.append([score[0], ll[0], *best, m.score[0], m.log_likelihood[0]])
    return np.array(rows)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gmapping", type=Path, required=True, help="an openslam_gmapping checkout")
    ap.add_argument("--log", default="intel", choices=sorted(bench_rbpf.LOGS))
    ap.add_argument("--data-root")
    ap.add_argument("--params", default="{}", help="JSON: RBPFParams fields for this engine")
    ap.add_argument("--count", type=int, default=120)
    ap.add_argument("--registered", type=int, default=20)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--show", type=int, default=10, help="probes printed in full")
    args = ap.parse_args(argv)

    from mrslam.algorithms.rbpf import RBPFParams

    params = RBPFParams(**json.loads(args.params))
    fl, laser, _ = bench_rbpf.load(bench_rbpf.data_root(args.data_root) / "radish" / bench_rbpf.LOGS[args.log])
    records = scenario(fl, params, args.count, args.registered, args.seed)
    with tempfile.TemporaryDirectory() as tmp:
        gm = gmapping_answers(build(args.gmapping, Path(tmp)), laser, params, records, 100.0)
    ours = engine_answers(laser, params, records)
    names = ["score", "loglik", "x", "y", "theta", "score*", "loglik*"]
    print(f"{len(gm)} probes on {args.log}; this engine's params {args.params}")
    for k in range(min(args.show, len(gm))):
        print(f"probe {k}: GMapping " + " ".join(f"{v:.5f}" for v in gm[k]))
        print("         engine   " + " ".join(f"{v:.5f}" for v in ours[k]))
    d = np.abs(ours - gm)
    d[:, 4] = np.abs(np.arctan2(np.sin(ours[:, 4] - gm[:, 4]), np.cos(ours[:, 4] - gm[:, 4])))
    for j, n in enumerate(names):
        print(
            f"{n:8s} |diff| median {np.median(d[:, j]):.6f}  max {d[:, j].max():.6f}  "
            f"mean ours {ours[:, j].mean():.4f} GMapping {gm[:, j].mean():.4f}"
        )
    moved = np.hypot(ours[:, 2] - gm[:, 2], ours[:, 3] - gm[:, 3])
    apart = f"{(moved > 0.01).sum()} of {len(moved)}; more than 5 cm: {(moved > 0.05).sum()}"
    print(f"optimised poses apart by more than 1 cm: {apart}")


if __name__ == "__main__":
    main()
