"""Formats plug in: each format module declares its entry check, reader,
`protocol` schema and simulator writer once (`formats.FORMATS`), and the
converter, the dataset.yaml schema and the simulator iterate the
declarations, so that a new format is one module plus one line."""

from __future__ import annotations

import numpy as np
import pytest

from mrslam.datasets import formats, registry
from mrslam.datasets.convert import convert
from mrslam.datasets.formats.declaration import FormatDeclaration
from mrslam.datasets.mcap_io import read_dataset
from mrslam.datasets.simulator import generate
from mrslam.records.errors import ConfigError

from helpers import toy_format
from helpers.tiny_scenario import scenario_folder

# the dataset.yaml schema as it was written by hand before the declarations
PROTOCOL_KEYS = ["on_error", "scan_times", "scan_rate_hz", "laser", "split", "odometry", "detections", "time_rate_hz"]


def test_the_schema_lists_the_declared_formats_and_their_protocol_keys():
    schema = registry.dataset_schema()
    assert schema["properties"]["format"]["enum"] == ["carmen", "mrclam", "dpslam", "rosbag_vicon"]
    assert list(schema["properties"]["protocol"]["properties"]) == PROTOCOL_KEYS
    assert formats.find("dpslam").protocol["time_rate_hz"]["exclusiveMinimum"] == 0
    assert sorted(formats.simulator_writers()) == ["carmen", "mrclam", "rosbag_vicon"]
    assert registry.schema()["properties"]["format"]["enum"] == []  # the file: filled in from the declarations


def test_a_protocol_key_declared_by_two_formats_is_refused(monkeypatch):
    twice = FormatDeclaration("twice", toy_format.check_entry, toy_format.read, protocol={"on_error": {}})
    monkeypatch.setattr(formats, "FORMATS", (*formats.FORMATS, twice))
    with pytest.raises(ValueError, match="format twice: protocol key 'on_error' is declared twice"):
        registry.dataset_schema()


def toy_folder(tmp_path, files=("robot1.toy", "robot2.toy"), protocol=None):
    return scenario_folder(tmp_path / "toy_site", "toy", files, name="toy_site", protocol=protocol)


def test_a_format_not_declared_is_refused_by_the_schema(tmp_path):
    with pytest.raises(ConfigError, match=r"key 'format': 'toy' is not one of \['carmen', 'mrclam', 'dpslam'"):
        registry.parse_entry(toy_folder(tmp_path) / "dataset.yaml")


def test_a_new_format_is_one_module_plus_one_line(tmp_path, monkeypatch):
    # the one line: the toy module's declaration in FORMATS
    monkeypatch.setattr(formats, "FORMATS", (*formats.FORMATS, toy_format.FORMAT))
    schema = registry.dataset_schema()
    assert schema["properties"]["format"]["enum"][-1] == "toy"
    assert schema["properties"]["protocol"]["properties"]["toy_clock_hz"] == toy_format.PROTOCOL["toy_clock_hz"]

    folder = toy_folder(tmp_path, protocol={"toy_clock_hz": 1000})
    entry = registry.parse_entry(folder / "dataset.yaml")  # the schema takes format toy and its protocol key
    written = generate(folder, tmp_path / "raw")  # the simulator writes it with the toy writer
    assert [p.name for p in written] == ["robot1.toy", "robot2.toy"]
    assert written[0].read_text().startswith("odom 0 ")
    ds = read_dataset(convert(entry, None, tmp_path / "toy_site.mcap", raw_dir=tmp_path / "raw"))
    assert ds.robot_names() == ["robot1", "robot2"] and ds.metadata["format"] == "toy"
    lm = ds.robots["robot1"].landmarks
    assert len(lm) > 0 and set(lm.landmark_id.tolist()) <= {7, 8}
    assert np.isfinite(ds.robots["robot2"].odom.pose).all()

    with pytest.raises(ConfigError, match=r"key 'protocol\.toy_clock_hz'"):  # its protocol schema applies
        registry.parse_entry(toy_folder(tmp_path / "bad", protocol={"toy_clock_hz": 0}) / "dataset.yaml")
    odd = registry.parse_entry(toy_folder(tmp_path / "odd", files=("robot1.toy", "other.toy")) / "dataset.yaml")
    with pytest.raises(ConfigError, match=r"key 'files': \['other.toy', 'robot1.toy'\], want robot1.toy..robot2.toy"):
        convert(odd, None, tmp_path / "odd.mcap", raw_dir=tmp_path / "raw")  # its entry check runs first
