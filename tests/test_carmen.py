"""CARMEN reader and writer: real RADISH logs, bad input, round trips."""

from __future__ import annotations

import gzip
import math
import os
import tempfile
import zlib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from mrslam.datasets import carmen_writer
from mrslam.datasets.carmen import (
    DEFAULT_RANGE_MAX,
    CarmenLaser,
    CarmenOdometry,
    CarmenTruePos,
    flaser_geometry,
    read_carmen,
)
from mrslam.datasets.carmen_writer import write_carmen
from mrslam.records import atomic
from mrslam.records.errors import FormatError, MissingFileError

RADISH = {
    "intel": ("intel-corrected.log.gz", 910, 180),
    "csail": ("csail-corrected.log.gz", 406, 361),
    "freiburg": ("freiburg-079-corrected.log.gz", 4791, 360),
}


# ---------------------------------------------------------------- helpers


def odom(t, x=0.0):
    return f"ODOM {x} 0 0 0.1 0.2 0 {t} host {t}"


def flaser(t, ranges=(1.0, 2.0, 3.0), n=None):
    n = len(ranges) if n is None else n
    return f"FLASER {n} {' '.join(map(str, ranges))} 1 2 3 4 5 6 {t} host {t}"


def write_log(tmp_path, lines, name="test.log", final_newline=True):
    path = tmp_path / name
    text = "\n".join(lines) + ("\n" if final_newline else "")
    path.write_text(text)
    return path


def assert_names(exc: Exception, path: Path, line: int | None, *words: str) -> None:
    message = str(exc)
    assert path.name in message
    if line is not None:
        assert f":{line}:" in message
    for word in words:
        assert word in message.lower(), message


def raises_at(path, line, *words, **kwargs):
    with pytest.raises(FormatError) as info:
        read_carmen(path, **kwargs)
    assert info.value.line == line
    assert_names(info.value, path, line, *words)
    return info.value


# ---------------------------------------------------------------- real logs


@pytest.fixture(scope="module")
def radish(data_root):
    """Every RADISH log, read once with all its lines (time_order="keep")."""
    return {name: read_carmen(data_root / "radish" / file, time_order="keep") for name, (file, _, _) in RADISH.items()}


@pytest.mark.parametrize("name", sorted(RADISH))
def test_radish_logs_parse_with_known_scan_counts(radish, name):
    _, n_scans, n_beams = RADISH[name]
    log = radish[name]
    assert len(log.flaser) == n_scans
    assert log.flaser.ranges.shape == (n_scans, n_beams)
    assert log.flaser.ranges.dtype == np.float32
    assert log.skipped == {"NEFF": n_scans}
    assert log.bad_lines == []


@pytest.mark.parametrize("name", sorted(RADISH))
def test_radish_ranges_are_finite_and_non_negative(radish, name):
    ranges = radish[name].flaser.ranges
    assert np.all(np.isfinite(ranges))
    assert np.all(ranges >= 0)


def test_intel_log_has_14541_odometry_records(radish):
    log = radish["intel"]
    assert len(log.odom) == 14541
    assert log.odom.pose.shape == (14541, 3)
    assert log.params == {"robot_frontlaser_offset": "0.0", "robot_rearlaser_offset": "0.0"}


@pytest.mark.parametrize("name", sorted(RADISH))
def test_radish_streams_read_in_skip_mode_have_increasing_times(data_root, name):
    log = read_carmen(data_root / "radish" / RADISH[name][0], on_error="skip")
    for stream in (log.odom, log.flaser):
        assert np.all(np.diff(stream.t) > 0)
    assert log.skipped["<bad>"] == len(log.bad_lines)
    assert all("time" in problem for _, problem in log.bad_lines)


def test_freiburg_and_intel_scan_times_increase_as_recorded(radish):
    assert np.all(np.diff(radish["freiburg"].flaser.t) > 0)
    intel = radish["intel"].flaser.t
    assert np.count_nonzero(np.diff(intel) <= 0) == 4


