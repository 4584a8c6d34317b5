"""What the fuzz suite (`tests/test_fuzz_readers.py`) feeds the readers.

Seeds: the small valid inputs of the readers' own tests (CARMEN, DP-SLAM,
g2o, MRCLAM's tiny folder, a Vicon CSV, dataset.yaml), never the real data.
Strategies: `mutated` breaks a seed the ways real files break (truncated,
swapped, duplicated or reversed lines and stamps, bad number tokens, huge
lines, non-UTF-8 bytes, CR/LF mixes, gzip, empty files); `nasty_yaml` adds
what only YAML can do (aliases, deep nesting, impossible dates).
`hard_deadline` stops an example that hangs, which hypothesis's deadline
only reports once the example has finished.
"""

from __future__ import annotations

import gzip
import signal
from collections.abc import Callable, Sequence
from contextlib import contextmanager

from hypothesis import strategies as st

# Tokens a number field may be given: what Python's float() or int() takes
# but a log format does not, overflow, non-finite spellings, junk.
NASTY_TOKENS = (
    "nan",
    "NaN",
    "-nan",
    "inf",
    "-inf",
    "+inf",
    "infinity",
    "-Infinity",
    "1e308",
    "-1e308",
    "1.7976931348623157e308",
    "1e309",
    "-1e400",
    "1e-400",
    "5e-324",
    "0x1p3",
    "0X1.8P1",
    "1_000",
    "1_0",
    "+-1",
    "--1",
    "1e",
    "e5",
    ".",
    "-",
    "1.5.2",
    "1,5",
    "1e+-5",
    "0b101",
    "0o17",
    "\u0661\u0662\u0663",  # Arabic-Indic digits: float() takes them
    "\uff11",  # fullwidth 1
    "1\x00",
    "9" * 400,
    "-" + "9" * 30,
    "+1",
    "-0",
    "1.",
    ".5",
    "1e5",
    "0",
    "99999999999999999999",
    "2147483648",
    "\ufffd",
)


# ---------------------------------------------------------------- seeds


def carmen_odom(t: float, x: float = 0.0) -> str:
    return f"ODOM {x} 0 0 0.1 0.2 0 {t} host {t}"


def carmen_flaser(t: float, ranges=(1.0, 2.0, 3.0), kind: str = "FLASER") -> str:
    return f"{kind} {len(ranges)} {' '.join(map(str, ranges))} 1 2 3 4 5 6 {t} host {t}"


def carmen_truepos(t: float) -> str:
    return f"TRUEPOS 1 2 3 4 5 6 {t} host {t}"


def carmen_robotlaser(t: float) -> str:
    return (
        "ROBOTLASER1 0 -1.5708 3.14159 0.0174533 81.9 0.01 0 3 1.0 2.0 3.0 "
        f"2 10 20 0.1 0.2 0.3 1.1 1.2 1.3 0.5 0.1 0.2 0.3 0.4 {t} host {t}"
    )


CARMEN_SEED = (
    "# CARMEN Logfile",
    "# message_name [message contents] ipc_timestamp ipc_hostname logger_timestamp",
    "PARAM robot_front_laser_max 50 0.5 host 0.0",
    carmen_odom(1.0),
    carmen_flaser(1.1),
    carmen_truepos(1.15),
    "NEFF 10",
    carmen_robotlaser(1.2),
    carmen_flaser(1.25, (4.0, 5.0), kind="RLASER"),
    carmen_odom(2.0, x=0.5),
    carmen_flaser(2.1, (1.5, 2.5, 3.5)),
    carmen_truepos(2.15),
    carmen_robotlaser(2.2),
    "",
    carmen_odom(3.0, x=1.0),
    carmen_flaser(3.1, (1.25, 2.25, 81.83)),
    carmen_truepos(3.15),
    "SYNC x 3.2 host 3.2",
)


def carmen_stamp(tokens: list[str]) -> int | None:
    """Index of the ipc_timestamp of a CARMEN record (third from the end)."""
    known = ("ODOM", "FLASER", "RLASER", "TRUEPOS", "ROBOTLASER1")
    return len(tokens) - 3 if tokens and tokens[0] in known and len(tokens) >= 4 else None


