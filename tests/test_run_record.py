"""run.json, maps.npz and the evaluation JSON: round trips, and every kind
of damage read back as a FormatError naming the file."""

from __future__ import annotations

import io
import json
import zipfile

import numpy as np
import pytest

from mrslam.core.streams import GridMap, LandmarkMap
from mrslam.records import run_record as rr
from mrslam.records.errors import FormatError, MissingFileError

INFO = {
    "status": "ok",
    "dataset": "toy",
    "method": "odometry",
    "seed": 3,
    "realisation": 2,
    "frame": "common",
    "frame_origin": "robot1",
    "merges": [{"robot": "robot2", "t": 1.5, "start_in_common": [1.0, -2.0, 0.5], "via": "encounter"}],
    "labels": ["oracle-initialised"],
    "notes": [],
    "landmark_origin": {"4": "robot2"},
    "timing": {"total_s": 1.25, "jit_compile_s": 0.0, "predict_s": 0.5},
    "cpu_timing": {"total_s": 2.5, "predict_s": 1.75},
    "deferred": {"deferred_fusion": "integration"},
    "memory": {"peak_rss_mb": 80.0, "rss_before_run_mb": 70.0},
    "machine": {"python": "3.11.7", "processor": "x86_64"},
}
NOT_APPLICABLE = {
    "status": "not_applicable",
    "reason": "needs scan data",
    "dataset": "toy",
    "method": "rbpf",
    "seed": 1,
}
EVALUATION = {
    "dataset": "toy",
    "method": "odometry",
    "seed": 3,
    "realisation": 2,
    "status": "ok",
    "metrics": {"ape_rmse": 0.1, "team_ape_rmse": None, "landmark_rmse_robot1_at_merge": 0.25},
    "unavailable": {"team_ape_rmse": "single robot"},
    "labels": [],
}


def maps():
    rng = np.random.default_rng(0)
    grid = GridMap(occupancy=rng.integers(-1, 2, (12, 17)).astype(np.int8), origin=(-1.5, 2.0), resolution=0.05)
    lms = LandmarkMap(landmark_id=np.array([3, 5, 8]), xy=rng.normal(size=(3, 2)), sd=np.zeros((3, 2)))
    history = [
        (2.0, LandmarkMap(landmark_id=np.array([3]), xy=rng.normal(size=(1, 2)), sd=np.zeros((1, 2)))),
        (9.5, lms),
    ]
    return grid, lms, history


# ---------------------------------------------------------------------------
# round trips


@pytest.mark.parametrize("info", [INFO, NOT_APPLICABLE])
def test_run_info_round_trip(tmp_path, info):
    path = rr.write_run_info(tmp_path / "run.json", info)
    assert rr.read_run_info(path) == info
    assert [p.name for p in tmp_path.iterdir()] == ["run.json"]  # no temporary left


def test_evaluation_round_trip(tmp_path):
    back = rr.read_evaluation(rr.write_evaluation(tmp_path / "seed3.json", EVALUATION))
    assert back["metrics"]["ape_rmse"] == 0.1 and back["metrics"]["team_ape_rmse"] is None
    assert back == EVALUATION  # strict JSON both ways: tests/test_evaluation_integrity.py


def test_maps_round_trip(tmp_path):
    grid, lms, history = maps()
    path = rr.write_maps(tmp_path / "maps.npz", grid, lms, history)
    g, lm, h = rr.read_maps(path)
    np.testing.assert_array_equal(g.occupancy, grid.occupancy)
    assert g.origin == grid.origin and g.resolution == grid.resolution
    np.testing.assert_array_equal(lm.landmark_id, lms.landmark_id)
    np.testing.assert_array_equal(lm.xy, lms.xy)
    assert [t for t, _ in h] == [2.0, 9.5]
    np.testing.assert_array_equal(h[0][1].xy, history[0][1].xy)


def test_a_run_without_maps_reads_as_none(tmp_path):
    assert rr.read_maps(rr.write_maps(tmp_path / "maps.npz", None, None, [])) == (None, None, [])


