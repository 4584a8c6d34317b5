"""MRCLAM reader and writer: the real Dataset6, bad input, round trips and
the odometry integration."""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
import pytest

from mrslam.core.streams import (
    Dataset,
    LandmarkMap,
    LandmarkObservations,
    Odometry,
    Poses,
    RobotDetections,
    RobotStreams,
)
from mrslam.datasets import mrclam
from mrslam.datasets.mrclam import integrate_odometry, read_barcodes, read_mrclam
from mrslam.datasets.mrclam_writer import write_mrclam
from mrslam.records.errors import ConfigError, FormatError, MissingFileError

# --------------------------------------------------------------------------
# Helpers
# --------------------------------------------------------------------------


def angle_diff(a, b):
    return (np.asarray(a) - np.asarray(b) + np.pi) % (2 * np.pi) - np.pi


def pose_at(poses: Poses, t: np.ndarray) -> np.ndarray:
    """Ground truth linearly interpolated at t (heading unwrapped first)."""
    heading = np.unwrap(poses.pose[:, 2])
    return np.column_stack(
        [
            np.interp(t, poses.t, poses.pose[:, 0]),
            np.interp(t, poses.t, poses.pose[:, 1]),
            np.interp(t, poses.t, heading),
        ]
    )


def compose(base: np.ndarray, rel: np.ndarray) -> np.ndarray:
    c, s = np.cos(base[2]), np.sin(base[2])
    return np.column_stack(
        [base[0] + c * rel[:, 0] - s * rel[:, 1], base[1] + s * rel[:, 0] + c * rel[:, 1], base[2] + rel[:, 2]]
    )


def data_lines(path: Path) -> int:
    return sum(1 for line in path.read_text().splitlines() if line.strip() and not line.lstrip().startswith("#"))


# --------------------------------------------------------------------------
# The real MRCLAM_Dataset6
# --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def real_folder(data_root) -> Path:
    return data_root / "mrclam" / "MRCLAM_Dataset6"


@pytest.fixture(scope="module")
def real(real_folder) -> Dataset:
    return read_mrclam(real_folder)


def test_real_dataset_has_five_robots_and_fifteen_landmarks(real):
    assert real.robot_names() == [f"robot{k}" for k in range(1, 6)]
    assert len(real.landmark_map) == 15
    assert real.landmark_map.landmark_id.tolist() == list(range(6, 21))
    for r in real.robots.values():
        assert r.ground_truth is not None and len(r.ground_truth) > 40000
        assert len(r.odom) > 50000


def test_real_measurements_split_into_landmarks_and_detections_without_loss(real, real_folder):
    lines = sum(data_lines(real_folder / f"Robot{k}_Measurement.dat") for k in range(1, 6))
    kept = sum(len(r.landmarks) + len(r.detections) for r in real.robots.values())
    unknown = int(real.metadata["skipped.unknown_barcode"])
    assert unknown == 6
    assert real.metadata["skipped.unknown_barcode.values"] == "34,43,50"
    assert kept == lines - unknown
    detections = [len(real.robots[f"robot{k}"].detections) for k in range(1, 6)]
    assert detections == [407, 792, 1277, 373, 1139]


def test_real_detections_name_other_robots_and_have_no_heading(real):
    for r in real.robots.values():
        assert set(r.detections.robot.tolist()) <= {1, 2, 3, 4, 5} - {r.index}
        assert np.isnan(r.detections.heading).all()
        assert set(r.landmarks.landmark_id.tolist()) <= set(range(6, 21))


def test_real_time_origin_is_the_earliest_robot_stamp(real):
    assert real.metadata["time_origin_unix"] == "1248444175.103"
    firsts = [s.t[0] for r in real.robots.values() for s in (r.odom, r.ground_truth, r.landmarks, r.detections)]
    assert min(firsts) == 0.0


def test_real_odometry_duplicates_are_counted(real):
    assert real.metadata["skipped.duplicate_time"] == "23"
    assert real.metadata["skipped.bad_line"] == "0"
    for r in real.robots.values():
        assert (np.diff(r.odom.t) > 0).all()


def test_real_time_axis_does_not_depend_on_the_robot_selection(real, real_folder):
    one = read_mrclam(real_folder, robots=["robot3"])
    assert one.robot_names() == ["robot3"]
    assert one.metadata["time_origin_unix"] == real.metadata["time_origin_unix"]
    np.testing.assert_array_equal(one.robots["robot3"].odom.t, real.robots["robot3"].odom.t)


