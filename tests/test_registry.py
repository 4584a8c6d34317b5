"""The dataset registry: validation, data root, checksums, download."""

from __future__ import annotations

import hashlib
import io
from pathlib import Path

import pytest
import yaml

from mrslam.datasets import registry
from mrslam.records.errors import ChecksumError, ConfigError, MissingFileError

GOOD = {
    "name": "mini",
    "format": "carmen",
    "description": "a test log",
    "citation": "Nobody, a test log, 2026.",
    "robots": 2,
    "files": [{"path": "radish/mini.log", "sha256": "0" * 64, "url": "https://example.org/mini.log"}],
    "protocol": {"split": {"segments": 2}},
}


def write_entry(tmp_path: Path, data: dict, name: str = "mini") -> Path:
    folder = tmp_path / "registry" / name
    folder.mkdir(parents=True)
    (folder / "dataset.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    return tmp_path / "registry"


def test_every_shipped_dataset_yaml_validates():
    names = registry.list_datasets()
    assert {"intel", "csail", "fr079", "mrclam6", "loop5"} <= set(names)
    for name in names:
        entry = registry.load_entry(name)
        assert entry.name == name
        assert entry.simulated or all(f.sha256 and f.url for f in entry.files)


def test_real_files_match_their_recorded_checksums(data_root):
    for name in ("intel", "csail", "fr079", "mrclam6", "loop5"):
        entry = registry.load_entry(name)
        sums = registry.verify_files(entry, data_root)
        assert len(sums) == len(entry.files)


@pytest.mark.parametrize(
    "mutate, key",
    [
        (lambda d: d.pop("citation"), "citation"),
        (lambda d: d.update(robots="two"), "robots"),
        (lambda d: d.update(format="bagz"), "format"),
        (lambda d: d["protocol"]["split"].update(segments=1), "protocol.split.segments"),
        (lambda d: d["protocol"].update(splitt={}), "protocol.splitt"),
        (lambda d: d["files"][0].pop("sha256"), "files.0.sha256"),
        (lambda d: d.update(name="Mini"), "name"),
        # paths stay inside the data root
        (lambda d: d["files"][0].update(path="../outside.log"), "files.0.path"),
        (lambda d: d["files"][0].update(path="radish/../../outside.log"), "files.0.path"),
        (lambda d: d["files"][0].update(path="./radish/mini.log"), "files.0.path"),
    ],
)
def test_bad_dataset_yaml_names_the_key(tmp_path, mutate, key):
    data = yaml.safe_load(yaml.safe_dump(GOOD))
    mutate(data)
    reg = write_entry(tmp_path, data)
    with pytest.raises(ConfigError) as err:
        registry.load_entry("mini", reg)
    assert key in str(err.value)
    assert "dataset.yaml" in str(err.value)


@pytest.mark.parametrize("value", [".nan", ".inf", "-.inf"])
def test_a_nan_or_infinity_is_refused_where_a_number_is_expected(tmp_path, value):
    reg = write_entry(tmp_path, GOOD)
    path = reg / "mini" / "dataset.yaml"
    text = path.read_text().replace("segments: 2", f"segments: {value}")
    path.write_text(text)
    with pytest.raises(ConfigError, match=r"key 'protocol.split.segments': .* is not a finite number") as err:
        registry.load_entry("mini", reg)
    assert text.splitlines()[err.value.line - 1].strip().startswith("segments:")


def test_bad_dataset_yaml_error_points_at_the_line(tmp_path):
    data = yaml.safe_load(yaml.safe_dump(GOOD))
    data["robots"] = -3
    reg = write_entry(tmp_path, data)
    with pytest.raises(ConfigError) as err:
        registry.load_entry("mini", reg)
    text = (reg / "mini" / "dataset.yaml").read_text().splitlines()
    assert text[err.value.line - 1].startswith("robots:")


def test_unknown_dataset_lists_the_known_ones():
    with pytest.raises(ConfigError, match="unknown dataset 'nosuch'.*intel"):
        registry.load_entry("nosuch")


@pytest.mark.parametrize("name", ["../etc", "a b", "x;rm -rf", "", "A"])
def test_names_that_could_reach_a_path_or_shell_are_refused(name):
    with pytest.raises(ConfigError, match="invalid dataset name"):
        registry.load_entry(name)


def test_a_name_with_a_trailing_newline_is_no_name():
    assert registry.NAME_RE.match("intel") and not registry.NAME_RE.match("intel\n")


def test_data_root_prefers_environment_then_config_then_repo(tmp_path, monkeypatch):
    monkeypatch.delenv(registry.ENV_DATA_ROOT, raising=False)
    assert registry.resolve_data_root(None) == registry.REPO_DIR / "data"
    assert registry.resolve_data_root(tmp_path / "cfg") == (tmp_path / "cfg").resolve()
    monkeypatch.setenv(registry.ENV_DATA_ROOT, str(tmp_path / "env"))
    assert registry.resolve_data_root(tmp_path / "cfg") == (tmp_path / "env").resolve()


def test_the_data_root_holding_a_mirror_folder_is_explicit_then_environment(tmp_path, monkeypatch):
    (tmp_path / "env" / "radish").mkdir(parents=True)
    (tmp_path / "arg" / "mrclam").mkdir(parents=True)
    monkeypatch.setenv(registry.ENV_DATA_ROOT, str(tmp_path / "env"))
    assert registry.data_root_holding("radish") == (tmp_path / "env").resolve()
    assert registry.data_root_holding("mrclam") is None  # not in the environment's root
    assert registry.data_root_holding("mrclam", tmp_path / "arg") == (tmp_path / "arg").resolve()
    assert registry.data_root_holding("radish", tmp_path / "arg") is None


def _entry_for(tmp_path, content: bytes, recorded: str | None = None):
    data = yaml.safe_load(yaml.safe_dump(GOOD))
    data["files"][0]["sha256"] = recorded or hashlib.sha256(content).hexdigest()
    return registry.load_entry("mini", write_entry(tmp_path, data))


def test_missing_file_error_names_file_and_download_hint(tmp_path):
    entry = _entry_for(tmp_path, b"x")
    with pytest.raises(MissingFileError, match=r"radish/mini.log.*make download"):
        registry.verify_files(entry, tmp_path / "root")


def test_checksum_mismatch_names_both_digests(tmp_path):
    entry = _entry_for(tmp_path, b"expected", recorded="1" * 64)
    root = tmp_path / "root"
    (root / "radish").mkdir(parents=True)
    (root / "radish" / "mini.log").write_bytes(b"something else")
    with pytest.raises(ChecksumError, match="1111") as err:
        registry.verify_files(entry, root)
    assert hashlib.sha256(b"something else").hexdigest() in str(err.value)


def test_download_verifies_before_moving_into_place(tmp_path):
    content = b"FLASER 1 1.0 0 0 0 0 0 0 1.0 h 1.0\n"
    entry = _entry_for(tmp_path, content)
    root = tmp_path / "root"
    fetched = registry.download(entry, root, opener=lambda url: io.BytesIO(content))
    assert fetched == [root / "radish" / "mini.log"]
    assert registry.verify_files(entry, root)
    # a second call fetches nothing
    assert registry.download(entry, root, opener=lambda url: pytest.fail("fetched again")) == []


def test_download_with_wrong_checksum_leaves_nothing_behind(tmp_path):
    entry = _entry_for(tmp_path, b"good", recorded=hashlib.sha256(b"good").hexdigest())
    root = tmp_path / "root"
    with pytest.raises(ChecksumError):
        registry.download(entry, root, opener=lambda url: io.BytesIO(b"tampered"))
    assert list((root / "radish").iterdir()) == []


# ---------------------------------------------------------------- what only YAML can do (fuzz findings)


def entry_error(tmp_path, text: str | bytes) -> ConfigError:
    """The ConfigError of the dataset.yaml `text` (GOOD's text with a change)."""
    from helpers.fuzz_inputs import hard_deadline

    path = write_entry(tmp_path, GOOD) / "mini" / "dataset.yaml"
    path.write_bytes(text.encode() if isinstance(text, str) else text)
    with hard_deadline(20), pytest.raises(ConfigError) as err:
        registry.parse_entry(path)
    message = str(err.value)
    assert "\n" not in message and message.startswith(f"{path}:{err.value.line}: "), message
    return err.value


GOOD_TEXT = yaml.safe_dump(GOOD, sort_keys=False)


def test_a_byte_that_is_not_utf8_names_its_line(tmp_path):
    # a UnicodeDecodeError with a traceback before
    err = entry_error(tmp_path, GOOD_TEXT.replace("a test log", "a t\xe9st log").encode("latin-1"))
    assert err.line == 3 and "not UTF-8 text: byte 0xe9" in err.problem


def test_a_character_yaml_refuses_names_its_line_in_one_line(tmp_path):
    # PyYAML's ReaderError has a position, no mark: no line, and a two-line message before
    err = entry_error(tmp_path, GOOD_TEXT.replace("a test log", "a test\x19 log"))
    assert err.line == 3 and "character U+0019 is not allowed" in err.problem


@pytest.mark.parametrize(
    "extra, problem",
    [
        # nine aliases of nine of ... : a NaN check over it never ended
        (
            "a: &a [x, x, x, x, x, x, x, x, x]\n"
            + "".join(f"{c}: &{c} [{', '.join([f'*{p}'] * 9)}]\n" for p, c in zip("abcdefgh", "bcdefghi", strict=True)),
            "aliases",
        ),
        ("loop: &l [*l]\n", "aliases"),  # a list that holds itself: RecursionError
        ("deep: " + "[" * 3000 + "]" * 3000 + "\n", "nested deeper than 100 levels"),  # RecursionError
        ("when: 2001-02-30\n", "'2001-02-30' is not a date"),  # ValueError from PyYAML's constructor
        ("1: one\n", "unknown key '1'"),  # an int key beside the str ones: TypeError in sorted()
        ("robots: 3\n", "key 'robots' is given twice"),  # PyYAML kept the last one silently
    ],
    ids=["billion-laughs", "self-alias", "deep", "no-such-date", "int-key", "twice"],
)
def test_yaml_that_only_a_yaml_reader_trips_over_is_one_line_error(tmp_path, extra, problem):
    err = entry_error(tmp_path, GOOD_TEXT + extra)
    assert problem in err.problem and err.line > GOOD_TEXT.count("\n")


@pytest.mark.parametrize(
    "old, new, key", [("robots: 2", "robots: 2.0", "robots"), ("segments: 2", "segments: 2.0", "segments")]
)
def test_a_float_where_an_integer_is_expected_is_refused(tmp_path, old, new, key):
    # JSON Schema takes 2.0 as an integer; np.linspace(0, 1, 3.0) in the split did not
    err = entry_error(tmp_path, GOOD_TEXT.replace(old, new))
    assert key in err.problem and "is not of type 'integer'" in err.problem
    assert GOOD_TEXT.splitlines()[err.line - 1].strip().startswith(key)
