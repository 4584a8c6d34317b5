"""Reading an MCAP file: the container checked (CRCs, framing, summary
against data) and each topic's messages decoded into columns, with their
stamps checked against their log times and their order; any problem
raises FormatError naming the file and the place."""

from __future__ import annotations

import io
import re
import struct
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Footer, Header, Metadata, Schema, Statistics
from rosbags.serde import SerdeError

from mrslam.core.streams import Poses
from mrslam.records.cdr_columns import columns_from_messages, decode_columns
from mrslam.records.errors import DataError, FormatError, MissingFileError

from .mcap_types import LASER_SCAN, OCCUPANCY_GRID, ODOMETRY, POSE_STAMPED, quat_to_yaw

# The most a chunk may claim to hold uncompressed (files written here chunk at
# 1 MiB; one map message may be a few MB): zstd reserves what the record claims.
MAX_CHUNK_BYTES = 1 << 30

# reading: integrity and structure
#
# Every read parses the container here rather than through the mcap
# library's readers: its SeekingReader checks chunk CRCs only when asked and
# never the data-section or summary CRC, its StreamReader never the summary
# CRC, and neither keeps a record's fields inside the record's own length,
# so a damaged file can decode as plausible numbers. Here every record is
# framed by its length within its section, every CRC the file records is
# compared, and the summary is checked against what the data section holds.
# The library's record classes still decode the records' fields.

MAGIC = b"\x89MCAP0\r\n"
_HEAD = 9  # opcode (1 byte) and record length (8)
_FOOTER_SIZE = _HEAD + 20  # summary_start, summary_offset_start, summary_crc
_MESSAGE_HEAD = 22  # channel_id, sequence, log_time, publish_time
# what the record classes raise on bytes that do not hold the record they read
_RECORD_ERRORS = (McapError, struct.error, UnicodeDecodeError)
# what decoding a CDR payload raises when it does not hold the message type
DECODE_ERRORS = (SerdeError, struct.error, ValueError)
ROBOT_NAME = re.compile(r"^robot\d+$")


@dataclass
class Contents:
    """A validated MCAP file: schemas and channels, statistics, metadata
    records by name, and (when read) each channel's messages in file order
    as (log times, payloads)."""

    schemas: dict[int, Schema]
    channels: dict[int, Channel]
    statistics: Statistics
    metadata: dict[str, dict[str, str]]
    messages: dict[int, tuple[list[int], list[bytes]]] | None

    def topic_counts(self) -> dict[str, int]:
        counts: dict[str, int] = {}
        for cid, n in self.statistics.channel_message_counts.items():
            topic = self.channels[cid].topic
            counts[topic] = counts.get(topic, 0) + n
        return counts


def why(exc: Exception) -> str:
    text = str(exc)
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


