"""Stage `run`: one method on one dataset with one seed.

Reads the canonical MCAP, hides the ground truth from the method (passing
only the oracle inputs a method declares, such as the true initial poses of
an oracle-initialised baseline), runs it, and writes the estimates (MCAP,
readable by `evo_traj mcap`), a JSON of timings and resources, and the maps.
"""
from __future__ import annotations

import importlib
import json
import platform
import resource
import time
from pathlib import Path

import numpy as np

from mrslam.algorithms.compile_clock import compile_seconds
from mrslam.algorithms.interface import MethodResult, without_ground_truth
from mrslam.datasets.errors import ConfigError
from mrslam.datasets.ground_truth import true_start_pose
from mrslam.datasets.atomic import atomic_file
from mrslam.datasets.mcap_io import read_dataset, write_trajectories
from mrslam.datasets.streams import Dataset

STREAMS = {"scan": "scans", "landmarks": "landmarks", "robot_detections": "detections"}


def load_method(name: str, cfg: dict):
    module = cfg.get("module", "")
    if not isinstance(module, str) or not module.replace("_", "").isalnum():
        raise ConfigError(None, f"key 'methods.{name}.module': {module!r} is not a module name")
    try:
        return importlib.import_module(f"mrslam.algorithms.{module}")
    except ModuleNotFoundError as exc:
        raise ConfigError(None, f"key 'methods.{name}.module': no module mrslam.algorithms.{module} ({exc})") from None


def _wants_initial_poses(module, params: dict) -> bool:
    return "initial_poses" in getattr(module, "ORACLE_INPUTS", ()) and params.get("init", "oracle") == "oracle"


def applicability(module, ds: Dataset, params: dict) -> str | None:
    """Why the method cannot run on `ds`, or None."""
    if _wants_initial_poses(module, params):
        lacking = [r for r, rs in ds.robots.items() if rs.ground_truth is None]
        if lacking:
            return f"oracle initial poses need ground truth, which {', '.join(lacking)} of {ds.name} lack"
    for stream in getattr(module, "REQUIRES", ()):
        attr = STREAMS[stream]
        lacking = [r for r, rs in ds.robots.items() if getattr(rs, attr) is None]
        if lacking:
            return f"needs {stream} data, which {', '.join(lacking)} of {ds.name} lack"
    return None


def oracle_inputs(module, ds: Dataset, params: dict) -> dict:
    if _wants_initial_poses(module, params):
        return {"initial_poses": {r: true_start_pose(rs) for r, rs in ds.robots.items()}}
    return {}


def _frames(result: MethodResult) -> dict[str, str]:
    return {r: ("map" if result.frame == "common" else f"{r}/map") for r in result.trajectories}


def _result_json(result: MethodResult, ds: Dataset, method: str, seed: int, wall: float, jit: float,
                 rss0: float) -> dict:
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # kB on Linux
    return {
        "status": "ok",
        "dataset": ds.name, "method": method, "seed": seed,
        "frame": result.frame,
        "frame_origin": result.frame_origin,
        "merges": [{"robot": m.robot, "t": m.t, "start_in_common": list(map(float, m.start_in_common)),
                    "via": m.via} for m in result.merges],
        "labels": result.labels, "notes": result.notes,
        "landmark_origin": {str(k): v for k, v in sorted(result.landmark_origin.items())},
        # total_s and the phases are net of numba compilation, which depends
        # on the state of the on-disk cache and is reported apart
        "timing": {"total_s": wall, "jit_compile_s": jit} | {f"{k}_s": v for k, v in sorted(result.phases.items())},
        "memory": {"peak_rss_mb": peak, "rss_before_run_mb": rss0},
        "machine": {"python": platform.python_version(), "processor": platform.machine()},
    }


def _save_maps(path: Path, result: MethodResult) -> None:
    arrays: dict[str, np.ndarray] = {}
    if result.grid_map is not None:
        g = result.grid_map
        arrays |= {"grid": g.occupancy, "grid_origin": np.asarray(g.origin), "grid_resolution": np.asarray(g.resolution)}
    if result.landmarks is not None:
        arrays |= {"landmark_id": result.landmarks.landmark_id, "landmark_xy": result.landmarks.xy}
    for k, (t, lm) in enumerate(result.landmark_history):
        arrays |= {f"history{k}_t": np.asarray(t), f"history{k}_id": lm.landmark_id, f"history{k}_xy": lm.xy}
    with atomic_file(path) as tmp:
        with open(tmp, "wb") as f:
            np.savez_compressed(f, **arrays)


def run(mcap: Path, method: str, cfg: dict, seed: int, out_dir: Path) -> dict:
    ds = read_dataset(mcap)
    module = load_method(method, cfg)
    out_dir.mkdir(parents=True, exist_ok=True)
    reason = applicability(module, ds, cfg.get("params", {}))
    if reason is not None:
        info = {"status": "not_applicable", "reason": reason, "dataset": ds.name, "method": method, "seed": seed}
        write_trajectories(out_dir / "estimate.mcap", {}, {}, {"status": "not_applicable"})
        _save_maps(out_dir / "maps.npz", MethodResult(trajectories={}))
    else:
        params = dict(cfg.get("params", {})) | oracle_inputs(module, ds, cfg.get("params", {}))
        hidden = without_ground_truth(ds)
        rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
        t0, c0 = time.perf_counter(), compile_seconds()
        result = module.run(hidden, params, seed)
        jit = compile_seconds() - c0
        wall = time.perf_counter() - t0 - jit
        info = _result_json(result, ds, method, seed, wall, jit, rss0)
        write_trajectories(out_dir / "estimate.mcap", result.trajectories, _frames(result),
                           {"method": method, "seed": str(seed), "frame": result.frame})
        _save_maps(out_dir / "maps.npz", result)
    # run.json last: its presence marks a complete run
    with atomic_file(out_dir / "run.json") as tmp:
        tmp.write_text(json.dumps(info, indent=2, sort_keys=True))
    return info