DPSLAM_BEAMS = 181


def _dpslam_laser(scale: float) -> str:
    return "Laser 181 " + " ".join(f"{1.0 + scale * (k % 7) / 10:.3f}" for k in range(DPSLAM_BEAMS)) + " "


DPSLAM_SEED = (
    "Odometry 0.0 1.5 0.25 ",
    _dpslam_laser(0.0),
    "Odometry 0.1 1.5 0.26 ",
    _dpslam_laser(1.0),
    "Odometry 0.2 1.6 0.27 ",
    _dpslam_laser(2.0),
)

G2O_SEED = (
    "# a comment",
    "VERTEX_SE2 0 0 0 0",
    "VERTEX_SE2 1 1.0 0.1 0.2",
    "VERTEX_SE2 2 2.0 0.2 0.4",
    "",
    "EDGE_SE2 0 1 1.0 0.1 0.2 10 1 2 20 3 30",
    "EDGE_SE2 1 2 1.0 0.1 0.2 10 0 0 10 0 10",
    "EDGE_SE2 2 0 -2.0 -0.2 -0.4 5 0 0 5 0 5",
    "FIX 0",
)

NODE_POSES_SEED = ("0 0 0", "1.0 0.1 0.2", "2.0 0.2 0.4")

MRCLAM_HEADER = "# test data\n# (4 header lines, so data start on line 5)\n# format\n# columns\n"
# tests/test_mrclam.py's tiny folder: robots 1, 2 (barcodes 5, 14); landmarks 3, 4 (63, 81)
MRCLAM_SEED = {
    "Barcodes.dat": ("1\t5", "2\t14", "3\t63", "4\t81"),
    "Landmark_Groundtruth.dat": ("3\t1.0\t0.0\t0.001\t0.002", "4\t0.0\t2.0\t0.001\t0.002"),
    "Robot1_Odometry.dat": ("100.0\t0.1\t0.0", "100.5\t0.1\t0.2", "101.0\t0.0\t0.0"),
    "Robot1_Measurement.dat": ("100.2\t63\t1.0\t0.0", "100.2\t14\t2.0\t0.5", "100.7\t81\t2.0\t1.5"),
    "Robot1_Groundtruth.dat": ("99.5\t0.0\t0.0\t0.0", "100.5\t0.05\t0.0\t0.0"),
    "Robot2_Odometry.dat": ("100.1\t0.0\t0.1", "100.6\t0.0\t0.1"),
    "Robot2_Measurement.dat": ("100.3\t5\t2.0\t3.0",),
    "Robot2_Groundtruth.dat": ("99.8\t2.0\t0.0\t3.1", "100.8\t2.0\t0.0\t3.2"),
}


def mrclam_lines(name: str) -> tuple[str, ...]:
    """The seed file `name` as lines, its 4 header lines included."""
    return tuple(MRCLAM_HEADER.splitlines()) + MRCLAM_SEED[name]


VICON_SEED = (
    "Objects",
    "100",
    ",,Global Angle robot1:robot1,,,,,,Global Angle robot2:robot2,,,,,",
    "Frame,Sub Frame,RX,RY,RZ,TX,TY,TZ,RX,RY,RZ,TX,TY,TZ",
    ",,rad,rad,rad,mm,mm,mm,rad,rad,rad,mm,mm,mm",
    "1,0,0,0,0.5,1000.1234,2000.5678,250,0,0,-3.1,10,20,250",
    "2,0,0,0,0.51,1001,2001,250,,,,,,",
    "3,0,0.01,0,0.52,1002,2002,250,0,0,-3.0,11,21,250",
    "5,0,0,0,0.53,1003,2003,250,0,0,-2.9,12,22,250",
)

