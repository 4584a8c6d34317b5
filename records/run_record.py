"""The record of one run, and of its evaluation: writers and readers.

A run folder (`results/runs/<dataset>/<method>/seed<k>/`) holds, besides the
estimate MCAP (`estimates.write_trajectories`):

- `maps.npz`: the method's maps, arrays
  `grid` (int8 rows x cols: 1 occupied, 0 free, -1 unknown),
  `grid_origin` (x, y of cell (0, 0)'s lower-left corner), `grid_resolution`
  (metres per cell, a scalar); `landmark_id` (N,) and `landmark_xy` (N, 2);
  and per landmark snapshot k = 0, 1, ...: `history<k>_t` (a scalar),
  `history<k>_id` (M,), `history<k>_xy` (M, 2). Each group is all there
  or absent.
- `run.json`: what ran and how (`RUN_SCHEMA`); written last, so that its
  presence marks a complete run.

The evaluation of a run (`results/eval/<dataset>/<method>/seed<k>.json`)
follows `EVALUATION_SCHEMA`.

Writers write atomically (`atomic.atomic_file`) and refuse a record that
does not follow its schema (a bug in the caller). Readers validate: a
missing file raises MissingFileError, a cut or garbage file, a schema
violation, a damaged archive or an array of the wrong shape or type raises
FormatError naming the file and the problem.
"""

from __future__ import annotations

import io
import json
import math
import re
import struct
import zipfile
import zlib
from collections.abc import Sequence
from pathlib import Path

import jsonschema
import numpy as np

from mrslam.core.streams import GridMap, LandmarkMap

from .atomic import atomic_file
from .errors import DataError, FormatError, MissingFileError

_NAME = {"type": "string", "minLength": 1}
_NUMBER = {"type": "number"}
_STRINGS = {"type": "array", "items": {"type": "string"}}
# the realisation of the data the dataset's MCAP holds (1 when absent)
_REALISATION = {"type": "integer"}
STATUS = ("ok", "not_applicable")

RUN_SCHEMA = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "run.json",
    "type": "object",
    "required": ["status", "dataset", "method", "seed"],
    "properties": {
        "status": {"enum": list(STATUS)},
        "dataset": _NAME,
        "method": _NAME,
        "seed": {"type": "integer"},
        "realisation": _REALISATION,
        "reason": {"type": "string"},
        "frame": {"enum": ["common", "per_robot"]},
        "frame_origin": {"type": ["string", "null"]},
        "merges": {
            "type": "array",
            "items": {
                "type": "object",
                "required": ["robot", "t", "start_in_common", "via"],
                "properties": {
                    "robot": _NAME,
                    "t": _NUMBER,
                    "start_in_common": {"type": "array", "items": _NUMBER, "minItems": 3, "maxItems": 3},
                    "via": {"type": "string"},
                },
            },
        },
        "labels": _STRINGS,
        "notes": _STRINGS,
        "landmark_origin": {"type": "object", "additionalProperties": {"type": "string"}},
        # wall seconds, and every thread's CPU seconds, both net of compilation
        "timing": {"type": "object", "required": ["total_s", "jit_compile_s"], "additionalProperties": _NUMBER},
        "cpu_timing": {"type": "object", "required": ["total_s"], "additionalProperties": _NUMBER},
        # carved phase -> the phase whose work it completes
        "deferred": {"type": "object", "additionalProperties": {"type": "string"}},
        "memory": {"type": "object", "required": ["peak_rss_mb", "rss_before_run_mb"], "additionalProperties": _NUMBER},
        "machine": {"type": "object", "additionalProperties": {"type": "string"}},
        # an external method's run: the results imported, not a run timed here
        "external": {
            "type": "object",
            "required": ["source", "folder", "files"],
            "properties": {
                "source": {"type": "string"},
                "folder": {"type": "string"},
                "files": {
                    "type": "array",
                    "items": {
                        "type": "object",
                        "required": ["path", "sha256"],
                        "properties": {"path": {"type": "string"}, "sha256": {"type": "string"}},
                    },
                },
            },
        },
    },
    "if": {"properties": {"status": {"const": "ok"}}},
    # frame_origin, labels, notes, landmark_origin: optional, the evaluation
    # says what it cannot measure without them; timing and memory are
    # measured for the methods run here, not for imported results
    "then": {
        "required": ["frame", "merges"],
        "if": {"required": ["external"]},
        "else": {"required": ["timing", "cpu_timing", "memory"]},
    },
    "else": {"required": ["reason"]},
}

