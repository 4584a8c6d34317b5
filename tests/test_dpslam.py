"""DP-SLAM raw log reader: the real loop5 log and bad input."""

from __future__ import annotations

import gzip
import math
from pathlib import Path

import numpy as np
import pytest

from mrslam.datasets.dpslam import DEFAULT_RANGE_MAX, N_BEAMS, read_dpslam
from mrslam.records.errors import FormatError, MissingFileError


def odometry(x=0.0):
    return f"Odometry {x} 1.5 0.25 "


def laser(values=None, n=N_BEAMS):
    values = [1.0] * N_BEAMS if values is None else values
    return f"Laser {n} {' '.join(map(str, values))} "


def write_log(tmp_path, lines, final_newline=True, name="test.log"):
    path = tmp_path / name
    path.write_text("\n".join(lines) + ("\n" if final_newline else ""))
    return path


def raises_at(path: Path, line: int, *words: str):
    with pytest.raises(FormatError) as info:
        read_dpslam(path)
    message = str(info.value)
    assert info.value.line == line
    assert path.name in message and f":{line}:" in message
    for word in words:
        assert word in message.lower(), message
    return info.value


# ---------------------------------------------------------------- real log


@pytest.fixture(scope="module")
def loop5(data_root):
    return read_dpslam(data_root / "dpslam" / "loop5.log")


def test_loop5_parses_551_pairs(loop5):
    assert len(loop5) == 551
    assert loop5.odometry.shape == (551, 3)
    assert loop5.ranges.shape == (551, 181) and loop5.ranges.dtype == np.float32
    assert loop5.bad_lines == []
    assert loop5.odom_line.tolist()[:2] == [1, 3] and loop5.laser_line.tolist()[:2] == [2, 4]


def test_loop5_times_are_synthesized_at_5_hz(loop5):
    assert loop5.rate_hz == 5.0
    np.testing.assert_allclose(loop5.t, np.arange(551) / 5.0)
    assert np.all(np.diff(loop5.t) > 0)


def test_loop5_ranges_are_finite_and_non_negative(loop5):
    assert np.all(np.isfinite(loop5.ranges)) and np.all(loop5.ranges >= 0)


def test_loop5_geometry_spans_minus_90_to_plus_90_degrees(loop5):
    assert loop5.angle_min == -math.pi / 2
    assert loop5.angle_min + 180 * loop5.angle_increment == pytest.approx(math.pi / 2)


def test_loop5_no_return_codes_start_at_the_default_range_max(loop5):
    # Genuine returns end at 8.178 m; 8.183..8.191 m are SICK mm-mode codes.
    r = loop5.ranges
    assert loop5.range_max == DEFAULT_RANGE_MAX
    assert not np.any((r > 8.179) & (r < np.float32(DEFAULT_RANGE_MAX)))
    assert r.max() < 8.192


def test_loop5_odometry_is_in_metres_and_wrapped_radians(loop5):
    steps = np.linalg.norm(np.diff(loop5.odometry[:, :2], axis=0), axis=1)
    assert steps.max() < 0.5
    assert np.all(np.abs(loop5.odometry[:, 2]) <= math.pi)


# ---------------------------------------------------------------- options


def test_rate_sets_the_synthesized_time_step(tmp_path):
    path = write_log(tmp_path, [odometry(), laser(), odometry(1), laser()])
    assert read_dpslam(path, rate_hz=10).t.tolist() == [0.0, 0.1]


@pytest.mark.parametrize("rate", [0.0, -5.0, math.nan, math.inf])
def test_invalid_rate_is_rejected(tmp_path, rate):
    with pytest.raises(ValueError, match="rate_hz"):
        read_dpslam(write_log(tmp_path, [odometry(), laser()]), rate_hz=rate)


def test_gzip_logs_are_read(tmp_path):
    path = tmp_path / "loop.log.gz"
    path.write_bytes(gzip.compress(f"{odometry()}\n{laser()}\n".encode()))
    assert len(read_dpslam(path)) == 1


# ---------------------------------------------------------------- bad input


def test_laser_with_fewer_values_than_declared_names_line(tmp_path):
    path = write_log(tmp_path, [odometry(), laser(), odometry(), laser([1.0] * 170)])
    raises_at(path, 4, "181 beams", "11 too few")


def test_laser_with_more_values_than_declared_names_line(tmp_path):
    path = write_log(tmp_path, [odometry(), laser([1.0] * 182)])
    raises_at(path, 2, "too many")


def test_final_line_cut_in_the_middle_is_reported_as_truncated(tmp_path):
    path = write_log(tmp_path, [odometry(), laser(), odometry(), laser()[:300]], final_newline=False)
    raises_at(path, 4, "truncated")


