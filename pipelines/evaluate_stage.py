"""Stage `evaluate`: metrics of one run against the dataset's ground truth.

Every metric is a number or, where it cannot be computed, None with the
reason next to it under `unavailable` (never a made-up value). Beside each
evaluation JSON goes `<name>.tf.mcap`: /tf_static `world` -> the estimate's
frame(s) under the evaluation's alignment, so that a viewer opening it with
the dataset and estimate MCAP files shows estimate and ground truth in one
frame."""

from __future__ import annotations

from pathlib import Path

from mrslam.core.streams import Dataset
from mrslam.datasets.mcap_io import first_time, read_dataset
from mrslam.evaluation import metric_registry
from mrslam.evaluation import trajectory_metrics as tm
from mrslam.evaluation.run_view import RunView
from mrslam.records.alignment import write_alignment
from mrslam.records.atomic import atomic_files
from mrslam.records.errors import FormatError
from mrslam.records.estimates import read_trajectories
from mrslam.records.run_record import read_maps, read_run_info, write_evaluation

# the key of `evaluate`'s result that holds what the .tf.mcap file shows;
# `write` leaves it out of the JSON
WORLD_FRAMES = "_world_frames"


def evaluate(dataset_mcap: Path, run_dir: Path, dataset: Dataset | None = None) -> dict:
    """The evaluation of the run in `run_dir` against `dataset_mcap`: every
    metric of `reports.metric_registry` that applies. Every input is
    validated as it is read (FormatError on a damaged one). `dataset`: the
    contents of `dataset_mcap` when the caller has read it."""
    info = read_run_info(run_dir / "run.json")
    out = {
        "dataset": info["dataset"],
        "method": info["method"],
        "seed": info["seed"],
        "realisation": info.get("realisation", 1),
        "status": info["status"],
        "metrics": {},
        "unavailable": {},
        "labels": info.get("labels", []),
    }
    if info["status"] != "ok":
        out["reason"] = info.get("reason", "")
        return out
    ds = read_dataset(dataset_mcap) if dataset is None else dataset
    if ds.name != info["dataset"]:
        raise FormatError(
            run_dir / "run.json", f"a run on dataset {info['dataset']!r}, but {dataset_mcap} holds {ds.name!r}"
        )
    if ds.realisation != out["realisation"]:
        raise FormatError(
            run_dir / "run.json",
            f"a run on realisation {out['realisation']} of {ds.name}, but {dataset_mcap} holds realisation "
            f"{ds.realisation}",
        )
    est = _estimate(run_dir / "estimate.mcap", info, ds)
    grid, landmarks, history = read_maps(run_dir / "maps.npz")
    view = RunView(info=info, dataset=ds, estimate=est, grid=grid, landmarks=landmarks, landmark_history=history)
    out["robots"] = _coverage(view)
    out["metrics"], out["unavailable"] = metric_registry.evaluate(view)
    out[WORLD_FRAMES] = _world_frames(view)
    return out


def _coverage(view: RunView) -> dict:
    """Which of the dataset's robots the result covers (docs/evaluation.md, "Evaluation:
    partial teams"), so that a number over fewer robots than the dataset has
    is never taken for the team's (the `robots.*` metrics count them)."""
    names = view.dataset.robot_names()
    return {
        "dataset": names,
        "in_result": [r for r in names if r in view.estimate],
        "left_out": [r for r in names if r not in view.estimate],
        "evaluated": list(view.robots),
        "frame": view.info["frame"],
    }


def _world_frames(view: RunView) -> dict:
    """Where the estimate's frames lie in `world` (frame -> [x, y, theta]):
    the common frame under the team alignment, or each robot's own frame
    under its own alignment (as the team and per-robot APE align them),
    with the reason when there is none; and the time to log them at."""
    frames, reason = {}, ""
    try:
        if view.common_frame:
            al = view.alignment
            if al is not None:
                frames["map"] = [*map(float, al.translation), al.rotation]
        else:
            for r, (ref, e) in view.pairs.items():
                al = tm.se2_alignment(e.positions_xyz[:, :2], ref.positions_xyz[:, :2])
                frames[f"{r}/map"] = [*map(float, al.translation), al.rotation]
    except tm.EvaluationError as exc:
        reason = str(exc)
    if not frames and not reason:
        reason = "no robot of the result has ground truth"
    return {"t": first_time(view.dataset), "frames": frames, "reason": reason}


def _estimate(path: Path, info: dict, ds) -> dict:
    """The run's trajectories, checked against its run.json and dataset."""
    est, meta = read_trajectories(path)
    recorded = (meta.get("method"), meta.get("seed"))
    if recorded != (info["method"], str(info["seed"])):
        raise FormatError(
            path,
            f"estimate of method {recorded[0]!r} seed {recorded[1]!r}, but run.json records "
            f"{info['method']!r} seed {info['seed']}",
        )
    strangers = sorted(set(est) - set(ds.robots))
    if strangers:
        raise FormatError(path, f"trajectory of {strangers[0]}, a robot {ds.name} does not have")
    return est


def tf_path(path: Path) -> Path:
    """The alignment file beside the evaluation JSON `path`: seed1.json -> seed1.tf.mcap."""
    return Path(path).with_suffix(".tf.mcap")


def write(out: dict, path: Path) -> None:
    """The evaluation JSON (`run_record.write_evaluation`) and its alignment
    file (`tf_path`), which appear together or not at all."""
    path = Path(path)
    world = out.get(WORLD_FRAMES) or {"t": 0.0, "frames": {}, "reason": f"run {out['status']}"}
    meta = {"dataset": out["dataset"], "method": out["method"], "seed": str(out["seed"])}
    if world["reason"]:
        meta["reason"] = world["reason"]
    with atomic_files(path.parent) as stage:
        write_evaluation(stage / path.name, {k: v for k, v in out.items() if k != WORLD_FRAMES})
        write_alignment(stage / tf_path(path).name, {f: tuple(p) for f, p in world["frames"].items()}, world["t"], meta)
