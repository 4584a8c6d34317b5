"""The configuration's methods: which declared method each names
(`algorithms.registry`), and its params checked against that declaration
before any job runs.

Every method declares `parse_params(params)`, which builds its typed
parameters with the shared strict loader (`algorithms.params`); the runner
resolves the `per_dataset` overrides of every method the same way
(`algorithms.params.for_dataset`). A typo, a wrong type or an out-of-range
value therefore fails when the workflow starts, naming the configuration
key, instead of inside a job hours later.
"""

from __future__ import annotations

import string
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mrslam.algorithms import registry
from mrslam.algorithms.interface import MethodDeclaration
from mrslam.algorithms.params import PER_DATASET, ParamError, for_dataset, join, settings
from mrslam.datasets import external_results
from mrslam.records.errors import ConfigError

ENTRY_KEYS = ("module", "params")
EXTERNAL = "external"
EXTERNAL_KEYS = ("path", "format", "frame", "topics", "example_of")
EXTERNAL_FORMATS = external_results.FORMATS
EXTERNAL_FRAMES = external_results.FRAMES
# what a path pattern may name: the run's dataset, seed and realisation, and the results folder
PATH_FIELDS = ("dataset", "seed", "realisation", "results")


@dataclass(frozen=True)
class ExternalSpec:
    """Where an external method's results are and how to read them: `path`
    a pattern of PATH_FIELDS, `format` one of EXTERNAL_FORMATS, `frame`
    whether the robots' results share one frame, `topics` overrides of the
    reader's topic and frame names, and `example_of` the method of this
    configuration whose runs the workflow writes in that format itself (the
    worked example: docs/external.md, "Evaluating your own SLAM system")."""

    path: str
    format: str = "auto"
    frame: str = "per_robot"
    topics: dict[str, str] = field(default_factory=dict)
    example_of: str | None = None

    def folder(self, *, dataset: str, seed: int, realisation: int, results: str) -> Path:
        """The results folder of one run."""
        return Path(self.path.format(dataset=dataset, seed=seed, realisation=realisation, results=results))


def is_external(cfg: Any) -> bool:
    """Whether a method entry is of kind `external`."""
    return isinstance(cfg, Mapping) and EXTERNAL in cfg


def external_spec(name: str, cfg: Mapping[str, Any]) -> ExternalSpec:
    """The checked `external` entry of method `name` (ConfigError naming the key)."""
    key = f"methods.{name}"
    extra = sorted(set(cfg) - {EXTERNAL})
    if extra:
        raise ConfigError(None, f"key '{key}.{extra[0]}': an external method has only the key '{EXTERNAL}'")
    spec = cfg[EXTERNAL]
    key += f".{EXTERNAL}"
    if not isinstance(spec, Mapping):
        raise ConfigError(None, f"key '{key}': must be a mapping with {', '.join(EXTERNAL_KEYS)}")
    unknown = sorted(set(spec) - set(EXTERNAL_KEYS))
    if unknown:
        raise ConfigError(None, f"key '{key}.{unknown[0]}': unknown (known: {', '.join(EXTERNAL_KEYS)})")
    path = spec.get("path")
    if not isinstance(path, str) or not path.strip():
        example = "external/x/{dataset}/seed{seed}"
        raise ConfigError(None, f"key '{key}.path': give the results folder's pattern, e.g. {example!r}")
    try:
        fields = [f for _, f, _, _ in string.Formatter().parse(path) if f is not None]
    except ValueError as exc:
        raise ConfigError(None, f"key '{key}.path': {path!r} is not a pattern ({exc})") from None
    bad = next((f for f in fields if f not in PATH_FIELDS), None)
    if bad is not None:
        raise ConfigError(None, f"key '{key}.path': {{{bad}}} is not a field (fields: {', '.join(PATH_FIELDS)})")
    for item, allowed in (("format", EXTERNAL_FORMATS), ("frame", EXTERNAL_FRAMES)):
        value = spec.get(item, ExternalSpec.__dataclass_fields__[item].default)
        if value not in allowed:
            raise ConfigError(None, f"key '{key}.{item}': {value!r} is not one of {', '.join(allowed)}")
    topics = spec.get("topics") or {}
    if not isinstance(topics, Mapping) or not all(isinstance(v, str) for v in topics.values()):
        raise ConfigError(None, f"key '{key}.topics': must map names to topic or frame names")
    example_of = spec.get("example_of")
    if example_of is not None and not isinstance(example_of, str):
        raise ConfigError(None, f"key '{key}.example_of': must name a method")
    if example_of is not None and ("realisation" in fields or not {"dataset", "seed"} <= set(fields)):
        raise ConfigError(
            None, f"key '{key}.path': a worked example's folder names {{dataset}} and {{seed}}, not {{realisation}}"
        )
    return ExternalSpec(
        path=path,
        format=spec.get("format", "auto"),
        frame=spec.get("frame", "per_robot"),
        topics=dict(topics),
        example_of=example_of,
    )