@pytest.mark.parametrize("robot", [f"robot{k}" for k in range(1, 6)])
def test_real_integrated_odometry_follows_ground_truth_for_ten_seconds(real, robot):
    r = real.robots[robot]
    window = r.odom.t <= r.odom.t[0] + 10.0
    t, rel = r.odom.t[window], r.odom.pose[window]
    start = pose_at(r.ground_truth, t[:1])[0]
    est = compose(start, rel)
    truth = pose_at(r.ground_truth, t)
    travelled = np.sum(np.hypot(*np.diff(truth[:, :2], axis=0).T))
    assert travelled > 0.3  # the window really tests the integration
    assert np.max(np.hypot(*(est[:, :2] - truth[:, :2]).T)) < 0.3
    assert np.max(np.abs(angle_diff(est[:, 2], truth[:, 2]))) < 0.3


def test_real_detection_ranges_and_bearings_match_ground_truth(real):
    errors, bearing_errors = [], []
    for r in real.robots.values():
        d = r.detections
        for other in np.unique(d.robot):
            gt_a, gt_b = r.ground_truth, real.robots[f"robot{other}"].ground_truth
            sel = (d.robot == other) & (d.t >= max(gt_a.t[0], gt_b.t[0])) & (d.t <= min(gt_a.t[-1], gt_b.t[-1]))
            a, b = pose_at(gt_a, d.t[sel]), pose_at(gt_b, d.t[sel])
            delta = b[:, :2] - a[:, :2]
            errors.append(d.range[sel] - np.hypot(*delta.T))
            bearing_errors.append(angle_diff(d.bearing[sel], np.arctan2(delta[:, 1], delta[:, 0]) - a[:, 2]))
    errors, bearing_errors = np.concatenate(errors), np.concatenate(bearing_errors)
    assert len(errors) > 3000
    assert np.median(np.abs(errors)) < 0.3
    assert np.median(np.abs(bearing_errors)) < 0.1


def test_real_landmark_ranges_and_bearings_match_true_positions(real):
    lmap = real.landmark_map
    errors, bearing_errors = [], []
    for r in real.robots.values():
        lm = r.landmarks
        sel = (lm.t >= r.ground_truth.t[0]) & (lm.t <= r.ground_truth.t[-1])
        me = pose_at(r.ground_truth, lm.t[sel])
        where = lmap.xy[np.searchsorted(lmap.landmark_id, lm.landmark_id[sel])]
        delta = where - me[:, :2]
        errors.append(lm.range[sel] - np.hypot(*delta.T))
        bearing_errors.append(angle_diff(lm.bearing[sel], np.arctan2(delta[:, 1], delta[:, 0]) - me[:, 2]))
    errors, bearing_errors = np.concatenate(errors), np.concatenate(bearing_errors)
    assert len(errors) > 10000
    assert np.median(np.abs(errors)) < 0.3
    assert np.median(np.abs(bearing_errors)) < 0.1


def test_real_ground_truth_headings_are_wrapped(real):
    for r in real.robots.values():
        theta = r.ground_truth.pose[:, 2]
        assert theta.min() >= -np.pi and theta.max() < np.pi


def test_real_dataset_loads_quickly(real_folder):
    start = time.perf_counter()
    read_mrclam(real_folder)
    # A couple of seconds is the requirement; the bound leaves room for slow CI.
    assert time.perf_counter() - start < 5.0


def test_real_dataset_survives_a_write_read_round_trip(real, real_folder, tmp_path):
    origin = float(real.metadata["time_origin_unix"])
    out = write_mrclam(tmp_path / "copy", real, time_origin_unix=origin, barcodes=read_barcodes(real_folder))
    back = read_mrclam(out)
    assert back.metadata["time_origin_unix"] == real.metadata["time_origin_unix"]
    assert back.metadata["skipped.unknown_barcode"] == "0"
    for name, r in real.robots.items():
        b = back.robots[name]
        np.testing.assert_allclose(b.odom.t, r.odom.t, atol=1e-6)
        np.testing.assert_array_equal(b.odom.twist, r.odom.twist)
        np.testing.assert_allclose(b.odom.pose, r.odom.pose, atol=1e-6)
        np.testing.assert_array_equal(b.detections.robot, r.detections.robot)
        np.testing.assert_array_equal(b.landmarks.landmark_id, r.landmarks.landmark_id)
        np.testing.assert_allclose(b.ground_truth.pose, r.ground_truth.pose, atol=1e-8)


