"""Fuzz suite of the raw-format readers (issue 30, "nothing silent").

Property, for every reader of `datasets/` (CARMEN, MRCLAM, DP-SLAM, g2o,
the Vicon CSV and the ROS bags, dataset.yaml, the shared line reader and
its number tokens): whatever the input, the reader returns a valid result
(every number finite but for the documented markers, stamps strictly
increasing per stream, or the protocol's repair applied and counted) or
raises one `DataError` whose one-line message names the file, and the line
where the format has lines. Any other exception, a hang or a non-finite
number is a failure. Inputs are the readers' own small test inputs,
mutated (`helpers/fuzz_inputs.py`).

Settings: the profile ``mrslam-fuzz`` (CI, `make test`) is derandomised, so
every run tries the same examples, and small (the whole suite about 30 s
on two cores).
For a longer, random search set the number of examples per test:

    MRSLAM_FUZZ_EXAMPLES=5000 .venv/bin/pytest -q tests/test_fuzz_readers.py

(profile ``mrslam-fuzz-long``: random examples, failures kept in
`.hypothesis/` and replayed first next time).
"""

from __future__ import annotations

import csv
import functools
import io
import math
import os
import re
import tempfile
from collections.abc import Callable
from datetime import timedelta
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mrslam.core.streams import Dataset
from mrslam.datasets import registry, text_lines
from mrslam.datasets.carmen import flaser_geometry, read_carmen
from mrslam.datasets.dpslam import N_BEAMS, read_dpslam
from mrslam.datasets.g2o import read_g2o, read_node_poses
from mrslam.datasets.mrclam import read_mrclam
from mrslam.datasets.rosbag_vicon import read_rosbag_vicon
from mrslam.datasets.vicon_csv import read_vicon_csv
from mrslam.records.errors import DataError, FormatError

from helpers.fuzz_inputs import (
    CARMEN_SEED,
    DPSLAM_SEED,
    G2O_SEED,
    MRCLAM_SEED,
    NASTY_TOKENS,
    NODE_POSES_SEED,
    VICON_SEED,
    carmen_stamp,
    hard_deadline,
    mrclam_lines,
    mutated,
    nasty_yaml,
)

# ---------------------------------------------------------------- settings

CI_EXAMPLES = 100
LONG = os.environ.get("MRSLAM_FUZZ_EXAMPLES")
# No hypothesis deadline in CI: on a loaded machine an example may take
# ten times its usual few milliseconds, and a deadline missed once is a
# (flaky) failure. `hard_deadline` stops one that hangs instead.
settings.register_profile(
    "mrslam-fuzz",
    max_examples=CI_EXAMPLES,
    derandomize=True,
    database=None,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    print_blob=True,
)
settings.register_profile(
    "mrslam-fuzz-long",
    settings.get_profile("mrslam-fuzz"),
    max_examples=int(LONG) if LONG else CI_EXAMPLES,
    derandomize=False,
    database=settings.default.database,
    deadline=timedelta(seconds=5),
)
PROFILE = settings.get_profile("mrslam-fuzz-long" if LONG else "mrslam-fuzz")
# An example reads a few small files once per mode; one still running after
# this long hangs.
HANG_S = 30.0


def fuzz(weight: float = 1.0) -> settings:
    """The profile, with `weight` times its examples (cheap tests run more)."""
    return settings(PROFILE, max_examples=max(1, round(PROFILE.max_examples * weight)))


# ---------------------------------------------------------------- the property


def outcome(read: Callable, *args, **kwargs):
    """(result, None) or (None, the DataError raised); any other exception
    propagates, which hypothesis reports as the failure."""
    with hard_deadline(HANG_S):
        try:
            return read(*args, **kwargs), None
        except DataError as exc:
            return None, exc


def check_error(exc: DataError, files: set[Path], *, lines: bool, lineless: tuple[str, ...] = ()) -> None:
    """One line naming one of `files`; a line number too if the format has
    lines, unless the problem is about the file as a whole (`lineless`:
    regular expressions of such problems)."""
    message = str(exc)
    assert "\n" not in message and "\r" not in message, message
    assert exc.path is not None and Path(exc.path) in files, message
    assert message.startswith(f"{exc.path}:"), message
    if lines and exc.line is None:
        assert any(re.search(p, exc.problem) for p in lineless), f"no line: {message}"
    if exc.line is not None:
        assert exc.line >= 1 and message.startswith(f"{exc.path}:{exc.line}: "), message