@pytest.mark.parametrize("name", sorted(RADISH))
def test_corrected_logs_follow_each_scan_with_an_odom_of_unset_time(radish, name):
    log, n_scans = radish[name], RADISH[name][1]
    after = np.isin(log.odom.line, log.flaser.line + 1)
    assert np.count_nonzero(after) == n_scans
    assert np.array_equal(log.odom.pose[after], log.flaser.laser_pose)
    # Mostly 0; a few hold leftover memory such as 8.98e-67 or -0.96.
    assert np.mean(log.odom.t[after] == 0) > 0.9


def test_intel_in_strict_mode_stops_at_its_first_backward_odom_time(data_root):
    raises_at(data_root / "radish" / "intel-corrected.log.gz", 32, "backwards", "odom")


def test_csail_timestamps_are_rounded_to_six_digits(radish):
    assert len(np.unique(radish["csail"].flaser.t)) == 2


def test_intel_no_return_readings_are_at_the_default_range_max(radish):
    log = radish["intel"]
    far = log.flaser.ranges[log.flaser.ranges > 30]
    assert set(np.unique(far).tolist()) == {np.float32(81.83)}
    assert flaser_geometry(180, log.params)[2] == DEFAULT_RANGE_MAX


@pytest.mark.parametrize("name, expected", [("intel", 81.83), ("csail", 50.0), ("freiburg", 80.99)])
def test_radish_range_max_comes_from_the_robot_front_laser_max_param(radish, name, expected):
    log = radish[name]
    assert flaser_geometry(log.flaser.n_beams, log.params)[2] == expected


# ---------------------------------------------------------------- geometry


def test_flaser_geometry_181_beams_spans_minus_90_to_plus_90_in_1_degree_steps():
    angle_min, inc, range_max = flaser_geometry(181, {})
    assert angle_min == -math.pi / 2
    assert inc == pytest.approx(math.radians(1))
    assert angle_min + 180 * inc == pytest.approx(math.pi / 2)
    assert range_max == DEFAULT_RANGE_MAX


def test_flaser_geometry_180_beams_ends_at_plus_89_degrees():
    angle_min, inc, _ = flaser_geometry(180, {})
    assert inc == pytest.approx(math.radians(1))
    assert angle_min + 179 * inc == pytest.approx(math.radians(89))


def test_flaser_geometry_360_and_361_beams_use_half_degree_steps():
    assert flaser_geometry(360)[1] == pytest.approx(math.radians(0.5))
    assert flaser_geometry(361)[1] == pytest.approx(math.radians(0.5))


def test_flaser_geometry_reads_rear_and_fallback_range_params():
    params = {"robot_rear_laser_max": "20", "laser_front_laser_max_range": "30"}
    assert flaser_geometry(181, params, laser="rear")[2] == 20.0
    assert flaser_geometry(181, params)[2] == 30.0


def test_flaser_geometry_rejects_a_non_numeric_range_param():
    with pytest.raises(FormatError, match="robot_front_laser_max"):
        flaser_geometry(181, {"robot_front_laser_max": "far"})


def test_flaser_geometry_needs_two_beams():
    with pytest.raises(ValueError):
        flaser_geometry(1)


# ---------------------------------------------------------------- parsing


def test_all_message_types_parse_into_their_records(tmp_path):
    robotlaser = (
        "ROBOTLASER1 0 -1.5708 3.14159 0.0174533 81.9 0.01 0 3 1.0 2.0 3.0 "
        "2 10 20 0.1 0.2 0.3 1.1 1.2 1.3 0.5 0.1 0.2 0.3 0.4 {t} host {t}"
    )
    lines = [
        "# comment",
        "",
        "PARAM robot_front_laser_max 50 123.0 host 0.1",
        odom(1.0, x=2.5),
        flaser(1.1),
        "RLASER 2 4.0 5.0 1 2 3 4 5 6 1.2 host 1.2",
        robotlaser.format(t=1.3),
        robotlaser.format(t=1.4),
        "TRUEPOS 1 2 3 4 5 6 1.5 host 1.5",
        "NEFF 10",
        "SYNC x 1.6 host 1.6",
        "NEFF 9",
    ]
    log = read_carmen(write_log(tmp_path, lines, name="all.clf"))
    assert log.params == {"robot_front_laser_max": "50"}
    assert log.odom.pose.tolist() == [[2.5, 0, 0]]
    assert (log.odom.tv[0], log.odom.rv[0], log.odom.t[0]) == (0.1, 0.2, 1.0)
    assert log.flaser.ranges.tolist() == [[1, 2, 3]]
    assert log.flaser.laser_pose.tolist() == [[1, 2, 3]]
    assert log.flaser.odom_pose.tolist() == [[4, 5, 6]]
    assert log.flaser.line.tolist() == [5]
    assert log.rlaser.ranges.tolist() == [[4, 5]]
    rl = log.robotlaser
    assert len(rl) == 2 and rl.n_beams == 3
    assert rl.start_angle[0] == -1.5708 and rl.fov[0] == 3.14159
    assert rl.resolution[0] == 0.0174533 and rl.max_range[0] == 81.9
    assert rl.laser_pose[0].tolist() == [0.1, 0.2, 0.3]
    assert rl.robot_pose[0].tolist() == [1.1, 1.2, 1.3]
    assert rl.t.tolist() == [1.3, 1.4]
    assert log.truepos.true_pose.tolist() == [[1, 2, 3]]
    assert log.truepos.odom_pose.tolist() == [[4, 5, 6]]
    assert log.skipped == {"NEFF": 2, "SYNC": 1}


