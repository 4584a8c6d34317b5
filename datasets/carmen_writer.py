"""Writing CARMEN logs (`write_carmen`): ODOM, TRUEPOS, FLASER and RLASER
records in the layout `carmen.read_carmen` reads, with the PARAM lines and
comments given; the file appears whole."""

from __future__ import annotations

import gzip
from collections.abc import Callable, Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from mrslam.records.atomic import atomic_file

from .carmen import DEFAULT_HOST, DEFAULT_RANGE_MAX, CarmenLaser, CarmenOdometry, CarmenTruePos

# ---------------------------------------------------------------- writing

_KINDS: tuple[tuple[str, type[Any]], ...] = (
    ("ODOM", CarmenOdometry),
    ("TRUEPOS", CarmenTruePos),
    ("FLASER", CarmenLaser),
    ("RLASER", CarmenLaser),
)
_FORMAT_COMMENTS = {
    "ODOM": "# ODOM x y theta tv rv accel",
    "TRUEPOS": "# TRUEPOS true_x true_y true_theta odom_x odom_y odom_theta",
    "FLASER": "# FLASER num_readings [range_readings] x y theta odom_x odom_y odom_theta",
    "RLASER": "# RLASER num_readings [range_readings] x y theta odom_x odom_y odom_theta",
}


def write_carmen(
    path: str | Path,
    *,
    params: Mapping[str, object] | None = None,
    odom: CarmenOdometry | None = None,
    flaser: CarmenLaser | None = None,
    rlaser: CarmenLaser | None = None,
    truepos: CarmenTruePos | None = None,
    host: str = DEFAULT_HOST,
    comments: Iterable[str] = (),
) -> Path:
    """Write a CARMEN log atomically (gzip if `path` ends in ``.gz``).

    PARAM lines come first, then all records merged in time order (ODOM before
    TRUEPOS before FLASER before RLASER at equal times). The ``logger_timestamp``
    is written as seconds since the earliest record, as CARMEN's logger does.

    Parameters
    ----------
    path : str or Path
        Destination; it is replaced only once the whole file is written.
    params : mapping, optional
        PARAM name -> value; neither may contain whitespace.
    odom, flaser, rlaser, truepos : record, optional
        Records as `read_carmen` returns them; times must be finite and
        increase strictly, values finite, ranges >= 0.
    host : str
        The hostname token.
    comments : iterable of str
        Lines written as ``# ...`` comments after the header (e.g. provenance).

    Returns
    -------
    Path
        The written file.
    """
    path = Path(path)
    _check_word(host, "host")
    words = {str(k): str(v) for k, v in (params or {}).items()}
    for name, value in words.items():
        _check_word(name, "PARAM name")
        _check_word(value, f"PARAM {name} value")
    comments = [str(c) for c in comments]
    if any("\n" in c or "\r" in c for c in comments):
        raise ValueError("a comment must be a single line")
    given = {"ODOM": odom, "TRUEPOS": truepos, "FLASER": flaser, "RLASER": rlaser}
    tables = [(kind, rec) for kind, _ in _KINDS if (rec := given[kind]) is not None]
    for kind, rec in tables:
        _check_record(kind, rec)
    t0 = min((float(rec.t[0]) for _, rec in tables if len(rec)), default=0.0)
    _write_atomically(path, _log_lines(words, tables, host, t0, comments))
    return path


def _check_word(text: str, what: str) -> None:
    if not text or any(c.isspace() for c in text):
        raise ValueError(f"{what} {text!r} must be a non-empty token without whitespace")


def _check_record(kind: str, rec) -> None:
    expected = dict(_KINDS)[kind]
    if not isinstance(rec, expected):
        raise TypeError(f"{kind}: expected a {expected.__name__}, got {type(rec).__name__}")
    t = rec.t
    if not np.all(np.isfinite(t)):
        raise ValueError(f"{kind}: times must be finite")
    back = np.flatnonzero(np.diff(t) <= 0)
    if back.size:
        i = int(back[0]) + 1
        raise ValueError(
            f"{kind}: times must increase strictly, record {i} at {t[i]!r} "
            f"follows {t[i - 1]!r} (read_carmen would reject the file)"
        )
    for name in _value_fields(kind):
        if not np.all(np.isfinite(getattr(rec, name))):
            raise ValueError(f"{kind}: {name} must be finite")
    if kind in ("FLASER", "RLASER"):
        r = rec.ranges
        if not np.all(np.isfinite(r) & (r >= 0)):
            raise ValueError(
                f"{kind}: ranges must be finite and >= 0; write a beam with no "
                f"return as the maximum range (e.g. {DEFAULT_RANGE_MAX} m)"
            )