# The one problem of a text file as a whole: its gzip stream (the message
# names the last good line instead).
GZIP = r"gzip data is truncated or corrupt after line \d+"


# The number syntax of the text formats, written out again here: ASCII
# decimal, optional sign, fraction and exponent; no hex, no digit
# separators, no other scripts' digits.
DECIMAL = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")


def decimal_tokens(path: Path, keep: Callable[[list[str]], list[str]], *, comments: bool = False) -> None:
    """Every number token of the file (`keep` picks them from a line's
    tokens; `comments`: a ``#`` anywhere starts a comment) is a decimal:
    what a strict read accepted."""
    for n, text in text_lines.iter_lines(path):
        tok = (text.split("#", 1)[0] if comments else text).split()
        bad = [t for t in keep(tok) if not DECIMAL.fullmatch(t)]
        assert not bad, f"line {n}: {bad[0]!r} was read as a number"


def numbers_after_type(tok: list[str]) -> list[str]:
    return tok[1:] if tok and not tok[0].startswith("#") else []


def numbers_all(tok: list[str]) -> list[str]:
    return tok if tok and not tok[0].startswith("#") else []


def finite(*arrays: np.ndarray) -> bool:
    return all(np.isfinite(np.asarray(a, dtype=np.float64)).all() for a in arrays)


def increasing(t: np.ndarray, strictly: bool = True) -> bool:
    d = np.diff(np.asarray(t, dtype=np.float64))
    return bool((d > 0).all() if strictly else (d >= 0).all())


def write(folder: Path, name: str, data: bytes) -> Path:
    path = folder / name
    path.write_bytes(data)
    return path


# ---------------------------------------------------------------- CARMEN

CARMEN_RECORDS = ("odom", "flaser", "rlaser", "robotlaser", "truepos")


def check_carmen(log, on_error: str, time_order: str) -> None:
    record_lines = []
    expected_issues = []
    for name in CARMEN_RECORDS:
        rec = getattr(log, name)
        values = {k: v for k, v in vars(rec).items() if isinstance(v, np.ndarray) and k != "line"}
        for k, v in values.items():
            assert finite(v), f"{name}.{k} not finite"
        if "ranges" in values:
            assert (rec.ranges >= 0).all() and rec.ranges.ndim == 2
        assert increasing(rec.line) and (rec.line >= 1).all()
        record_lines += rec.line.tolist()
        back = np.flatnonzero(np.diff(rec.t) <= 0) + 1
        if time_order == "strict":
            assert back.size == 0, f"{name}: time does not increase at line {rec.line[back[0]]}"
        expected_issues += rec.line[back].tolist()
    assert sorted(line for line, _ in log.time_issues) == sorted(expected_issues)
    bad = [line for line, _ in log.bad_lines]
    assert log.skipped.get("<bad>", 0) == len(bad)
    if on_error == "strict":
        assert not bad
    assert not set(bad) & set(record_lines)
    assert all(isinstance(v, str) for v in log.params.values())
    assert all(isinstance(n, int) and n > 0 for n in log.skipped.values())


def carmen_numbers(tok: list[str]) -> list[str]:
    """The number tokens of a CARMEN record: all but its type and host."""
    if not tok or tok[0] not in ("ODOM", "FLASER", "RLASER", "TRUEPOS", "ROBOTLASER1"):
        return []
    return tok[1:-2] + tok[-1:]


def check_carmen_geometry(log) -> None:
    """The beam geometry the converter takes from the log's PARAM lines."""
    if len(log.flaser) and log.flaser.n_beams >= 2:
        got, exc = outcome(flaser_geometry, log.flaser.n_beams, log.params)
        if exc is not None:
            assert isinstance(exc, FormatError) and "PARAM" in exc.problem, str(exc)
        else:
            assert finite(got) and got[1] > 0 and got[2] > 0


@fuzz(5)
@given(data=mutated(CARMEN_SEED, stamp=carmen_stamp))
def test_carmen_reader_returns_a_valid_log_or_one_line_error(data):
    with tempfile.TemporaryDirectory() as tmp:
        path = write(Path(tmp), "robot.log", data)
        for on_error in ("strict", "skip"):
            for time_order in ("strict", "keep"):
                log, exc = outcome(read_carmen, path, on_error=on_error, time_order=time_order)
                if exc is not None:
                    check_error(exc, {path}, lines=True, lineless=(GZIP,))
                else:
                    check_carmen(log, on_error, time_order)
                    check_carmen_geometry(log)
                    if on_error == "strict":
                        decimal_tokens(path, carmen_numbers)