DATASET_YAML_SEED = (
    "name: mini",
    "format: carmen",
    "description: a test log",
    "citation: >-",
    "  Nobody, a test log, 2026.",
    "sources:",
    "  - url: http://example.org/",
    "    note: where it came from",
    "robots: 2",
    "seed: 1",
    "files:",
    "  - path: radish/mini.log.gz",
    "    sha256: " + "0" * 64,
    "    url: https://example.org/mini.log.gz",
    "protocol:",
    "  scan_times: repair",
    "  split:",
    "    segments: 2",
    "    concurrent: true",
    "    boundaries: [0.0, 0.5, 1.0]",
    "  odometry:",
    "    source: simulated",
    "    noise: {a1: 0.05, a2: 0.05, a3: 0.05, a4: 0.05, min_trans: 0.01}",
    "  detections:",
    "    enabled: true",
    "    max_range: 6.0",
)

# YAML that only a YAML reader can trip over: a billion laughs, a loop, deep
# nesting, an impossible date, keys of mixed types, YAML 1.1 number forms.
NASTY_YAML = (
    "a: &a [x, x, x, x, x, x, x, x, x]\n"
    + "".join(f"{c}: &{c} [{', '.join([f'*{p}'] * 9)}]\n" for p, c in zip("abcdefgh", "bcdefghi", strict=True)),
    "protocol: &p {split: *p}\n",
    "loop: &l [*l]\n",
    "x: " + "[" * 5000 + "]" * 5000 + "\n",
    "x: " + "{a: " * 3000 + "1" + "}" * 3000 + "\n",
    "description: 2001-02-30\n",
    "description: 2001-12-14t21:59:43.10-05:00\n",
    "1: one\nzz: two\n",
    "? [1, 2]\n: x\n",
    "robots: 2.0\n",
    "robots: 0x2\n",
    "robots: 1_0\n",
    "robots: true\n",
    "seed: 1.5\n",
    "seed: 99999999999999999999999999\n",
    "protocol: {split: {segments: 2.0}}\n",
    "protocol: {scan_rate_hz: 1e400}\n",
    "protocol: {scan_rate_hz: .NaN}\n",
    "protocol: {time_rate_hz: 1e-320}\n",
    "name: !!python/object/apply:os.system [true]\n",
    "citation: !!binary aGVsbG8gd29ybGQ=\n",
    "files: [{path: a, path: b}]\n",
    "name: mini\nname: other\n",
    "%YAML 1.2\n---\nname: mini\n",
    "--- \nname: mini\n---\nname: two\n",
    "\tname: mini\n",
    "name: 'mini\n",
)


# ---------------------------------------------------------------- mutations


def _index(draw, n: int) -> int:
    return draw(st.integers(0, max(n - 1, 0)))


# float() and int() read these; a number token in a log must not be one
PYTHON_ONLY = ("1_000", "1_0", "\u0661\u0662\u0663", "\uff11")


def _token(draw) -> str:
    return draw(
        st.one_of(
            st.sampled_from(NASTY_TOKENS),
            st.sampled_from(NASTY_TOKENS),
            st.sampled_from(PYTHON_ONLY),
            st.text(max_size=6),
            st.floats(allow_nan=True, allow_infinity=True).map(repr),
            st.integers(-(10**20), 10**20).map(str),
        )
    )