# --------------------------------------------------------------------------
# A tiny hand-written folder for bad input
# --------------------------------------------------------------------------

HEADER = "# test data\n# (4 header lines, so data start on line 5)\n# format\n# columns\n"

TINY = {
    # robots 1, 2 (barcodes 5, 14); landmarks 3, 4 (barcodes 63, 81)
    "Barcodes.dat": ["1\t5", "2\t14", "3\t63", "4\t81"],
    "Landmark_Groundtruth.dat": ["3\t1.0\t0.0\t0.001\t0.002", "4\t0.0\t2.0\t0.001\t0.002"],
    "Robot1_Odometry.dat": ["100.0\t0.1\t0.0", "100.5\t0.1\t0.2", "101.0\t0.0\t0.0"],
    "Robot1_Measurement.dat": ["100.2\t63\t1.0\t0.0", "100.2\t14\t2.0\t0.5", "100.7\t81\t2.0\t1.5"],
    "Robot1_Groundtruth.dat": ["99.5\t0.0\t0.0\t0.0", "100.5\t0.05\t0.0\t0.0"],
    "Robot2_Odometry.dat": ["100.1\t0.0\t0.1", "100.6\t0.0\t0.1"],
    "Robot2_Measurement.dat": ["100.3\t5\t2.0\t3.0"],
    "Robot2_Groundtruth.dat": ["99.8\t2.0\t0.0\t3.1", "100.8\t2.0\t0.0\t3.2"],
}


@pytest.fixture
def tiny(tmp_path) -> Path:
    folder = tmp_path / "tiny"
    folder.mkdir()
    for name, rows in TINY.items():
        (folder / name).write_text(HEADER + "\n".join(rows) + "\n")
    return folder


def set_line(path: Path, number: int, text: str) -> None:
    """Replace (or, one past the end, append) the 1-based line `number`."""
    lines = path.read_text().splitlines()
    if number == len(lines) + 1:
        lines.append(text)
    else:
        lines[number - 1] = text
    path.write_text("\n".join(lines) + "\n")


def test_tiny_folder_reads(tiny):
    ds = read_mrclam(tiny, name="tiny")
    assert ds.name == "tiny"
    assert ds.robot_names() == ["robot1", "robot2"]
    assert ds.metadata["time_origin_unix"] == "99.5"
    r1 = ds.robots["robot1"]
    np.testing.assert_allclose(r1.odom.t, [0.5, 1.0, 1.5])
    assert r1.landmarks.landmark_id.tolist() == [3, 4]
    assert r1.detections.robot.tolist() == [2]
    assert ds.robots["robot2"].detections.robot.tolist() == [1]
    np.testing.assert_allclose(ds.landmark_map.sd, [[0.001, 0.002]] * 2)
    # 3.2 rad is past pi and comes back wrapped.
    assert ds.robots["robot2"].ground_truth.pose[1, 2] == pytest.approx(3.2 - 2 * np.pi)


BAD_LINES = [
    # file, line, replacement, problem text
    ("Robot1_Odometry.dat", 6, "100.5\t0.1", "expected 3 columns"),
    ("Robot1_Odometry.dat", 6, "100.5", "truncated"),
    ("Robot1_Odometry.dat", 6, "100.5\t0.1\t0.2\t0.3", "got 4"),
    ("Robot1_Odometry.dat", 6, "100.5\tfast\t0.2", "non-numeric value 'fast' in column 'v'"),
    ("Robot1_Odometry.dat", 6, "100.5\t0.1\tnan", "non-finite value nan in column 'omega'"),
    ("Robot1_Groundtruth.dat", 6, "100.5\tinf\t0.0\t0.0", "non-finite value inf in column 'x'"),
    ("Robot1_Measurement.dat", 7, "100.7\t81\t-2.0\t1.5", "negative range -2.0"),
    ("Robot1_Measurement.dat", 7, "100.7\t81\t2.0\t-inf", "non-finite value -inf in column 'bearing'"),
    ("Robot1_Measurement.dat", 7, "100.7\t8.5\t2.0\t1.5", "barcode must be an integer"),
    ("Robot1_Measurement.dat", 7, "100.1\t81\t2.0\t1.5", "time goes backwards"),
    ("Robot1_Measurement.dat", 7, "100.7\t5\t2.0\t1.5", "robot 1 observes its own barcode 5"),
    ("Robot1_Odometry.dat", 6, "99.9\t0.1\t0.2", "time goes backwards"),
    ("Robot2_Groundtruth.dat", 6, "99.0\t2.0\t0.0\t3.2", "time goes backwards"),
    ("Barcodes.dat", 9, "5\t14", "barcode 14 is listed twice"),
    ("Barcodes.dat", 9, "2\t99", "subject 2 is listed twice"),
    ("Landmark_Groundtruth.dat", 7, "9\t0.0\t2.0\t0.001\t0.002", "subject 9 has no barcode"),
    ("Landmark_Groundtruth.dat", 6, "4\t0.0\t2.0\t-0.001\t0.002", "negative standard deviation"),
]


