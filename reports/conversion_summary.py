"""The table `make reproduce` prints after conversion: per dataset and
robot, the messages per topic and the duration, read from each MCAP file's
summary section (nothing is decoded)."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

from mrslam.core.streams import robot_number
from mrslam.datasets.mcap_io import read_summary

TOPICS = ("odom", "scan", "ground_truth", "landmarks", "robot_detections")


def mcap_overview(path: Path) -> dict:
    """Robots, messages per robot and topic, duration and skip counts of a
    canonical MCAP file, after checking its CRCs and structure."""
    summary = read_summary(path)
    meta = summary.metadata.get("dataset", {})
    per_robot: dict[str, dict[str, int]] = {}
    for topic, n in summary.topic_counts.items():
        parts = topic.strip("/").split("/", 1)
        if parts[0].startswith("robot") and len(parts) == 2:
            per_robot.setdefault(parts[0], {})[parts[1]] = n
    return {
        "name": meta.get("name") or path.stem,
        "robots": sorted(per_robot, key=robot_number),
        "counts": per_robot,
        "duration_s": (summary.end_ns - summary.start_ns) / 1e9,
        "messages": summary.message_count,
        "skipped": skipped_counts(meta),
        "simulated": meta.get("simulated", "?"),
    }


# the table's names of the kinds the readers count; others (a CARMEN
# message type such as NEFF) keep theirs
KIND_NAMES = {
    "<bad>": "bad line",
    "bad_line": "bad line",
    "unknown_barcode": "unknown barcode",
    "duplicate_time": "repeated stamp",
    "vicon_occluded": "occluded Vicon frame",
}


def _count(value) -> int | None:
    """A skip count as the metadata holds it: a number, or a JSON object of
    numbers (per robot) summed; None for anything else."""
    try:
        value = json.loads(value) if isinstance(value, str) else value
    except ValueError:
        return None
    if isinstance(value, dict):
        counts = [_count(v) for v in value.values()]
        known = [c for c in counts if c is not None]
        return sum(known) if len(known) == len(counts) else None
    return int(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else None


def skipped_counts(meta: dict) -> dict[str, dict[str, int]]:
    """Every count of skipped lines the dataset metadata records, per file
    ("" where a reader counts over its whole input) and kind: the `skipped`
    JSON {file: {kind: n}} (CARMEN) and the `skipped.<kind>` keys (MRCLAM,
    the Vicon CSV); zero counts are left out."""
    try:
        files = json.loads(meta.get("skipped") or "{}")
    except ValueError:
        files = {}
    found = {
        file: {kind: _count(n) for kind, n in kinds.items()}
        for file, kinds in (files.items() if isinstance(files, dict) else [])
        if isinstance(kinds, dict)
    }
    for key, value in meta.items():
        # `skipped.<kind>.values` lists what was skipped (barcodes), not how many
        if key.startswith("skipped.") and not key.endswith(".values"):
            found.setdefault("", {})[key.removeprefix("skipped.")] = _count(value)
    kept = {file: {k: n for k, n in sorted(kinds.items()) if n} for file, kinds in sorted(found.items())}
    return {file: kinds for file, kinds in kept.items() if kinds}


def _cell(text: str) -> str:
    """`text` safe in a Markdown table cell (no tag, no column break)."""
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace("|", "\\|")


def _skipped_text(skipped: dict[str, dict[str, int]]) -> str:
    """`kind n, ...` per file, files named where more than one has skips."""
    parts = []
    for file, kinds in skipped.items():
        text = ", ".join(f"{KIND_NAMES.get(k, k)} {n}" for k, n in kinds.items())
        parts.append(f"{file}: {text}" if file and len(skipped) > 1 else text)
    return _cell("; ".join(parts)) or "-"


def summary_table(paths: list[Path], skipped: Sequence[str] = ()) -> str:
    lines = [
        "| dataset | robot | " + " | ".join(TOPICS) + " | duration [s] | skipped lines |",
        "|---|---|" + "---:|" * len(TOPICS) + "---:|---|",
    ]
    for path in sorted(paths):
        ov = mcap_overview(path)
        for k, r in enumerate(ov["robots"]):
            counts = ov["counts"][r]
            cells = [str(counts.get(t, 0)) for t in TOPICS]
            name = ov["name"] if k == 0 else ""
            skip = _skipped_text(ov["skipped"]) if k == 0 else ""
            dur = f"{ov['duration_s']:.1f}" if k == 0 else ""
            lines.append(f"| {name} | {r} | " + " | ".join(cells) + f" | {dur} | {skip} |")
    text = "\n".join(lines) + "\n"
    if skipped:
        text += (
            "\nNot converted (files not in the data root; set MRSLAM_DATA_ROOT or run "
            f"`make download`): {', '.join(skipped)}\n"
        )
    return text
