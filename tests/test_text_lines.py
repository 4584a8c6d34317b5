"""The shared line machinery of the text readers: numbered lines of plain
and gzip files, bad lines under the on_error policy, token checks."""

from __future__ import annotations

import gzip
from collections import Counter

import numpy as np
import pytest

from mrslam.datasets import text_lines
from mrslam.datasets.text_lines import (
    TRUNCATED,
    LineError,
    LineErrors,
    check_on_error,
    count_token,
    finite_number_tokens,
    integer_token,
    iter_lines,
    need_tokens,
    number_tokens,
    range_tokens,
    too_few_or_many,
)
from mrslam.records.errors import FormatError, MissingFileError

# ---------------------------------------------------------------- lines


def test_lines_are_numbered_from_one_and_keep_their_line_ends(tmp_path):
    path = tmp_path / "a.log"
    path.write_text("one\ntwo\nthree")
    assert list(iter_lines(path)) == [(1, "one\n"), (2, "two\n"), (3, "three")]


def test_gzip_is_recognised_by_its_magic_bytes_not_its_name(tmp_path):
    path = tmp_path / "plain-name.log"
    path.write_bytes(gzip.compress(b"a\nb\n"))
    assert list(iter_lines(path)) == [(1, "a\n"), (2, "b\n")]


def test_truncated_gzip_names_the_last_complete_line(tmp_path):
    data = gzip.compress("".join(f"line {i}\n" for i in range(5000)).encode(), mtime=0)
    path = tmp_path / "cut.log.gz"
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(FormatError, match=r"cut\.log\.gz: gzip data is truncated or corrupt after line \d+"):
        list(iter_lines(path))


def test_what_decompression_makes_of_an_input_is_bounded(tmp_path, monkeypatch):
    long_line = tmp_path / "long.log.gz"
    long_line.write_bytes(gzip.compress(b"FLASER " + b"1.0 " * 100_000 + b"\n"))
    monkeypatch.setattr(text_lines, "MAX_LINE_CHARS", 1000)
    exact = tmp_path / "exact.log"
    exact.write_text("x" * 1000 + "\r\n" + "y" * 1000)  # at the bound, with and without a line end
    assert [len(t.rstrip()) for _, t in iter_lines(exact)] == [1000, 1000]
    with pytest.raises(FormatError, match=r"long\.log\.gz:1: line longer than 1000 characters"):
        list(iter_lines(long_line))
    many = tmp_path / "many.log.gz"
    many.write_bytes(gzip.compress(b"ODOM 0 0 0\n" * 100_000))  # 1.1 MB from 2 kB
    monkeypatch.setattr(text_lines, "MAX_TOTAL_CHARS", 50_000)
    with pytest.raises(FormatError, match=r"many\.log\.gz:4546: input over 50000 characters \(decompressed\)"):
        list(iter_lines(many))


def test_missing_file_and_folder_are_missing_file_errors(tmp_path):
    with pytest.raises(MissingFileError, match="nowhere.log: file not found"):
        list(iter_lines(tmp_path / "nowhere.log"))
    with pytest.raises(MissingFileError, match="not a regular file"):
        list(iter_lines(tmp_path))


# ---------------------------------------------------------------- bad lines


def test_strict_raises_one_line_naming_file_line_and_problem():
    errors = LineErrors("logs/run.log")
    with pytest.raises(FormatError) as info:
        errors.add(7, "ODOM: token 3 is 'x', not a number (non-numeric)")
    assert str(info.value) == "logs/run.log:7: ODOM: token 3 is 'x', not a number (non-numeric)"
    assert info.value.line == 7 and info.value.__cause__ is None and info.value.__suppress_context__


def test_skip_lists_and_counts_bad_lines():
    tally = Counter({"NEFF": 2})
    errors = LineErrors("run.log", "skip", tally=tally, key="<bad>")
    errors.add(3, "first")
    errors.add(9, "second")
    assert errors.bad_lines == [(3, "first"), (9, "second")] and len(errors) == 2
    assert tally == {"NEFF": 2, "<bad>": 2}


def test_a_line_error_in_the_block_becomes_a_bad_line_and_other_errors_pass():
    errors = LineErrors("run.log", "skip")
    with errors.on_line(4, "FLASER 3 1 2\n"):
        raise LineError("FLASER declares 3 beams")
    with errors.on_line(5, "FLASER 3 1"):
        raise LineError("FLASER declares 3 beams")
    with errors.on_line(6, "ODOM 1 2 3\n"):
        pass
    assert errors.bad_lines == [(4, "FLASER declares 3 beams"), (5, "FLASER declares 3 beams" + TRUNCATED)]
    with pytest.raises(KeyError):
        with errors.on_line(7):
            raise KeyError("not a line problem")
    assert len(errors) == 2


