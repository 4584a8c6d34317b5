"""Write a simulation in the raw format its dataset.yaml names.

    rosbag_vicon  robotK.bag + vicon.csv          (rosbag_vicon.write_rosbag_vicon)
    carmen        robotK.log, RADISH style        (carmen.write_carmen)
    mrclam        Barcodes.dat, RobotK_*.dat ...  (mrclam.write_mrclam)

`generate` is the entry point the pipeline calls: it reads the scenario,
simulates with the dataset's seed and writes the files atomically. The
raw clocks start at a fixed, format-typical epoch (so stamps look like the
real recordings of each kind); every reader shifts them back to t = 0.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from mrslam.core.streams import Dataset, Odometry, RobotStreams
from mrslam.records.atomic import atomic_dir
from mrslam.records.errors import ConfigError

from .routes import wrap
from .scenario import dataset_scenario
from .simulation import SimulationResult, simulate
from .variation import Variation, vary

# Wall-clock origins of the raw files: the year of the real experiments.
EPOCH = {
    "rosbag_vicon": 1_420_070_400.0,  # 2015-01-01, the hybrid paper's lab runs
    "carmen": 1_072_915_200.0,  # 2004-01-01, the RADISH Fort AP Hill logs
    "mrclam": 1_248_307_200.0,  # 2009-07-23, the UTIAS MRCLAM recordings
}


def _interp_pose(t_src: np.ndarray, pose: np.ndarray, t: np.ndarray) -> np.ndarray:
    theta = np.unwrap(pose[:, 2])
    return np.column_stack(
        [np.interp(t, t_src, pose[:, 0]), np.interp(t, t_src, pose[:, 1]), wrap(np.interp(t, t_src, theta))]
    )


def write_rosbag_vicon_files(result: SimulationResult, folder: Path) -> list[str]:
    from ..rosbag_vicon_writer import write_rosbag_vicon

    rates = {s.ground_truth.rate for s in result.scenario.robots if s.ground_truth is not None}
    if len(rates) > 1:
        raise ConfigError(None, f"{result.scenario.name}: one Vicon CSV needs one ground-truth rate, got {rates}")
    paths = write_rosbag_vicon(
        folder, result.to_dataset(), epoch=EPOCH["rosbag_vicon"], vicon_rate=rates.pop() if rates else None
    )
    return [p.name for p in paths]


def write_carmen_files(result: SimulationResult, folder: Path) -> list[str]:
    from ..carmen import CarmenLaser, CarmenOdometry, CarmenTruePos
    from ..carmen_writer import write_carmen

    epoch = EPOCH["carmen"]
    names = []
    for r in result.robot_names():
        run = result.robots[r]
        od = run.odom
        kwargs: dict[str, Any] = {
            "odom": CarmenOdometry(t=epoch + od.t, pose=od.pose, tv=od.twist[:, 0], rv=od.twist[:, 1])
        }
        params = {}
        if run.scans is not None:
            sc = run.scans
            # CARMEN has no "no return" value of its own: the maximum range is it.
            ranges = np.where(np.isfinite(sc.ranges), sc.ranges, np.float32(sc.range_max))
            at_scan = _interp_pose(od.t, od.pose, sc.t)
            kwargs["flaser"] = CarmenLaser(t=epoch + sc.t, ranges=ranges, laser_pose=at_scan, odom_pose=at_scan)
            params["robot_front_laser_max"] = repr(float(sc.range_max))
        if run.ground_truth is not None:
            gt = run.ground_truth
            kwargs["truepos"] = CarmenTruePos(
                t=epoch + gt.t, true_pose=gt.pose, odom_pose=_interp_pose(od.t, od.pose, gt.t)
            )
        name = f"{r}.log"
        write_carmen(
            folder / name,
            params=params,
            host=r,
            comments=[f"simulated by mrslam.datasets.simulator: scenario {result.scenario.name}, seed {result.seed}"],
            **kwargs,
        )
        names.append(name)
    return names


def _forward_twist(odom: Odometry) -> Odometry:
    """MRCLAM holds the command of record k from t_k to t_{k+1}; our twist
    at k is the motion over (t_{k-1}, t_k], so it moves one record back."""
    twist = np.zeros_like(odom.twist)
    twist[:-1] = odom.twist[1:]
    return Odometry(t=odom.t, pose=odom.pose, twist=twist)


def write_mrclam_files(result: SimulationResult, folder: Path) -> list[str]:
    from ..mrclam_writer import write_mrclam

    ds = result.to_dataset()
    clash = sorted(
        set(ds.landmark_map.landmark_id.tolist()) & {rs.index for rs in ds.robots.values()}
        if ds.landmark_map is not None
        else set()
    )
    if clash:
        raise ConfigError(
            None,
            f"{result.scenario.name}: landmark ids {clash} are also robot numbers; "
            "MRCLAM gives robots and landmarks one subject numbering",
        )
    robots = {
        r: RobotStreams(
            name=r,
            odom=_forward_twist(rs.odom),
            ground_truth=rs.ground_truth,
            landmarks=rs.landmarks,
            detections=rs.detections,
        )
        for r, rs in ds.robots.items()
    }
    write_mrclam(
        folder, Dataset(name=ds.name, robots=robots, landmark_map=ds.landmark_map), time_origin_unix=EPOCH["mrclam"]
    )
    return sorted(p.name for p in folder.iterdir() if not p.name.startswith("."))


WRITERS = {
    "rosbag_vicon": write_rosbag_vicon_files,
    "carmen": write_carmen_files,
    "mrclam": write_mrclam_files,
}


def write_raw(
    result: SimulationResult,
    fmt: str | None,
    out_dir: str | Path,
    expect: list[str] | None = None,
    where: Path | None = None,
) -> list[Path]:
    """Write `result` as raw files of format `fmt` into `out_dir`, which is
    replaced atomically. With `expect`, the file names written must be
    exactly those (else ConfigError naming `where`, and nothing changes)."""
    writer = WRITERS.get(fmt) if fmt is not None else None
    if writer is None:
        raise ConfigError(where, f"format: {fmt!r}; the simulator writes {', '.join(WRITERS)}")
    out_dir = Path(out_dir)
    with atomic_dir(out_dir) as tmp:
        names = writer(result, tmp)
        if expect is not None and sorted(names) != sorted(expect):
            raise ConfigError(where, f"files: lists {sorted(expect)}, but the simulation writes {sorted(names)}")
    return [out_dir / n for n in names]


def generate(
    dataset_dir: str | Path, out_dir: str | Path, seed: int | None = None, variation: Variation | None = None
) -> list[Path]:
    """Simulate the scenario of `dataset_dir/dataset.yaml` (with `variation`
    applied) and write its raw files into `out_dir` (replaced atomically;
    nothing partial is left on failure); `seed` overrides the dataset's
    seed. The files written must be exactly those the dataset.yaml lists."""
    dataset_dir = Path(dataset_dir)
    desc, scenario = dataset_scenario(dataset_dir)
    if variation is not None:
        scenario = vary(scenario, variation)
    seed = int(desc.get("seed", 0)) if seed is None else int(seed)
    listed = [str(f.get("path")) for f in desc.get("files") or []]
    return write_raw(
        simulate(scenario, seed), desc.get("format"), out_dir, expect=listed, where=dataset_dir / "dataset.yaml"
    )