def test_absent_message_types_give_empty_arrays(tmp_path):
    log = read_carmen(write_log(tmp_path, [odom(1.0)]))
    assert log.flaser.ranges.shape == (0, 0)
    assert log.rlaser.laser_pose.shape == (0, 3)
    assert len(log.robotlaser) == 0 and len(log.truepos) == 0


def test_gzip_is_detected_by_content_not_by_name(tmp_path):
    text = "\n".join([odom(1.0), odom(2.0)]) + "\n"
    packed = tmp_path / "packed.log"
    packed.write_bytes(gzip.compress(text.encode()))
    plain = tmp_path / "plain.log.gz"
    plain.write_text(text)
    assert len(read_carmen(packed).odom) == 2
    assert len(read_carmen(plain).odom) == 2


def test_windows_line_endings_are_accepted(tmp_path):
    path = tmp_path / "crlf.log"
    path.write_bytes((odom(1.0) + "\r\n" + flaser(1.5) + "\r\n").encode())
    log = read_carmen(path)
    assert len(log.odom) == 1 and len(log.flaser) == 1


# ---------------------------------------------------------------- bad input


def test_flaser_with_fewer_beams_than_declared_names_line(tmp_path):
    path = write_log(tmp_path, [odom(1.0), flaser(2.0, ranges=[1.0] * 170, n=180)])
    raises_at(path, 2, "180 beams", "too few")


def test_flaser_with_more_values_than_declared_names_line(tmp_path):
    path = write_log(tmp_path, [flaser(1.0, ranges=[1.0] * 4, n=3)])
    raises_at(path, 1, "too many")


def test_final_line_cut_in_the_middle_is_reported_as_truncated(tmp_path):
    cut = flaser(2.0)[:25]
    path = write_log(tmp_path, [flaser(1.0), cut], final_newline=False)
    raises_at(path, 2, "truncated")


def test_odom_with_a_missing_field_names_line(tmp_path):
    path = write_log(tmp_path, [odom(1.0), "ODOM 0 0 0 0 0 2.0 host 2.0"])
    raises_at(path, 2, "odom", "too few")


def test_non_numeric_token_names_line_and_token(tmp_path):
    path = write_log(tmp_path, [odom(1.0), odom(2.0).replace("0.1", "fast")])
    raises_at(path, 2, "non-numeric", "'fast'", "token 5")


def test_non_integer_beam_count_names_line(tmp_path):
    path = write_log(tmp_path, [flaser(1.0).replace("FLASER 3", "FLASER three")])
    raises_at(path, 1, "beam count", "not an integer")


@pytest.mark.parametrize("token", ["1_000", "\u0661\u0662", "\uff11"])
def test_numbers_only_python_takes_are_bad_values(tmp_path, token):
    # float() reads "1_000" as 1000 and other scripts' digits as digits; no log writer prints them
    path = write_log(tmp_path, [odom(1.0), odom(2.0, x=token)])
    raises_at(path, 2, "not a number", repr(token), "token 2")


def test_a_stamp_only_python_takes_is_a_bad_value(tmp_path):
    path = write_log(tmp_path, [flaser(1.0), flaser(2.0).replace(" 2.0 host", " 2_0 host")])
    raises_at(path, 2, "not a number", "'2_0'")