def test_a_beam_count_only_python_takes_names_line(tmp_path):
    # int("1_81") is 181, which would have passed for the right count
    path = write_log(tmp_path, [odometry(), laser().replace("Laser 181", "Laser 1_81")])
    raises_at(path, 2, "beam count '1_81'", "not an integer")


def test_an_odometry_value_only_python_takes_names_line(tmp_path):
    path = write_log(tmp_path, [odometry(x="1_5"), laser()])
    raises_at(path, 1, "'1_5'", "not a number")


def test_wrong_beam_count_names_line(tmp_path):
    path = write_log(tmp_path, [odometry(), laser([1.0] * 180, n=180)])
    raises_at(path, 2, "180 beams", "wrong beam count")


def test_odometry_with_a_missing_field_names_line(tmp_path):
    path = write_log(tmp_path, ["Odometry 1.0 2.0", laser()])
    raises_at(path, 1, "odometry", "has 3 (1 too few)")


def test_non_integer_beam_count_names_line_and_token(tmp_path):
    path = write_log(tmp_path, [odometry(), "Laser many 1 2 "])
    raises_at(path, 2, "beam count 'many' (token 2) is not an integer", "odometry line 1 is dropped")


def test_non_numeric_token_names_line(tmp_path):
    path = write_log(tmp_path, [odometry(), laser([1.0] * 100 + ["far"] + [1.0] * 80)])
    raises_at(path, 2, "non-numeric", "'far'", "token 103")


@pytest.mark.parametrize("value, word", [("nan", "not finite"), ("inf", "not finite"), ("-1.0", "negative")])
def test_invalid_range_names_line_and_beam_index(tmp_path, value, word):
    values = [1.0] * N_BEAMS
    values[42] = value
    path = write_log(tmp_path, [odometry(), laser(values)])
    raises_at(path, 2, "beam 42", word)


def test_non_finite_odometry_names_line(tmp_path):
    path = write_log(tmp_path, ["Odometry nan 0 0", laser()])
    raises_at(path, 1, "not finite")


def test_laser_without_a_preceding_odometry_names_line(tmp_path):
    path = write_log(tmp_path, [odometry(), laser(), laser()])
    raises_at(path, 3, "without a preceding odometry")


def test_two_odometry_lines_in_a_row_name_the_unpaired_one(tmp_path):
    path = write_log(tmp_path, [odometry(), laser(), odometry(), odometry(), laser()])
    raises_at(path, 3, "not followed by a laser")


def test_odometry_at_the_end_of_the_file_is_reported_as_truncated(tmp_path):
    path = write_log(tmp_path, [odometry(), laser(), odometry()])
    raises_at(path, 3, "not followed by a laser", "truncated")


def test_unknown_record_names_line(tmp_path):
    path = write_log(tmp_path, [odometry(), laser(), "Sonar 1 2 3"])
    raises_at(path, 3, "unknown record", "'sonar'")


def test_missing_file_raises_missing_file_error(tmp_path):
    with pytest.raises(MissingFileError, match="nowhere.log.*not found"):
        read_dpslam(tmp_path / "nowhere.log")


def test_truncated_gzip_names_file(tmp_path):
    text = "".join(f"{odometry(i)}\n{laser()}\n" for i in range(50))
    data = gzip.compress(text.encode())
    path = tmp_path / "cut.log.gz"
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(FormatError, match=r"cut\.log\.gz.*truncated"):
        read_dpslam(path, on_error="skip")


def test_skip_mode_drops_bad_pairs_keeps_time_slots_and_lists_lines(tmp_path):
    lines = [
        odometry(0),
        laser(),  # slot 0
        odometry(1),
        laser([1.0] * 10),  # slot 1: short Laser -> pair dropped
        odometry(2),
        odometry(3),
        laser(),  # line 5 unpaired; slot 2 pairs with line 6
        laser(),  # slot 3: no Odometry
        "Odometry x 0 0",
        laser(),  # bad Odometry, slot 4 has no Odometry
        odometry(5),
        laser(),  # slot 5
    ]
    log = read_dpslam(write_log(tmp_path, lines), on_error="skip")
    assert [line for line, _ in log.bad_lines] == [4, 5, 8, 9, 10]
    assert "dropped" in log.bad_lines[0][1]
    assert log.odometry[:, 0].tolist() == [0, 3, 5]
    assert log.t.tolist() == [0.0, 2 / 5, 5 / 5]
    assert log.odom_line.tolist() == [1, 6, 11]
