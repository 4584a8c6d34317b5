"""TUM trajectory files (datasets/tum.py): what is written reads back, and
a bad line is one error naming the file and the line."""

from __future__ import annotations

import numpy as np
import pytest

from mrslam.core.streams import Poses
from mrslam.datasets.tum import read_tum, write_tum
from mrslam.records.errors import FormatError, MissingFileError


def test_written_poses_read_back_to_the_writers_rounding(tmp_path):
    theta = np.array([0.3, -3.1, 3.1, np.pi - 1e-9])
    poses = Poses(t=np.array([0.1, 0.2, 0.35, 1e5 + 0.5]), pose=np.column_stack([[1, 1.5, 2, -40], [2] * 4, theta]))
    back = read_tum(write_tum(tmp_path / "r.tum", poses, comment="two\nlines"))
    np.testing.assert_allclose(back.t, poses.t, rtol=0, atol=1e-9)
    np.testing.assert_allclose(back.pose[:, :2], poses.pose[:, :2], rtol=0, atol=1e-7)
    d = np.angle(np.exp(1j * (back.pose[:, 2] - theta)))
    assert np.abs(d).max() < 1e-9


@pytest.mark.parametrize(
    "text, line, problem",
    [
        ("# c\n0 1 2 0 0 0 0 1\n0 1 2 0 0 0 0 1\n", 3, "does not follow line 2"),
        ("0 1 2 0 0 0 0\n", 1, "needs 8 tokens but has 7"),
        ("0 1 2 0 0 0 0 0\n", 1, "not a rotation"),
        ("0 1 nan 0 0 0 0 1\n", 1, "not a finite number"),
    ],
)
def test_a_bad_line_names_the_file_and_line(tmp_path, text, line, problem):
    path = tmp_path / "r.tum"
    path.write_text(text)
    with pytest.raises(FormatError, match=f"r.tum:{line}: .*{problem}"):
        read_tum(path)


def test_an_empty_or_missing_file_is_one_error(tmp_path):
    (tmp_path / "empty.tum").write_text("# only a comment\n\n")
    with pytest.raises(FormatError, match="no poses"):
        read_tum(tmp_path / "empty.tum")
    with pytest.raises(MissingFileError):
        read_tum(tmp_path / "none.tum")