EVALUATION_SCHEMA = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "evaluation",
    "type": "object",
    "required": ["dataset", "method", "seed", "status", "metrics", "unavailable", "labels"],
    "properties": {
        "dataset": _NAME,
        "method": _NAME,
        "seed": {"type": "integer"},
        "realisation": _REALISATION,
        "status": {"enum": list(STATUS)},
        "reason": {"type": "string"},
        # a metric that cannot be computed is null, with its reason under `unavailable`
        "metrics": {"type": "object", "additionalProperties": {"type": ["number", "null"]}},
        "unavailable": {"type": "object", "additionalProperties": {"type": "string"}},
        "labels": _STRINGS,
        # which of the dataset's robots the result covers (absent for a run that failed)
        "robots": {
            "type": "object",
            "required": ["dataset", "in_result", "left_out", "frame"],
            "properties": {
                "dataset": _STRINGS,
                "in_result": _STRINGS,
                "left_out": _STRINGS,
                # in the result and with ground truth: the robots its metrics cover
                "evaluated": _STRINGS,
                "frame": _NAME,
            },
        },
    },
}


# ---------------------------------------------------------------------------
# JSON records


def _schema_problem(data, schema: dict) -> str | None:
    """The first violation of `schema` (the shallowest), naming the key."""
    # a key's own violation (a bad status) explains more than what the if/then/else
    # branch it selects then requires of the other keys
    errors = sorted(
        jsonschema.Draft202012Validator(schema).iter_errors(data),
        key=lambda e: (
            list(e.schema_path)[:1] in (["then"], ["else"]),
            len(e.absolute_path),
            list(map(str, e.absolute_path)),
        ),
    )
    if not errors:
        return None
    err = errors[0]
    path = [str(k) for k in err.absolute_path]
    if err.validator == "required":
        missing = [k for k in err.validator_value if k not in err.instance]
        return f"missing required key {'.'.join(path + missing[:1])!r}"
    message = err.message if len(err.message) <= 160 else err.message[:157] + "..."  # quotes the value
    return f"key {'.'.join(path) or '<top level>'!r}: {message}"


def strict_json(data, **dumps_options) -> str:
    """JSON text without NaN or Infinity, which are not JSON (Python writes
    them unless told not to; strict readers refuse them): ValueError naming
    the key of a non-finite number instead."""
    try:
        return json.dumps(data, allow_nan=False, **dumps_options)
    except ValueError:
        raise ValueError(f"key {_nonfinite_key(data)!r} is not a finite number: JSON cannot hold it") from None


def _nonfinite_key(data, prefix: str = "") -> str | None:
    items = data.items() if isinstance(data, dict) else enumerate(data) if isinstance(data, (list, tuple)) else ()
    for k, v in items:
        key = f"{prefix}.{k}" if prefix else str(k)
        if isinstance(v, float) and not math.isfinite(v):
            return key
        found = _nonfinite_key(v, key)
        if found is not None:
            return found
    return None


def strict_loads(text: str):
    """`json.loads` refusing NaN and Infinity (ValueError naming which)."""

    def refuse(token: str):
        raise ValueError(f"{token} is not JSON (a number must be finite)")

    return json.loads(text, parse_constant=refuse)