# ---------------------------------------------------------------- DP-SLAM


def check_dpslam(log, on_error: str) -> None:
    n = len(log)
    assert log.ranges.shape == (n, N_BEAMS) and log.odometry.shape == (n, 3)
    assert finite(log.t, log.odometry, log.ranges) and (log.ranges >= 0).all()
    assert increasing(log.t) and (log.t >= 0).all()
    assert (log.odom_line < log.laser_line).all() and increasing(log.laser_line)
    if on_error == "strict":
        assert not log.bad_lines


@fuzz(3)
@given(data=mutated(DPSLAM_SEED))
def test_dpslam_reader_returns_a_valid_log_or_one_line_error(data):
    with tempfile.TemporaryDirectory() as tmp:
        path = write(Path(tmp), "loop.log", data)
        for on_error in ("strict", "skip"):
            log, exc = outcome(read_dpslam, path, on_error=on_error)
            if exc is not None:
                check_error(exc, {path}, lines=True, lineless=(GZIP,))
            else:
                check_dpslam(log, on_error)
                if on_error == "strict":
                    decimal_tokens(path, numbers_after_type)


# ---------------------------------------------------------------- g2o


def check_graph(g) -> None:
    assert finite(g.vertex_pose, g.edge_measurement, g.edge_information)
    assert len(set(g.vertex_id.tolist())) == len(g.vertex_id)
    ids = set(g.vertex_id.tolist())
    assert set(g.edge_from.tolist()) <= ids and set(g.edge_to.tolist()) <= ids
    assert set(g.fixed.tolist()) <= ids
    info = g.edge_information
    assert np.array_equal(info, np.swapaxes(info, 1, 2))
    if len(info):
        assert (np.linalg.eigvalsh(info)[:, 0] > 0).all()


@fuzz(3)
@given(graph=mutated(G2O_SEED), nodes=mutated(NODE_POSES_SEED))
def test_g2o_readers_return_a_valid_graph_or_one_line_error(graph, nodes):
    with tempfile.TemporaryDirectory() as tmp:
        path = write(Path(tmp), "graph.g2o", graph)
        g, exc = outcome(read_g2o, path)
        if exc is not None:
            check_error(exc, {path}, lines=True, lineless=(GZIP,))
        else:
            check_graph(g)
            decimal_tokens(path, numbers_after_type)
        path = write(Path(tmp), "nodes.dat", nodes)
        poses, exc = outcome(read_node_poses, path)
        if exc is not None:
            check_error(exc, {path}, lines=True, lineless=(GZIP,))
        else:
            assert poses.shape[1] == 3 and finite(poses)
            decimal_tokens(path, numbers_all)


# ---------------------------------------------------------------- datasets


def check_streams(ds: Dataset, *, twist_nan: bool) -> None:
    """What every method relies on, for a reader that returns a Dataset.
    The documented non-finite markers: +inf for a beam with no return,
    NaN for a detection heading not measured (and, where `twist_nan`, an
    odometry twist not given)."""
    for name, r in ds.robots.items():
        assert r.name == name
        od = r.odom
        assert finite(od.t, od.pose) and increasing(od.t), f"{name} odometry"
        assert np.isfinite(od.twist).all() or (twist_nan and not np.isinf(od.twist).any()), f"{name} twist"
        if r.scans is not None:
            sc = r.scans
            assert finite(sc.t) and increasing(sc.t), f"{name} scan times"
            assert not np.isnan(sc.ranges).any() and (sc.ranges >= 0).all(), f"{name} ranges"
            assert finite([sc.angle_min, sc.angle_increment, sc.range_min, sc.range_max])
        if r.ground_truth is not None:
            gt = r.ground_truth
            assert finite(gt.t, gt.pose) and increasing(gt.t), f"{name} ground truth"
        if r.landmarks is not None:
            lm = r.landmarks
            assert finite(lm.t, lm.range, lm.bearing) and increasing(lm.t, strictly=False), f"{name} landmarks"
            assert (lm.range >= 0).all()
        if r.detections is not None:
            det = r.detections
            assert finite(det.t, det.range, det.bearing) and increasing(det.t, strictly=False), f"{name} detections"
            assert (det.range >= 0).all() and not np.isinf(det.heading).any()
            assert (det.robot >= 1).all() and not (det.robot == r.index).any()
    if ds.landmark_map is not None:
        lmap = ds.landmark_map
        assert finite(lmap.xy, lmap.sd) and (lmap.sd >= 0).all()
        assert len(set(lmap.landmark_id.tolist())) == len(lmap.landmark_id)
    if ds.grid_map is not None:
        g = ds.grid_map
        assert finite(g.origin, [g.resolution]) and g.resolution > 0
        assert set(np.unique(g.occupancy).tolist()) <= {-1, 0, 1}
    if "time_origin_unix" in ds.metadata:
        assert math.isfinite(float(ds.metadata["time_origin_unix"]))


