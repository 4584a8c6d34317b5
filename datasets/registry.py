"""The dataset registry: one folder per dataset under `datasets/entries/`,
each with a `dataset.yaml` validated against `schema/dataset.schema.yaml`.

Files are found under the data root, resolved in this order:
the environment variable MRSLAM_DATA_ROOT, else `data_root` from the
workflow configuration, else `data/` in the repository.
"""

from __future__ import annotations

import hashlib
import math
import os
import re
import shutil
import urllib.request
from dataclasses import dataclass, field, replace
from pathlib import Path

import jsonschema
import yaml

from mrslam.records.atomic import atomic_file
from mrslam.records.errors import ChecksumError, ConfigError, MissingFileError

PACKAGE_DIR = Path(__file__).resolve().parent
# the dataset entry folders: data, apart from the code
REGISTRY_DIR = PACKAGE_DIR / "entries"
REPO_DIR = PACKAGE_DIR.parent
SCHEMA_PATH = PACKAGE_DIR / "schema" / "dataset.schema.yaml"
NAME_RE = re.compile(r"^[a-z][a-z0-9_]{0,39}\Z")  # \Z: no newline after it either
ENV_DATA_ROOT = "MRSLAM_DATA_ROOT"
MAX_YAML_DEPTH = 100  # a dataset.yaml nests 4 deep; PyYAML recurses, and deeper input exhausts the stack


@dataclass(frozen=True)
class DataFile:
    path: str
    sha256: str | None = None
    url: str | None = None


@dataclass(frozen=True)
class DatasetEntry:
    """A validated dataset.yaml."""

    name: str
    folder: Path
    format: str
    description: str
    citation: str
    robots: int
    files: tuple[DataFile, ...]
    sources: tuple[str, ...] = ()
    simulate: str | None = None
    # base seed of the synthetic noise; None: recorded data, one realisation
    seed: int | None = None
    protocol: dict = field(default_factory=dict)
    # a generated variant (sensitivity studies): the base dataset's name and
    # the nested scenario keys it overrides
    variant_of: str | None = None
    overrides: dict = field(default_factory=dict)

    @property
    def simulated(self) -> bool:
        return self.simulate is not None

    @property
    def has_realisations(self) -> bool:
        """Whether the conversion draws noise (simulated sensors, odometry
        or detections), so that each seed can have its own realisation."""
        return self.seed is not None

    def realisation_of(self, seed: int) -> int:
        """The data realisation a method's seed k runs on: k where the data
        are synthetic, the one recording otherwise (README, "Report and
        claims")."""
        return int(seed) if self.has_realisations else 1

    def data_seed(self, realisation: int) -> int:
        """The noise seed of realisation k >= 1: the dataset's seed + k - 1
        (realisation 1 is the dataset's own seed)."""
        if realisation < 1:
            raise ConfigError(None, f"{self.name}: realisation {realisation}: realisations count from 1")
        if not self.has_realisations:
            if realisation != 1:
                raise ConfigError(
                    self.folder / "dataset.yaml",
                    f"realisation {realisation}: {self.name} is recorded data with one realisation (no 'seed' key)",
                )
            return 0
        assert self.seed is not None
        return int(self.seed) + int(realisation) - 1


class _Loader(yaml.SafeLoader):
    """yaml.SafeLoader whose every refusal is a YAMLError with a line.

    Refused besides what SafeLoader refuses: aliases (``*name``: a few lines
    of them stand for an exponentially large document, which every later
    walk over it would expand), nesting beyond `MAX_YAML_DEPTH`, a key given
    twice (SafeLoader keeps the last one silently) and a date that does not
    exist (SafeLoader raises a bare ValueError for 2001-02-30)."""

    def __init__(self, stream):
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            raise yaml.composer.ComposerError(
                None, None, "aliases (*name) are not allowed here", self.peek_event().start_mark
            )
        self._depth += 1
        try:
            if self._depth > MAX_YAML_DEPTH:
                mark = self.peek_event().start_mark
                raise yaml.composer.ComposerError(None, None, f"nested deeper than {MAX_YAML_DEPTH} levels", mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen = set()
            for key_node, _ in node.value:
                if not isinstance(key_node, yaml.ScalarNode):
                    continue  # a list or mapping as a key: SafeLoader refuses it as unhashable
                key = (key_node.tag, key_node.value)
                if key in seen:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"key {key_node.value!r} is given twice", key_node.start_mark
                    )
                seen.add(key)
        return super().construct_mapping(node, deep)

    def construct_yaml_timestamp(self, node):
        try:
            return super().construct_yaml_timestamp(node)
        except ValueError as err:
            raise yaml.constructor.ConstructorError(
                None, None, f"{node.value!r} is not a date ({err})", node.start_mark
            ) from None


_Loader.add_constructor("tag:yaml.org,2002:timestamp", _Loader.construct_yaml_timestamp)


