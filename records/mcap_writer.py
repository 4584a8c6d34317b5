"""Writing an MCAP file: one schema and channel per type and topic, ZSTD
chunks with the data-section CRC, no machine-dependent strings (identical
inputs give identical bytes); the occupancy-grid message every writer of
a map shares."""

from __future__ import annotations

import numpy as np
from mcap.writer import CompressionType, Writer

from mrslam.core.streams import GridMap

from .mcap_types import OCCUPANCY_GRID, split_stamp, stamp_ns, yaw_to_quat


class McapOut:
    """Thin wrapper: one schema and channel per type and topic."""

    def __init__(self, stream, store):
        self._store = store
        # the data-section CRC (off by default in the library) lets a reader
        # check every byte before the summary, metadata records included
        self._writer = Writer(stream, compression=CompressionType.ZSTD, enable_data_crcs=True)
        # The library string goes into every file; keep it free of versions
        # that change between machines so identical inputs give identical bytes.
        self._writer.start(profile="ros2", library="mrslam-eval")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._t = store.types

    def channel(self, topic: str, msgtype: str) -> int:
        if topic not in self._channels:
            if msgtype not in self._schemas:
                text, _ = self._store.generate_msgdef(msgtype, ros_version=2)
                self._schemas[msgtype] = self._writer.register_schema(
                    name=msgtype, encoding="ros2msg", data=text.encode()
                )
            self._channels[topic] = self._writer.register_channel(
                topic=topic, message_encoding="cdr", schema_id=self._schemas[msgtype]
            )
        return self._channels[topic]

    def write(self, topic: str, msgtype: str, msg, t: float) -> None:
        channel = self.channel(topic, msgtype)
        ns = stamp_ns(t)
        self._writer.add_message(
            channel_id=channel,
            log_time=ns,
            publish_time=ns,
            data=self._store.serialize_cdr(msg, msgtype),
        )

    def header(self, t: float, frame_id: str):
        sec, nsec = split_stamp(t)
        return self._t["std_msgs/msg/Header"](
            stamp=self._t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec),
            frame_id=frame_id,
        )

    def pose(self, x: float, y: float, theta: float):
        qx, qy, qz, qw = yaw_to_quat(theta)
        T = self._t
        return T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
            orientation=T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
        )

    def metadata(self, name: str, data: dict[str, str]) -> None:
        self._writer.add_metadata(name, data)

    def finish(self) -> None:
        self._writer.finish()


def occupancy_grid(out: McapOut, g: GridMap, t: float, frame: str):
    """`g` as a nav_msgs/msg/OccupancyGrid in `frame`, stamped `t`."""
    T = out._t
    rows, cols = g.occupancy.shape
    # ROS occupancy values: 100 occupied, 0 free, -1 unknown.
    data = np.where(g.occupancy > 0, 100, np.where(g.occupancy == 0, 0, -1)).astype(np.int8)
    sec, nsec = split_stamp(t)
    return T[OCCUPANCY_GRID](
        header=out.header(t, frame),
        info=T["nav_msgs/msg/MapMetaData"](
            map_load_time=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec),
            resolution=float(g.resolution),
            width=cols,
            height=rows,
            origin=out.pose(float(g.origin[0]), float(g.origin[1]), 0.0),
        ),
        data=data.ravel(),
    )
