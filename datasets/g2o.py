"""2-D pose graphs in g2o's text format, and node ground-truth tables.

Records read (one per line, whitespace separated; blank lines and ``#``
lines are ignored):

- ``VERTEX_SE2 id x y theta``
- ``EDGE_SE2 from to dx dy dtheta I11 I12 I13 I22 I23 I33``: the measured
  pose of `to` in the frame of `from`, and the upper triangle of its 3x3
  information matrix (row by row), in (x, y, theta) order;
- ``FIX id``: the vertex is held fixed.

Anything else (3-D records, landmarks, parameters) is a `FormatError`, as is
a wrong field count, a non-number, a non-finite value, an information matrix
that is not symmetric positive definite, a duplicate vertex, a self-loop or
an edge (or FIX) naming a vertex the file does not define: a silently
dropped edge would change the optimum without a trace.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Iterable

import numpy as np

from mrslam.core.pose_graph import PoseGraph2D

from .errors import FormatError, MissingFileError

_FIELDS = {"VERTEX_SE2": 5, "EDGE_SE2": 12, "FIX": 2}
_UPPER = np.triu_indices(3)


def _numbers(tokens: list[str], source, line: int, what: str) -> list[float]:
    try:
        values = [float(v) for v in tokens]
    except ValueError:
        raise FormatError(source, f"{what}: expected numbers, got {' '.join(tokens)!r}", line) from None
    if not all(map(math.isfinite, values)):
        raise FormatError(source, f"{what}: non-finite value in {' '.join(tokens)!r}", line)
    return values


def _vertex_id(token: str, source, line: int, what: str) -> int:
    try:
        return int(token)
    except ValueError:
        raise FormatError(source, f"{what}: vertex id {token!r} is not an integer", line) from None


def _information(upper: np.ndarray, lines: list[int], source) -> np.ndarray:
    """(M, 3, 3) symmetric matrices from upper triangles (M, 6), checked
    positive definite all at once (one file has thousands of edges)."""
    info = np.zeros((len(upper), 3, 3))
    info[:, _UPPER[0], _UPPER[1]] = upper
    info[:, _UPPER[1], _UPPER[0]] = upper
    if len(info):
        bad = np.flatnonzero(np.linalg.eigvalsh(info)[:, 0] <= 0)
        if len(bad):
            k = int(bad[0])
            raise FormatError(source, f"EDGE_SE2: information matrix {upper[k].tolist()} is not positive definite",
                              lines[k])
    return info


def parse_g2o(lines: Iterable[str], source: str | Path | None = None) -> PoseGraph2D:
    """Parse g2o text (an iterable of lines); `source` names it in errors."""
    vertices: dict[int, tuple[float, float, float]] = {}
    edges: list[tuple[int, int, list[float], np.ndarray, int]] = []
    fixed: list[tuple[int, int]] = []
    for n, raw in enumerate(lines, start=1):
        tokens = raw.split()
        if not tokens or tokens[0].startswith("#"):
            continue
        tag = tokens[0]
        if tag not in _FIELDS:
            raise FormatError(source, f"unsupported record {tag!r} (this reader takes 2-D graphs: "
                                      f"{', '.join(_FIELDS)})", n)
        if len(tokens) != _FIELDS[tag]:
            raise FormatError(source, f"{tag}: expected {_FIELDS[tag] - 1} fields, got {len(tokens) - 1}", n)
        if tag == "VERTEX_SE2":
            vid = _vertex_id(tokens[1], source, n, tag)
            if vid in vertices:
                raise FormatError(source, f"VERTEX_SE2: vertex {vid} defined twice", n)
            vertices[vid] = tuple(_numbers(tokens[2:5], source, n, tag))
        elif tag == "EDGE_SE2":
            a, b = (_vertex_id(t, source, n, tag) for t in tokens[1:3])
            if a == b:
                raise FormatError(source, f"EDGE_SE2: edge from vertex {a} to itself", n)
            edges.append((a, b, _numbers(tokens[3:], source, n, tag), n))
        else:
            fixed.append((_vertex_id(tokens[1], source, n, tag), n))
    # g2o files may list edges before the vertices they join, so the
    # references are checked once the whole file is read
    for a, b, _, n in edges:
        missing = [v for v in (a, b) if v not in vertices]
        if missing:
            raise FormatError(source, f"EDGE_SE2: vertex {missing[0]} is not defined in the file", n)
    for v, n in fixed:
        if v not in vertices:
            raise FormatError(source, f"FIX: vertex {v} is not defined in the file", n)
    ids = np.fromiter(vertices, dtype=np.int64, count=len(vertices))
    values = np.array([e[2] for e in edges], dtype=float).reshape(-1, 9)
    info = _information(values[:, 3:], [e[3] for e in edges], source)
    return PoseGraph2D(
        vertex_id=ids,
        vertex_pose=np.array(list(vertices.values()), dtype=float).reshape(-1, 3),
        edge_from=np.array([e[0] for e in edges], dtype=np.int64),
        edge_to=np.array([e[1] for e in edges], dtype=np.int64),
        edge_measurement=values[:, :3].copy(),
        edge_information=info,
        fixed=np.array(sorted({v for v, _ in fixed}), dtype=np.int64),
    )


def _lines(path: Path):
    if not path.is_file():
        raise MissingFileError(path, "no such file")
    with open(path, encoding="ascii", errors="replace") as f:
        yield from f


def read_g2o(path: str | Path) -> PoseGraph2D:
    path = Path(path)
    return parse_g2o(_lines(path), path)


def read_node_poses(path: str | Path) -> np.ndarray:
    """A table of ``x y theta`` rows, one per node in vertex order (the
    ``*_nodes_groundTruth.dat`` files that come with benchmark graphs)."""
    path = Path(path)
    rows = []
    for n, raw in enumerate(_lines(path), start=1):
        tokens = raw.split()
        if not tokens or tokens[0].startswith("#"):
            continue
        if len(tokens) != 3:
            raise FormatError(path, f"expected 3 fields (x y theta), got {len(tokens)}", n)
        rows.append(_numbers(tokens, path, n, "node pose"))
    return np.array(rows, dtype=float).reshape(-1, 3)
