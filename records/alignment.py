"""An evaluation's alignment file: where each estimate frame lies in
`world`, as one /tf_static message; beside a dataset and an estimate file
it puts the estimate in the ground truth's frame."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mrslam.records.atomic import atomic_file
from mrslam.records.errors import FormatError

from .mcap_reader import DECODE_ERRORS, expect_type, scan_file, topics_of, why
from .mcap_types import TF_MESSAGE, quat_to_yaw, typestore
from .mcap_writer import McapOut
from .viewer_topics import write_static

ALIGNMENT_METADATA = "alignment"


def write_alignment(
    path: str | Path, frames: dict[str, tuple[float, float, float]], t: float, metadata: dict[str, str]
) -> Path:
    """Where each estimate frame lies in `world` (frame -> (x, y, theta)) as
    one /tf_static message at time `t`, atomically: beside a dataset and an
    estimate file it puts the estimate in the ground truth's frame."""
    path = Path(path)
    with atomic_file(path) as tmp, open(tmp, "wb") as f:
        out = McapOut(f, typestore())
        write_static(out, [("world", frame, pose) for frame, pose in sorted(frames.items())], t)
        out.metadata(ALIGNMENT_METADATA, {k: str(v) for k, v in sorted(metadata.items())})
        out.finish()
    return path


def read_alignment(path: str | Path) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Back from `write_alignment`: frame -> (x, y, theta) in `world`, and
    the metadata, after the file checks; any problem raises FormatError."""
    path = Path(path)
    contents = scan_file(path, with_messages=True)
    if ALIGNMENT_METADATA not in contents.metadata:
        raise FormatError(path, f"no {ALIGNMENT_METADATA!r} metadata record (not an alignment file?)")
    frames = {}
    for name, topic in topics_of(path, contents).items():
        if name != "/tf_static":
            raise FormatError(path, f"topic {name} in an alignment file (expected /tf_static)")
        expect_type(path, topic, TF_MESSAGE)
        for raw in topic.payloads:
            try:
                msg = typestore().deserialize_cdr(raw, TF_MESSAGE)
            except DECODE_ERRORS as exc:
                raise FormatError(path, f"{name}: cannot decode {TF_MESSAGE} ({why(exc)})") from None
            for tr in msg.transforms:
                q = tr.transform.rotation
                frames[tr.child_frame_id] = np.array(
                    [tr.transform.translation.x, tr.transform.translation.y, float(quat_to_yaw(q.x, q.y, q.z, q.w))]
                )
    return frames, contents.metadata[ALIGNMENT_METADATA]