def test_an_uncompressed_npz_of_the_same_layout_reads(tmp_path):
    grid, _, _ = maps()
    path = tmp_path / "maps.npz"
    np.savez(path, grid=grid.occupancy, grid_origin=np.array(grid.origin), grid_resolution=np.array(0.05))
    assert rr.read_maps(path)[0].resolution == 0.05


def test_writers_refuse_a_record_that_breaks_its_schema(tmp_path):
    with pytest.raises(ValueError, match="missing required key 'timing'"):
        rr.write_run_info(tmp_path / "run.json", {k: v for k, v in INFO.items() if k != "timing"})
    assert not (tmp_path / "run.json").exists()


# ---------------------------------------------------------------------------
# damage


def test_missing_files_are_named(tmp_path):
    for read in (rr.read_run_info, rr.read_maps, rr.read_evaluation):
        with pytest.raises(MissingFileError, match="nope"):
            read(tmp_path / "nope")


@pytest.mark.parametrize("cut", [0, 1, 40, 200, -2])
def test_a_cut_run_json_is_a_format_error(tmp_path, cut):
    text = rr.write_run_info(tmp_path / "run.json", INFO).read_text()
    (tmp_path / "run.json").write_text(text[:cut])
    with pytest.raises(FormatError, match=r"run\.json(:\d+)?: (empty file|not valid JSON)"):
        rr.read_run_info(tmp_path / "run.json")


@pytest.mark.parametrize(
    "content, reason",
    [
        (b"\x89PNG\r\n\x1a\n\x00\x00", "not UTF-8 text"),
        (b"[1, 2, 3]", "key '<top level>': .* is not of type 'object'"),
        (json.dumps({**INFO, "seed": "three"}).encode(), "key 'seed': 'three' is not of type 'integer'"),
        (json.dumps({k: v for k, v in INFO.items() if k != "merges"}).encode(), "missing required key 'merges'"),
        (json.dumps({**INFO, "status": "done"}).encode(), "key 'status'"),
        (json.dumps({**INFO, "timing": {"total_s": "1"}}).encode(), "missing required key 'timing.jit_compile_s'"),
        (
            json.dumps({k: v for k, v in INFO.items() if k != "cpu_timing"}).encode(),
            "missing required key 'cpu_timing'",
        ),
        (json.dumps({**INFO, "cpu_timing": {"predict_s": 1.0}}).encode(), "missing required key 'cpu_timing.total_s'"),
        (json.dumps({**INFO, "deferred": {"deferred_fusion": 1}}).encode(), "key 'deferred.deferred_fusion'"),
        (json.dumps({**INFO, "realisation": "2"}).encode(), "key 'realisation': '2' is not of type 'integer'"),
        (
            json.dumps({k: v for k, v in NOT_APPLICABLE.items() if k != "reason"}).encode(),
            "missing required key 'reason'",
        ),
    ],
)
def test_a_run_json_that_is_not_a_run_record_is_a_format_error(tmp_path, content, reason):
    path = tmp_path / "run.json"
    path.write_bytes(content)
    with pytest.raises(FormatError, match=f"run.json: .*{reason}"):
        rr.read_run_info(path)


def test_a_cut_evaluation_is_a_format_error(tmp_path):
    path = rr.write_evaluation(tmp_path / "seed3.json", EVALUATION)
    path.write_text(path.read_text()[:-30])
    with pytest.raises(FormatError, match="seed3.json:.*not valid JSON"):
        rr.read_evaluation(path)
    path.write_text(json.dumps({**EVALUATION, "metrics": {"ape_rmse": "low"}}))
    with pytest.raises(FormatError, match="seed3.json: not a valid evaluation record: key 'metrics.ape_rmse'"):
        rr.read_evaluation(path)


