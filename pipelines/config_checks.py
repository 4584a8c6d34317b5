"""The workflow's configuration, made what every rule reads and checked
before any job runs (docs/workflow.md, "Workflow" and "Narrowing the matrix").

pipelines/common.smk calls `check_config`, then `check_start`, once:

- `check_config` refuses a templated configuration file, resolves the
  methods from the catalogue (pipelines/catalogue.py: each configuration
  file's, merged as Snakemake merges the files, with `method_params` laid
  over them), narrows the matrix to what --config names (`datasets`,
  `methods`, `seeds`, `claim_seeds` replace the file's; a `methods` mapping
  is merged into them as Snakemake merges it) and validates the result
  against pipelines/config.schema.yaml;
- `check_start` checks every dataset, the sensitivity study, every
  method's params (an error in a catalogue entry names
  pipelines/methods.yaml, one in an override names its `method_params`
  key), the results folder and the comparisons' names.

A problem is a DataError naming the key; `error_line` is the one line the
workflow prints for it before it exits with status 2.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from snakemake.common.configfile import load_configfile
from snakemake.utils import update_config

from mrslam.datasets import registry
from mrslam.datasets.registry import DatasetEntry
from mrslam.pipelines import catalogue, methods, sensitivity
from mrslam.pipelines.config_files import refuse_templates
from mrslam.records.errors import ConfigError, DataError
from mrslam.reports.claims import load_claims

# the keys of the matrix that --config narrows (docs/workflow.md, "Narrowing the matrix")
MATRIX_KEYS = ("datasets", "methods", "seeds", "claim_seeds")
SCHEMA = Path(__file__).with_name("config.schema.yaml")


@dataclass(frozen=True)
class Sources:
    """Where a run's configuration came from: its configuration files in
    Snakemake's order (workflow.configfiles) and what --config gave, as
    Snakemake parsed it (workflow.config_settings.config); `given_first`
    when the files are the Snakefile's `configfile:` (no --configfile)."""

    files: tuple[str, ...] = ()
    given: Mapping[str, Any] = field(default_factory=dict)
    # whether the files are the Snakefile's own `configfile:` (no
    # --configfile), which Snakemake reads into what --config gave
    given_first: bool = False

    def where(self) -> str:
        """The sources, as an error line names them."""
        given = ["--config"] if self.given else []
        return ", ".join([*self.files, *given]) or "the configuration"


def error_line(exc: DataError, sources: Sources) -> str:
    """The one line the workflow prints for `exc`: where, the key, the problem."""
    return f"error: {sources.where()}: {exc.problem}" if exc.path is None else f"error: {exc}"


def items(value: Any) -> list[str]:
    """The names or seeds of a --config value: Snakemake hands `seeds=1,2`
    over as the text "1,2", `'seeds=[1,2]'` as the list ["1", "2"] and
    `seeds=1` as the number 1."""
    values = value if isinstance(value, list) else [] if value is None else str(value).split(",")
    return [str(v).strip() for v in values if str(v).strip()]


def given_matrix(given: Mapping[str, Any]) -> dict[str, list[str]]:
    """The matrix keys --config gives as a list or as comma-separated names
    or seeds ({key: [text, ...]}); a mapping given for `methods` is a
    configuration, merged as Snakemake merges any (`resolve_methods`)."""
    return {k: items(given[k]) for k in MATRIX_KEYS if k in given and not isinstance(given[k], Mapping)}


def seeds(key: str, texts: list[str]) -> list[int]:
    """Seeds from --config; ConfigError naming the key and the first bad one."""
    bad = next((s for s in texts if not (s.isdigit() and int(s) >= 1)), None)
    if bad is not None or not texts:
        got = f"{bad!r} is not" if bad is not None else "none given; give"
        raise ConfigError("--config", f"key '{key}': {got} a seed >= 1 ({key}=1,2 or '{key}=[1,2]')")
    return [int(s) for s in texts]


def file_methods(files: tuple[str, ...], cat: Mapping[str, Any], source: str) -> catalogue.Expanded:
    """The methods of the configuration files, each file's expanded from the
    catalogue to {name: entry} and merged into the earlier files' as
    Snakemake merges the files (their methods were mappings before the
    catalogue, and merge as they did)."""
    out = catalogue.Expanded({}, source=source)
    for path in files:
        value = load_configfile(path).get("methods")
        if value is None:
            continue
        expanded = catalogue.expand(value, cat, catalogue.shown(path), source)
        update_config(out.entries, expanded.entries)
        out.named = (out.named - set(expanded.entries)) | expanded.named
    return out


def chosen(names: list[str], known: Mapping[str, Any], sources: Sources) -> dict[str, Any]:
    """The configured entries of the methods `names`, in their order;
    ConfigError naming the first one not configured."""
    if not names:
        raise ConfigError("--config", "key 'methods': none given; name configured ones (methods=a,b)")
    for name in names:
        if name not in known:
            files = ", ".join(sources.files) or "the configuration"
            raise ConfigError(
                "--config", f"key 'methods': {name!r} is not configured in {files} (configured: {', '.join(known)})"
            )
    return {name: known[name] for name in names}