# ---------------------------------------------------------------- MRCLAM

MRCLAM_FILES = sorted(MRCLAM_SEED)


def check_mrclam(ds: Dataset, on_error: str) -> None:
    check_streams(ds, twist_nan=False)
    for r in ds.robots.values():
        if r.ground_truth is not None:
            assert (np.abs(r.ground_truth.pose[:, 2]) <= math.pi).all()
        if r.landmarks is not None:
            assert (r.landmarks.landmark_id >= 1).all()
        assert r.detections is not None and np.isnan(r.detections.heading).all()
        assert set(r.detections.robot.tolist()) <= {x.index for x in ds.robots.values()}
    assert ds.landmark_map is not None and (ds.landmark_map.landmark_id >= 1).all()
    for key in ("skipped.unknown_barcode", "skipped.duplicate_time", "skipped.bad_line"):
        assert int(ds.metadata[key]) >= 0
    if on_error == "strict":
        assert ds.metadata["skipped.bad_line"] == "0"


@st.composite
def mrclam_folder(draw) -> dict[str, bytes | None]:
    """File name -> bytes (None: the file is missing); one to three files
    mutated, the others as in the seed."""
    files: dict[str, bytes | None] = {n: ("\n".join(mrclam_lines(n)) + "\n").encode() for n in MRCLAM_FILES}
    for name in draw(st.lists(st.sampled_from(MRCLAM_FILES), min_size=1, max_size=3, unique=True)):
        if draw(st.integers(0, 19)) == 0:
            files[name] = None
        else:
            files[name] = draw(mutated(mrclam_lines(name), stamp=lambda tok: 0 if tok else None, gzip_ok=False))
    return files


@fuzz(3)
@given(files=mrclam_folder())
def test_mrclam_reader_returns_a_valid_dataset_or_one_line_error(files):
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "tiny"
        folder.mkdir()
        for name, data in files.items():
            if data is not None:
                write(folder, name, data)
        names = {folder} | {folder / n for n in files}
        for on_error in ("strict", "skip"):
            ds, exc = outcome(read_mrclam, folder, on_error=on_error)
            if exc is not None:
                # folder-level problems (missing files, robots without files) have no line
                check_error(exc, names, lines=True, lineless=(r"missing|robot \d+|subject \d+|folder",))
            else:
                check_mrclam(ds, on_error)
                if on_error == "strict":
                    for name in files:
                        decimal_tokens(folder / name, numbers_all, comments=True)


# ---------------------------------------------------------------- Vicon CSV and ROS bags

VICON_CSV = ("\n".join(VICON_SEED) + "\n").encode()


@functools.cache
def seed_bags() -> dict[str, bytes]:
    """robot1.bag, robot2.bag of a small recording (not a fixture: hypothesis
    would print its bytes with every failing example)."""
    from helpers.fuzz_bags import toy_bags

    with tempfile.TemporaryDirectory() as tmp:
        return toy_bags(Path(tmp))


def check_vicon(v) -> None:
    assert math.isfinite(v.rate) and v.rate > 0
    for track in v.tracks.values():
        assert increasing(track.frames) and finite(track.pose) and track.occluded >= 0
        assert len(track.frames) == len(track.pose)


