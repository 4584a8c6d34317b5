"""A run's estimate file: each robot's estimated trajectory as
geometry_msgs/msg/PoseStamped on `/<r>/estimate` (readable by `evo_traj
mcap`), with viewer topics for its frames, map and landmarks."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from mrslam.core.streams import GridMap, LandmarkMap, Poses, robot_number
from mrslam.records.atomic import atomic_file
from mrslam.records.errors import FormatError

from .mcap_reader import ROBOT_NAME, decode_topic, expect_type, poses_of, scan_file, topics_of
from .mcap_types import MARKER_ARRAY, OCCUPANCY_GRID, PATH, POSE_STAMPED, TF_MESSAGE, typestore
from .mcap_writer import McapOut, occupancy_grid
from .viewer_topics import landmark_markers, write_path, write_tf

ESTIMATE_TOPIC = "/{robot}/estimate"
ESTIMATE_PATH = "/{robot}/estimate_path"
ESTIMATE_MAP = "/estimate/map"
ESTIMATE_LANDMARKS = "/estimate/landmarks"
ESTIMATE_METADATA = "estimate"
# the estimate file's viewer topics, which `read_trajectories` checks by type only
ESTIMATE_VIEW_TYPES = {"/tf": TF_MESSAGE, ESTIMATE_MAP: OCCUPANCY_GRID, ESTIMATE_LANDMARKS: MARKER_ARRAY}


@dataclass(frozen=True)
class EstimateScene:
    """What a viewer shows of a run beside its poses: where each robot's
    odom frame (`<r>/odom`) lies in the frame of its estimate over time,
    and the method's map and landmarks in `map_frame` (left out without one)."""

    odom_frames: dict[str, Poses] = field(default_factory=dict)
    grid_map: GridMap | None = None
    landmarks: LandmarkMap | None = None
    map_frame: str | None = None


def write_trajectories(
    path: str | Path,
    trajectories: dict[str, Poses],
    frame_of: dict[str, str],
    metadata: dict[str, str],
    scene: EstimateScene | None = None,
) -> Path:
    """Per-robot estimated trajectories as geometry_msgs/msg/PoseStamped on
    `/<r>/estimate` (readable by `evo_traj mcap`), atomically; for viewers
    also each as a nav_msgs/msg/Path on `/<r>/estimate_path`, and what
    `scene` holds: `frame_of[r]` -> `<r>/odom` on /tf, the map on
    /estimate/map (nav_msgs/msg/OccupancyGrid), the landmarks on
    /estimate/landmarks (visualization_msgs/msg/MarkerArray). Paths, map
    and landmarks are logged once, at the first estimated time."""
    path = Path(path)
    store = typestore()
    scene = scene or EstimateScene()
    with atomic_file(path) as tmp, open(tmp, "wb") as f:
        out = McapOut(f, store)
        T = out._t
        for r in sorted(trajectories, key=robot_number):
            traj = trajectories[r]
            for t, (x, y, th) in zip(traj.t, traj.pose, strict=True):
                msg = T[POSE_STAMPED](header=out.header(t, frame_of[r]), pose=out.pose(x, y, th))
                out.write(ESTIMATE_TOPIC.format(robot=r), POSE_STAMPED, msg, t)
        _write_estimate_scene(out, trajectories, frame_of, scene)
        out.metadata(ESTIMATE_METADATA, {k: str(v) for k, v in sorted(metadata.items())})
        out.finish()
    return path


def _write_estimate_scene(
    out: McapOut, trajectories: dict[str, Poses], frame_of: dict[str, str], scene: EstimateScene
) -> None:
    robots = sorted(trajectories, key=robot_number)
    for r in robots:
        write_path(out, ESTIMATE_PATH.format(robot=r), frame_of[r], trajectories[r])
        if r in scene.odom_frames:
            write_tf(out, frame_of[r], f"{r}/odom", scene.odom_frames[r])
    starts = [float(trajectories[r].t[0]) for r in robots if len(trajectories[r])]
    if scene.map_frame is None or not starts:
        return
    t0 = min(starts)
    if scene.grid_map is not None:
        out.write(ESTIMATE_MAP, OCCUPANCY_GRID, occupancy_grid(out, scene.grid_map, t0, scene.map_frame), t0)
    if scene.landmarks is not None and len(scene.landmarks):
        out.write(ESTIMATE_LANDMARKS, MARKER_ARRAY, landmark_markers(out, scene.landmarks, t0, scene.map_frame), t0)


def read_trajectories(path: str | Path) -> tuple[dict[str, Poses], dict[str, str]]:
    """Back from `write_trajectories`: trajectories per robot, and metadata,
    after the same checks as `read_dataset` (the viewer topics: their types
    only); any problem raises FormatError."""
    path = Path(path)
    contents = scan_file(path, with_messages=True)
    if ESTIMATE_METADATA not in contents.metadata:
        raise FormatError(path, f"no {ESTIMATE_METADATA!r} metadata record (not an estimate file?)")
    store = typestore()
    trajs = {}
    for name, topic in topics_of(path, contents).items():
        parts = name.strip("/").split("/")
        robot_topic = len(parts) == 2 and ROBOT_NAME.match(parts[0])
        if name in ESTIMATE_VIEW_TYPES or (robot_topic and parts[1] == "estimate_path"):
            expect_type(path, topic, ESTIMATE_VIEW_TYPES.get(name, PATH))
            continue
        if not robot_topic or parts[1] != "estimate":
            raise FormatError(path, f"topic {name} in an estimate file (expected /robot<K>/estimate)")
        try:
            trajs[parts[0]] = poses_of(decode_topic(store, topic, "estimate", path), "pose.")
        except ValueError as exc:
            raise FormatError(path, f"{name}: inconsistent poses ({exc})") from None
    return dict(sorted(trajs.items(), key=lambda kv: robot_number(kv[0]))), contents.metadata[ESTIMATE_METADATA]