def _write_json(path: str | Path, data: dict, schema: dict) -> Path:
    text = strict_json(data, indent=2, sort_keys=True)
    # checked as a reader will see it (tuples become lists, numpy floats floats)
    problem = _schema_problem(json.loads(text), schema)
    if problem is not None:
        raise ValueError(f"{schema['title']} record for {path} does not follow its schema: {problem}")
    with atomic_file(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def _read_json(path: str | Path, schema: dict) -> dict:
    path = Path(path)
    what = schema["title"]
    if not path.is_file():
        raise MissingFileError(path, f"no such file (the {what} record)")
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise FormatError(path, f"not UTF-8 text (byte {exc.start}); not a {what} record") from None
    except OSError as exc:
        raise DataError(path, f"cannot read the file ({exc.strerror})") from None
    if not text.strip():
        raise FormatError(path, f"empty file, not a {what} record")
    try:
        data = strict_loads(text)
    except json.JSONDecodeError as exc:
        raise FormatError(
            path, f"not valid JSON ({exc.msg}, column {exc.colno}; cut short?)", line=exc.lineno
        ) from None
    except ValueError as exc:  # NaN or Infinity
        raise FormatError(path, f"not valid JSON: {exc}") from None
    problem = _schema_problem(data, schema)
    if problem is not None:
        raise FormatError(path, f"not a valid {what} record: {problem}")
    return data


def write_run_info(path: str | Path, info: dict) -> Path:
    """`run.json`, atomically."""
    return _write_json(path, info, RUN_SCHEMA)


def read_run_info(path: str | Path) -> dict:
    """`run.json`, validated against `RUN_SCHEMA`."""
    return _read_json(path, RUN_SCHEMA)


def write_evaluation(path: str | Path, evaluation: dict) -> Path:
    """An evaluation JSON, atomically."""
    return _write_json(path, evaluation, EVALUATION_SCHEMA)


def read_evaluation(path: str | Path) -> dict:
    """An evaluation JSON, validated against `EVALUATION_SCHEMA`."""
    return _read_json(path, EVALUATION_SCHEMA)


# ---------------------------------------------------------------------------
# maps.npz

GRID = ("grid", "grid_origin", "grid_resolution")
LANDMARKS = ("landmark_id", "landmark_xy")
HISTORY = re.compile(r"^history(\d+)_(t|id|xy)$")


def write_maps(
    path: str | Path,
    grid_map: GridMap | None,
    landmarks: LandmarkMap | None,
    landmark_history: Sequence[tuple[float, LandmarkMap]] = (),
) -> Path:
    """A method's maps as `maps.npz` (layout: module doc), atomically."""
    arrays: dict[str, np.ndarray] = {}
    if grid_map is not None:
        arrays |= {
            "grid": np.asarray(grid_map.occupancy, dtype=np.int8),
            "grid_origin": np.asarray(grid_map.origin, dtype=np.float64),
            "grid_resolution": np.asarray(grid_map.resolution, dtype=np.float64),
        }
    if landmarks is not None:
        arrays |= {
            "landmark_id": np.asarray(landmarks.landmark_id, dtype=np.int64),
            "landmark_xy": np.asarray(landmarks.xy, dtype=np.float64),
        }
    for k, (t, lm) in enumerate(landmark_history):
        arrays |= {
            f"history{k}_t": np.asarray(t, dtype=np.float64),
            f"history{k}_id": np.asarray(lm.landmark_id, dtype=np.int64),
            f"history{k}_xy": np.asarray(lm.xy, dtype=np.float64),
        }
    with atomic_file(path) as tmp, open(tmp, "wb") as f:
        np.savez_compressed(f, **arrays)  # type: ignore[arg-type]  # mypy: a key might be "allow_pickle"
    return Path(path)


def _declared_members(raw: bytes) -> int | None:
    """The member count the end-of-central-directory record declares (None
    when there is no such record where numpy puts it, at the very end)."""
    eocd = len(raw) - 22
    if eocd < 0 or raw[eocd : eocd + 4] != b"PK\x05\x06":
        return None
    (count,) = struct.unpack_from("<H", raw, eocd + 10)
    locator = eocd - 20
    if count == 0xFFFF and locator >= 0 and raw[locator : locator + 4] == b"PK\x06\x07":
        (at,) = struct.unpack_from("<Q", raw, locator + 8)
        if raw[at : at + 4] == b"PK\x06\x06" and at + 40 <= len(raw):
            (count,) = struct.unpack_from("<Q", raw, at + 32)
    return count


def _load_arrays(path: Path) -> dict[str, np.ndarray]:
    """Every array of the archive, each member read whole so that zipfile
    checks its CRC."""
    if not path.is_file():
        raise MissingFileError(path, "no such file (the maps archive)")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise DataError(path, f"cannot read the file ({exc.strerror})") from None
    arrays = {}
    try:
        with zipfile.ZipFile(io.BytesIO(raw)) as zf:
            members = zf.infolist()
            # zipfile reads the directory by its byte size, not its member
            # count: a damaged entry can hide the entries after it
            declared = _declared_members(raw)
            if declared != len(members):
                raise FormatError(
                    path, f"the archive's directory is damaged ({len(members)} members readable, {declared} declared)"
                )
            for member in members:
                name = member.filename
                if not name.endswith(".npy"):
                    raise FormatError(path, f"archive member {name!r} is not a .npy array")
                if member.flag_bits & 0x1:  # zipfile would ask for a password
                    raise FormatError(path, f"archive member {name!r} is marked encrypted")
                if member.compress_type not in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED):
                    raise FormatError(
                        path,
                        f"archive member {name!r}: compression method {member.compress_type}, "
                        "which numpy does not write",
                    )
                arrays[name.removesuffix(".npy")] = np.lib.format.read_array(
                    io.BytesIO(zf.read(member)), allow_pickle=False
                )
    except (zipfile.BadZipFile, zlib.error, EOFError, ValueError, NotImplementedError) as exc:
        # ValueError: numpy's complaint about a .npy header or data it cannot read;
        # NotImplementedError: zipfile's, about a format version it does not know
        raise FormatError(path, f"damaged or not an .npz archive ({type(exc).__name__}: {exc})") from None
    return arrays


