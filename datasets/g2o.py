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

from collections.abc import Iterable
from pathlib import Path

import numpy as np

from mrslam.core.pose_graph import PoseGraph2D

from .text_lines import (
    LineError,
    LineErrors,
    finite_number_tokens,
    integer_token,
    iter_lines,
)

_FIELDS = {"VERTEX_SE2": 5, "EDGE_SE2": 12, "FIX": 2}
_UPPER = np.triu_indices(3)


def _information(upper: np.ndarray, lines: list[int], errors: LineErrors) -> np.ndarray:
    """(M, 3, 3) symmetric matrices from upper triangles (M, 6), checked
    positive definite all at once (one file has thousands of edges)."""
    info = np.zeros((len(upper), 3, 3))
    info[:, _UPPER[0], _UPPER[1]] = upper
    info[:, _UPPER[1], _UPPER[0]] = upper
    if len(info):
        bad = np.flatnonzero(np.linalg.eigvalsh(info)[:, 0] <= 0)
        if len(bad):
            k = int(bad[0])
            errors.add(lines[k], f"EDGE_SE2: information matrix {upper[k].tolist()} is not positive definite")
    return info


def _read_record(tokens: list[str], n: int, vertices: dict, edges: list, fixed: list) -> None:
    tag = tokens[0]
    if tag not in _FIELDS:
        raise LineError(f"unsupported record {tag!r} (this reader takes 2-D graphs: {', '.join(_FIELDS)})")
    if len(tokens) != _FIELDS[tag]:
        raise LineError(f"{tag}: expected {_FIELDS[tag] - 1} fields, got {len(tokens) - 1}")
    if tag == "VERTEX_SE2":
        vid = integer_token(tokens, 1, "vertex id")
        if vid in vertices:
            raise LineError(f"VERTEX_SE2: vertex {vid} defined twice")
        vertices[vid] = tuple(finite_number_tokens(tokens, 2, 5).tolist())
    elif tag == "EDGE_SE2":
        a, b = (integer_token(tokens, i, "vertex id") for i in (1, 2))
        if a == b:
            raise LineError(f"EDGE_SE2: edge from vertex {a} to itself")
        edges.append((a, b, finite_number_tokens(tokens, 3, 12), n))
    else:
        fixed.append((integer_token(tokens, 1, "vertex id"), n))


def parse_g2o(lines: Iterable[str], source: str | Path | None = None) -> PoseGraph2D:
    """Parse g2o text (an iterable of lines); `source` names it in errors."""
    errors = LineErrors(source)
    vertices: dict[int, tuple[float, float, float]] = {}
    edges: list[tuple[int, int, np.ndarray, int]] = []
    fixed: list[tuple[int, int]] = []
    for n, raw in enumerate(lines, start=1):
        tokens = raw.split()
        if tokens and not tokens[0].startswith("#"):
            with errors.on_line(n):
                _read_record(tokens, n, vertices, edges, fixed)
    # g2o files may list edges before the vertices they join, so the
    # references are checked once the whole file is read
    for a, b, _, n in edges:
        missing = [v for v in (a, b) if v not in vertices]
        if missing:
            errors.add(n, f"EDGE_SE2: vertex {missing[0]} is not defined in the file")
    for v, n in fixed:
        if v not in vertices:
            errors.add(n, f"FIX: vertex {v} is not defined in the file")
    ids = np.fromiter(vertices, dtype=np.int64, count=len(vertices))
    values = np.array([e[2] for e in edges], dtype=float).reshape(-1, 9)
    info = _information(values[:, 3:], [e[3] for e in edges], errors)
    return PoseGraph2D(
        vertex_id=ids,
        vertex_pose=np.array(list(vertices.values()), dtype=float).reshape(-1, 3),
        edge_from=np.array([e[0] for e in edges], dtype=np.int64),
        edge_to=np.array([e[1] for e in edges], dtype=np.int64),
        edge_measurement=values[:, :3].copy(),
        edge_information=info,
        fixed=np.array(sorted({v for v, _ in fixed}), dtype=np.int64),
    )


def read_g2o(path: str | Path) -> PoseGraph2D:
    """The pose graph of a g2o file (plain or gzip)."""
    path = Path(path)
    return parse_g2o((text for _, text in iter_lines(path)), path)


def read_node_poses(path: str | Path) -> np.ndarray:
    """A table of ``x y theta`` rows, one per node in vertex order (the
    ``*_nodes_groundTruth.dat`` files that come with benchmark graphs)."""
    path = Path(path)
    errors = LineErrors(path)
    rows = []
    for n, raw in iter_lines(path):
        tokens = raw.split()
        if not tokens or tokens[0].startswith("#"):
            continue
        with errors.on_line(n):
            if len(tokens) != 3:
                raise LineError(f"expected 3 fields (x y theta), got {len(tokens)}")
            rows.append(finite_number_tokens(tokens, 0, 3, record="node pose"))
    return np.array(rows, dtype=float).reshape(-1, 3)