def test_a_beam_count_only_python_takes_is_bad(tmp_path):
    # int("3_0") is 30; the line has 3 ranges, so a lenient count would be "too few"
    path = write_log(tmp_path, [flaser(1.0).replace("FLASER 3", "FLASER 0_3")])
    raises_at(path, 1, "beam count '0_3'", "not an integer")


def test_a_range_param_only_python_takes_is_refused():
    with pytest.raises(FormatError, match="robot_front_laser_max = '8_0'"):
        flaser_geometry(181, {"robot_front_laser_max": "8_0"})


STREAM_LINES = {
    "ODOM": odom,
    "FLASER": flaser,
    "RLASER": lambda t: flaser(t).replace("FLASER", "RLASER"),
    "TRUEPOS": lambda t: f"TRUEPOS 1 2 3 4 5 6 {t} host {t}",
    "ROBOTLASER1": lambda t: (
        f"ROBOTLASER1 0 -1.57 3.14 0.01 81.9 0.01 0 2 1.0 2.0 0 1 2 3 4 5 6 0.1 0.2 0.3 0.4 0.5 {t} host {t}"
    ),
}


@pytest.mark.parametrize("kind", sorted(STREAM_LINES))
@pytest.mark.parametrize(
    "stamps, line, word",
    [
        ([1.0, 3.0, 2.0, 4.0], 3, "backwards"),
        ([1.0, 2.0, 2.0, 3.0], 3, "duplicate"),
        ([4.0, 3.0, 2.0, 1.0], 2, "backwards"),
    ],
    ids=["swapped", "duplicated", "reversed"],
)
def test_stamps_out_of_order_in_any_stream_name_file_line_and_stream(tmp_path, kind, stamps, line, word):
    make = STREAM_LINES[kind]
    # another stream's records between them: order is per stream
    lines = [text for t in stamps for text in (make(t), odom(10.0 + t) if kind != "ODOM" else "NEFF 1")]
    err = raises_at(write_log(tmp_path, lines), 2 * line - 1, word)
    assert f"{kind} time" in err.problem and f"previous {kind} (line {2 * line - 3})" in err.problem
    log = read_carmen(write_log(tmp_path, lines), time_order="keep")
    assert [n for n, _ in log.time_issues][0] == 2 * line - 1


def test_beam_count_change_names_line_and_earlier_count(tmp_path):
    path = write_log(tmp_path, [flaser(1.0), flaser(2.0), flaser(3.0, ranges=[1.0, 2.0])])
    raises_at(path, 3, "2 beams", "have 3", "line 1")


@pytest.mark.parametrize(
    "value, word", [("nan", "not finite"), ("inf", "not finite"), ("1e39", "not finite"), ("-0.5", "negative")]
)
def test_invalid_range_names_line_and_beam_index(tmp_path, value, word):
    path = write_log(tmp_path, [flaser(1.0), flaser(2.0, ranges=[1.0, 2.0, value])])
    raises_at(path, 2, "beam 2", word)


def test_non_finite_pose_names_line(tmp_path):
    path = write_log(tmp_path, [odom(1.0, x="nan")])
    raises_at(path, 1, "not a finite number")


def test_time_going_backwards_names_line(tmp_path):
    path = write_log(tmp_path, [odom(1.0), odom(2.0), odom(1.5)])
    raises_at(path, 3, "backwards", "line 2")


def test_duplicate_timestamp_names_line(tmp_path):
    path = write_log(tmp_path, [odom(1.0), flaser(1.0), odom(1.0)])
    raises_at(path, 3, "duplicate timestamp", "line 1")


def test_times_are_checked_per_message_type(tmp_path):
    log = read_carmen(write_log(tmp_path, [flaser(5.0), odom(1.0), odom(2.0), flaser(6.0)]))
    assert len(log.odom) == 2 and len(log.flaser) == 2


def test_keep_time_order_keeps_records_and_lists_the_issues(tmp_path):
    path = write_log(tmp_path, [odom(1.0), odom(2.0), odom(1.5), odom(1.5)])
    log = read_carmen(path, time_order="keep")
    assert log.odom.t.tolist() == [1.0, 2.0, 1.5, 1.5]
    assert [line for line, _ in log.time_issues] == [3, 4]
    assert "backwards" in log.time_issues[0][1] and "duplicate" in log.time_issues[1][1]