def yaml_line(text: str, key_path: list) -> int | None:
    """1-based line of the node at `key_path` in YAML `text` (or of the
    deepest ancestor that exists), for error messages."""
    try:
        node = yaml.compose(text, Loader=_Loader)
    except yaml.YAMLError:
        return None
    line = None
    for key in key_path:
        if node is None:
            break
        line = node.start_mark.line + 1
        if isinstance(node, yaml.MappingNode):
            node = next((v for k, v in node.value if isinstance(k, yaml.ScalarNode) and k.value == str(key)), None)
        elif isinstance(node, yaml.SequenceNode) and isinstance(key, int) and key < len(node.value):
            node = node.value[key]
        else:
            node = None
    if node is not None:
        line = node.start_mark.line + 1
    return line


def _decode(path: Path, data: bytes) -> str:
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        line = data[: err.start].count(b"\n") + 1
        raise ConfigError(path, f"not UTF-8 text: byte {data[err.start]:#04x} ({err.reason})", line=line) from None


def _yaml_problem(exc: yaml.YAMLError) -> str:
    if isinstance(exc, yaml.reader.ReaderError):
        return f"character U+{exc.character:04X} is not allowed ({exc.reason})"
    return " ".join(str(getattr(exc, "problem", None) or exc).split())


def _error_line(exc: yaml.YAMLError, text: str) -> int | None:
    mark = getattr(exc, "problem_mark", None)
    if mark is not None:
        return mark.line + 1
    if isinstance(exc, yaml.reader.ReaderError):  # a character YAML does not allow: a position, no mark
        return len(re.findall(r"\r\n|[\r\n\x85\u2028\u2029]", text[: exc.position])) + 1
    return None


def load_yaml(path: Path) -> tuple[dict, str]:
    """Parse a YAML file into a mapping; errors name the file and line."""
    if not path.is_file():
        raise MissingFileError(path, "file not found")
    text = _decode(path, path.read_bytes())
    try:
        data = yaml.load(text, Loader=_Loader)
    except yaml.YAMLError as exc:
        raise ConfigError(path, f"invalid YAML: {_yaml_problem(exc)}", line=_error_line(exc, text)) from None
    if not isinstance(data, dict):
        raise ConfigError(path, "expected a mapping at the top level")
    return data, text


def _non_finite(value, key_path: list) -> tuple[list, float] | None:
    """(key path, value) of the first NaN or infinity in `value`, or None."""
    if isinstance(value, float) and not math.isfinite(value):
        return key_path, value
    items = value.items() if isinstance(value, dict) else enumerate(value) if isinstance(value, list) else ()
    for k, v in items:
        found = _non_finite(v, key_path + [k])
        if found is not None:
            return found
    return None


def _exact_integer(checker, instance) -> bool:
    return isinstance(instance, int) and not isinstance(instance, bool)


# JSON Schema counts 2.0 as an integer; the code that takes the value
# (range, np.linspace, a seed) does not.
_ExactValidator = jsonschema.validators.extend(
    jsonschema.Draft202012Validator,
    type_checker=jsonschema.Draft202012Validator.TYPE_CHECKER.redefine("integer", _exact_integer),
)


def validate(data: dict, schema: dict, path: Path | None, text: str, *, exact_integers: bool = False) -> None:
    """Validate against a JSON schema; the first error names the key. A
    NaN or infinity (YAML's .nan, .inf) is refused wherever it stands: no
    check downstream would see it for what it is. With `exact_integers`,
    an integer key takes no float (2.0)."""
    found = _non_finite(data, [])
    if found is not None:
        bad, value = found
        key = ".".join(str(k) for k in bad) or "<top level>"
        raise ConfigError(path, f"key {key!r}: {value} is not a finite number", line=yaml_line(text, bad))
    validator = (_ExactValidator if exact_integers else jsonschema.Draft202012Validator)(schema)
    errors = sorted(validator.iter_errors(data), key=lambda e: (len(e.absolute_path), list(map(str, e.absolute_path))))
    if not errors:
        return
    err = errors[0]
    key_path = list(err.absolute_path)
    key = ".".join(str(k) for k in key_path) or "<top level>"
    if err.validator == "additionalProperties":
        extra = sorted(set(err.instance) - set(err.schema.get("properties", {})), key=str)
        key_path = key_path + extra[:1]
        key = ".".join(str(k) for k in key_path)
        problem = f"unknown key {key!r}"
    elif err.validator == "required":
        missing = [k for k in err.validator_value if k not in err.instance]
        key = ".".join(str(k) for k in key_path + missing[:1])
        problem = f"missing required key {key!r}"
    else:
        problem = f"key {key!r}: {err.message}"
    raise ConfigError(path, problem, line=yaml_line(text, key_path))


_SCHEMA_CACHE: dict[Path, dict] = {}


def schema(path: Path = SCHEMA_PATH) -> dict:
    if path not in _SCHEMA_CACHE:
        _SCHEMA_CACHE[path] = yaml.safe_load(path.read_text())
    return _SCHEMA_CACHE[path]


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
    validate(data, schema(), path, text, exact_integers=True)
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
    """The data root, in the README's order ("Data root"): MRSLAM_DATA_ROOT,
    else `config_root` (relative to the repository), else data/."""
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