class _Scanner:
    """One pass over the bytes of an MCAP file; every problem raises
    FormatError naming the file and the place."""

    def __init__(self, path: Path, data: bytes):
        self.path = path
        self.buf = memoryview(data)
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.metadata: dict[str, dict[str, str]] = {}
        self.messages: dict[int, tuple[list[int], list[bytes]]] = {}
        self.counts = {"chunks": 0, "metadata": 0, "attachments": 0}
        self.data_crc = 0

    def fail(self, reason: str):
        raise FormatError(self.path, reason)

    # -- framing and record decoding

    def records(self, buf: memoryview, start: int, end: int, where: str):
        """(offset, opcode, body) of each record in buf[start:end]."""
        pos = start
        while pos < end:
            if end - pos < _HEAD:
                self.fail(f"{where}: {end - pos} stray bytes at byte {pos}, too few for a record")
            opcode = buf[pos]
            (length,) = struct.unpack_from("<Q", buf, pos + 1)
            if length > end - pos - _HEAD:
                self.fail(
                    f"{where}: record at byte {pos} (opcode 0x{opcode:02x}) claims {length} bytes, "
                    f"past the end of the section at byte {end}"
                )
            yield pos, opcode, buf[pos + _HEAD : pos + _HEAD + length]
            pos += _HEAD + length

    def decode(self, cls, body: memoryview, where: str):
        try:
            return cls.read(ReadDataStream(io.BytesIO(body)))
        except _RECORD_ERRORS as exc:
            self.fail(f"{where}: malformed {cls.__name__} record ({why(exc)})")

    # -- the file

    def run(self, with_messages: bool) -> Contents:
        """Check the file from its ends inwards: magic, footer, summary
        (CRC, records), data section (framing, DataEnd CRC, records), then
        the statistics against what was read."""
        buf = self.buf
        n = len(buf)
        if n == 0:
            self.fail("empty file (0 bytes), not an MCAP file")
        if bytes(buf[:8]) != MAGIC:
            self.fail("not an MCAP file (no MCAP magic at the start)")
        if n < 2 * len(MAGIC) + _FOOTER_SIZE or bytes(buf[-8:]) != MAGIC:
            self.fail(f"truncated MCAP file: no MCAP magic at the end ({n} bytes)")
        footer_at = n - len(MAGIC) - _FOOTER_SIZE
        if buf[footer_at] != Opcode.FOOTER or struct.unpack_from("<Q", buf, footer_at + 1)[0] != 20:
            self.fail(f"no Footer record before the final magic (byte {footer_at})")
        footer = self.decode(Footer, buf[footer_at + _HEAD : footer_at + _FOOTER_SIZE], "footer")
        start = footer.summary_start
        if start == 0:
            self.fail("no summary section (was the file finished?)")
        if not len(MAGIC) < start <= footer_at:
            self.fail(f"the footer puts the summary section at byte {start}, outside the file ({n} bytes)")
        if footer.summary_crc:
            crc = zlib.crc32(buf[start : footer_at + _FOOTER_SIZE - 4])
            if crc != footer.summary_crc:
                self.fail(f"summary section CRC mismatch (recorded {footer.summary_crc:08x}, computed {crc:08x})")
        summary = self.summary(start, footer_at)
        data_records = list(self.records(buf, len(MAGIC), start, "data section"))
        self.data_end(data_records)
        chunks = self.data_section(data_records, with_messages)
        if not self.data_crc:
            # without a data-section CRC only the chunks' own CRCs cover their bytes
            for at, body in chunks:
                self.chunk(at, body, False)
        self.cross_check(summary, with_messages)
        channels = self.channels if with_messages else summary["channels"]
        return Contents(
            schemas=self.schemas if with_messages else summary["schemas"],
            channels=channels,
            statistics=summary["statistics"],
            metadata=self.metadata,
            messages=self.messages if with_messages else None,
        )

    def summary(self, start: int, end: int) -> dict:
        """The summary section's schemas, channels and statistics."""
        schemas: dict = {}
        channels: dict = {}
        out: dict = {"schemas": schemas, "channels": channels, "statistics": None}
        for at, opcode, body in self.records(self.buf, start, end, "summary section"):
            where = f"summary section, byte {at}"
            if opcode == Opcode.SCHEMA:
                rec = self.decode(Schema, body, where)
                schemas[rec.id] = rec
            elif opcode == Opcode.CHANNEL:
                rec = self.decode(Channel, body, where)
                channels[rec.id] = rec
            elif opcode == Opcode.STATISTICS:
                if out["statistics"] is not None:
                    self.fail(f"{where}: a second Statistics record")
                out["statistics"] = self.decode(Statistics, body, where)
            elif opcode in (
                Opcode.HEADER,
                Opcode.FOOTER,
                Opcode.MESSAGE,
                Opcode.CHUNK,
                Opcode.DATA_END,
                Opcode.METADATA,
                Opcode.ATTACHMENT,
            ):
                self.fail(f"{where}: a {Opcode(opcode).name} record, which belongs in the data section")
        if out["statistics"] is None:
            self.fail("the summary section has no Statistics record")
        for cid, ch in channels.items():
            if ch.schema_id and ch.schema_id not in schemas:
                self.fail(
                    f"summary section: channel {cid} ({ch.topic}) refers to schema {ch.schema_id}, "
                    "which the summary does not define"
                )
        return out

    def data_end(self, records: list) -> None:
        """The DataEnd record closes the data section; its CRC covers
        everything before it."""
        if not records or records[-1][1] != Opcode.DATA_END:
            self.fail("no DataEnd record just before the summary section")
        at, _, body = records[-1]
        if len(body) < 4:
            self.fail(f"the DataEnd record at byte {at} is {len(body)} bytes long, too short")
        (self.data_crc,) = struct.unpack_from("<I", body)
        if self.data_crc:
            crc = zlib.crc32(self.buf[:at])
            if crc != self.data_crc:
                self.fail(f"data section CRC mismatch (recorded {self.data_crc:08x}, computed {crc:08x})")

    def data_section(self, records: list, with_messages: bool) -> list[tuple[int, memoryview]]:
        """Read the data section's records in file order (chunks too when
        `with_messages`); return the chunks left unread."""
        first_at, first_opcode, first_body = records[0]
        if first_opcode != Opcode.HEADER:
            self.fail(f"the first record (byte {first_at}) is not a Header")
        header = self.decode(Header, first_body, "header")
        if header.profile != "ros2":
            self.fail(f"MCAP profile is {header.profile!r}, expected 'ros2'")
        chunks = []
        for at, opcode, body in records[1:-1]:
            where = f"data section, byte {at}"
            if opcode == Opcode.CHUNK:
                self.counts["chunks"] += 1
                if with_messages:
                    self.chunk(at, body, True)
                else:
                    chunks.append((at, body))
            elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL, Opcode.MESSAGE):
                if with_messages:  # else the chunks, which may define their channels, stay unread
                    self.content(opcode, body, where)
            elif opcode == Opcode.METADATA:
                self.counts["metadata"] += 1
                rec = self.decode(Metadata, body, where)
                self.metadata[rec.name] = dict(rec.metadata)
            elif opcode == Opcode.ATTACHMENT:
                self.counts["attachments"] += 1
            elif opcode in (Opcode.HEADER, Opcode.FOOTER, Opcode.DATA_END, Opcode.STATISTICS):
                self.fail(f"{where}: an out-of-place {Opcode(opcode).name} record")
        return chunks

    def chunk(self, at: int, body: memoryview, with_messages: bool) -> None:
        """Decompress the chunk record at byte `at` and check its CRC; read
        its records when `with_messages`."""
        where = f"chunk at byte {at}"
        chunk = self.decode(Chunk, body, where)
        # Chunk.read takes what the record holds when its length field claims more
        (claimed,) = struct.unpack_from("<Q", body, 32 + len(chunk.compression.encode()))
        if claimed != len(chunk.data):
            self.fail(f"{where}: claims {claimed} compressed bytes, holds {len(chunk.data)}")
        if chunk.uncompressed_size > MAX_CHUNK_BYTES:
            # zstd would make room for what the record claims before reading a byte
            self.fail(f"{where}: claims {chunk.uncompressed_size} bytes uncompressed, over the {MAX_CHUNK_BYTES} read")
        try:
            if chunk.compression == "zstd":
                # zstd sizes its output by the frame's own header where it has one
                framed = zstandard.frame_content_size(chunk.data)
                if framed > chunk.uncompressed_size:
                    self.fail(f"{where}: its zstd frame declares {framed} bytes, the record {chunk.uncompressed_size}")
                data = zstandard.decompress(chunk.data, chunk.uncompressed_size)
            elif chunk.compression == "":
                data = chunk.data
            else:
                self.fail(f"{where}: compression {chunk.compression!r}, which canonical files do not use")
        except zstandard.ZstdError as exc:
            self.fail(f"{where}: cannot decompress ({exc})")
        if len(data) != chunk.uncompressed_size:
            self.fail(f"{where}: {len(data)} bytes uncompressed, the record says {chunk.uncompressed_size}")
        if chunk.uncompressed_crc:
            crc = zlib.crc32(data)
            if crc != chunk.uncompressed_crc:
                self.fail(f"{where}: CRC mismatch (recorded {chunk.uncompressed_crc:08x}, computed {crc:08x})")
        if not with_messages:
            return
        inner = memoryview(data)
        times = []
        for pos, opcode, body in self.records(inner, 0, len(inner), where):
            if opcode in (Opcode.SCHEMA, Opcode.CHANNEL, Opcode.MESSAGE):
                t = self.content(opcode, body, f"{where}, offset {pos}")
                if t is not None:
                    times.append(t)
            elif opcode in Opcode.__members__.values():
                self.fail(f"{where}, offset {pos}: a {Opcode(opcode).name} record inside a chunk")
            # records of opcodes this version of the format does not define are skipped, as the spec says
        if times and (min(times), max(times)) != (chunk.message_start_time, chunk.message_end_time):
            self.fail(
                f"{where}: its messages span log times {min(times)}..{max(times)} ns, the record says "
                f"{chunk.message_start_time}..{chunk.message_end_time}"
            )

    def content(self, opcode: int, body: memoryview, where: str) -> int | None:
        """A schema, channel or message record, in file order; a message's log time."""
        if opcode == Opcode.MESSAGE:
            if len(body) < _MESSAGE_HEAD:
                self.fail(f"{where}: a Message record of {len(body)} bytes")
            cid, _, log_time, _ = struct.unpack_from("<HIQQ", body)
            if cid not in self.channels:
                self.fail(f"{where}: a message on channel {cid}, which no Channel record before it defines")
            times, payloads = self.messages.setdefault(cid, ([], []))
            times.append(log_time)
            payloads.append(bytes(body[_MESSAGE_HEAD:]))
            return log_time
        elif opcode == Opcode.SCHEMA:
            rec = self.decode(Schema, body, where)
            if rec.id == 0:
                self.fail(f"{where}: a Schema record with the reserved id 0")
            self.schemas[rec.id] = rec
        else:
            rec = self.decode(Channel, body, where)
            if rec.schema_id and rec.schema_id not in self.schemas:
                self.fail(
                    f"{where}: channel {rec.id} ({rec.topic}) refers to schema {rec.schema_id}, "
                    "which no Schema record before it defines"
                )
            self.channels[rec.id] = rec
        return None

    def cross_check(self, summary: dict, with_messages: bool) -> None:
        """The summary's statistics agree with the data section."""
        stats = summary["statistics"]
        seen = {"chunks": stats.chunk_count, "metadata": stats.metadata_count, "attachments": stats.attachment_count}
        for what, n in seen.items():
            if self.counts[what] != n:
                self.fail(f"the statistics count {n} {what} records, the data section holds {self.counts[what]}")
        counts = {cid: n for cid, n in stats.channel_message_counts.items() if n}
        unknown = sorted(set(counts) - set(summary["channels"]))
        if unknown:
            self.fail(f"the statistics count messages on channel {unknown[0]}, which the summary does not define")
        if sum(counts.values()) != stats.message_count:
            self.fail(
                f"the statistics count {stats.message_count} messages in all but "
                f"{sum(counts.values())} over the channels"
            )
        if not with_messages:
            return
        if (len(self.schemas), len(self.channels)) != (stats.schema_count, stats.channel_count):
            self.fail(
                f"the statistics count {stats.schema_count} schemas and {stats.channel_count} channels, "
                f"the data section defines {len(self.schemas)} and {len(self.channels)}"
            )
        for cid, ch in summary["channels"].items():
            if cid not in self.channels or self.channels[cid] != ch:
                self.fail(f"channel {cid} ({ch.topic}) differs between the summary and the data section")
        read = {cid: len(times) for cid, (times, _) in self.messages.items()}
        if read != counts:
            cid = next(c for c in sorted(set(read) | set(counts)) if read.get(c) != counts.get(c))
            topic = self.channels[cid].topic if cid in self.channels else f"channel {cid}"
            self.fail(f"{topic}: {read.get(cid, 0)} messages read, the statistics count {counts.get(cid, 0)}")
        if read:
            first = min(min(times) for times, _ in self.messages.values())
            last = max(max(times) for times, _ in self.messages.values())
            if (first, last) != (stats.message_start_time, stats.message_end_time):
                self.fail(
                    f"messages span log times {first}..{last} ns, the statistics say "
                    f"{stats.message_start_time}..{stats.message_end_time}"
                )


