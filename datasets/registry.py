"""The dataset registry: one folder per dataset under `datasets/entries/`,
each with a `dataset.yaml` validated against `schema/dataset.schema.yaml`
completed by the format declarations (`formats`: the formats it may name
and their `protocol` keys).

Files are found under the data root, resolved in this order:
the environment variable MRSLAM_DATA_ROOT, else `data_root` from the
workflow configuration, else `data/` in the repository.
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import urllib.request
from dataclasses import replace
from pathlib import Path

import yaml

from mrslam.records.atomic import atomic_file
from mrslam.records.errors import ChecksumError, ConfigError, MissingFileError

from . import formats
from .dataset_entry import DataFile, DatasetEntry, load_yaml, validate, yaml_line

PACKAGE_DIR = Path(__file__).resolve().parent
# the dataset entry folders: data, apart from the code
REGISTRY_DIR = PACKAGE_DIR / "entries"
REPO_DIR = PACKAGE_DIR.parent
SCHEMA_PATH = PACKAGE_DIR / "schema" / "dataset.schema.yaml"
NAME_RE = re.compile(r"^[a-z][a-z0-9_]{0,39}\Z")  # \Z: no newline after it either
ENV_DATA_ROOT = "MRSLAM_DATA_ROOT"


_SCHEMA_CACHE: dict[Path, dict] = {}


def schema(path: Path = SCHEMA_PATH) -> dict:
    if path not in _SCHEMA_CACHE:
        _SCHEMA_CACHE[path] = yaml.safe_load(path.read_text())
    return _SCHEMA_CACHE[path]


def dataset_schema() -> dict:
    """The schema of a dataset.yaml: `schema/dataset.schema.yaml` with the
    formats and their protocol keys the format declarations give."""
    return formats.dataset_schema(schema(SCHEMA_PATH))


def check_name(name: str, what: str = "dataset") -> str:
    """Names reach paths and shell commands: allow only [a-z0-9_]."""
    if not isinstance(name, str) or not NAME_RE.match(name):
        raise ConfigError(None, f"invalid {what} name {name!r}: use lower-case letters, digits and _")
    return name


def list_datasets(registry_dir: Path = REGISTRY_DIR) -> list[str]:
    return sorted(p.parent.name for p in registry_dir.glob("*/dataset.yaml"))


def load_entry(name: str, registry_dir: Path = REGISTRY_DIR) -> DatasetEntry:
    check_name(name)
    path = registry_dir / name / "dataset.yaml"
    if not path.is_file():
        known = ", ".join(list_datasets(registry_dir)) or "none"
        raise ConfigError(None, f"unknown dataset {name!r} (known: {known})")
    return parse_entry(path)


def parse_entry(path: Path) -> DatasetEntry:
    data, text = load_yaml(path)
    validate(data, dataset_schema(), path, text, exact_integers=True)
    if data["name"] != path.parent.name:
        raise ConfigError(
            path,
            f"key 'name': {data['name']!r} differs from the folder name {path.parent.name!r}",
            line=yaml_line(text, ["name"]),
        )
    if "simulate" not in data:
        for i, f in enumerate(data["files"]):
            if "sha256" not in f:
                raise ConfigError(
                    path,
                    f"missing required key 'files.{i}.sha256' (every downloaded file needs a checksum)",
                    line=yaml_line(text, ["files", i]),
                )
    if "simulate" in data and "seed" not in data:
        raise ConfigError(
            path,
            "missing required key 'seed' (a simulated dataset draws its noise from it)",
            line=yaml_line(text, ["simulate"]),
        )
    return DatasetEntry(
        name=data["name"],
        folder=path.parent,
        format=data["format"],
        description=data["description"],
        citation=data["citation"].strip(),
        robots=data["robots"],
        files=tuple(DataFile(**f) for f in data["files"]),
        sources=tuple(s["url"] for s in data.get("sources", [])),
        simulate=data.get("simulate"),
        seed=data.get("seed"),
        protocol=data.get("protocol", {}),
    )


def variant(base: DatasetEntry, name: str, overrides: dict) -> DatasetEntry:
    """A generated variant of simulated dataset `base`: its scenario with the
    nested keys of `overrides` replaced (`simulator.scenario.override`)."""
    check_name(name)
    if not base.simulated:
        raise ConfigError(None, f"variant {name!r}: {base.name} is not simulated, so it has no scenario to vary")
    return replace(base, name=name, variant_of=base.name, overrides=dict(overrides))


def resolve_data_root(config_root: str | Path | None = None) -> Path:
    """The data root, in the order of docs/datasets.md, "Data root":
    MRSLAM_DATA_ROOT, else `config_root` (relative to the repository), else
    data/."""
    return data_root_source(config_root)[0]


def data_root_source(
    config_root: str | Path | None = None, config_what: str = "the configured data_root"
) -> tuple[Path, str]:
    """The data root of `resolve_data_root` and how it was chosen, in words
    (`config_what` names where `config_root` came from)."""
    env = os.environ.get(ENV_DATA_ROOT)
    if env:
        overridden = f", which overrides {config_what}" if config_root else ""
        return Path(env).expanduser().resolve(), f"from the environment variable {ENV_DATA_ROOT}{overridden}"
    if config_root:
        root = Path(config_root).expanduser()
        return (root if root.is_absolute() else REPO_DIR / root).resolve(), f"from {config_what}"
    return REPO_DIR / "data", f"the default, data/ in the repository ({ENV_DATA_ROOT} is not set)"


def data_root_holding(folder: str, explicit: str | Path | None = None) -> Path | None:
    """`explicit` (a command's --data-root), else the data root of
    `resolve_data_root`, if it holds the mirror's `folder` (e.g. "radish");
    else None. The one search the tests and benchmarks use."""
    root = Path(explicit).expanduser().resolve() if explicit else resolve_data_root()
    return root if (root / folder).is_dir() else None


def sha256_of(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def input_paths(entry: DatasetEntry, root: Path) -> list[Path]:
    return [root / f.path for f in entry.files]


def is_available(entry: DatasetEntry, root: Path) -> bool:
    return entry.simulated or all(p.is_file() for p in input_paths(entry, root))


def file_state(entry: DatasetEntry, root: Path) -> str:
    """What the data root holds of `entry`: "simulated", "missing" (a file
    is not there), "checksum mismatch" (a file's sha256 differs from the one
    its dataset.yaml records) or "available"."""
    if entry.simulated:
        return "simulated"
    if not is_available(entry, root):
        return "missing"
    if any(f.sha256 and sha256_of(root / f.path) != f.sha256 for f in entry.files):
        return "checksum mismatch"
    return "available"


def verify_files(entry: DatasetEntry, root: Path) -> dict[str, str]:
    """Check every file exists and has its recorded checksum; returns
    {relative path: sha256}."""
    sums = {}
    for f in entry.files:
        p = root / f.path
        if not p.is_file():
            hint = f" (run `make download` to fetch it from {f.url})" if f.url else ""
            raise MissingFileError(p, f"missing input of dataset {entry.name!r}{hint}")
        digest = sha256_of(p)
        if f.sha256 and digest != f.sha256:
            raise ChecksumError(p, f"sha256 is {digest}, dataset {entry.name!r} expects {f.sha256}")
        sums[f.path] = digest
    return sums


def download(entry: DatasetEntry, root: Path, opener=urllib.request.urlopen) -> list[Path]:
    """Fetch the missing files of `entry` from their source URLs into `root`,
    verifying each checksum before the file is moved into place."""
    fetched = []
    for f in entry.files:
        dest = root / f.path
        if dest.is_file():
            continue
        if not f.url:
            raise MissingFileError(dest, f"missing, and dataset {entry.name!r} names no URL for it")
        dest.parent.mkdir(parents=True, exist_ok=True)
        with atomic_file(dest) as tmp:
            with open(tmp, "wb") as out, opener(f.url) as src:
                shutil.copyfileobj(src, out)
            digest = sha256_of(tmp)
            if f.sha256 and digest != f.sha256:
                raise ChecksumError(f.url, f"downloaded sha256 {digest} differs from {f.sha256}")
        fetched.append(dest)
    return fetched
