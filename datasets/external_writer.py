"""Results in the shapes outside SLAM systems leave, for the worked example
of evaluating one (docs/external.md, "Evaluating your own SLAM system") and for the
tests of `external_results`, which reads them back.

- `write_tum_folder`: `<robot>.tum` per robot, what research code writes.
- `write_slam_toolbox_bag`: a rosbag2 directory holding what slam_toolbox
  publishes: /tf `<map frame> -> <r>/odom` at each estimated time (the
  estimate composed with the inverse of the odometry there) over the
  odometry's `<r>/odom -> <r>/base_link`, and the map. odom -> base_link
  is also put at each estimated time (odometry interpolated), so that the
  TF chain gives the estimate back exactly at those times; slam_toolbox
  itself stamps map -> odom transform_timeout after its scan, which a
  reader's interpolation absorbs but a round-trip test could not check.
- `write_path_bag`: nav_msgs/msg/Path per robot on /<r>/path (optionally
  after `earlier` growing partial paths, as systems republish theirs).

Frames and topics are those `external_results` reads by default: map
frame `map` and /map in a common frame, `<r>/map` and /<r>/map per robot.
Maps are OccupancyGrids of 0 free, 100 occupied, -1 unknown with an
unrotated origin; stamps are the data times in seconds. Every output
appears whole or not at all (`atomic`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer

from mrslam.core.se2 import compose, inverse
from mrslam.core.streams import GridMap, Poses
from mrslam.records.atomic import atomic_dir, atomic_files
from mrslam.records.mcap_types import split_stamp, stamp_ns, typestore, yaw_to_quat

from .detections import interpolate_poses
from .tum import write_tum

STORAGES = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}


def write_tum_folder(folder: str | Path, trajectories: dict[str, Poses]) -> list[Path]:
    """`<robot>.tum` per robot into `folder`, all together or none."""
    folder = Path(folder)
    with atomic_files(folder) as stage:
        for r, poses in trajectories.items():
            write_tum(stage / f"{r}.tum", poses, comment=f"{r}: t x y z qx qy qz qw")
    return [folder / f"{r}.tum" for r in trajectories]


class _Messages:
    """Messages gathered, then written to a rosbag2 directory in stamp order
    (readers that merge topics by time expect it)."""

    def __init__(self) -> None:
        self.store = typestore()
        self.T = self.store.types
        self.queue: list[tuple[int, int, str, str, Any]] = []

    def header(self, t: float, frame_id: str) -> Any:
        sec, nsec = split_stamp(t)
        return self.T["std_msgs/msg/Header"](
            stamp=self.T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec), frame_id=frame_id
        )

    def pose(self, x: float, y: float, theta: float) -> Any:
        qx, qy, qz, qw = yaw_to_quat(float(theta))
        return self.T["geometry_msgs/msg/Pose"](
            position=self.T["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=0.0),
            orientation=self.T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
        )

    def put(self, topic: str, msgtype: str, t: float, msg: Any) -> None:
        self.queue.append((stamp_ns(t), len(self.queue), topic, msgtype, msg))

    def transform(self, t: float, parent: str, child: str, pose: np.ndarray) -> Any:
        T = self.T
        qx, qy, qz, qw = yaw_to_quat(float(pose[2]))
        return T["geometry_msgs/msg/TransformStamped"](
            header=self.header(t, parent),
            child_frame_id=child,
            transform=T["geometry_msgs/msg/Transform"](
                translation=T["geometry_msgs/msg/Vector3"](x=float(pose[0]), y=float(pose[1]), z=0.0),
                rotation=T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
            ),
        )

    def grid(self, topic: str, g: GridMap, t: float, frame: str) -> None:
        rows, cols = g.occupancy.shape
        data = np.where(g.occupancy > 0, 100, np.where(g.occupancy == 0, 0, -1)).astype(np.int8)
        sec, nsec = split_stamp(t)
        info = self.T["nav_msgs/msg/MapMetaData"](
            map_load_time=self.T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec),
            resolution=float(g.resolution),
            width=cols,
            height=rows,
            origin=self.pose(float(g.origin[0]), float(g.origin[1]), 0.0),
        )
        msg = self.T["nav_msgs/msg/OccupancyGrid"](header=self.header(t, frame), info=info, data=data.ravel())
        self.put(topic, "nav_msgs/msg/OccupancyGrid", t, msg)

    def write(self, folder: Path, storage: str) -> Path:
        """The bag as directory `folder`, atomically. rosbags names the
        storage file after the directory it creates, so the bag is made
        under the staging folder with the final name and moved up."""
        with atomic_dir(folder) as tmp:
            inner = tmp / folder.name
            with Writer(inner, version=Writer.VERSION_LATEST, storage_plugin=STORAGES[storage]) as w:
                conns: dict[str, Any] = {}
                for ns, _, topic, msgtype, msg in sorted(self.queue, key=lambda q: (q[0], q[1])):
                    if topic not in conns:
                        conns[topic] = w.add_connection(topic, msgtype, typestore=self.store)
                    w.write(conns[topic], ns, self.store.serialize_cdr(msg, msgtype))
            for p in inner.iterdir():
                p.rename(tmp / p.name)
            inner.rmdir()
        return folder


def _map_frames(robots: list[str], frame: str) -> dict[str, str]:
    if frame not in ("common", "per_robot"):
        raise ValueError(f"frame {frame!r}: want 'common' or 'per_robot'")
    return {r: "map" if frame == "common" else f"{r}/map" for r in robots}


def _put_maps(out: _Messages, maps: dict[str, GridMap] | GridMap | None, frame: str, t: float) -> None:
    """The map on /map (common), or each robot's on /<r>/map (per_robot), once at `t`."""
    if maps is None:
        return
    if isinstance(maps, GridMap):
        if frame != "common":
            raise ValueError("one GridMap is a common-frame map; per robot, pass {robot: GridMap}")
        out.grid("/map", maps, t, "map")
        return
    if frame != "per_robot":
        raise ValueError("maps per robot are in per_robot frames; in a common frame, pass one GridMap")
    for r, g in maps.items():
        out.grid(f"/{r}/map", g, t, f"{r}/map")