def _read_bytes(path: Path) -> bytes:
    if not path.is_file():
        raise MissingFileError(path, "no such MCAP file")
    try:
        return path.read_bytes()
    except OSError as exc:
        raise DataError(path, f"cannot read the file ({exc.strerror})") from None


def scan_file(path: str | Path, with_messages: bool) -> Contents:
    """Validate the file at `path` (CRCs, framing, summary against data) and
    return what it holds; its messages too when `with_messages`, else only
    the summary, metadata and record counts (no decompression when a
    data-section CRC covers the chunks)."""
    path = Path(path)
    return _Scanner(path, _read_bytes(path)).run(with_messages)


STAMP = ["header.stamp.sec", "header.stamp.nanosec"]
POSE = ["position.x", "position.y", "orientation.x", "orientation.y", "orientation.z", "orientation.w"]
FIELDS = {
    "odom": STAMP + [f"pose.pose.{p}" for p in POSE] + ["twist.twist.linear.x", "twist.twist.angular.z"],
    "scan": STAMP + ["angle_min", "angle_increment", "range_min", "range_max", "ranges"],
    "ground_truth": STAMP + [f"pose.{p}" for p in POSE],
    "estimate": STAMP + [f"pose.{p}" for p in POSE],
    "landmarks": STAMP + ["landmark_id", "range", "bearing"],
    "robot_detections": STAMP + ["observed_index", "range", "bearing", "relative_heading"],
}
TYPES = {
    "odom": ODOMETRY,
    "scan": LASER_SCAN,
    "ground_truth": POSE_STAMPED,
    "estimate": POSE_STAMPED,
    "landmarks": "mrslam_msgs/msg/LandmarkObservation",
    "robot_detections": "mrslam_msgs/msg/RobotDetection",
    "/world/landmarks": "mrslam_msgs/msg/LandmarkArray",
    "/world/map": OCCUPANCY_GRID,
}


