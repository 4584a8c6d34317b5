"""Numbered lines of a text input, the checks of their tokens, and the bad ones.

What the line-by-line readers (CARMEN, DP-SLAM, g2o, MRCLAM) share:

- `iter_lines`: ``(line number, text)`` of a plain or gzip file;
- `LineError`: a parser's problem with the line at hand, without file or
  line, which `LineErrors` adds;
- `LineErrors`: the bad lines of one file under an ``on_error`` policy:
  ``"strict"`` raises `FormatError` naming the file, the 1-based line and
  the problem at the first bad line, ``"skip"`` lists ``(line, problem)``;
- token checks that raise `LineError` naming the record, the token and the
  problem: `integer_token`, `count_token`, `need_tokens`, `number_tokens`,
  `finite_number_tokens`, `range_tokens`;
- the number syntax of the formats, `parse_number` and `parse_integer`:
  ASCII decimals with optional sign, fraction and exponent (``-1.5e+03``;
  ``nan`` and ``inf`` spelled out are read, so that the finite checks can
  name them), integers of ASCII digits within 64 bits. Python's float()
  and int() take more (``1_000``, Arabic-Indic or fullwidth digits), which
  no log writer prints: such a token is not a number.
"""

from __future__ import annotations

import gzip
import io
import re
import zlib
from collections import Counter
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from mrslam.records.errors import FormatError, MissingFileError

ON_ERROR = ("strict", "skip")
TRUNCATED = "; the file ends inside this line (truncated)"

_GZIP_MAGIC = b"\x1f\x8b"
# Bounds on what a text input may expand to (docs/bad-input.md, "Bad input"): a log
# line of a thousand beams is about 10 kB, the largest log here 0.2 GB.
MAX_LINE_CHARS = 1 << 20
MAX_TOTAL_CHARS = 16 << 30


# [0-9], not \d, which takes every script's digits; no alternative overlaps
# another, so a long bad token fails in linear time
_DECIMAL = r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?"
DECIMAL = re.compile(_DECIMAL)
_DECIMALS = re.compile(f"{_DECIMAL}(?: {_DECIMAL})*")  # a row's tokens joined by spaces: one check
# how writers print non-finite values; read as such, so that the error says so
_NON_FINITE = re.compile(r"[+-]?(?:nan|inf|infinity)", re.IGNORECASE)
_INTEGER = re.compile(r"[+-]?[0-9]+")
_INT64 = (-(2**63), 2**63 - 1)


# ---------------------------------------------------------------- numbers


def parse_number(token: str) -> float | None:
    """`token` as a float if it is a number in the formats' syntax (NaN and
    infinity spelled out included), else None."""
    if DECIMAL.fullmatch(token) or _NON_FINITE.fullmatch(token):
        return float(token)
    return None


def parse_integer(token: str) -> int | None:
    """`token` as an int if it is ASCII digits with an optional sign and
    fits in 64 bits, else None."""
    if not _INTEGER.fullmatch(token):
        return None
    value = int(token)
    return value if _INT64[0] <= value <= _INT64[1] else None


# ---------------------------------------------------------------- lines


def _open_text(path: Path) -> io.TextIOBase:
    with open(path, "rb") as f:
        is_gzip = f.read(2) == _GZIP_MAGIC
    # Undecodable bytes must still reach the parser, which names the line.
    if is_gzip:
        return io.TextIOWrapper(gzip.open(path, "rb"), encoding="utf-8", errors="replace")
    return open(path, encoding="utf-8", errors="replace")


def iter_lines(path: str | Path) -> Iterator[tuple[int, str]]:
    """Yield ``(line_number, text)`` of a plain or gzip (by magic bytes) file,
    each text with its line end.

    Raises `MissingFileError` if the file is missing and `FormatError` naming
    the last complete line if the gzip stream is truncated or corrupt.
    """
    path = Path(path)
    if not path.exists():
        raise MissingFileError(path, "file not found")
    if not path.is_file():
        raise MissingFileError(path, "not a regular file")
    with _open_text(path) as f:
        lineno = total = 0
        try:
            while text := f.readline(MAX_LINE_CHARS + 2):  # room for the line end
                lineno += 1
                total += len(text)
                if len(text.rstrip("\r\n")) > MAX_LINE_CHARS:
                    raise FormatError(path, f"line longer than {MAX_LINE_CHARS} characters", line=lineno)
                if total > MAX_TOTAL_CHARS:
                    raise FormatError(path, f"input over {MAX_TOTAL_CHARS} characters (decompressed)", line=lineno)
                yield lineno, text
        except (EOFError, gzip.BadGzipFile, zlib.error) as exc:
            raise FormatError(
                path, f"gzip data is truncated or corrupt after line {lineno}, the last complete line ({exc})"
            ) from exc


# ---------------------------------------------------------------- bad lines


class LineError(Exception):
    """A problem with the line being parsed; `LineErrors` adds file and line."""


def check_on_error(on_error: str) -> None:
    """ValueError unless `on_error` is one of `ON_ERROR`."""
    if on_error not in ON_ERROR:
        raise ValueError(f"on_error must be 'strict' or 'skip', got {on_error!r}")