def _last_time(trajectories: dict[str, Poses]) -> float:
    ends = [float(p.t[-1]) for p in trajectories.values() if len(p)]
    if not ends:
        raise ValueError("no estimated poses to write")
    return max(ends)


def write_slam_toolbox_bag(
    folder: str | Path,
    *,
    trajectories: dict[str, Poses],
    odometry: dict[str, Poses],
    maps: dict[str, GridMap] | GridMap | None,
    frame: Literal["common", "per_robot"],
    storage: Literal["mcap", "sqlite3"] = "mcap",
) -> Path:
    """A rosbag2 directory `folder` as slam_toolbox's topics would record:
    /tf map -> <r>/odom at the estimated times and <r>/odom -> <r>/base_link
    at the odometry's times and the estimated ones, and the map(s) once at
    the last estimated time (module docstring)."""
    folder = Path(folder)
    map_frame = _map_frames(list(trajectories), frame)
    out = _Messages()
    tf = "tf2_msgs/msg/TFMessage"
    if missing := sorted(set(trajectories) - set(odometry)):
        raise ValueError(f"write_slam_toolbox_bag: no odometry for {', '.join(missing)}")
    for r, est in trajectories.items():
        odom = odometry[r]
        at_est, _ = interpolate_poses(odom, est.t)  # held at the ends outside the odometry's span
        map_odom = compose(est.pose, inverse(at_est))
        for t, p in zip(est.t, map_odom, strict=True):
            out.put("/tf", tf, t, out.T[tf](transforms=[out.transform(t, map_frame[r], f"{r}/odom", p)]))
        # odom -> base_link at the odometry's stamps, and at the estimate's
        # stamps that are not among them (a repeat would differ in rounding)
        have = set(stamp_ns(t) for t in odom.t)
        extra = np.array([stamp_ns(t) not in have for t in est.t], dtype=bool)
        t_all = np.concatenate([odom.t, est.t[extra]])
        p_all = np.concatenate([odom.pose, at_est[extra]])
        for t, p in zip(t_all, p_all, strict=True):
            out.put("/tf", tf, t, out.T[tf](transforms=[out.transform(t, f"{r}/odom", f"{r}/base_link", p)]))
    _put_maps(out, maps, frame, _last_time(trajectories))
    return out.write(folder, storage)


def write_path_bag(
    folder: str | Path,
    *,
    trajectories: dict[str, Poses],
    frame: Literal["common", "per_robot"],
    maps: dict[str, GridMap] | GridMap | None = None,
    earlier: int = 0,
    storage: Literal["mcap", "sqlite3"] = "mcap",
) -> Path:
    """A rosbag2 directory `folder` with each robot's trajectory as one
    nav_msgs/msg/Path on /<r>/path at its last time, after `earlier`
    partial paths (the first k/(earlier+1) of the poses, growing), and the
    map(s) as `write_slam_toolbox_bag` puts them."""
    folder = Path(folder)
    map_frame = _map_frames(list(trajectories), frame)
    out = _Messages()
    path_t, stamped = out.T["nav_msgs/msg/Path"], out.T["geometry_msgs/msg/PoseStamped"]
    for r, est in trajectories.items():
        if not len(est):
            continue  # a robot the system lost: no path
        poses = [
            stamped(header=out.header(t, map_frame[r]), pose=out.pose(*p)) for t, p in zip(est.t, est.pose, strict=True)
        ]
        for k in range(1, earlier + 2):
            n = max(1, len(poses) * k // (earlier + 1))
            t = float(est.t[n - 1])
            out.put(f"/{r}/path", "nav_msgs/msg/Path", t, path_t(header=out.header(t, map_frame[r]), poses=poses[:n]))
    _put_maps(out, maps, frame, _last_time(trajectories))
    return out.write(folder, storage)
