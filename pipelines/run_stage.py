"""Stage `run`: one method on one dataset with one seed.

Reads the canonical MCAP, hides the ground truth from the method (passing
only the oracle inputs a method declares, such as the true initial poses of
an oracle-initialised baseline), runs it, and writes the estimates (MCAP,
readable by `evo_traj mcap` and, with the dataset MCAP, by Foxglove: the
map, landmarks and each robot's odom frame in the estimate's frame), a JSON
of timings and resources, and the maps.
"""

from __future__ import annotations

import platform
import resource
import time
from pathlib import Path

from mrslam.algorithms.compile_clock import compile_seconds
from mrslam.algorithms.interface import MethodInputError, MethodResult, without_ground_truth
from mrslam.core.se2 import compose, inverse
from mrslam.core.streams import Dataset, Poses
from mrslam.datasets.detections import interpolate_poses
from mrslam.datasets.errors import FormatError
from mrslam.datasets.ground_truth import true_start_pose
from mrslam.datasets.mcap_io import EstimateScene, read_dataset, write_trajectories
from mrslam.datasets.run_record import write_maps, write_run_info
from mrslam.pipelines import numeric_env
from mrslam.pipelines.methods import dataset_params, load_method, parse

STREAMS = {"scan": "scans", "landmarks": "landmarks", "robot_detections": "detections"}


def _wants_initial_poses(module, params) -> bool:
    """`params`: the method's typed parameters (`parse_params`)."""
    return "initial_poses" in getattr(module, "ORACLE_INPUTS", ()) and getattr(params, "init", None) == "oracle"


def applicability(module, ds: Dataset, params) -> str | None:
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


def oracle_inputs(module, ds: Dataset, params) -> dict:
    if _wants_initial_poses(module, params):
        return {"initial_poses": {r: true_start_pose(rs) for r, rs in ds.robots.items()}}
    return {}


def _frames(result: MethodResult) -> dict[str, str]:
    return {r: ("map" if result.frame == "common" else f"{r}/map") for r in result.trajectories}


def _map_frame(result: MethodResult, frames: dict[str, str]) -> str | None:
    """The frame of the method's map and landmarks: the common frame, or the
    one robot's own frame; None when the robots are in frames of their own."""
    if result.frame == "common":
        return "map"
    return next(iter(frames.values())) if len(frames) == 1 else None


def _odom_frames(result: MethodResult, ds: Dataset) -> dict[str, Poses]:
    """Robot -> where its odom frame lies in its estimate's frame at each
    estimated time: the estimated pose after the odometry's pose (linearly
    interpolated) undone, so that a viewer chaining the two puts the robot
    where the method does."""
    out = {}
    for r, est in result.trajectories.items():
        odom = ds.robots[r].odom
        at, _ = interpolate_poses(Poses(t=odom.t, pose=odom.pose), est.t)
        out[r] = Poses(t=est.t, pose=compose(est.pose, inverse(at)))
    return out


def _scene(result: MethodResult, ds: Dataset, frames: dict[str, str]) -> EstimateScene:
    return EstimateScene(
        odom_frames=_odom_frames(result, ds),
        grid_map=result.grid_map,
        landmarks=result.landmarks,
        map_frame=_map_frame(result, frames),
    )


def _result_json(
    result: MethodResult, ds: Dataset, method: str, seed: int, wall: float, cpu: float, jit: float, rss0: float
) -> dict:
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # kB on Linux
    return {
        "status": "ok",
        "dataset": ds.name,
        "method": method,
        "seed": seed,
        "realisation": ds.realisation,
        "frame": result.frame,
        "frame_origin": result.frame_origin,
        "merges": [
            {"robot": m.robot, "t": m.t, "start_in_common": list(map(float, m.start_in_common)), "via": m.via}
            for m in result.merges
        ],
        "labels": result.labels,
        "notes": result.notes,
        "landmark_origin": {str(k): v for k, v in sorted(result.landmark_origin.items())},
        # total_s and the phases are net of numba compilation, which depends
        # on the state of the on-disk cache and is reported apart
        "timing": {"total_s": wall, "jit_compile_s": jit} | {f"{k}_s": v for k, v in sorted(result.phases.items())},
        # every thread's CPU time, net of compilation too
        "cpu_timing": {"total_s": cpu} | {f"{k}_s": v for k, v in sorted(result.phases_cpu.items())},
        # carved phase -> the phase whose work it completes
        "deferred": dict(sorted(result.deferred.items())),
        "memory": {"peak_rss_mb": peak, "rss_before_run_mb": rss0},
        "machine": {
            "python": platform.python_version(),
            "processor": platform.machine(),
            "numpy_simd": " ".join(numeric_env.simd_in_use()),
        },
    }


def _save_maps(path: Path, result: MethodResult) -> None:
    write_maps(path, result.grid_map, result.landmarks, result.landmark_history)


def run(mcap: Path, method: str, cfg: dict, seed: int, out_dir: Path, dataset: Dataset | None = None) -> dict:
    """`dataset`: the contents of `mcap` when the caller has read it already."""
    ds = read_dataset(mcap) if dataset is None else dataset
    module = load_method(method, cfg)
    typed = parse(method, cfg, ds.name, where="--method-config")
    out_dir.mkdir(parents=True, exist_ok=True)
    # run.json marks a complete run: a previous one must not vouch for the
    # estimate and maps this run is about to replace, should it stop midway
    (out_dir / "run.json").unlink(missing_ok=True)
    reason = applicability(module, ds, typed)
    if reason is not None:
        info = {
            "status": "not_applicable",
            "reason": reason,
            "dataset": ds.name,
            "method": method,
            "seed": seed,
            "realisation": ds.realisation,
        }
        write_trajectories(out_dir / "estimate.mcap", {}, {}, {"status": "not_applicable"})
        _save_maps(out_dir / "maps.npz", MethodResult(trajectories={}))
    else:
        params = dataset_params(cfg, ds.name) | oracle_inputs(module, ds, typed)
        hidden = without_ground_truth(ds)
        rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
        t0, p0, c0 = time.perf_counter(), time.process_time(), compile_seconds()
        try:
            result = module.run(hidden, params, seed)
        except MethodInputError as exc:
            raise FormatError(mcap, f"{method} cannot use this input: {exc}") from None
        jit = compile_seconds() - c0
        wall = time.perf_counter() - t0 - jit
        cpu = max(time.process_time() - p0 - jit, 0.0)
        info = _result_json(result, ds, method, seed, wall, cpu, jit, rss0)
        frames = _frames(result)
        write_trajectories(
            out_dir / "estimate.mcap",
            result.trajectories,
            frames,
            {"method": method, "seed": str(seed), "frame": result.frame},
            scene=_scene(result, ds, frames),
        )
        _save_maps(out_dir / "maps.npz", result)
    # run.json last: its presence marks a complete run
    write_run_info(out_dir / "run.json", info)
    return info