def _npz_cases(tmp_path):
    grid, lms, history = maps()
    good = rr.write_maps(tmp_path / "good.npz", grid, lms, history).read_bytes()
    with zipfile.ZipFile(io.BytesIO(good)) as zf:
        grid_npy = zf.getinfo("grid.npy")
    local_extra = int.from_bytes(good[grid_npy.header_offset + 28 : grid_npy.header_offset + 30], "little")
    data_at = grid_npy.header_offset + 30 + len("grid.npy") + local_extra
    middle = data_at + grid_npy.compress_size // 2  # inside grid.npy's deflated bytes

    def archive(**arrays):
        buf = io.BytesIO()
        np.savez(buf, **arrays)
        return buf.getvalue()

    flipped = bytearray(good)
    for k in range(middle, middle + 8):
        flipped[k] ^= 0xFF
    return {
        "empty": (b"", "not an .npz archive"),
        "garbage": (bytes(range(256)) * 4, "not an .npz archive"),
        "cut in half": (good[: len(good) // 2], "not an .npz archive"),
        "cut at the end": (good[:-5], "not an .npz archive"),
        "flipped bytes": (bytes(flipped), "damaged"),
        "missing origin": (
            archive(grid=grid.occupancy, grid_resolution=np.array(0.05)),
            "'grid' without 'grid_origin'",
        ),
        "missing xy": (archive(landmark_id=np.arange(3)), "'landmark_id' without 'landmark_xy'"),
        "grid of floats": (
            archive(grid=np.zeros((3, 3)), grid_origin=np.zeros(2), grid_resolution=np.array(0.1)),
            "'grid' is float64 of shape",
        ),
        "grid values": (
            archive(grid=np.full((3, 3), 7, np.int8), grid_origin=np.zeros(2), grid_resolution=np.array(0.1)),
            "values other than",
        ),
        "flat xy": (archive(landmark_id=np.arange(3), landmark_xy=np.zeros(6)), "'landmark_xy' is float64 of shape"),
        "lengths": (archive(landmark_id=np.arange(3), landmark_xy=np.zeros((4, 2))), "differ in length"),
        "nan xy": (archive(landmark_id=np.arange(1), landmark_xy=np.full((1, 2), np.nan)), "not finite"),
        "gap in history": (
            archive(history1_t=np.array(1.0), history1_id=np.arange(1), history1_xy=np.zeros((1, 2))),
            "snapshots numbered",
        ),
        "stranger": (archive(other=np.zeros(2)), "unexpected array 'other'"),
        "pickled": (
            archive(landmark_id=np.array([{}], dtype=object), landmark_xy=np.zeros((1, 2))),
            "not an .npz archive",
        ),
        "zero resolution": (
            archive(grid=np.zeros((2, 2), np.int8), grid_origin=np.zeros(2), grid_resolution=np.array(0.0)),
            "not a valid grid geometry",
        ),
        "hidden member": (_hide_last_member(good), "directory is damaged"),
    }


def _hide_last_member(good: bytes) -> bytes:
    """Grow the comment length of the first directory entry over the others:
    zipfile then lists one member, silently."""
    data = bytearray(good)
    cd = data.index(b"PK\x01\x02")
    data[cd + 32 : cd + 34] = (len(data) - cd).to_bytes(2, "little")
    return bytes(data)


@pytest.mark.parametrize(
    "case",
    [
        "empty",
        "garbage",
        "cut in half",
        "cut at the end",
        "flipped bytes",
        "missing origin",
        "missing xy",
        "grid of floats",
        "grid values",
        "flat xy",
        "lengths",
        "nan xy",
        "gap in history",
        "stranger",
        "pickled",
        "zero resolution",
        "hidden member",
    ],
)
def test_a_damaged_maps_archive_is_a_format_error(tmp_path, case):
    content, reason = _npz_cases(tmp_path)[case]
    path = tmp_path / "maps.npz"
    path.write_bytes(content)
    with pytest.raises(FormatError, match="maps.npz: .*" + reason.replace("(", r"\(")) as info:
        rr.read_maps(path)
    assert "\n" not in str(info.value)
