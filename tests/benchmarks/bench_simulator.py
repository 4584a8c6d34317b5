"""Benchmark of the simulator (not a test): simulated seconds per wall
second for each shipped scenario, with and without writing the raw files,
and ray casts per second of the numba kernel.

    .venv/bin/python tests/benchmarks/bench_simulator.py [--repeat N]

Each figure is the best of N runs after one warm-up run (JIT compilation
and caches are excluded).
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

from mrslam.datasets.simulator import dataset_scenario, generate, simulate
from mrslam.datasets.simulator.raycast import cast_scans, warm_up

DATASETS = Path(__file__).resolve().parents[2] / "datasets" / "entries"
SCENARIOS = ["vicon_lab", "ap_hill", "landmark_field"]


def best_of(repeat: int, fn) -> float:
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def ray_rate(world, bounds, n_scans: int, beams: int, max_range: float, repeat: int) -> float:
    rng = np.random.default_rng(0)
    x0, y0, x1, y1 = bounds
    poses = np.column_stack(
        [rng.uniform(x0, x1, n_scans), rng.uniform(y0, y1, n_scans), rng.uniform(-np.pi, np.pi, n_scans)]
    )
    angles = np.linspace(-np.pi / 2, np.pi / 2, beams)
    moving = np.zeros((n_scans, 2, 3))
    wall = best_of(repeat, lambda: cast_scans(poses, angles, max_range, world.segments, world.circles, moving))
    return n_scans * beams / wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    warm_up()
    print(
        f"# {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
        f"numba {numba.__version__} ({numba.get_num_threads()} threads), numpy {np.__version__}"
    )
    print(
        f"{'scenario':16s} {'robots':>6s} {'sim s':>6s} {'simulate s':>10s} {'sim s/wall s':>12s} "
        f"{'generate s':>10s} {'sim s/wall s':>12s}"
    )
    for name in SCENARIOS:
        desc, sc = dataset_scenario(DATASETS / name)
        t_sim = best_of(args.repeat, lambda: simulate(sc, desc["seed"]))  # noqa: B023 -- called within this iteration only
        with tempfile.TemporaryDirectory() as tmp:
            t_gen = best_of(args.repeat, lambda: generate(DATASETS / name, Path(tmp) / "raw"))  # noqa: B023 -- called within this iteration only
        print(
            f"{name:16s} {len(sc.robots):6d} {sc.duration:6.0f} {t_sim:10.3f} {sc.duration / t_sim:12.1f} "
            f"{t_gen:10.3f} {sc.duration / t_gen:12.1f}"
        )
    print()
    for name, beams, rmax in (("vicon_lab", 361, 5.6), ("ap_hill", 181, 30.0)):
        _, sc = dataset_scenario(DATASETS / name)
        rate = ray_rate(sc.world, sc.world.bounds, 4000, beams, rmax, args.repeat)
        print(
            f"ray casts/s {name:12s} {rate:12.3e}  ({len(sc.world.segments)} segments, "
            f"{len(sc.world.circles)} circles + 2 moving, {beams} beams, {rmax} m)"
        )
    numba.set_num_threads(1)
    _, sc = dataset_scenario(DATASETS / "vicon_lab")
    rate = ray_rate(sc.world, sc.world.bounds, 1000, 361, 5.6, args.repeat)
    print(f"ray casts/s vicon_lab, 1 thread {rate:12.3e}")


if __name__ == "__main__":
    main()