class _Line:
    """Line-level mutations; each returns the new list of lines."""

    def __init__(self, draw, sep: str | None, stamp: Callable[[list[str]], int | None] | None):
        self.draw, self.sep, self.stamp = draw, sep, stamp

    def split(self, line: str) -> list[str]:
        return line.split(self.sep) if self.sep else line.split()

    def join(self, tokens: list[str]) -> str:
        return (self.sep or " ").join(tokens)

    def _pick(self, lines: list[str]) -> int:
        return _index(self.draw, len(lines))

    def token(self, lines: list[str]) -> list[str]:
        i = self._pick(lines)
        tok = self.split(lines[i])
        if tok:
            tok[_index(self.draw, len(tok))] = _token(self.draw)
        lines[i] = self.join(tok)
        return lines

    def column(self, lines: list[str]) -> list[str]:
        """One value in the same column of every line (a whole stream at 1e308)."""
        j, value = self.draw(st.integers(0, 5)), _token(self.draw)
        for i, line in enumerate(lines):
            tok = self.split(line)
            if j < len(tok) and not tok[0].startswith("#"):
                tok[j] = value
                lines[i] = self.join(tok)
        return lines

    def drop_token(self, lines: list[str]) -> list[str]:
        i = self._pick(lines)
        tok = self.split(lines[i])
        if tok:
            del tok[_index(self.draw, len(tok))]
        lines[i] = self.join(tok)
        return lines

    def add_token(self, lines: list[str]) -> list[str]:
        i = self._pick(lines)
        tok = self.split(lines[i])
        tok.insert(self.draw(st.integers(0, len(tok))), _token(self.draw))
        lines[i] = self.join(tok)
        return lines

    def delete(self, lines: list[str]) -> list[str]:
        del lines[self._pick(lines)]
        return lines

    def duplicate(self, lines: list[str]) -> list[str]:
        i = self._pick(lines)
        lines.insert(i, lines[i])
        return lines

    def swap(self, lines: list[str]) -> list[str]:
        i, j = self._pick(lines), self._pick(lines)
        lines[i], lines[j] = lines[j], lines[i]
        return lines

    def reverse(self, lines: list[str]) -> list[str]:
        start = self._pick(lines)
        return lines[:start] + lines[start:][::-1]

    def truncate_line(self, lines: list[str]) -> list[str]:
        i = self._pick(lines)
        lines[i] = lines[i][: self.draw(st.integers(0, len(lines[i])))]
        return lines

    def long_line(self, lines: list[str]) -> list[str]:
        i = self._pick(lines)
        tok = self.split(lines[i])
        k = self.draw(st.integers(1, 3000))
        filler = tok[1:2] or ["1.0"]
        lines[i] = self.join(tok[:1] + filler * k + tok[1:])
        return lines

    def insert_text(self, lines: list[str]) -> list[str]:
        lines.insert(self.draw(st.integers(0, len(lines))), self.draw(st.text(max_size=40)))
        return lines

    def _stamped(self, lines: list[str]) -> list[int]:
        if self.stamp is None:
            return []
        return [i for i, line in enumerate(lines) if self.stamp(self.split(line)) is not None]

    def _set_stamp(self, lines: list[str], i: int, value: str) -> None:
        tok = self.split(lines[i])
        k = self.stamp(tok) if self.stamp else None
        if k is not None:
            tok[k] = value
            lines[i] = self.join(tok)

    def _get_stamp(self, lines: list[str], i: int) -> str:
        tok = self.split(lines[i])
        k = self.stamp(tok) if self.stamp else None
        return tok[k] if k is not None else "0"

    def stamp_swap(self, lines: list[str]) -> list[str]:
        rows = self._stamped(lines)
        if len(rows) >= 2:
            i, j = rows[_index(self.draw, len(rows))], rows[_index(self.draw, len(rows))]
            a, b = self._get_stamp(lines, i), self._get_stamp(lines, j)
            self._set_stamp(lines, i, b)
            self._set_stamp(lines, j, a)
        return lines

    def stamp_copy(self, lines: list[str]) -> list[str]:
        rows = self._stamped(lines)
        if len(rows) >= 2:
            i, j = rows[_index(self.draw, len(rows))], rows[_index(self.draw, len(rows))]
            self._set_stamp(lines, j, self._get_stamp(lines, i))
        return lines

    def stamps_reversed(self, lines: list[str]) -> list[str]:
        rows = self._stamped(lines)
        stamps = [self._get_stamp(lines, i) for i in rows]
        for i, value in zip(rows, reversed(stamps), strict=True):
            self._set_stamp(lines, i, value)
        return lines

    def stamp_step(self, lines: list[str]) -> list[str]:
        """A stamp nudged back or forward by a little (a 6-digit print)."""
        rows = self._stamped(lines)
        if rows:
            i = rows[_index(self.draw, len(rows))]
            try:
                value = float(self._get_stamp(lines, i))
            except ValueError:
                return lines
            step = self.draw(st.sampled_from([-1.0, -0.5, -1e-6, 0.0, 1e-6, 0.5]))
            self._set_stamp(lines, i, repr(value + step))
        return lines