@pytest.mark.parametrize("name,line,text,problem", BAD_LINES)
def test_bad_line_is_reported_with_file_line_and_problem(tiny, name, line, text, problem):
    set_line(tiny / name, line, text)
    with pytest.raises(FormatError) as caught:
        read_mrclam(tiny)
    err = caught.value
    assert f"{name}:{line}: " in str(err)
    assert problem in err.problem
    assert err.line == line and Path(err.path).name == name


def test_first_bad_line_is_reported_when_there_are_several(tiny):
    set_line(tiny / "Robot1_Odometry.dat", 7, "101.0 x")
    set_line(tiny / "Robot1_Odometry.dat", 6, "100.5\t0.1\tnan")
    with pytest.raises(FormatError, match=r"Robot1_Odometry.dat:6: non-finite"):
        read_mrclam(tiny)


@pytest.mark.parametrize("name,line,text,problem", BAD_LINES)
def test_skip_mode_drops_and_counts_the_bad_line(tiny, name, line, text, problem):
    good = read_mrclam(tiny)
    set_line(tiny / name, line, text)
    ds = read_mrclam(tiny, on_error="skip")
    assert ds.metadata["skipped.bad_line"] == "1"

    def sizes(d):
        return [len(s) for r in d.robots.values() for s in (r.odom, r.ground_truth, r.landmarks, r.detections)]

    if name.startswith("Robot"):
        assert sum(sizes(ds)) == sum(sizes(good)) - 1


def test_skip_mode_keeps_the_times_non_decreasing(tiny):
    set_line(tiny / "Robot1_Odometry.dat", 5, "100.0\t0.1\t0.0")
    set_line(tiny / "Robot1_Odometry.dat", 6, "200.0\t0.1\t0.2")  # spurious jump
    set_line(tiny / "Robot1_Odometry.dat", 7, "100.7\t0.0\t0.0")
    ds = read_mrclam(tiny, on_error="skip")
    assert ds.metadata["skipped.bad_line"] == "1"
    assert (np.diff(ds.robots["robot1"].odom.t) >= 0).all()


def test_equal_measurement_stamps_are_legitimate(tiny):
    ds = read_mrclam(tiny)  # Robot1_Measurement has two records at 100.2
    r1 = ds.robots["robot1"]
    assert len(r1.landmarks) + len(r1.detections) == 3
    assert ds.metadata["skipped.duplicate_time"] == "0"


@pytest.mark.parametrize("name", ["Robot1_Odometry.dat", "Robot2_Groundtruth.dat"])
def test_duplicate_odometry_and_ground_truth_stamps_keep_the_first(tiny, name):
    path = tiny / name
    first = path.read_text().splitlines()[4].split("\t")
    set_line(path, 6, "\t".join([first[0], "0.7", "0.3"] + ["0.0"] * (len(first) - 3)))
    ds = read_mrclam(tiny)
    assert ds.metadata["skipped.duplicate_time"] == "1"
    robot = ds.robots["robot1" if name.startswith("Robot1") else "robot2"]
    stream = robot.odom if "Odometry" in name else robot.ground_truth
    assert len(stream) == len(TINY[name]) - 1
    if "Odometry" in name:
        np.testing.assert_allclose(stream.twist[0], [0.1, 0.0])