@fuzz(4)
@given(data=mutated(VICON_SEED, sep=",", stamp=lambda tok: 0 if tok and tok[0][:1].isdigit() else None))
def test_vicon_csv_reader_returns_valid_tracks_or_one_line_error(data):
    from helpers.fuzz_bags import odom_bag

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        path = write(folder, "vicon.csv", data)
        for rotation in ("helical", "euler_xyz"):
            v, exc = outcome(read_vicon_csv, path, rotation=rotation)
            if exc is not None:
                check_error(exc, {path}, lines=True)
                return
            check_vicon(v)
        text = io.StringIO(data.decode("utf-8-sig", "replace"), newline="")
        cells = [c.strip() for row in list(csv.reader(text))[5:] for c in row]
        assert all(DECIMAL.fullmatch(c) for c in cells if c), "a cell was read as a number"
        # the ground-truth times the frames and the rate give
        bag = odom_bag(folder / "robot1.bag")
        ds, exc = outcome(read_rosbag_vicon, {"robot1": bag}, path, require_scan=False)
        if exc is not None:
            check_error(exc, {path}, lines=True)
        else:
            check_streams(ds, twist_nan=True)


@st.composite
def broken_bag(draw, seed: bytes) -> bytes:
    """The seed bag with a few bytes overwritten, inserted or cut."""
    data = bytearray(seed)
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.sampled_from(["overwrite", "overwrite", "insert", "cut", "zero"]))
        at = draw(st.integers(0, max(len(data) - 1, 0)))
        if op == "overwrite":
            chunk = draw(st.binary(min_size=1, max_size=8))
            data[at : at + len(chunk)] = chunk
        elif op == "insert":
            data[at:at] = draw(st.binary(min_size=1, max_size=8))
        elif op == "zero":
            data[at : at + 8] = bytes(8)
        else:
            del data[at:]
    return bytes(data)


@fuzz(1.5)
@given(data=st.data())
def test_rosbag_reader_returns_a_valid_dataset_or_one_line_error_on_damaged_bags(data):
    name = data.draw(st.sampled_from(sorted(seed_bags())))
    raw = data.draw(broken_bag(seed_bags()[name]))
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        bags = {n.removesuffix(".bag"): write(folder, n, raw if n == name else b) for n, b in seed_bags().items()}
        csv = write(folder, "vicon.csv", VICON_CSV)
        ds, exc = outcome(read_rosbag_vicon, bags, csv)
        if exc is not None:
            check_error(exc, {folder / name}, lines=False)
        else:
            check_streams(ds, twist_nan=True)


@fuzz(1)
@given(data=st.data())
def test_rosbag_reader_refuses_bad_values_and_stamps_in_a_well_formed_bag(data):
    from helpers.fuzz_bags import recording, write_recording

    rec = data.draw(recording())
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "robot1.bag"
        write_recording(path, rec)
        ds, exc = outcome(read_rosbag_vicon, {"robot1": path}, None, require_scan=False)
        if exc is not None:
            check_error(exc, {path}, lines=False)
        else:
            check_streams(ds, twist_nan=True)


# ---------------------------------------------------------------- dataset.yaml


def check_entry(entry: registry.DatasetEntry) -> None:
    assert isinstance(entry.name, str) and registry.NAME_RE.match(entry.name)
    assert entry.format in ("carmen", "mrclam", "dpslam", "rosbag_vicon")
    assert type(entry.robots) is int and 1 <= entry.robots <= 64
    assert entry.seed is None or type(entry.seed) is int
    assert entry.files and all(isinstance(f.path, str) for f in entry.files)
    assert isinstance(entry.protocol, dict)
    split = entry.protocol.get("split", {})
    assert type(split.get("segments", 2)) is int

    def walk(value) -> None:
        if isinstance(value, float):
            assert math.isfinite(value)
        for v in value.values() if isinstance(value, dict) else value if isinstance(value, list) else ():
            walk(v)

    walk(entry.protocol)


@fuzz(3)
@given(data=nasty_yaml())
def test_dataset_yaml_gives_a_valid_entry_or_one_line_error(data):
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "mini"
        folder.mkdir()
        path = write(folder, "dataset.yaml", data)
        entry, exc = outcome(registry.parse_entry, path)
        if exc is not None:
            check_error(exc, {path}, lines=True, lineless=(r"top level", r"empty"))
        else:
            check_entry(entry)


# ---------------------------------------------------------------- lines and tokens