class LineErrors:
    """The bad lines of one file, handled per the ``on_error`` policy.

    ``add(line, problem)`` raises `FormatError` (``"strict"``) or appends
    ``(line, problem)`` to `bad_lines` and counts it in ``tally[key]``, if
    a tally is given (``"skip"``). ``with errors.on_line(line, text):``
    around the parse of one line turns a `LineError` raised in it into
    ``add``.
    """

    def __init__(
        self, path: str | Path | None, on_error: str = "strict", *, tally: Counter | None = None, key: str = "<bad>"
    ):
        check_on_error(on_error)
        self.path = path
        self.strict = on_error == "strict"
        self.bad_lines: list[tuple[int, str]] = []
        self.tally, self.key = tally, key
        self._line = 0
        self._text: str | None = None

    def __len__(self) -> int:
        return len(self.bad_lines)

    def add(self, line: int, problem: str) -> None:
        """Report `problem` on 1-based `line` per the policy."""
        if self.strict:
            raise FormatError(self.path, problem, line=line) from None
        self.bad_lines.append((line, problem))
        if self.tally is not None:
            self.tally[self.key] += 1

    def on_line(self, line: int, text: str | None = None) -> LineErrors:
        """Context for parsing `line`; `text`, the line as read, tells
        whether the file ends inside it (no line end), which the problem
        then says. One line at a time: the context is not reentrant."""
        self._line, self._text = line, text
        return self

    def __enter__(self) -> LineErrors:
        return self

    def __exit__(self, kind, exc, tb) -> bool:
        if kind is None or not issubclass(kind, LineError):
            return False
        problem = str(exc)
        if self._text is not None and not self._text.endswith("\n"):
            problem += TRUNCATED
        self.add(self._line, problem)
        return True


# ---------------------------------------------------------------- tokens
#
# `tok` is a line split at whitespace; indices are 0-based, messages count
# tokens from 1 and name the record by its first token unless told.


def too_few_or_many(have: int, want: int) -> str:
    """``"3 too few"`` or ``"2 too many"`` (empty when they agree)."""
    if have < want:
        return f"{want - have} too few"
    return f"{have - want} too many" if have > want else ""


def need_tokens(tok: list[str], want: int, layout: str) -> None:
    """The line has exactly `want` tokens; `layout` says why."""
    if len(tok) != want:
        raise LineError(
            f"{layout}, so the line needs {want} tokens but has {len(tok)} ({too_few_or_many(len(tok), want)})"
        )


def integer_token(tok: list[str], i: int, what: str) -> int:
    """Token `i` as an integer; `what` names it (e.g. "beam count")."""
    if i >= len(tok):
        raise LineError(f"{tok[0]}: the line ends before the {what} (truncated line)")
    value = parse_integer(tok[i])
    if value is None:
        kind = "out of the 64-bit range" if _INTEGER.fullmatch(tok[i]) else "not an integer"
        raise LineError(f"{tok[0]}: {what} {tok[i]!r} (token {i + 1}) is {kind}")
    return value


def count_token(tok: list[str], i: int, what: str) -> int:
    """Token `i` as an integer >= 0."""
    value = integer_token(tok, i, what)
    if value < 0:
        raise LineError(f"{tok[0]}: {what} is negative ({value})")
    return value


def _number(tok: list[str], i: int, record: str) -> float:
    value = parse_number(tok[i])
    if value is None:
        raise LineError(f"{record}: token {i + 1} is {tok[i]!r}, not a number (non-numeric)")
    return value


def number_tokens(tok: list[str], start: int, stop: int, *, record: str | None = None) -> np.ndarray:
    """Tokens ``start:stop`` as float64 (inf and NaN included)."""
    words = tok[start:stop]
    if _DECIMALS.fullmatch(" ".join(words)):
        return np.array(words, dtype=np.float64)
    # the slow path for spelled-out non-finite values, and to name the bad token
    record = tok[0] if record is None else record
    return np.array([_number(tok, i, record) for i in range(start, start + len(words))], dtype=np.float64)


def finite_number_tokens(tok: list[str], start: int, stop: int, *, record: str | None = None) -> np.ndarray:
    """Tokens ``start:stop`` as finite float64."""
    values = number_tokens(tok, start, stop, record=record)
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        i = start + int(bad[0])
        record = tok[0] if record is None else record
        raise LineError(f"{record}: token {i + 1} is {tok[i]!r}, not a finite number")
    return values


def range_tokens(tok: list[str], start: int, n: int) -> np.ndarray:
    """The `n` range readings from token `start`, float32, finite and >= 0."""
    values = number_tokens(tok, start, start + n)
    # Checked after the cast: 1e39 is finite as float64 but inf as float32.
    with np.errstate(over="ignore"):
        ranges = values.astype(np.float32)
    bad = np.flatnonzero(~(np.isfinite(ranges) & (ranges >= 0)))
    if bad.size:
        i = int(bad[0])
        kind = "negative" if ranges[i] < 0 else "not finite"
        raise LineError(
            f"{tok[0]}: range of beam {i} (0-based) is {tok[start + i]!r}, {kind}; ranges must be finite and >= 0"
        )
    return ranges