# token mutations weigh most: a bad number in an otherwise good file is what
# a lenient parser lets through
LINE_OPS = (
    "token",
    "token",
    "token",
    "token",
    "column",
    "drop_token",
    "add_token",
    "delete",
    "duplicate",
    "swap",
    "reverse",
    "truncate_line",
    "long_line",
    "insert_text",
    "stamp_swap",
    "stamp_copy",
    "stamps_reversed",
    "stamp_step",
)
LINE_ENDS = ("\n", "\r\n", "\r")


def _encode(draw, lines: list[str]) -> bytes:
    ends = draw(st.sampled_from(["lf", "crlf", "cr", "mixed"]))
    parts = []
    for line in lines:
        end = {"lf": "\n", "crlf": "\r\n", "cr": "\r"}.get(ends) or draw(st.sampled_from(LINE_ENDS))
        parts.append(line + end)
    text = "".join(parts)
    if lines and draw(st.booleans()):
        text = text.rstrip("\r\n")  # no line end after the last line
    return text.encode("utf-8", "surrogatepass")


def _byte_ops(draw, data: bytes) -> bytes:
    for op in draw(st.lists(st.sampled_from(["insert", "overwrite", "cut", "bom", "latin1"]), max_size=2)):
        at = draw(st.integers(0, len(data)))
        if op == "insert":
            data = data[:at] + draw(st.binary(min_size=1, max_size=8)) + data[at:]
        elif op == "overwrite":
            chunk = draw(st.binary(min_size=1, max_size=4))
            data = data[:at] + chunk + data[at + len(chunk) :]
        elif op == "cut":
            data = data[:at]
        elif op == "bom":
            data = b"\xef\xbb\xbf" + data
        else:
            data = data[:at] + b"\xe9\xff\xfe" + data[at:]
    return data


@st.composite
def mutated(
    draw,
    seed: Sequence[str],
    *,
    sep: str | None = None,
    stamp: Callable[[list[str]], int | None] | None = None,
    gzip_ok: bool = True,
) -> bytes:
    """Bytes of `seed` (lines) broken by a few line, stamp and byte mutations,
    sometimes gzip-compressed (and then sometimes cut short); now and then
    the file is empty or random bytes instead. `sep` splits a line into
    tokens (None: whitespace); `stamp` gives the index of a line's stamp
    token, or None for a line without one."""
    kind = draw(st.sampled_from(["mutated"] * 8 + ["empty", "random"]))
    if kind == "empty":
        return b""
    if kind == "random":
        return draw(st.binary(max_size=600))
    lines = list(seed)
    ops = _Line(draw, sep, stamp)
    for name in draw(st.lists(st.sampled_from(LINE_OPS), max_size=4)):
        if lines:
            lines = getattr(ops, name)(lines)
    data = _byte_ops(draw, _encode(draw, lines))
    if gzip_ok and draw(st.integers(0, 9)) == 0:
        data = gzip.compress(data, mtime=0)
        if draw(st.booleans()):
            data = data[: draw(st.integers(0, len(data)))]
    return data


@st.composite
def nasty_yaml(draw) -> bytes:
    """A dataset.yaml: the seed mutated, or with a nasty document spliced in
    (replacing a key or appended)."""
    if draw(st.booleans()):
        return draw(mutated(DATASET_YAML_SEED, sep=" ", gzip_ok=False))
    snippet = draw(st.sampled_from(NASTY_YAML))
    key = snippet.split(":", 1)[0].strip()
    kept = [line for line in DATASET_YAML_SEED if not (line.startswith(key + ":") and draw(st.booleans()))]
    at = draw(st.sampled_from([0, len(kept)]))
    return ("\n".join(kept[:at]) + "\n" + snippet + "\n".join(kept[at:]) + "\n").encode()


# ---------------------------------------------------------------- hangs


class Hang(Exception):
    """An example ran past `hard_deadline`."""


@contextmanager
def hard_deadline(seconds: float):
    """Raise `Hang` in the main thread if the block runs longer than
    `seconds` (SIGALRM; a no-op where there is none)."""
    if not hasattr(signal, "setitimer"):
        yield
        return

    def stop(signum, frame):
        raise Hang(f"still running after {seconds} s")

    previous = signal.signal(signal.SIGALRM, stop)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