def test_unknown_barcodes_are_counted_not_errors(tiny):
    set_line(tiny / "Robot1_Measurement.dat", 8, "100.9\t99\t1.0\t0.0")
    set_line(tiny / "Robot1_Measurement.dat", 9, "101.0\t98\t1.0\t0.0")
    ds = read_mrclam(tiny)
    assert ds.metadata["skipped.unknown_barcode"] == "2"
    assert ds.metadata["skipped.unknown_barcode.values"] == "98,99"
    assert ds.metadata["skipped.bad_line"] == "0"
    r1 = ds.robots["robot1"]
    assert len(r1.landmarks) + len(r1.detections) == 3


def test_comments_blank_lines_and_spaces_are_accepted(tiny):
    path = tiny / "Robot1_Odometry.dat"
    path.write_text(HEADER + "100.0  0.1   0.0\n\n# a comment\n100.5 \t 0.1 0.2  # trailing\n")
    assert len(read_mrclam(tiny).robots["robot1"].odom) == 2


@pytest.mark.parametrize("name", list(TINY))
def test_missing_file_is_named(tiny, name):
    (tiny / name).unlink()
    with pytest.raises(MissingFileError, match=name):
        read_mrclam(tiny)


def test_missing_folder_is_named(tmp_path):
    with pytest.raises(MissingFileError, match="nowhere"):
        read_mrclam(tmp_path / "nowhere")


def test_robot_in_barcodes_without_files_is_an_error(tiny):
    for kind in ("Odometry", "Measurement", "Groundtruth"):
        (tiny / f"Robot2_{kind}.dat").unlink()
    with pytest.raises(MissingFileError, match=r"robot 2 is listed in Barcodes.dat.*no Robot2_\*"):
        read_mrclam(tiny)


def test_robot_files_without_a_barcode_entry_are_an_error(tiny):
    (tiny / "Robot7_Odometry.dat").write_text(HEADER + "100.0\t0.1\t0.0\n")
    with pytest.raises(FormatError, match=r"Robot7_Odometry.dat: robot 7 .* not in Barcodes.dat"):
        read_mrclam(tiny)


def test_robot_files_of_a_landmark_subject_are_an_error(tiny):
    (tiny / "Robot3_Odometry.dat").write_text(HEADER + "100.0\t0.1\t0.0\n")
    with pytest.raises(FormatError, match=r"Robot3_Odometry.dat: subject 3 is a landmark"):
        read_mrclam(tiny)


def test_bad_options_are_config_errors(tiny):
    with pytest.raises(ConfigError, match="on_error"):
        read_mrclam(tiny, on_error="ignore")
    with pytest.raises(ConfigError, match="robots: 'robot3'"):
        read_mrclam(tiny, robots=["robot3"])


def test_selected_robot_keeps_the_folder_time_origin(tiny):
    ds = read_mrclam(tiny, robots=[2])
    assert ds.robot_names() == ["robot2"]
    assert ds.metadata["time_origin_unix"] == "99.5"  # from Robot1_Groundtruth.dat
    assert ds.robots["robot2"].detections.robot.tolist() == [1]


# --------------------------------------------------------------------------
# Writer
# --------------------------------------------------------------------------


def synthetic_dataset(seed: int = 0) -> Dataset:
    """Three robots, four landmarks, values already at the printed precision."""
    rng = np.random.default_rng(seed)
    robots = {}
    for k in (1, 2, 3):
        t = np.round(np.cumsum(rng.uniform(0.005, 0.02, 300)) - 0.004 + 0.001 * k, 6)
        twist = np.round(np.column_stack([rng.uniform(0, 0.3, 300), rng.uniform(-1, 1, 300)]), 6)
        t_lm = np.round(np.sort(rng.uniform(0, 3, 40)), 6)
        t_det = np.round(np.sort(rng.uniform(0, 3, 10)), 6)
        others = [o for o in (1, 2, 3) if o != k]
        robots[f"robot{k}"] = RobotStreams(
            name=f"robot{k}",
            odom=Odometry(t=t, pose=integrate_odometry(t, twist), twist=twist),
            ground_truth=Poses(
                t=t,
                pose=np.round(
                    np.column_stack([rng.normal(size=300), rng.normal(size=300), rng.uniform(-np.pi, np.pi, 300)]), 8
                ),
            ),
            landmarks=LandmarkObservations(
                t=t_lm,
                landmark_id=rng.choice([10, 11, 12, 13], 40),
                range=np.round(rng.uniform(0.5, 5, 40), 6),
                bearing=np.round(rng.uniform(-3, 3, 40), 6),
            ),
            detections=RobotDetections(
                t=t_det,
                robot=rng.choice(others, 10),
                range=np.round(rng.uniform(0.5, 5, 10), 6),
                bearing=np.round(rng.uniform(-3, 3, 10), 6),
                heading=np.full(10, np.nan),
            ),
        )
    lmap = LandmarkMap(landmark_id=[10, 11, 12, 13], xy=np.round(rng.normal(size=(4, 2)), 8), sd=np.full((4, 2), 0.001))
    return Dataset(name="sim", robots=robots, landmark_map=lmap)


