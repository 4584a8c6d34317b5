"""A dataset entry: its `dataset.yaml` read (`load_yaml`: YAML that refuses
aliases, deep nesting, repeated keys and impossible dates, errors naming
the file and line), checked against a JSON schema (`validate`: the first
error names the key and its line) and held as a `DatasetEntry`. The
registry (`registry`) finds the entries and the format declarations
(`formats`) check what each format can produce."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import jsonschema
import yaml

from mrslam.records.errors import ConfigError, MissingFileError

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
        are synthetic, the one recording otherwise (docs/evaluation.md, "Report and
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
