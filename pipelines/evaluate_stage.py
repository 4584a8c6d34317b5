"""Stage `evaluate`: metrics of one run against the dataset's ground truth.

Every metric is a number or, where it cannot be computed, None with the
reason next to it under `unavailable` (never a made-up value)."""
from __future__ import annotations

from pathlib import Path

from mrslam.core.streams import Dataset
from mrslam.datasets.errors import FormatError
from mrslam.datasets.mcap_io import read_dataset, read_trajectories
from mrslam.datasets.run_record import read_maps, read_run_info, write_evaluation
from mrslam.reports import metric_registry
from mrslam.reports.run_view import RunView


def evaluate(dataset_mcap: Path, run_dir: Path, dataset: Dataset | None = None) -> dict:
    """The evaluation of the run in `run_dir` against `dataset_mcap`: every
    metric of `reports.metric_registry` that applies. Every input is
    validated as it is read (FormatError on a damaged one). `dataset`: the
    contents of `dataset_mcap` when the caller has read it."""
    info = read_run_info(run_dir / "run.json")
    out = {"dataset": info["dataset"], "method": info["method"], "seed": info["seed"],
           "realisation": info.get("realisation", 1), "status": info["status"], "metrics": {}, "unavailable": {},
           "labels": info.get("labels", [])}
    if info["status"] != "ok":
        out["reason"] = info.get("reason", "")
        return out
    ds = read_dataset(dataset_mcap) if dataset is None else dataset
    if ds.name != info["dataset"]:
        raise FormatError(run_dir / "run.json", f"a run on dataset {info['dataset']!r}, "
                          f"but {dataset_mcap} holds {ds.name!r}")
    est = _estimate(run_dir / "estimate.mcap", info, ds)
    grid, landmarks, history = read_maps(run_dir / "maps.npz")
    view = RunView(info=info, dataset=ds, estimate=est, grid=grid, landmarks=landmarks, landmark_history=history)
    out["robots"] = _coverage(view)
    out["metrics"], out["unavailable"] = metric_registry.evaluate(view)
    return out


def _coverage(view: RunView) -> dict:
    """Which of the dataset's robots the result covers (README, "Evaluation:
    partial teams"), so that a number over fewer robots than the dataset has
    is never taken for the team's (the `robots.*` metrics count them)."""
    names = view.dataset.robot_names()
    return {"dataset": names, "in_result": [r for r in names if r in view.estimate],
            "left_out": [r for r in names if r not in view.estimate], "frame": view.info["frame"]}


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


def write(out: dict, path: Path) -> None:
    """The evaluation JSON, atomically (`run_record.write_evaluation`)."""
    write_evaluation(path, out)