def _check(path: Path, arrays: dict, name: str, ndim: int, kinds: str, cols: int | None = None) -> np.ndarray:
    a = arrays[name]
    if a.ndim != ndim or a.dtype.kind not in kinds or (cols is not None and a.shape[1] != cols):
        shape = {0: "a scalar", 1: "(N,)", 2: f"(N, {cols})" if cols else "(rows, cols)"}[ndim]
        kind = {"iu": "integer", "f": "float", "fiu": "numeric"}[kinds]
        raise FormatError(path, f"array {name!r} is {a.dtype} of shape {a.shape}, expected {kind} {shape}")
    if a.dtype.kind == "f" and not np.isfinite(a).all():
        raise FormatError(path, f"array {name!r} holds values that are not finite")
    return a


def _group(path: Path, arrays: dict, names: tuple[str, ...]) -> bool:
    present = [n for n in names if n in arrays]
    if present and len(present) != len(names):
        missing = [n for n in names if n not in arrays]
        raise FormatError(path, f"array {present[0]!r} without {missing[0]!r}")
    return bool(present)


def _landmarks(path: Path, arrays: dict, ids: str, xy: str) -> LandmarkMap:
    i = _check(path, arrays, ids, 1, "iu")
    p = _check(path, arrays, xy, 2, "fiu", 2)
    if len(i) != len(p):
        raise FormatError(path, f"arrays {ids!r} and {xy!r} differ in length ({len(i)} and {len(p)})")
    return LandmarkMap(landmark_id=i, xy=p, sd=np.zeros((len(i), 2)))


def read_maps(path: str | Path) -> tuple[GridMap | None, LandmarkMap | None, list[tuple[float, LandmarkMap]]]:
    """(grid map, landmarks, landmark snapshots) from `maps.npz`, each None
    (or empty) where the run has none, after checking the layout."""
    path = Path(path)
    arrays = _load_arrays(path)
    history_ids = sorted({int(m.group(1)) for m in map(HISTORY.match, arrays) if m})
    known = set(GRID) | set(LANDMARKS) | {f"history{k}_{p}" for k in history_ids for p in ("t", "id", "xy")}
    unknown = sorted(set(arrays) - known)
    if unknown:
        raise FormatError(path, f"unexpected array {unknown[0]!r}")
    grid = None
    if _group(path, arrays, GRID):
        occ = _check(path, arrays, "grid", 2, "iu")
        if not np.isin(occ, (-1, 0, 1)).all():
            raise FormatError(path, "array 'grid' holds values other than 1 (occupied), 0 (free), -1 (unknown)")
        origin = _check(path, arrays, "grid_origin", 1, "fiu")
        res = _check(path, arrays, "grid_resolution", 0, "fiu")
        if len(origin) != 2 or not res > 0:
            raise FormatError(path, f"grid origin {origin.tolist()} or resolution {res} is not a valid grid geometry")
        grid = GridMap(occupancy=occ, origin=(float(origin[0]), float(origin[1])), resolution=float(res))
    lms = _landmarks(path, arrays, *LANDMARKS) if _group(path, arrays, LANDMARKS) else None
    if history_ids != list(range(len(history_ids))):
        raise FormatError(path, f"landmark snapshots numbered {history_ids}, expected 0 to {len(history_ids) - 1}")
    history = []
    for k in history_ids:
        names = (f"history{k}_t", f"history{k}_id", f"history{k}_xy")
        _group(path, arrays, names)
        t = _check(path, arrays, names[0], 0, "fiu")
        history.append((float(t), _landmarks(path, arrays, names[1], names[2])))
    return grid, lms, history