def robotlaser(t, ranges=(1.0, 2.0), remissions=(), declared_remissions=None):
    k = len(remissions) if declared_remissions is None else declared_remissions
    return (
        f"ROBOTLASER1 0 -1.57 3.14 0.01 81.9 0.01 0 {len(ranges)} {' '.join(map(str, ranges))} "
        f"{k} {' '.join(map(str, remissions))} 1 2 3 4 5 6 0.1 0.2 0.3 0.4 0.5 {t} host {t}"
    )


def test_robotlaser_with_fewer_remissions_than_declared_names_line(tmp_path):
    path = write_log(tmp_path, [robotlaser(1.0, remissions=[5.0]), robotlaser(2.0, declared_remissions=2)])
    raises_at(path, 2, "2 remissions", "too few")


def test_robotlaser_beam_count_change_names_line(tmp_path):
    path = write_log(tmp_path, [robotlaser(1.0), robotlaser(2.0, ranges=[1.0, 2.0, 3.0])])
    raises_at(path, 2, "3 beams", "have 2")


def test_line_not_starting_with_a_message_type_is_bad(tmp_path):
    path = write_log(tmp_path, [odom(1.0), "1.0 2.0 3.0"])
    raises_at(path, 2, "message type")


def test_param_without_value_is_bad(tmp_path):
    path = write_log(tmp_path, ["PARAM robot_width"])
    raises_at(path, 1, "param", "value")


def _gzip_log(tmp_path, n_lines=400):
    text = "".join(f"ODOM {i * 0.01} {i * 0.02} 0.5 0 0 0 {i * 0.1 + 0.05} host {i}\n" for i in range(n_lines))
    return gzip.compress(text.encode(), mtime=0)


