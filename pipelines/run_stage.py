"""Stage `run`: one method on one dataset with one seed.

Reads the canonical MCAP, hides the ground truth from the method (passing
only the oracle inputs a method declares, such as the true initial poses of
an oracle-initialised baseline), runs it, and writes the run's files (`run_outputs`: the estimates, the
maps and a JSON of timings and resources). A method of kind `external` is
not run: its results are imported (`import_stage`).
"""

from __future__ import annotations

import platform
import resource
import time
from pathlib import Path

from mrslam.algorithms.compile_clock import compile_seconds
from mrslam.algorithms.interface import MethodDeclaration, MethodInputError, MethodResult, without_ground_truth
from mrslam.core.streams import Dataset
from mrslam.datasets.ground_truth import true_start_pose
from mrslam.datasets.mcap_io import read_dataset
from mrslam.pipelines import import_stage, numeric_env, run_outputs
from mrslam.pipelines.methods import dataset_params, is_external, load_method, parse
from mrslam.records.errors import FormatError

STREAMS = {"scan": "scans", "landmarks": "landmarks", "robot_detections": "detections"}


def _wants_initial_poses(method: MethodDeclaration, params) -> bool:
    """`params`: the method's typed parameters (`parse_params`)."""
    return "initial_poses" in method.oracle_inputs and getattr(params, "init", None) == "oracle"


def applicability(method: MethodDeclaration, ds: Dataset, params) -> str | None:
    """Why the method cannot run on `ds`, or None."""
    if _wants_initial_poses(method, params):
        lacking = [r for r, rs in ds.robots.items() if rs.ground_truth is None]
        if lacking:
            return f"oracle initial poses need ground truth, which {', '.join(lacking)} of {ds.name} lack"
    for stream in method.requires:
        attr = STREAMS[stream]
        lacking = [r for r, rs in ds.robots.items() if getattr(rs, attr) is None]
        if lacking:
            return f"needs {stream} data, which {', '.join(lacking)} of {ds.name} lack"
    return None


def oracle_inputs(method: MethodDeclaration, ds: Dataset, params) -> dict:
    if _wants_initial_poses(method, params):
        return {"initial_poses": {r: true_start_pose(rs) for r, rs in ds.robots.items()}}
    return {}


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


def run(mcap: Path, method: str, cfg: dict, seed: int, out_dir: Path, dataset: Dataset | None = None) -> dict:
    """`dataset`: the contents of `mcap` when the caller has read it already.
    An external method's results are imported instead (`import_stage`)."""
    ds = read_dataset(mcap) if dataset is None else dataset
    if is_external(cfg):
        return import_stage.import_run(ds, method, cfg, seed, out_dir)
    declared = load_method(method, cfg)
    typed = parse(method, cfg, ds.name, where="--method-config")
    run_outputs.start(out_dir)
    reason = applicability(declared, ds, typed)
    if reason is not None:
        info = run_outputs.write_not_applicable(out_dir, ds, method, seed, reason)
    else:
        params = dataset_params(cfg, ds.name) | oracle_inputs(declared, ds, typed)
        hidden = without_ground_truth(ds)
        rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
        t0, p0, c0 = time.perf_counter(), time.process_time(), compile_seconds()
        try:
            result = declared.run(hidden, params, seed)
        except MethodInputError as exc:
            raise FormatError(mcap, f"{method} cannot use this input: {exc}") from None
        jit = compile_seconds() - c0
        wall = time.perf_counter() - t0 - jit
        cpu = max(time.process_time() - p0 - jit, 0.0)
        info = _result_json(result, ds, method, seed, wall, cpu, jit, rss0)
        run_outputs.write_result(out_dir, result, ds, method, seed, info)
    return info
