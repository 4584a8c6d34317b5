"""Stage `evaluate`: metrics of one run against the dataset's ground truth.

Every metric is a number or, where it cannot be computed, None with the
reason next to it under `unavailable` (never a made-up value)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from mrslam.datasets.errors import FormatError
from mrslam.datasets.ground_truth import true_start_pose
from mrslam.datasets.mcap_io import read_dataset, read_trajectories
from mrslam.datasets.run_record import read_maps, read_run_info, write_evaluation
from mrslam.core.streams import Dataset, LandmarkMap, robot_number
from mrslam.reports import map_metrics as mm
from mrslam.reports import trajectory_metrics as tm

RPE_METRES = 1.0
RPE_FRAMES = 10


def evaluate(dataset_mcap: Path, run_dir: Path, dataset: Dataset | None = None) -> dict:
    """The evaluation of the run in `run_dir` against `dataset_mcap`; every
    input is validated as it is read (FormatError on a damaged one).
    `dataset`: the contents of `dataset_mcap` when the caller has read it."""
    info = read_run_info(run_dir / "run.json")
    out = {"dataset": info["dataset"], "method": info["method"], "seed": info["seed"],
           "realisation": info.get("realisation", 1), "status": info["status"], "metrics": {}, "unavailable": {},
           "labels": info.get("labels", [])}
    metrics, unavailable = out["metrics"], out["unavailable"]

    def missing(name, why):
        metrics[name] = None
        unavailable[name] = why

    if info["status"] != "ok":
        out["reason"] = info.get("reason", "")
        return out
    ds = read_dataset(dataset_mcap) if dataset is None else dataset
    if ds.name != info["dataset"]:
        raise FormatError(run_dir / "run.json", f"a run on dataset {info['dataset']!r}, "
                          f"but {dataset_mcap} holds {ds.name!r}")
    est = _estimate(run_dir / "estimate.mcap", info, ds)
    refs = {r: rs.ground_truth for r, rs in ds.robots.items() if rs.ground_truth is not None}
    _coverage(out, ds, est, info["frame"], [r for r in est if r in refs])
    metrics["time.total_s"] = info["timing"]["total_s"]
    for k, v in info["timing"].items():
        if k != "total_s":
            metrics[f"time.{k}"] = v
    for k, v in info["cpu_timing"].items():
        metrics[f"cpu_time.{k}"] = v
    _whole_phase_metrics(info, metrics, missing)
    metrics["memory.peak_rss_mb"] = info["memory"]["peak_rss_mb"]
    if not refs:
        for name in ("ape_rmse", "team_ape_rmse", "rpe_1m", "rpe_10f"):
            missing(name, f"{ds.name} has no ground truth")
        return out

    robots = sorted(set(est) & set(refs), key=robot_number)
    pairs = {r: tm.associate(refs[r], est[r]) for r in robots}
    per = [tm.ape_per_robot(pairs[r]) for r in robots]
    for r, v in zip(robots, per):
        metrics[f"ape_rmse.{r}"] = v
    metrics["ape_rmse"] = float(np.mean(per))
    metrics["rpe_1m"] = _mean_or_none([_try(tm.rpe, pairs[r], RPE_METRES, "m") for r in robots])
    metrics["rpe_10f"] = _mean_or_none([_try(tm.rpe, pairs[r], RPE_FRAMES, "frames") for r in robots])

    alignment = None
    if info["frame"] != "common":
        missing("team_ape_rmse", "the method never merged the robots: each is in its own frame")
    elif len(robots) < 2:
        missing("team_ape_rmse", "single robot" if len(ds.robots) < 2 else
                f"only {', '.join(robots) or 'no robot'} of the {len(ds.robots)} robots in the result: "
                f"the method merged no other robot into its frame (left out: {', '.join(out['robots']['left_out'])})")
    else:
        team, team_per, alignment = tm.ape_team(pairs)
        metrics["team_ape_rmse"] = team
        for r, v in team_per.items():
            metrics[f"team_ape_rmse.{r}"] = v

    _merge_metrics(info, ds, metrics, missing)
    grid, lms, history = read_maps(run_dir / "maps.npz")
    if alignment is None and len(robots) >= 1 and info["frame"] == "common":
        _, _, alignment = tm.ape_team(pairs)
    if lms is not None and ds.landmark_map is not None and alignment is not None:
        metrics["landmark_rmse"], metrics["landmarks_mapped"] = mm.landmark_rmse(lms, ds.landmark_map, alignment)
        _transformed_landmark_metrics(info, history, ds.landmark_map, alignment, metrics)
    if grid is not None and ds.grid_map is not None and alignment is not None:
        metrics["map_precision"], metrics["map_recall"] = mm.occupancy_precision_recall(grid, ds.grid_map, alignment)
    return out


def _coverage(out: dict, ds, est: dict, frame: str, evaluated: list[str]) -> None:
    """Which of the dataset's robots the result covers (README, "Evaluation:
    partial teams"): `robots` in the evaluation, and `robots.in_result`,
    `robots.evaluated` and `robots.dataset` as metrics, so that a number
    over fewer robots than the dataset has is never taken for the team's."""
    names = ds.robot_names()
    out["robots"] = {"dataset": names, "in_result": [r for r in names if r in est],
                     "left_out": [r for r in names if r not in est], "frame": frame}
    out["metrics"] |= {"robots.dataset": len(names), "robots.in_result": len(out["robots"]["in_result"]),
                       "robots.evaluated": len(evaluated)}


