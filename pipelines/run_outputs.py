"""The files a run leaves in its folder, whoever made its result: a method
run here (`run_stage`) or an outside system's results imported
(`import_stage`). The estimate MCAP (readable by `evo_traj mcap` and, with
the dataset MCAP, by Foxglove: the map, landmarks and each robot's odom
frame in the estimate's frame), the maps, and run.json, written last: its
presence marks a complete run, so a run about to replace the others
removes it first (`start`)."""

from __future__ import annotations

from pathlib import Path

from mrslam.algorithms.interface import MethodResult
from mrslam.core.se2 import compose, inverse
from mrslam.core.streams import Dataset, Poses
from mrslam.datasets.detections import interpolate_poses
from mrslam.records.estimates import EstimateScene, write_trajectories
from mrslam.records.run_record import write_maps, write_run_info


def start(out_dir: Path) -> None:
    """Make the folder; a previous run's run.json must not vouch for the
    estimate and maps this run is about to replace, should it stop midway."""
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "run.json").unlink(missing_ok=True)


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


def _save_maps(path: Path, result: MethodResult) -> None:
    write_maps(path, result.grid_map, result.landmarks, result.landmark_history)


def write_not_applicable(out_dir: Path, ds: Dataset, method: str, seed: int, reason: str) -> dict:
    """The files of a run that could not be made on `ds`, and its record."""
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
    write_run_info(out_dir / "run.json", info)
    return info


def write_result(out_dir: Path, result: MethodResult, ds: Dataset, method: str, seed: int, info: dict) -> None:
    """The estimate, the maps, then run.json."""
    frames = _frames(result)
    write_trajectories(
        out_dir / "estimate.mcap",
        result.trajectories,
        frames,
        {"method": method, "seed": str(seed), "frame": result.frame},
        scene=_scene(result, ds, frames),
    )
    _save_maps(out_dir / "maps.npz", result)
    write_run_info(out_dir / "run.json", info)