def test_writer_round_trip_preserves_values(tmp_path):
    ds = synthetic_dataset()
    # Subject 99 is in the mapping but not in the dataset: it must not be written.
    codes = {1: 5, 2: 14, 3: 41, 10: 63, 11: 81, 12: 7, 13: 70, 99: 1}
    write_mrclam(tmp_path / "out", ds, time_origin_unix=1.25e9, barcodes=codes)
    back = read_mrclam(tmp_path / "out")
    t0 = min(s.t.min() for r in ds.robots.values() for s in (r.odom, r.ground_truth, r.landmarks, r.detections))
    assert float(back.metadata["time_origin_unix"]) == pytest.approx(1.25e9 + t0, abs=1e-6)
    assert back.robot_names() == ds.robot_names()
    np.testing.assert_array_equal(back.landmark_map.landmark_id, ds.landmark_map.landmark_id)
    np.testing.assert_allclose(back.landmark_map.xy, ds.landmark_map.xy, atol=1e-8)
    np.testing.assert_allclose(back.landmark_map.sd, ds.landmark_map.sd, atol=1e-8)
    for name, r in ds.robots.items():
        b = back.robots[name]
        np.testing.assert_allclose(b.odom.t + t0, r.odom.t, atol=1e-6)
        np.testing.assert_allclose(b.odom.twist, r.odom.twist, atol=1e-9)
        np.testing.assert_allclose(b.odom.pose, r.odom.pose, atol=1e-5)
        np.testing.assert_allclose(b.ground_truth.pose, r.ground_truth.pose, atol=1e-8)
        np.testing.assert_allclose(b.landmarks.t + t0, r.landmarks.t, atol=1e-6)
        np.testing.assert_array_equal(b.landmarks.landmark_id, r.landmarks.landmark_id)
        np.testing.assert_allclose(b.landmarks.range, r.landmarks.range, atol=1e-9)
        np.testing.assert_allclose(b.landmarks.bearing, r.landmarks.bearing, atol=1e-9)
        np.testing.assert_array_equal(b.detections.robot, r.detections.robot)
        np.testing.assert_allclose(b.detections.range, r.detections.range, atol=1e-9)
    assert "99" not in (tmp_path / "out" / "Barcodes.dat").read_text().split()


def test_writer_files_look_like_the_originals(tmp_path):
    write_mrclam(tmp_path / "out", synthetic_dataset())
    names = sorted(os.listdir(tmp_path / "out"))
    assert names == sorted(
        ["Barcodes.dat", "Landmark_Groundtruth.dat"]
        + [f"Robot{k}_{kind}.dat" for k in (1, 2, 3) for kind in ("Groundtruth", "Measurement", "Odometry")]
    )
    lines = (tmp_path / "out" / "Robot1_Odometry.dat").read_text().splitlines()
    assert lines[0].startswith("# UTIAS Multi-Robot Cooperative Localization")
    assert lines[3].startswith("# Time [s]")
    assert len(lines[4].split()) == 3
    assert sorted(os.listdir(tmp_path)) == ["out"]


def test_writer_default_barcodes_equal_subjects(tmp_path):
    write_mrclam(tmp_path / "out", synthetic_dataset())
    assert read_barcodes(tmp_path / "out") == {s: s for s in (1, 2, 3, 10, 11, 12, 13)}


def test_writer_replaces_an_existing_folder(tmp_path):
    dest = tmp_path / "out"
    dest.mkdir()
    (dest / "stale.txt").write_text("old")
    write_mrclam(dest, synthetic_dataset())
    assert not (dest / "stale.txt").exists()
    assert sorted(os.listdir(tmp_path)) == ["out"]