def _whole_phase_metrics(info: dict, metrics: dict, missing) -> None:
    """`<phase>_whole_s`: a phase plus the carved phases that complete its
    work later (run.json's `deferred`, such as the hybrid's lazy fusion
    finishing its integration), so that methods that defer work and methods
    that do not compare; for integration also per merge."""
    deferred = info.get("deferred", {})
    for target in sorted({"integration", *deferred.values()}):
        parts = [target, *sorted(p for p, t in deferred.items() if t == target)]
        for kind, timing in (("time", info["timing"]), ("cpu_time", info["cpu_timing"])):
            if f"{target}_s" in timing:
                metrics[f"{kind}.{target}_whole_s"] = sum(timing.get(f"{p}_s", 0.0) for p in parts)
    merges = sum(m["via"] != "oracle" for m in info["merges"])
    for kind in ("time", "cpu_time"):
        whole = metrics.get(f"{kind}.integration_whole_s")
        if whole is None:
            continue
        name = f"{kind}.integration_whole_per_merge_s"
        if merges:
            metrics[name] = whole / merges
        else:
            missing(name, "the run made no merge (oracle-given ones aside) to divide its integration by")


def _estimate(path: Path, info: dict, ds) -> dict:
    """The run's trajectories, checked against its run.json and dataset."""
    est, meta = read_trajectories(path)
    recorded = (meta.get("method"), meta.get("seed"))
    if recorded != (info["method"], str(info["seed"])):
        raise FormatError(path, f"estimate of method {recorded[0]!r} seed {recorded[1]!r}, but run.json records "
                          f"{info['method']!r} seed {info['seed']}")
    strangers = sorted(set(est) - set(ds.robots))
    if strangers:
        raise FormatError(path, f"trajectory of {strangers[0]}, a robot {ds.name} does not have")
    return est


def _transformed_landmark_metrics(info: dict, history: list, truth: LandmarkMap, alignment, metrics: dict) -> None:
    """How the landmarks a newcomer brought into the common map compare with
    robot 1's right after the first merge, and how their error evolves
    (the UKF paper's Fig. 1). Needs the method's landmark snapshots."""
    origin = {int(k): v for k, v in info.get("landmark_origin", {}).items()}
    merges = sorted((m for m in info["merges"] if m["via"] != "oracle"), key=lambda m: m["t"])
    if not origin or not merges or not history:
        return
    merge = merges[0]
    after = next(((t, lm) for t, lm in history if t >= merge["t"]), None)
    if after is None:
        return

    def rmse(lm: LandmarkMap, robot: str) -> float:
        keep = np.array([origin.get(int(i)) == robot for i in lm.landmark_id], dtype=bool)
        sub = LandmarkMap(landmark_id=lm.landmark_id[keep], xy=lm.xy[keep], sd=lm.sd[keep])
        return mm.landmark_rmse(sub, truth, alignment)[0] if keep.any() else float("nan")

    base = rmse(after[1], "robot1")
    moved = rmse(after[1], merge["robot"])
    final = rmse(history[-1][1], merge["robot"])
    metrics["landmark_rmse_robot1_at_merge"] = base
    metrics["landmark_rmse_transformed_at_merge"] = moved
    metrics["landmark_rmse_transformed_final"] = final
    if np.isfinite(base) and base > 0 and np.isfinite(moved):
        metrics["merge_landmark_error_ratio"] = moved / base
    if np.isfinite(moved) and moved > 0 and np.isfinite(final):
        metrics["transformed_landmark_error_final_over_merge"] = final / moved


def _try(fn, *args):
    try:
        return fn(*args)
    except tm.EvaluationError:
        return None


def _mean_or_none(values):
    vals = [v for v in values if v is not None and np.isfinite(v)]
    return float(np.mean(vals)) if vals else None


def _merge_metrics(info: dict, ds, metrics: dict, missing) -> None:
    """Merge errors relative to the robot whose start frame is the common
    frame (the run's `frame_origin`; robot1 whenever robot1 merged)."""
    if not any(m["via"] != "oracle" for m in info["merges"]):
        return
    origin = info.get("frame_origin")
    if origin is None:
        missing("merge_trans_error", "the run does not say which robot's start frame is the common frame")
        return
    start = {r: true_start_pose(rs) if rs.ground_truth is not None else None for r, rs in ds.robots.items()}
    errors = tm.merge_errors(info["merges"], start, origin)
    for m in info["merges"]:
        r = m["robot"]
        if r in errors:
            metrics[f"merge_trans_error.{r}"], metrics[f"merge_rot_error.{r}"] = errors[r]
            metrics[f"merge_time.{r}"] = m["t"]


def write(out: dict, path: Path) -> None:
    """The evaluation JSON, atomically (`run_record.write_evaluation`)."""
    write_evaluation(path, out)