@fuzz(3)
@given(data=st.one_of(mutated(CARMEN_SEED, stamp=carmen_stamp), st.binary(max_size=2000)))
def test_line_reader_numbers_every_line_or_names_the_file(data):
    with tempfile.TemporaryDirectory() as tmp:
        path = write(Path(tmp), "text.log", data)
        lines, exc = outcome(lambda: list(text_lines.iter_lines(path)))
        if exc is not None:
            check_error(exc, {path}, lines=True, lineless=(GZIP,))
            return
        assert [n for n, _ in lines] == list(range(1, len(lines) + 1))
        assert all(t.endswith("\n") for _, t in lines[:-1])
        assert all(len(t.rstrip("\r\n")) <= text_lines.MAX_LINE_CHARS for _, t in lines)
        if data[:2] != b"\x1f\x8b":
            # universal newlines, undecodable bytes replaced: nothing lost
            decoded = io.TextIOWrapper(io.BytesIO(data), encoding="utf-8", errors="replace").read()
            assert "".join(t for _, t in lines) == decoded


TOKENS = st.one_of(
    st.sampled_from(NASTY_TOKENS),
    st.text(max_size=8),
    st.floats().map(repr),
    st.floats().map(lambda x: f"{x:.6f}"),
    st.integers(-(10**30), 10**30).map(str),
)


@fuzz(10)
@given(token=TOKENS)
def test_number_tokens_follow_the_decimal_syntax_and_are_finite(token):
    want = float(token) if DECIMAL.fullmatch(token) else None
    ok = want is not None and math.isfinite(want)
    for check in (text_lines.finite_number_tokens, text_lines.range_tokens):
        args = (["REC", token], 1, 2) if check is text_lines.finite_number_tokens else (["REC", token], 1, 1)
        try:
            value = float(check(*args)[0])
        except text_lines.LineError as exc:
            assert "\n" not in str(exc)
            if check is text_lines.finite_number_tokens:
                assert not ok, f"{token!r} refused: {exc}"
        else:
            assert ok and math.isfinite(value), f"{token!r} taken as {value!r}"
            if check is text_lines.finite_number_tokens:
                assert value == want


@fuzz(10)
@given(token=TOKENS)
def test_integer_tokens_are_ascii_digits_within_64_bits(token):
    ok = re.fullmatch(r"[+-]?[0-9]+", token) is not None and -(2**63) <= int(token) < 2**63
    try:
        value = text_lines.integer_token(["REC", token], 1, "count")
    except text_lines.LineError as exc:
        assert not ok, f"{token!r} refused: {exc}"
    else:
        assert ok and value == int(token), f"{token!r} taken as {value!r}"


# ---------------------------------------------------------------- huge lines

HUGE = "1.0 " * (text_lines.MAX_LINE_CHARS // 4 + 10)


@pytest.mark.parametrize(
    "name, seed, read",
    [
        ("robot.log", CARMEN_SEED, read_carmen),
        ("loop.log", DPSLAM_SEED, read_dpslam),
        ("graph.g2o", G2O_SEED, read_g2o),
        ("nodes.dat", NODE_POSES_SEED, read_node_poses),
    ],
)
def test_a_line_over_the_bound_is_one_line_error(tmp_path, name, seed, read):
    lines = list(seed)
    lines.insert(2, lines[2].split(" ", 1)[0] + " " + HUGE)
    path = write(tmp_path, name, ("\n".join(lines) + "\n").encode())
    _, exc = outcome(read, path)
    assert exc is not None and exc.line == 3 and "longer than" in exc.problem, exc
    check_error(exc, {path}, lines=True)


def test_a_huge_mrclam_or_vicon_line_is_one_line_error(tmp_path):
    folder = tmp_path / "tiny"
    folder.mkdir()
    for name in MRCLAM_FILES:
        lines = list(mrclam_lines(name))
        if name == "Robot1_Odometry.dat":
            lines[5] = "100.5 " + HUGE
        write(folder, name, ("\n".join(lines) + "\n").encode())
    _, exc = outcome(read_mrclam, folder)
    assert exc is not None and exc.line == 6, exc
    check_error(exc, {folder / "Robot1_Odometry.dat"}, lines=True)
    lines = list(VICON_SEED)
    lines[6] = "2,0," + "9" * 200_000 + ",0,0,0,0,0,0,0,0,0,0,0"
    csv = write(tmp_path, "vicon.csv", ("\n".join(lines) + "\n").encode())
    _, exc = outcome(read_vicon_csv, csv)
    assert exc is not None and exc.line == 7, exc
    check_error(exc, {csv}, lines=True)