def test_without_the_text_no_truncation_is_claimed():
    with pytest.raises(FormatError) as info:
        with LineErrors(None).on_line(2):
            raise LineError("bad")
    assert str(info.value) == "<input>:2: bad"


def test_unknown_policy_is_rejected():
    check_on_error("skip")
    with pytest.raises(ValueError, match="on_error must be 'strict' or 'skip', got 'ignore'"):
        LineErrors("run.log", "ignore")


# ---------------------------------------------------------------- tokens


def problem(check, *args, **kwargs) -> str:
    with pytest.raises(LineError) as info:
        check(*args, **kwargs)
    return str(info.value)


def test_token_counts():
    assert too_few_or_many(3, 5) == "2 too few" and too_few_or_many(6, 5) == "1 too many"
    assert too_few_or_many(5, 5) == ""
    need_tokens("A 1 2".split(), 3, "A has 2 fields")
    assert (
        problem(need_tokens, "A 1".split(), 3, "A has 2 fields")
        == "A has 2 fields, so the line needs 3 tokens but has 2 (1 too few)"
    )


def test_integer_and_count_tokens():
    tok = "FLASER 3 x -2".split()
    assert integer_token(tok, 1, "beam count") == 3 and integer_token(tok, 3, "offset") == -2
    assert problem(integer_token, tok, 2, "beam count") == "FLASER: beam count 'x' (token 3) is not an integer"
    assert (
        problem(integer_token, tok, 4, "beam count") == "FLASER: the line ends before the beam count (truncated line)"
    )
    assert count_token(tok, 1, "beam count") == 3
    assert problem(count_token, tok, 3, "beam count") == "FLASER: beam count is negative (-2)"


def test_number_tokens_name_the_token_that_is_not_a_number():
    tok = "ODOM 1 nan far".split()
    np.testing.assert_array_equal(number_tokens(tok, 1, 3), [1.0, np.nan])
    assert problem(number_tokens, tok, 1, 4) == "ODOM: token 4 is 'far', not a number (non-numeric)"
    assert problem(finite_number_tokens, tok, 1, 3) == "ODOM: token 3 is 'nan', not a finite number"
    assert (
        problem(finite_number_tokens, "1 2 inf".split(), 0, 3, record="node pose")
        == "node pose: token 3 is 'inf', not a finite number"
    )


@pytest.mark.parametrize("value, kind", [("nan", "not finite"), ("1e39", "not finite"), ("-0.5", "negative")])
def test_range_tokens_are_float32_finite_and_non_negative(value, kind):
    ranges = range_tokens("L 2 1.5 81.83 7".split(), 2, 2)
    assert ranges.dtype == np.float32 and ranges.tolist() == [1.5, np.float32(81.83)]
    assert (
        problem(range_tokens, f"L 3 1 2 {value}".split(), 2, 3)
        == f"L: range of beam 2 (0-based) is {value!r}, {kind}; ranges must be finite and >= 0"
    )


# ---------------------------------------------------------------- number syntax


@pytest.mark.parametrize("token", ["1_000", "\u0661\u0662\u0663", "\uff11", "0x1p3", "+-1", "1e", ".", "1,5"])
def test_a_number_token_is_an_ascii_decimal_not_what_float_takes(token):
    # float() takes "1_000" and other scripts' digits; the log formats do not
    assert text_lines.parse_number(token) is None
    tok = ["ODOM", "1", token]
    assert problem(finite_number_tokens, tok, 1, 3) == f"ODOM: token 3 is {token!r}, not a number (non-numeric)"
    assert problem(range_tokens, ["L", token], 1, 1).startswith("L: token 2")


@pytest.mark.parametrize("token, value", [("1e5", 1e5), ("+.5", 0.5), ("-0", 0.0), ("1.", 1.0), ("-1.5E-03", -1.5e-3)])
def test_decimal_forms_are_numbers(token, value):
    assert text_lines.parse_number(token) == value
    assert finite_number_tokens(["R", token], 1, 2).tolist() == [value]


@pytest.mark.parametrize("token", ["nan", "-Infinity", "1e309"])
def test_non_finite_numbers_are_named_as_such(token):
    assert problem(finite_number_tokens, ["R", token], 1, 2) == f"R: token 2 is {token!r}, not a finite number"


@pytest.mark.parametrize(
    "token, kind",
    [("1_0", "not an integer"), ("\u0661", "not an integer"), ("9" * 20, "out of the 64-bit range")],
)
def test_an_integer_token_is_ascii_digits_within_64_bits(token, kind):
    # int() takes "1_0" and "\u0661"; an id of 20 digits overflows the int64 columns
    assert text_lines.parse_integer(token) is None
    assert (
        problem(integer_token, ["FLASER", token], 1, "beam count")
        == f"FLASER: beam count {token!r} (token 2) is {kind}"
    )
    assert text_lines.parse_integer("+7") == 7 and text_lines.parse_integer(str(-(2**63))) == -(2**63)