def resolve_methods(
    cfg: dict[str, Any], sources: Sources, catalogue_path: str | Path = catalogue.CATALOGUE
) -> catalogue.Expanded:
    """Set cfg["methods"] to the run's {name: entry}: the configuration
    files' methods (`file_methods`; with no file, cfg's own), `method_params`
    laid over them (cfg's: the files' and --config's, as Snakemake merged
    them), then --config's `methods`: names choose among them, a mapping is
    merged into them (first, as Snakemake orders them, when `given_first`).
    Returned with where each entry came from."""
    cat = catalogue.load(catalogue_path)
    source = catalogue.shown(catalogue_path)
    given = sources.given
    if sources.files:
        resolved = file_methods(sources.files, cat, source)
    else:
        resolved = catalogue.expand({} if "methods" in given else cfg.get("methods"), cat, None, source)
        resolved.source = source
    catalogue.apply_overrides(resolved, cfg.get(catalogue.OVERRIDES))
    if isinstance(given.get("methods"), Mapping):
        update_config(resolved.entries, copy.deepcopy(dict(given["methods"])))
        if sources.given_first:
            # Snakemake starts from --config and merges the Snakefile's
            # configfile into it: the methods --config names come first
            order = dict.fromkeys([*given["methods"], *resolved.entries])
            resolved.entries = {name: resolved.entries[name] for name in order}
        # entries --config changed are its, as they were before the catalogue
        resolved.named -= set(given["methods"])
        for name in given["methods"]:
            resolved.overridden.pop(name, None)
    elif "methods" in given:
        resolved.entries = chosen(items(given["methods"]), resolved.entries, sources)
    if "methods" in cfg or resolved.entries:  # else the schema names the missing key
        cfg["methods"] = resolved.entries
    return resolved


def narrow(
    cfg: dict[str, Any], sources: Sources, catalogue_path: str | Path = catalogue.CATALOGUE
) -> catalogue.Expanded:
    """`cfg` narrowed in place to the datasets, methods and seeds --config
    names, its methods resolved (`resolve_methods`); `seeds` alone sets the
    claim runs' seeds too."""
    given = given_matrix(sources.given)
    if "datasets" in given:
        cfg["datasets"] = given["datasets"]
    resolved = resolve_methods(cfg, sources, catalogue_path)
    for key in ("seeds", "claim_seeds"):
        if key in given:
            cfg[key] = seeds(key, given[key])
    if "seeds" in given and "claim_seeds" not in given:
        # the seeds asked for are the seeds of every run, the claims' too
        cfg.pop("claim_seeds", None)
    return resolved


def check_config(
    cfg: dict[str, Any],
    sources: Sources,
    catalogue_path: str | Path = catalogue.CATALOGUE,
    schema: Path = SCHEMA,
) -> catalogue.Expanded:
    """`cfg` narrowed (`narrow`) and validated against the schema: one line
    naming the key on a problem (a DataError)."""
    refuse_templates(sources.files)
    resolved = narrow(cfg, sources, catalogue_path)
    registry.validate(cfg, registry.schema(schema), None, "")
    return resolved


def attributed(exc: ConfigError, name: str, resolved: catalogue.Expanded) -> ConfigError:
    """A problem with method `name`'s entry, named where it was written: an
    overridden param as its `method_params` key, the rest of a catalogue
    entry in the catalogue; a method of the configuration as it is."""
    if exc.path is not None or name not in resolved.named or not exc.problem.startswith("key '"):
        return exc
    key, _, problem = exc.problem[len("key '") :].partition("': ")
    params = f"methods.{name}.params."
    if key.startswith(params):
        sub = key[len(params) :]
        if sub.split(".")[0].split("[")[0] in resolved.overridden.get(name, ()):
            return ConfigError(None, f"key '{catalogue.OVERRIDES}.{name}.{sub}': {problem}")
    return ConfigError(resolved.source or None, exc.problem)


def check_methods(entries: Mapping[str, Any], resolved: catalogue.Expanded, known_datasets: list[str]) -> None:
    """Every method's entry and params (pipelines/methods.py, `validate`),
    the internal ones first, since an external worked example names one;
    a problem `attributed` to where it was written."""
    order = sorted(entries, key=lambda n: methods.is_external(entries[n]))
    for name in order:
        scope = {name: entries[name]}
        try:
            if methods.is_external(entries[name]):
                of = methods.external_spec(name, entries[name]).example_of
                if of is not None and of in entries:
                    scope[of] = entries[of]
            else:
                methods.validate(scope, known_datasets)
        except ConfigError as exc:
            raise attributed(exc, name, resolved) from None
        # what is left for an external method: whether this run has the
        # internal one its worked example is written from, the
        # configuration's business
        methods.validate(scope, known_datasets)


def check_start(cfg: Mapping[str, Any], resolved: catalogue.Expanded) -> tuple[dict[str, DatasetEntry], Path]:
    """Every name, entry and method parameter of the checked `cfg`, before
    any job runs: ({dataset: entry}, the data root), the sensitivity
    study's variants among the datasets; a DataError naming the key."""
    entries = {name: registry.load_entry(name) for name in cfg["datasets"]}
    study = cfg.get("sensitivity")
    if study and study["claim"] not in {c["id"] for c in load_claims()}:
        raise DataError(None, f"key 'sensitivity.claim': {study['claim']!r} is not a claim of reports/claims.yaml")
    for name, point in sensitivity.variants(study).items():
        entries[name] = registry.variant(registry.load_entry(point["of"]), name, sensitivity.variation(point))
    if not entries:
        raise DataError(None, "no datasets: name some under 'datasets' (or a 'sensitivity' study)")
    check_methods(cfg["methods"], resolved, registry.list_datasets())
    results = Path(cfg.get("results", "results"))
    if results.exists() and not results.is_dir():
        raise DataError(None, f"key 'results': {results} exists and is not a folder")
    for pair in cfg.get("comparisons", []):
        registry.check_name(pair[0], "method")
        registry.check_name(pair[1], "method")
    return entries, registry.resolve_data_root(cfg.get("data_root"))
