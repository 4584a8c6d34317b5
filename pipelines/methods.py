"""The configuration's methods: which module each names, and its params
checked against the module's declaration before any job runs.

Every method module declares `parse_params(params)`, which builds its typed
parameters with the shared strict loader (`algorithms.params`); the runner
resolves the `per_dataset` overrides of every method the same way
(`algorithms.params.for_dataset`). A typo, a wrong type or an out-of-range
value therefore fails when the workflow starts, naming the configuration
key, instead of inside a job hours later.
"""

from __future__ import annotations

import importlib
from collections.abc import Iterable, Mapping
from types import ModuleType
from typing import Any

from mrslam.algorithms.params import PER_DATASET, ParamError, for_dataset, join, settings
from mrslam.datasets.errors import ConfigError

ENTRY_KEYS = ("module", "params")


def load_method(name: str, cfg: Mapping[str, Any]) -> ModuleType:
    """The module of method `name`'s configuration entry."""
    if not isinstance(cfg, Mapping):
        raise ConfigError(None, f"key 'methods.{name}': must be a mapping with 'module' and 'params'")
    unknown = sorted(set(cfg) - set(ENTRY_KEYS))
    if unknown:
        raise ConfigError(
            None, f"key 'methods.{name}.{unknown[0]}': unknown (a method entry has {' and '.join(ENTRY_KEYS)})"
        )
    module = cfg.get("module", "")
    if not isinstance(module, str) or not module.replace("_", "").isalnum():
        raise ConfigError(None, f"key 'methods.{name}.module': {module!r} is not a module name")
    try:
        mod = importlib.import_module(f"mrslam.algorithms.{module}")
    except ModuleNotFoundError as exc:
        raise ConfigError(None, f"key 'methods.{name}.module': no module mrslam.algorithms.{module} ({exc})") from None
    if not callable(getattr(mod, "parse_params", None)) or not callable(getattr(mod, "run", None)):
        raise ConfigError(
            None,
            f"key 'methods.{name}.module': mrslam.algorithms.{module} declares no "
            "run(dataset, params, seed) and parse_params(params)",
        )
    return mod


def dataset_params(cfg: Mapping[str, Any], dataset: str | None) -> dict[str, Any]:
    """The params a method gets on `dataset`: its shared params with that
    dataset's `per_dataset` entries laid over them."""
    return for_dataset(cfg.get("params"), dataset)


def parse(name: str, cfg: Mapping[str, Any], dataset: str | None = None, where: str | None = None):
    """Method `name`'s typed parameters on `dataset` (ConfigError naming the
    key, and `where` the configuration came from, on any problem)."""
    module = load_method(name, cfg)
    prefix = f"methods.{name}.params"
    try:
        shared = settings(cfg.get("params"))
        per = shared.get(PER_DATASET) or {}
        params = dataset_params(cfg, dataset)
        try:
            return module.parse_params(params)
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
    an override for a dataset the registry does not know is a typo."""
    known = set(known_datasets)
    for name, cfg in methods.items():
        parse(name, cfg)
        per = settings(cfg.get("params")).get(PER_DATASET) or {}
        for ds in per if isinstance(per, Mapping) else ():
            if ds not in known:
                raise ConfigError(
                    None, f"key 'methods.{name}.params.{PER_DATASET}.{ds}': no dataset {ds!r} in the registry"
                )
            parse(name, cfg, ds)
