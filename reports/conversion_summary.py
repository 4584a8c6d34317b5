"""The table `make reproduce` prints after conversion: per dataset and
robot, the messages per topic and the duration, read from each MCAP file's
summary section (nothing is decoded)."""
from __future__ import annotations

import json
from pathlib import Path

from mrslam.datasets.mcap_io import read_summary
from mrslam.core.streams import robot_number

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
    skipped = json.loads(meta.get("skipped", "{}") or "{}")
    return {
        "name": meta.get("name") or path.stem,
        "robots": sorted(per_robot, key=robot_number),
        "counts": per_robot,
        "duration_s": (summary.end_ns - summary.start_ns) / 1e9,
        "messages": summary.message_count,
        "skipped": skipped,
        "simulated": meta.get("simulated", "?"),
    }


def _skipped_text(skipped) -> str:
    flat: dict[str, int] = {}
    for v in skipped.values() if isinstance(skipped, dict) else []:
        for k, n in (v.items() if isinstance(v, dict) else []):
            flat[k] = flat.get(k, 0) + int(n)
    return ", ".join(f"{k} {n}" for k, n in sorted(flat.items())) or "-"


def summary_table(paths: list[Path], skipped: list[str] = ()) -> str:
    lines = ["| dataset | robot | " + " | ".join(TOPICS) + " | duration [s] | skipped lines |",
             "|---|---|" + "---:|" * len(TOPICS) + "---:|---|"]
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
        text += ("\nNot converted (files not in the data root; set MRSLAM_DATA_ROOT or run "
                 f"`make download`): {', '.join(skipped)}\n")
    return text