def test_writer_refuses_non_finite_twist_and_leaves_nothing(tmp_path):
    ds = synthetic_dataset()
    ds.robots["robot2"].odom.twist[5, 1] = np.nan
    with pytest.raises(ValueError, match="robot2: odometry twist must be finite"):
        write_mrclam(tmp_path / "out", ds)
    assert os.listdir(tmp_path) == []


def test_writer_refuses_observations_it_could_not_read_back(tmp_path):
    ds = synthetic_dataset()
    ds.robots["robot1"].landmarks.landmark_id[0] = 42
    with pytest.raises(ValueError, match="landmark id"):
        write_mrclam(tmp_path / "out", ds)
    ds = synthetic_dataset()
    ds.robots["robot1"].detections.robot[0] = 1
    with pytest.raises(ValueError, match="detections of robot"):
        write_mrclam(tmp_path / "out", ds)


def _existing_folder(tmp_path) -> tuple[Path, dict[str, str]]:
    dest = tmp_path / "out"
    write_mrclam(dest, synthetic_dataset(seed=1))
    return dest, {p.name: p.read_text() for p in dest.iterdir()}


def test_writer_failure_while_writing_leaves_existing_folder_untouched(tmp_path, monkeypatch):
    dest, before = _existing_folder(tmp_path)
    real_write, calls = Path.write_text, []

    def failing(path, text, *args, **kwargs):
        calls.append(path)
        if len(calls) == 4:
            raise OSError("disk full (simulated)")
        return real_write(path, text, *args, **kwargs)

    monkeypatch.setattr(Path, "write_text", failing)
    with pytest.raises(OSError, match="simulated"):
        write_mrclam(dest, synthetic_dataset(seed=2))
    assert {p.name: p.read_text() for p in dest.iterdir()} == before
    assert sorted(os.listdir(tmp_path)) == ["out"]


def test_writer_failure_while_swapping_restores_existing_folder(tmp_path, monkeypatch):
    dest, before = _existing_folder(tmp_path)
    real_rename = os.rename

    def failing(src, dst):
        if ".tmp-" in str(src):
            raise OSError("rename failed (simulated)")
        real_rename(src, dst)

    monkeypatch.setattr(mrclam.os, "rename", failing)
    with pytest.raises(OSError, match="simulated"):
        write_mrclam(dest, synthetic_dataset(seed=2))
    monkeypatch.undo()
    assert {p.name: p.read_text() for p in dest.iterdir()} == before
    assert sorted(os.listdir(tmp_path)) == ["out"]


# --------------------------------------------------------------------------
# Odometry integration
# --------------------------------------------------------------------------


def test_constant_turn_for_one_period_closes_the_circle():
    omega, v = 0.7, 0.4
    t = np.linspace(0.0, 2 * np.pi / omega, 2001)
    pose = integrate_odometry(t, np.tile([v, omega], (len(t), 1)))
    assert np.hypot(*pose[-1, :2]) < 1e-9
    assert abs(angle_diff(pose[-1, 2], 0.0)) < 1e-9
    # Halfway round, the robot is one diameter to its left.
    np.testing.assert_allclose(pose[1000, :2], [0.0, 2 * v / omega], atol=1e-9)


def test_constant_turn_closes_the_circle_with_uneven_steps():
    omega, v = -1.3, 0.2
    period = 2 * np.pi / abs(omega)
    t = np.concatenate(([0.0], np.sort(np.random.default_rng(3).uniform(0, period, 500)), [period]))
    pose = integrate_odometry(t, np.tile([v, omega], (len(t), 1)))
    assert np.hypot(*pose[-1, :2]) < 1e-9
    assert abs(angle_diff(pose[-1, 2], 0.0)) < 1e-9


def test_zero_turn_rate_drives_a_straight_line():
    t = np.array([0.0, 0.5, 1.5, 3.0])
    pose = integrate_odometry(t, np.tile([0.2, 0.0], (4, 1)))
    expected = np.column_stack([0.2 * t, np.zeros(4), np.zeros(4)])
    np.testing.assert_allclose(pose, expected, atol=1e-15)


