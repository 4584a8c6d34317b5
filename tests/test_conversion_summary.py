"""The conversion summary (results/mcap/summary.md) shows every count of
skipped lines the MCAP metadata records: CARMEN's per file and kind,
MRCLAM's and the Vicon CSV's `skipped.<kind>` keys."""

from __future__ import annotations

import json

from mrslam.datasets import mcap_io
from mrslam.reports.conversion_summary import skipped_counts, summary_table

from helpers import toy_dataset

MRCLAM = {
    "skipped.unknown_barcode": "6",
    "skipped.unknown_barcode.values": "7",
    "skipped.duplicate_time": "23",
    "skipped.bad_line": "0",
}


def _row(tmp_path, meta: dict) -> str:
    """The skipped-lines cell of a toy dataset with metadata `meta`."""
    ds = toy_dataset()
    ds.metadata |= meta
    table = summary_table([mcap_io.write_dataset(tmp_path / "toy.mcap", ds)])
    return table.splitlines()[2].rstrip(" |").rsplit("| ", 1)[1]


def test_mrclam_counts_are_shown(tmp_path):
    # the barcodes themselves (`.values`) are not a count, a zero is left out
    assert skipped_counts(MRCLAM) == {"": {"duplicate_time": 23, "unknown_barcode": 6}}
    assert _row(tmp_path, MRCLAM) == "repeated stamp 23, unknown barcode 6"


def test_carmen_counts_per_kind_and_file(tmp_path):
    one = {"skipped": json.dumps({"csail.log": {"NEFF": 406, "<bad>": 2, "ODOM": 0}})}
    assert _row(tmp_path, one) == "bad line 2, NEFF 406"
    several = {"skipped": json.dumps({"robot1.log": {"NEFF": 3}, "robot2.log": {}, "robot3.log": {"<bad>": 1}})}
    assert skipped_counts(several) == {"robot1.log": {"NEFF": 3}, "robot3.log": {"<bad>": 1}}
    assert _row(tmp_path, several) == "robot1.log: NEFF 3; robot3.log: bad line 1"


def test_vicon_frames_and_unknown_kinds_read_safely_in_markdown(tmp_path):
    meta = {
        "skipped.vicon_occluded": json.dumps({"robot1": 70, "robot2": 2}),
        "skipped": json.dumps({"a|b.log": {"<WEIRD>": 1}}),
    }
    assert _row(tmp_path, meta) == "occluded Vicon frame 72; a\\|b.log: &lt;WEIRD&gt; 1"


def test_nothing_skipped_is_a_dash(tmp_path):
    assert _row(tmp_path, {"skipped": "{}"}) == "-"
    assert _row(tmp_path, {}) == "-"