def _value_fields(kind: str) -> tuple[str, ...]:
    return {
        "ODOM": ("pose", "tv", "rv", "accel"),
        "TRUEPOS": ("true_pose", "odom_pose"),
        "FLASER": ("laser_pose", "odom_pose"),
        "RLASER": ("laser_pose", "odom_pose"),
    }[kind]


def _numbers(values) -> str:
    # repr is the shortest text that parses back to the same float64.
    return " ".join(map(repr, values))


def _odom_line(kind: str, rec: CarmenOdometry, i: int, host: str, t0: float) -> str:
    t = float(rec.t[i])
    assert rec.tv is not None and rec.rv is not None and rec.accel is not None  # zeros if not given
    values = rec.pose[i].tolist() + [float(rec.tv[i]), float(rec.rv[i]), float(rec.accel[i]), t]
    return f"ODOM {_numbers(values)} {host} {t - t0!r}\n"


def _truepos_line(kind: str, rec: CarmenTruePos, i: int, host: str, t0: float) -> str:
    t = float(rec.t[i])
    values = rec.true_pose[i].tolist() + rec.odom_pose[i].tolist() + [t]
    return f"TRUEPOS {_numbers(values)} {host} {t - t0!r}\n"


def _laser_line(kind: str, rec: CarmenLaser, i: int, host: str, t0: float) -> str:
    t = float(rec.t[i])
    ranges = rec.ranges[i].tolist()
    values = rec.laser_pose[i].tolist() + rec.odom_pose[i].tolist() + [t]
    return f"{kind} {len(ranges)} {'%.4f ' * len(ranges) % tuple(ranges)}{_numbers(values)} {host} {t - t0!r}\n"


_LINE_WRITERS: dict[str, Callable[..., str]] = {
    "ODOM": _odom_line,
    "TRUEPOS": _truepos_line,
    "FLASER": _laser_line,
    "RLASER": _laser_line,
}


def _log_lines(params: dict[str, str], tables: list, host: str, t0: float, comments: list[str]) -> Iterator[str]:
    yield "# CARMEN Logfile\n"
    yield "# file format is one message per line\n"
    yield "# message_name [message contents] ipc_timestamp ipc_hostname logger_timestamp\n"
    yield "# PARAM param_name param_value\n"
    for kind, _ in tables:
        yield _FORMAT_COMMENTS[kind] + "\n"
    for comment in comments:
        yield f"# {comment}\n"
    for name, value in params.items():
        yield f"PARAM {name} {value} {t0!r} {host} 0.0\n"
    if not tables:
        return
    times = np.concatenate([rec.t for _, rec in tables])
    table_of = np.concatenate([np.full(len(rec), k) for k, (_, rec) in enumerate(tables)])
    index = np.concatenate([np.arange(len(rec)) for _, rec in tables])
    for j in np.lexsort((index, table_of, times)):
        kind, rec = tables[table_of[j]]
        yield _LINE_WRITERS[kind](kind, rec, int(index[j]), host, t0)


def _write_atomically(path: Path, lines: Iterable[str]) -> None:
    with atomic_file(path) as tmp, open(tmp, "wb") as raw:
        if path.name.lower().endswith(".gz"):
            # mtime=0 keeps the output byte-identical across runs; level 6, since
            # level 9 costs far more time on scan text for hardly a smaller file
            with gzip.GzipFile(filename=path.name, mode="wb", fileobj=raw, mtime=0, compresslevel=6) as out:
                _write_chunks(out, lines)
        else:
            _write_chunks(raw, lines)


def _write_chunks(out, lines: Iterable[str], chunk: int = 1000) -> None:
    buffer: list[str] = []
    for line in lines:
        buffer.append(line)
        if len(buffer) >= chunk:
            out.write("".join(buffer).encode("utf-8"))
            buffer.clear()
    out.write("".join(buffer).encode("utf-8"))