def load_method(name: str, cfg: Mapping[str, Any]) -> MethodDeclaration:
    """The declaration of method `name`'s configuration entry
    (`algorithms.registry`)."""
    if not isinstance(cfg, Mapping):
        raise ConfigError(None, f"key 'methods.{name}': must be a mapping with 'module' and 'params'")
    unknown = sorted(set(cfg) - set(ENTRY_KEYS))
    if unknown:
        raise ConfigError(
            None, f"key 'methods.{name}.{unknown[0]}': unknown (a method entry has {' and '.join(ENTRY_KEYS)})"
        )
    module = cfg.get("module", "")
    declared = registry.find(module) if isinstance(module, str) else None
    if declared is None:
        old = module.removesuffix("_method") if isinstance(module, str) else ""
        hint = ""
        if old == "ekf":
            hint = "; the EKF is the UKF's adapter: module 'ukf' with params filter: ekf"
        elif old != module and registry.find(old) is not None:
            hint = f"; the adapters moved into their packages, say {old!r}"
        raise ConfigError(
            None,
            f"key 'methods.{name}.module': {module!r} is not a declared method "
            f"(declared: {', '.join(registry.names())}; algorithms/registry.py){hint}",
        )
    return declared


def dataset_params(cfg: Mapping[str, Any], dataset: str | None) -> dict[str, Any]:
    """The params a method gets on `dataset`: its shared params with that
    dataset's `per_dataset` entries laid over them."""
    return for_dataset(cfg.get("params"), dataset)


def parse(name: str, cfg: Mapping[str, Any], dataset: str | None = None, where: str | None = None):
    """Method `name`'s typed parameters on `dataset` (ConfigError naming the
    key, and `where` the configuration came from, on any problem)."""
    declared = load_method(name, cfg)
    prefix = f"methods.{name}.params"
    try:
        shared = settings(cfg.get("params"))
        per = shared.get(PER_DATASET) or {}
        params = dataset_params(cfg, dataset)
        try:
            return declared.parse_params(params)
        except ParamError as exc:
            override = per.get(dataset) if isinstance(per, Mapping) and dataset is not None else None
            top = exc.key.split(".")[0].split("[")[0]
            if isinstance(override, Mapping) and top in override:
                raise ParamError(join(f"{PER_DATASET}.{dataset}", exc.key), exc.problem) from None
            raise
    except ParamError as exc:
        raise ConfigError(where, f"key '{join(prefix, exc.key)}': {exc.problem}") from None


def validate(methods: Mapping[str, Any], known_datasets: Iterable[str]) -> None:
    """Every method's params, shared and as each dataset overrides them;
    an override for a dataset the registry does not know is a typo. An
    external method's entry (`external_spec`), and the method its worked
    example is written from, which must be an internal one configured."""
    known = set(known_datasets)
    for name, cfg in methods.items():
        if is_external(cfg):
            of = external_spec(name, cfg).example_of
            if of is not None and (of not in methods or is_external(methods[of])):
                raise ConfigError(
                    None, f"key 'methods.{name}.external.example_of': {of!r} is not an internal method of this run"
                )
            continue
        parse(name, cfg)
        per = settings(cfg.get("params")).get(PER_DATASET) or {}
        for ds in per if isinstance(per, Mapping) else ():
            if ds not in known:
                raise ConfigError(
                    None, f"key 'methods.{name}.params.{PER_DATASET}.{ds}': no dataset {ds!r} in the registry"
                )
            parse(name, cfg, ds)