@dataclass
class Topic:
    """One topic's messages in file order."""

    name: str
    msgtype: str | None
    encoding: str
    log_times: np.ndarray
    payloads: list[bytes]


def topics_of(path: Path, contents: Contents) -> dict[str, Topic]:
    out: dict[str, Topic] = {}
    assert contents.messages is not None  # scanned with its messages
    for cid, (times, payloads) in contents.messages.items():
        ch = contents.channels[cid]
        if ch.topic in out:
            raise FormatError(path, f"two channels carry topic {ch.topic}")
        msgtype = contents.schemas[ch.schema_id].name if ch.schema_id else None
        out[ch.topic] = Topic(ch.topic, msgtype, ch.message_encoding, np.array(times, dtype=np.uint64), payloads)
    return out


def expect_type(path: Path, topic: Topic, msgtype: str) -> None:
    if topic.msgtype != msgtype:
        carries = "no schema" if topic.msgtype is None else topic.msgtype
        raise FormatError(path, f"{topic.name} carries {carries}, expected {msgtype}")
    if topic.encoding != "cdr":
        raise FormatError(path, f"{topic.name}: message encoding {topic.encoding!r}, expected 'cdr'")


def decode_topic(store, topic: Topic, kind: str, path: Path) -> dict[str, np.ndarray]:
    expect_type(path, topic, TYPES[kind])
    try:
        cols = decode_columns(store, TYPES[kind], topic.payloads)
        if cols is None:
            msgs = [store.deserialize_cdr(r, topic.msgtype) for r in topic.payloads]
            cols = columns_from_messages(msgs, FIELDS[kind])
    except DECODE_ERRORS as exc:
        raise FormatError(path, f"{topic.name}: cannot decode {topic.msgtype} ({why(exc)})") from None
    sec = cols["header.stamp.sec"].astype(np.int64)
    nsec = cols["header.stamp.nanosec"].astype(np.int64)
    # the writer puts the same time in the header and in the log time: a
    # payload that decodes but disagrees was not written as this type
    ns = sec * 1_000_000_000 + nsec
    bad = np.flatnonzero((nsec >= 1_000_000_000) | (sec < 0) | (ns != topic.log_times.astype(np.int64)))
    if len(bad):
        k = int(bad[0])
        raise FormatError(
            path,
            f"{topic.name}: message {k} has header stamp {int(sec[k])} s {int(nsec[k])} ns, "
            f"not its log time {int(topic.log_times[k])} ns",
        )
    _check_time_order(path, topic.name, kind, ns)
    t = sec.astype(np.float64) + nsec.astype(np.float64) * 1e-9
    return cols | {"t": t}


