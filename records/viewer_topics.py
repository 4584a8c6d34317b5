"""The topics of an MCAP file that are there for viewers (Foxglove's 3D
panel): transforms on /tf and /tf_static, paths and landmark markers, each
thinned to at most one pose per `TF_PERIOD_S` of its stream."""

from __future__ import annotations

import numpy as np

from mrslam.core.streams import LandmarkMap, Poses

from .mcap_types import MARKER_ARRAY, PATH, POSE_STAMPED, TF_MESSAGE, yaw_to_quat
from .mcap_writer import McapOut

# Viewer topics hold at most one pose per this interval of their stream:
# no faster than the odometry, which keeps the files small, and fast enough
# for a viewer interpolating between transforms.
TF_PERIOD_S = 0.1


def thinned(t: np.ndarray, period: float = TF_PERIOD_S) -> np.ndarray:
    """Indices of the first time in each `period`-long interval from t[0]
    (times in file order, non-decreasing)."""
    t = np.asarray(t, dtype=np.float64)
    if len(t) == 0:
        return np.zeros(0, dtype=np.int64)
    # the small offset keeps a time one period after another, but rounded
    # just below it, in the next interval
    _, first = np.unique(np.floor((t - t[0]) / period + 1e-6), return_index=True)
    return np.sort(first)


def transform(out: McapOut, t: float, parent: str, child: str, pose) -> object:
    """geometry_msgs/msg/TransformStamped: `child` at planar `pose` in `parent`."""
    T = out._t
    x, y, th = (float(v) for v in pose)
    qx, qy, qz, qw = yaw_to_quat(th)
    return T["geometry_msgs/msg/TransformStamped"](
        header=out.header(t, parent),
        child_frame_id=child,
        transform=T["geometry_msgs/msg/Transform"](
            translation=T["geometry_msgs/msg/Vector3"](x=x, y=y, z=0.0),
            rotation=T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
        ),
    )


def write_static(out: McapOut, transforms: list[tuple[str, str, tuple]], t: float) -> None:
    """One /tf_static message holding every (parent, child, pose), at `t`."""
    if transforms:
        msg = out._t[TF_MESSAGE](transforms=[transform(out, t, *tr) for tr in transforms])
        out.write("/tf_static", TF_MESSAGE, msg, t)


def write_tf(out: McapOut, parent: str, child: str, poses: Poses) -> None:
    """`child` in `parent` over time on /tf, thinned to TF_PERIOD_S."""
    TF = out._t[TF_MESSAGE]
    for k in thinned(poses.t):
        t = float(poses.t[k])
        out.write("/tf", TF_MESSAGE, TF(transforms=[transform(out, t, parent, child, poses.pose[k])]), t)


def write_path(out: McapOut, topic: str, frame: str, poses: Poses) -> None:
    """`poses` (thinned to TF_PERIOD_S) as one nav_msgs/msg/Path in `frame`,
    at the first pose's time: the whole path shows from the start."""
    if len(poses) == 0:
        return
    T = out._t
    keep = thinned(poses.t)
    stamped = [
        T[POSE_STAMPED](header=out.header(float(poses.t[k]), frame), pose=out.pose(*map(float, poses.pose[k])))
        for k in keep
    ]
    t0 = float(poses.t[0])
    out.write(topic, PATH, T[PATH](header=out.header(t0, frame), poses=stamped), t0)


def landmark_markers(out: McapOut, lm: LandmarkMap, t: float, frame: str):
    """One cylinder per landmark (marker id = landmark id) in `frame`."""
    T = out._t
    M = T["visualization_msgs/msg/Marker"]
    empty_image = T["sensor_msgs/msg/CompressedImage"](
        header=out.header(t, frame), format="", data=np.zeros(0, dtype=np.uint8)
    )
    markers = [
        M(
            header=out.header(t, frame),
            ns="landmarks",
            id=int(lid),
            type=M.CYLINDER,
            action=M.ADD,
            pose=out.pose(float(x), float(y), 0.0),
            scale=T["geometry_msgs/msg/Vector3"](x=0.15, y=0.15, z=0.4),
            color=T["std_msgs/msg/ColorRGBA"](r=1.0, g=0.6, b=0.0, a=1.0),
            lifetime=T["builtin_interfaces/msg/Duration"](sec=0, nanosec=0),
            frame_locked=False,
            points=[],
            colors=[],
            texture_resource="",
            texture=empty_image,
            uv_coordinates=[],
            text=str(int(lid)),
            mesh_resource="",
            mesh_file=T["visualization_msgs/msg/MeshFile"](filename="", data=np.zeros(0, dtype=np.uint8)),
            mesh_use_embedded_materials=False,
        )
        for lid, (x, y) in zip(lm.landmark_id, lm.xy, strict=True)
    ]
    return T[MARKER_ARRAY](markers=markers)