def test_integration_matches_the_textbook_closed_form():
    rng = np.random.default_rng(7)
    t = np.cumsum(rng.uniform(0.01, 0.5, 200))
    twist = np.column_stack([rng.uniform(-0.5, 0.5, 200), rng.uniform(-2, 2, 200)])
    twist[::7, 1] = 0.0
    x = y = th = 0.0
    expected = [(0.0, 0.0, 0.0)]
    for k in range(len(t) - 1):
        v, w = twist[k]
        dt = t[k + 1] - t[k]
        if w == 0.0:
            x, y = x + v * dt * np.cos(th), y + v * dt * np.sin(th)
        else:
            x += v / w * (np.sin(th + w * dt) - np.sin(th))
            y -= v / w * (np.cos(th + w * dt) - np.cos(th))
        th += w * dt
        expected.append((x, y, th))
    expected = np.array(expected)
    pose = integrate_odometry(t, twist)
    np.testing.assert_allclose(pose[:, :2], expected[:, :2], atol=1e-9)
    assert np.max(np.abs(angle_diff(pose[:, 2], expected[:, 2]))) < 1e-9
    assert pose[:, 2].min() >= -np.pi and pose[:, 2].max() < np.pi


def test_integration_of_short_inputs():
    assert integrate_odometry(np.empty(0), np.empty((0, 2))).shape == (0, 3)
    np.testing.assert_array_equal(integrate_odometry([5.0], [[1.0, 1.0]]), [[0.0, 0.0, 0.0]])


def test_skipped_landmark_line_still_names_a_landmark(tiny):
    set_line(tiny / "Landmark_Groundtruth.dat", 6, "4\t0.0\t2.0\t-0.001\t0.002")
    ds = read_mrclam(tiny, on_error="skip")
    assert ds.landmark_map.landmark_id.tolist() == [3]
    # Subject 4 is not mistaken for a robot without files; it is still observed.
    assert ds.robot_names() == ["robot1", "robot2"]
    assert ds.robots["robot1"].landmarks.landmark_id.tolist() == [3, 4]


# --------------------------------------------------------------------------
# Numbers the format does not write, and values that would overflow
# --------------------------------------------------------------------------


def test_digits_of_another_script_are_a_non_numeric_value(tiny):
    # numpy.loadtxt refuses the line, and the line-by-line pass used float(), which reads them
    set_line(tiny / "Robot1_Odometry.dat", 6, "\u0661\u0660\u0660.\u0665\t0.1\t0.2")
    with pytest.raises(FormatError, match=r"Robot1_Odometry.dat:6: non-numeric value '\S+' in column 'time'"):
        read_mrclam(tiny)


def test_stamps_that_would_overflow_the_time_axis_name_the_line(tiny):
    # both finite and in order; shifted to the time origin, 1e308 - (-1e308) is inf
    set_line(tiny / "Robot1_Groundtruth.dat", 5, "-1e308\t0.0\t0.0\t0.0")
    with pytest.raises(FormatError, match=r"Robot1_Groundtruth.dat:5: value -1e\+308 in column 'time' is beyond"):
        read_mrclam(tiny)


def test_velocities_that_would_overflow_the_integrated_odometry_name_the_line(tiny):
    # 1.7e308 m/s for 0.5 s twice: each step finite, their sum inf
    set_line(tiny / "Robot1_Odometry.dat", 5, "100.0\t1.7e308\t0.0")
    set_line(tiny / "Robot1_Odometry.dat", 6, "100.5\t1.7e308\t0.0")
    with pytest.raises(FormatError, match=r"Robot1_Odometry.dat:5: value 1.7e\+308 in column 'v' is beyond"):
        read_mrclam(tiny)
    ds = read_mrclam(tiny, on_error="skip")
    assert ds.metadata["skipped.bad_line"] == "2" and np.isfinite(ds.robots["robot1"].odom.pose).all()


def test_a_subject_beyond_the_int32_ids_names_the_line(tiny):
    # 1e19 does not fit int64: the landmark id came out as -9223372036854775808
    set_line(tiny / "Barcodes.dat", 8, "1e19\t81")
    set_line(tiny / "Landmark_Groundtruth.dat", 6, "1e19\t0.0\t2.0\t0.001\t0.002")
    with pytest.raises(FormatError, match=r"Barcodes.dat:8: subject must be an integer in 1..2147483647"):
        read_mrclam(tiny)