# streams of one reading per instant; the observation streams hold several
# readings of one instant (every landmark seen in one scan) in a row
STRICTLY_INCREASING = ("odom", "scan", "ground_truth", "estimate")


def _check_time_order(path: Path, name: str, kind: str, ns: np.ndarray) -> None:
    """Stamps in order, as every converter writes them: a reversed or
    duplicated stamp makes interpolation and alignment silently wrong."""
    step = np.diff(ns)
    bad = np.flatnonzero(step <= 0 if kind in STRICTLY_INCREASING else step < 0)
    if len(bad):
        k = int(bad[0])
        what = "the same as" if step[k] == 0 else "before"
        raise FormatError(
            path, f"{name}: message {k + 1} has stamp {int(ns[k + 1])} ns, {what} message {k}'s ({int(ns[k])} ns)"
        )


def yaw_of(cols: dict, prefix: str) -> np.ndarray:
    return quat_to_yaw(*(cols[f"{prefix}orientation.{a}"].astype(np.float64) for a in "xyzw"))


def poses_of(cols: dict, prefix: str) -> Poses:
    return Poses(
        t=cols["t"],
        pose=np.column_stack([cols[f"{prefix}position.x"], cols[f"{prefix}position.y"], yaw_of(cols, prefix)]),
    )