def test_truncated_gzip_names_file_and_last_good_line(tmp_path):
    data = _gzip_log(tmp_path)
    cut = data[: len(data) * 2 // 3]
    last_good = zlib.decompressobj(31).decompress(cut).count(b"\n")
    assert 0 < last_good < 400
    path = tmp_path / "cut.log.gz"
    path.write_bytes(cut)
    for mode in ("strict", "skip"):
        with pytest.raises(FormatError) as info:
            read_carmen(path, on_error=mode)
        assert_names(info.value, path, None, f"after line {last_good}", "truncated")


def test_corrupt_gzip_names_file(tmp_path):
    data = bytearray(_gzip_log(tmp_path))
    data[len(data) // 2] ^= 0xFF
    path = tmp_path / "corrupt.log.gz"
    path.write_bytes(bytes(data))
    with pytest.raises(FormatError) as info:
        read_carmen(path)
    assert_names(info.value, path, None, "corrupt")


def test_missing_file_raises_missing_file_error(tmp_path):
    with pytest.raises(MissingFileError) as info:
        read_carmen(tmp_path / "nowhere.log")
    assert_names(info.value, tmp_path / "nowhere.log", None, "not found")


def test_skip_mode_counts_bad_lines_and_keeps_the_good_ones(tmp_path):
    lines = [
        odom(1.0),
        "ODOM 0 0 0 0 0 2.0 host 2.0",
        flaser(1.5),
        flaser(2.5, ranges=[1.0, "nan", 2.0]),
        odom(0.5),
        "NEFF 10",
        "1.0 2.0",
        odom(3.0),
        flaser(3.5, ranges=[1.0]),
    ]
    log = read_carmen(write_log(tmp_path, lines), on_error="skip")
    assert [line for line, _ in log.bad_lines] == [2, 4, 5, 7, 9]
    assert log.skipped == {"<bad>": 5, "NEFF": 1}
    assert log.odom.line.tolist() == [1, 8]
    assert log.flaser.line.tolist() == [3]
    assert "too few" in log.bad_lines[0][1] and "beam 1" in log.bad_lines[1][1]


def test_invalid_mode_names_are_rejected(tmp_path):
    path = write_log(tmp_path, [odom(1.0)])
    with pytest.raises(ValueError):
        read_carmen(path, on_error="ignore")
    with pytest.raises(ValueError):
        read_carmen(path, time_order="sort")


# ---------------------------------------------------------------- writer


def small_log():
    odometry = CarmenOdometry(
        t=[0.5, 1.0, 2.0],
        pose=[[0, 0, 0], [0.1, 0.2, 0.3], [1 / 3, -2e-7, 3.1]],
        tv=[0.1, 0.2, 0.3],
        rv=[0, -0.1, 0.05],
        accel=[0, 0, 1],
    )
    scans = CarmenLaser(
        t=[0.75, 1.5],
        ranges=[[1.0, 2.123456, 81.83], [0, 0.05, 3.5]],
        laser_pose=[[0, 0, 0], [0.15, 0.25, 0.35]],
        odom_pose=[[0, 0, 0], [0.1, 0.2, 0.3]],
    )
    truth = CarmenTruePos(t=[0.5, 1.0], true_pose=[[1, 2, 3], [4, 5, 6]], odom_pose=[[0, 0, 0], [1, 1, 1]])
    return odometry, scans, truth


def assert_same_records(a, b, fields, ranges_atol=1e-4):
    for name in fields:
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    if hasattr(a, "ranges"):
        np.testing.assert_allclose(a.ranges, b.ranges, rtol=0, atol=ranges_atol)


@pytest.mark.parametrize("name", ["out.log", "out.log.gz"])
def test_round_trip_preserves_values(tmp_path, name):
    odometry, scans, truth = small_log()
    path = write_carmen(
        tmp_path / name, params={"robot_front_laser_max": 50}, odom=odometry, flaser=scans, rlaser=scans, truepos=truth
    )
    back = read_carmen(path)
    assert back.params == {"robot_front_laser_max": "50"}
    assert_same_records(odometry, back.odom, ["t", "pose", "tv", "rv", "accel"])
    assert_same_records(scans, back.flaser, ["t", "laser_pose", "odom_pose"])
    assert_same_records(scans, back.rlaser, ["t", "laser_pose", "odom_pose"])
    assert_same_records(truth, back.truepos, ["t", "true_pose", "odom_pose"])
    assert back.skipped == {} and back.bad_lines == []


def test_gz_suffix_writes_gzip_and_other_names_plain_text(tmp_path):
    odometry, _, _ = small_log()
    assert write_carmen(tmp_path / "a.log.gz", odom=odometry).read_bytes()[:2] == b"\x1f\x8b"
    assert write_carmen(tmp_path / "a.log", odom=odometry).read_bytes()[:1] == b"#"


def test_written_lines_follow_the_carmen_token_layout_in_time_order(tmp_path):
    odometry, scans, truth = small_log()
    path = write_carmen(tmp_path / "x.log", params={"a": "b"}, odom=odometry, flaser=scans, truepos=truth)
    records = [line.split() for line in path.read_text().splitlines() if not line.startswith("#")]
    assert records[0][:3] == ["PARAM", "a", "b"]
    kinds = [r[0] for r in records[1:]]
    assert kinds == ["ODOM", "TRUEPOS", "FLASER", "ODOM", "TRUEPOS", "FLASER", "ODOM"]
    for r in records[1:]:
        want = int(r[1]) + 11 if r[0] == "FLASER" else 10
        assert len(r) == want and r[-2] == "mrslam"
    first_odom = records[1]
    assert float(first_odom[7]) == 0.5 and float(first_odom[9]) == 0.0


def test_round_trip_of_the_intel_log_is_exact(data_root, tmp_path):
    log = read_carmen(data_root / "radish" / "intel-corrected.log.gz", on_error="skip")
    assert len(log.flaser) == 906
    path = write_carmen(tmp_path / "intel.log.gz", params=log.params, odom=log.odom, flaser=log.flaser)
    back = read_carmen(path)
    assert_same_records(log.odom, back.odom, ["t", "pose", "tv", "rv", "accel"])
    assert_same_records(log.flaser, back.flaser, ["t", "ranges", "laser_pose", "odom_pose"])
    assert back.params == log.params


def _temp_files(directory: Path) -> list[str]:
    return [p.name for p in directory.iterdir() if p.name.endswith(".tmp")]


def test_failed_write_leaves_destination_untouched_and_no_temp_file(tmp_path, monkeypatch):
    odometry, scans, _ = small_log()
    dest = tmp_path / "keep.log"
    dest.write_text("old content\n")

    def broken(*args):
        raise OSError("disk full")

    monkeypatch.setitem(carmen_writer._LINE_WRITERS, "FLASER", broken)
    with pytest.raises(OSError, match="disk full"):
        write_carmen(dest, odom=odometry, flaser=scans)
    assert dest.read_text() == "old content\n"
    assert _temp_files(tmp_path) == []


def test_failed_replace_leaves_no_temp_file(tmp_path, monkeypatch):
    odometry, _, _ = small_log()

    def refuse(src, dst):
        raise PermissionError("read-only destination")

    monkeypatch.setattr(atomic.os, "replace", refuse)
    with pytest.raises(PermissionError):
        write_carmen(tmp_path / "new.log.gz", odom=odometry)
    assert list(tmp_path.iterdir()) == []


def test_successful_write_leaves_no_temp_file_and_keeps_the_mode(tmp_path):
    odometry, _, _ = small_log()
    dest = tmp_path / "x.log"
    dest.write_text("old\n")
    dest.chmod(0o640)
    write_carmen(dest, odom=odometry)
    assert _temp_files(tmp_path) == []
    assert dest.stat().st_mode & 0o777 == 0o640


@pytest.mark.parametrize(
    "change, word",
    [
        (lambda o, s: (CarmenOdometry(t=[1.0, 1.0], pose=np.zeros((2, 3))), s), "increase"),
        (
            lambda o, s: (
                o,
                CarmenLaser(t=[1.0], ranges=[[np.inf]], laser_pose=np.zeros((1, 3)), odom_pose=np.zeros((1, 3))),
            ),
            "maximum range",
        ),
        (lambda o, s: (CarmenOdometry(t=[1.0], pose=[[np.nan, 0, 0]]), s), "finite"),
    ],
)
def test_writer_rejects_records_the_reader_would_reject(tmp_path, change, word):
    odometry, scans = change(*small_log()[:2])
    with pytest.raises(ValueError, match=word):
        write_carmen(tmp_path / "bad.log", odom=odometry, flaser=scans)
    assert list(tmp_path.iterdir()) == []


def test_writer_rejects_whitespace_in_param_values(tmp_path):
    with pytest.raises(ValueError, match="whitespace"):
        write_carmen(tmp_path / "p.log", params={"name": "two words"})


finite = st.floats(-1e4, 1e4, allow_nan=False, allow_infinity=False)


@st.composite
def random_logs(draw):
    def times(n):
        start = draw(st.floats(0, 2e9))
        steps = draw(arrays(np.float64, n, elements=st.floats(1e-3, 100)))
        return start + np.cumsum(steps)

    n_odom, n_scans = draw(st.integers(0, 5)), draw(st.integers(0, 4))
    beams = draw(st.integers(1, 8))
    odometry = CarmenOdometry(
        t=times(n_odom),
        pose=draw(arrays(np.float64, (n_odom, 3), elements=finite)),
        tv=draw(arrays(np.float64, n_odom, elements=finite)),
    )
    scans = CarmenLaser(
        t=times(n_scans),
        ranges=draw(arrays(np.float32, (n_scans, beams), elements=st.floats(0, 100, width=32))),
        laser_pose=draw(arrays(np.float64, (n_scans, 3), elements=finite)),
        odom_pose=draw(arrays(np.float64, (n_scans, 3), elements=finite)),
    )
    return odometry, scans


@settings(max_examples=40, deadline=None)
@given(random_logs(), st.booleans())
def test_round_trip_of_random_logs_preserves_values(log, compress):
    odometry, scans = log
    with tempfile.TemporaryDirectory() as tmp:
        path = write_carmen(Path(tmp) / ("r.log.gz" if compress else "r.log"), odom=odometry, flaser=scans)
        back = read_carmen(path)
        assert sorted(os.listdir(tmp)) == [path.name]
    assert_same_records(odometry, back.odom, ["t", "pose", "tv", "rv", "accel"])
    assert len(back.flaser) == len(scans)
    if len(scans):
        assert_same_records(scans, back.flaser, ["t", "laser_pose", "odom_pose"])
