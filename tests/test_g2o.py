"""g2o reader: records, bad input with file and line, the benchmark graphs."""

from __future__ import annotations

import numpy as np
import pytest

from mrslam.datasets.g2o import parse_g2o, read_g2o, read_node_poses
from mrslam.records.errors import FormatError, MissingFileError

GOOD = """\
# a comment
VERTEX_SE2 0 0 0 0
VERTEX_SE2 1 1.0 0.1 0.2

EDGE_SE2 0 1 1.0 0.1 0.2 10 1 2 20 3 30
FIX 0
"""


def test_parses_vertices_edges_upper_triangular_information_and_fix():
    g = parse_g2o(GOOD.splitlines())
    assert g.n_vertices == 2 and g.n_edges == 1
    np.testing.assert_array_equal(g.vertex_id, [0, 1])
    np.testing.assert_allclose(g.vertex_pose[1], [1.0, 0.1, 0.2])
    np.testing.assert_allclose(g.edge_measurement[0], [1.0, 0.1, 0.2])
    np.testing.assert_allclose(g.edge_information[0], [[10, 1, 2], [1, 20, 3], [2, 3, 30]])
    np.testing.assert_array_equal(g.fixed, [0])


def test_edges_may_come_before_their_vertices():
    lines = ["EDGE_SE2 0 1 1 0 0 1 0 0 1 0 1", "VERTEX_SE2 0 0 0 0", "VERTEX_SE2 1 1 0 0"]
    assert parse_g2o(lines).n_edges == 1


@pytest.mark.parametrize(
    "line, problem",
    [
        ("VERTEX_SE3:QUAT 2 0 0 0 0 0 0 1", "unsupported record 'VERTEX_SE3:QUAT'"),
        ("VERTEX_SE2 2 0 0", "expected 4 fields, got 3"),
        ("VERTEX_SE2 2 0 zero 0", "VERTEX_SE2: token 4 is 'zero', not a number"),
        ("VERTEX_SE2 2 0 nan 0", "VERTEX_SE2: token 4 is 'nan', not a finite number"),
        ("VERTEX_SE2 x 0 0 0", r"vertex id 'x' \(token 2\) is not an integer"),
        ("EDGE_SE2 0 1 1 0 0 1 0 0 1 0 inf", "EDGE_SE2: token 12 is 'inf', not a finite number"),
        ("VERTEX_SE2 1 0 0 0", "vertex 1 defined twice"),
        ("EDGE_SE2 0 1 1 0 0 1 0 0 1 0", "expected 11 fields, got 10"),
        ("EDGE_SE2 0 1 1 0 0 1 0 0 -1 0 1", "not positive definite"),
        ("EDGE_SE2 0 1 1 0 0 1 2 0 1 0 1", "not positive definite"),
        ("EDGE_SE2 1 1 1 0 0 1 0 0 1 0 1", "edge from vertex 1 to itself"),
        ("EDGE_SE2 0 7 1 0 0 1 0 0 1 0 1", "vertex 7 is not defined"),
        ("FIX 9", "FIX: vertex 9 is not defined"),
    ],
)
def test_bad_lines_raise_format_errors_with_file_and_line(line, problem):
    lines = GOOD.splitlines()[:3] + [line]
    with pytest.raises(FormatError, match=problem) as exc:
        parse_g2o(lines, "graph.g2o")
    assert exc.value.path == "graph.g2o" and exc.value.line == 4
    assert str(exc.value).startswith("graph.g2o:4: ")


@pytest.mark.parametrize(
    "line, problem",
    [
        # int() reads "1_0" as 10, which would join the wrong vertices
        ("EDGE_SE2 0 1_0 1 0 0 1 0 0 1 0 1", r"vertex id '1_0' \(token 3\) is not an integer"),
        # 20 digits do not fit the int64 id column
        ("VERTEX_SE2 " + "9" * 20 + " 0 0 0", "out of the 64-bit range"),
        ("VERTEX_SE2 7 0 1_0 0", "token 4 is '1_0', not a number"),
    ],
)
def test_ids_and_values_only_python_takes_name_file_and_line(line, problem):
    with pytest.raises(FormatError, match=problem) as exc:
        parse_g2o(GOOD.splitlines()[:3] + [line], "graph.g2o")
    assert exc.value.line == 4


def test_missing_file_and_node_table(tmp_path):
    with pytest.raises(MissingFileError):
        read_g2o(tmp_path / "none.g2o")
    table = tmp_path / "nodes.dat"
    table.write_text("0 0 0\n1 2 0.5\n")
    np.testing.assert_allclose(read_node_poses(table), [[0, 0, 0], [1, 2, 0.5]])
    table.write_text("0 0 0\n1 2\n")
    with pytest.raises(FormatError, match=r"nodes.dat:2: expected 3 fields"):
        read_node_poses(table)


def test_reads_the_benchmark_graphs(data_root):
    m = read_g2o(data_root / "posegraph" / "manhattanOlson3500.g2o")
    assert (m.n_vertices, m.n_edges) == (3500, 5598)
    truth = read_node_poses(data_root / "posegraph" / "manhattanOlson3500_nodes_groundTruth.dat")
    assert truth.shape == (3500, 3)
    intel = read_g2o(data_root / "posegraph" / "intel.g2o")
    assert (intel.n_vertices, intel.n_edges) == (943, 1837)
    # information matrices as written: odometry-like edges of intel weigh
    # heading 10 times more than position
    np.testing.assert_allclose(np.diag(intel.edge_information[0]), [500, 500, 5000])
