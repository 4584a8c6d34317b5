"""The catalogue of methods, pipelines/methods.yaml, and the methods of a
configuration resolved from it (docs/methods.md, "Methods").

Every method the shipped configurations run is defined once, in the
catalogue: a module of algorithms/ with its params (the calibrated ones
included), or an outside system's results (`external`). A configuration
names the methods it runs, in the order the workflow runs and reports them,
and may override a catalogue method's params, visibly, under one key:

    methods: [odometry, ukf, hybrid]
    method_params:
      hybrid: {particles: 50}   # laid over the catalogue's params

An item of `methods` may instead define a method of that configuration
alone, `{name: {module: ..., params: ...}}` or `{name: {external: ...}}`,
under a name the catalogue does not hold. `methods` may also be a mapping
{name: entry} that defines every method in full, the form the workflow
sees: `expand` turns either form into that mapping, and `apply_overrides`
lays `method_params` over it. pipelines/config_checks.py does both for a
workflow run; `configured_methods` does them for one file.
"""

from __future__ import annotations

import copy
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from mrslam.pipelines.methods import is_external
from mrslam.records.errors import ConfigError

CATALOGUE = Path(__file__).with_name("methods.yaml")
OVERRIDES = "method_params"
NAME = re.compile(r"^[a-z][a-z0-9_]{0,39}$")


def shown(path: str | Path) -> str:
    """`path` as an error line names it: relative to the working folder
    (the repository root, for the workflow) when it lies under it."""
    p = Path(path)
    try:
        return str(p.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(p)


def load(path: str | Path = CATALOGUE) -> dict[str, dict[str, Any]]:
    """The catalogue at `path`, {name: entry} in its order (ConfigError
    naming the key). An entry's own keys are checked where it is used
    (pipelines/methods.py)."""
    where = shown(path)
    try:
        data = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(where, f"cannot read the catalogue of methods ({exc})") from None
    if not isinstance(data, Mapping) or set(data) != {"methods"} or not isinstance(data["methods"], Mapping):
        raise ConfigError(where, "key 'methods': the catalogue holds one mapping, methods: {name: entry}")
    for name, entry in data["methods"].items():
        if not isinstance(name, str) or not NAME.match(name):
            raise ConfigError(where, f"key 'methods': {name!r} is not a method name (lower-case letters, digits, _)")
        if not isinstance(entry, Mapping):
            raise ConfigError(where, f"key 'methods.{name}': must be a mapping (module and params, or external)")
    return dict(data["methods"])


@dataclass
class Expanded:
    """A configuration's methods as the workflow sees them: `entries`
    {name: entry} in the configuration's order, `named` the names whose
    entry is the catalogue's, `overridden` {name: the params keys
    `method_params` set} for those whose params a configuration changed,
    and `source` the catalogue file, as error lines name it."""

    entries: dict[str, Any]
    named: set[str] = field(default_factory=set)
    overridden: dict[str, tuple[str, ...]] = field(default_factory=dict)
    source: str = ""


def expand(
    methods: Any, catalogue: Mapping[str, Any], where: str | Path | None = None, source: str = "pipelines/methods.yaml"
) -> Expanded:
    """One configuration's `methods` (a list of catalogue names and
    `{name: entry}` items, or a mapping of entries) as {name: entry}; each
    catalogue entry a copy of its own. ConfigError naming the key, `where`
    the configuration came from and `source` the catalogue."""
    if isinstance(methods, Mapping):
        return Expanded(copy.deepcopy(dict(methods)))
    if not isinstance(methods, list):
        raise ConfigError(where, f"key 'methods': name the methods to run, a list of names of the catalogue {source}")
    out = Expanded({})
    for i, item in enumerate(methods):
        if isinstance(item, str):
            if item not in catalogue:
                raise ConfigError(
                    where,
                    f"key 'methods': {item!r} is not in the catalogue {source} (catalogue: {', '.join(catalogue)})",
                )
            name, entry = item, copy.deepcopy(catalogue[item])
            out.named.add(name)
        elif isinstance(item, Mapping) and len(item) == 1 and isinstance(next(iter(item)), str):
            name, entry = next(iter(item.items()))
            if name in catalogue:
                raise ConfigError(
                    where,
                    f"key 'methods.{i}.{name}': {name!r} is defined in the catalogue {source}; "
                    f"name it, and override its params under '{OVERRIDES}.{name}'",
                )
            entry = copy.deepcopy(entry)
        else:
            raise ConfigError(
                where, f"key 'methods.{i}': give a method name, or {{name: entry}} for a method of this configuration"
            )
        if name in out.entries:
            raise ConfigError(where, f"key 'methods': {name!r} is named twice")
        out.entries[name] = entry
    return out


def merge(base: dict[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    """`over` laid over `base` in place and returned, as Snakemake merges a
    configuration into another (snakemake.utils.update_config): a mapping
    key by key, anything else replaced."""
    for key, value in over.items():
        if isinstance(value, Mapping) and isinstance(base.get(key), dict):
            merge(base[key], value)
        else:
            base[key] = copy.deepcopy(value)
    return base


def apply_overrides(methods: Expanded, overrides: Any, where: str | Path | None = None) -> None:
    """Lay each `method_params.<name>` over the params of catalogue method
    <name>, in place (`merge`: a nested mapping such as `per_dataset` key
    by key), and record which params keys it set. ConfigError naming the
    key: a method the configuration does not run, one it defines itself, or
    an external one (which has no params)."""
    if overrides is None:
        return
    if not isinstance(overrides, Mapping):
        example = "{hybrid: {particles: 50}}"
        raise ConfigError(where, f"key '{OVERRIDES}': must map method names to params, e.g. {example}")
    for name, params in overrides.items():
        key = f"{OVERRIDES}.{name}"
        if name not in methods.entries:
            raise ConfigError(
                where, f"key '{key}': {name!r} is not a method of this configuration ({', '.join(methods.entries)})"
            )
        if name not in methods.named:
            raise ConfigError(
                where,
                f"key '{key}': {name!r} is defined in the configuration, not the catalogue: give its params there",
            )
        if is_external(methods.entries[name]):
            raise ConfigError(where, f"key '{key}': {name!r} is an external method, which has no params")
        if not isinstance(params, Mapping):
            raise ConfigError(where, f"key '{key}': must map the params to override to values, e.g. {{particles: 50}}")
        if not params:
            continue
        entry = methods.entries[name]
        entry["params"] = merge(copy.deepcopy(entry.get("params") or {}), params)
        methods.overridden[name] = tuple(dict.fromkeys([*methods.overridden.get(name, ()), *params]))


def configured_methods(path: str | Path, catalogue: str | Path = CATALOGUE) -> dict[str, Any]:
    """The methods configuration file `path` runs, {name: entry} as the
    workflow sees them without --config (the benchmarks and tests read a
    configuration's methods through this)."""
    where = shown(path)
    cfg = yaml.safe_load(Path(path).read_text()) or {}
    methods = expand(cfg.get("methods"), load(catalogue), where, shown(catalogue))
    apply_overrides(methods, cfg.get(OVERRIDES), where)
    return methods.entries
