# Shared definitions: which datasets exist, which are available, where
# results go. Names are validated before they reach a path or a command.
import json
import sys
from pathlib import Path

from mrslam.datasets import registry
from mrslam.pipelines.code_digest import dataset_digest, stage_digests
from mrslam.pipelines import methods, results_lock, sensitivity
from mrslam.reports.claims import claim_runs, load_claims

from mrslam.datasets.errors import DataError


def _checked_start():
    """Every name, entry and method parameter checked before any job runs:
    one line naming the key and exit 2 on a problem, no traceback."""
    try:
        entries = {name: registry.load_entry(name) for name in config["datasets"]}
        study = config.get("sensitivity")
        if study and study["claim"] not in {c["id"] for c in load_claims()}:
            raise DataError(None, f"key 'sensitivity.claim': {study['claim']!r} is not a claim of reports/claims.yaml")
        for name, point in sensitivity.variants(study).items():
            entries[name] = registry.variant(registry.load_entry(point["of"]), name, sensitivity.variation(point))
        if not entries:
            raise DataError(None, "no datasets: name some under 'datasets' (or a 'sensitivity' study)")
        methods.validate(config["methods"], registry.list_datasets())
        for pair in config.get("comparisons", []):
            registry.check_name(pair[0], "method")
            registry.check_name(pair[1], "method")
        return entries, registry.resolve_data_root(config.get("data_root"))
    except DataError as exc:
        where = ", ".join(map(str, workflow.configfiles)) or "the configuration"
        print(f"error: {where}: {exc.problem}" if exc.path is None else f"error: {exc}", file=sys.stderr)
        sys.exit(2)


RESULTS = config.get("results", "results")
METHODS = list(config["methods"])
SEEDS = config["seeds"]
ENTRIES, DATA_ROOT = _checked_start()
VARIANTS = sensitivity.variants(config.get("sensitivity"))
# the runs a claim uses get the claim seeds (README, "Report and claims")
CLAIM_SEEDS = sorted(set(SEEDS) | set(config.get("claim_seeds", SEEDS)))
CLAIM_RUNS = claim_runs(load_claims())
# one workflow run per results folder, whatever other Snakemake runs do to
# .snakemake/locks; dry runs, queries and job processes do not lock
results_lock.hold(workflow, RESULTS)
CLI = f"{sys.executable} -m mrslam.pipelines.cli"
# a job re-runs when the source of its stage changed (pipelines/code_digest.py)
CODE = stage_digests()
AVAILABLE = [n for n, e in ENTRIES.items() if registry.is_available(e, DATA_ROOT)]
MISSING = [n for n in ENTRIES if n not in AVAILABLE]
SIMULATED = [n for n in AVAILABLE if ENTRIES[n].simulated]
REAL = [n for n in AVAILABLE if not ENTRIES[n].simulated]
if MISSING:
    print(f"note: not in the data root {DATA_ROOT}, skipped: {', '.join(MISSING)}", file=sys.stderr)


def seeds_of(dataset, method):
    return CLAIM_SEEDS if (dataset, method) in CLAIM_RUNS else SEEDS


def dataset_mcap(wc):
    """The dataset MCAP a run with seed wc.seed reads: realisation k for seed k."""
    return f"{RESULTS}/mcap/{wc.dataset}/r{ENTRIES[wc.dataset].realisation_of(int(wc.seed))}.mcap"


def all_evaluations():
    return [f"{RESULTS}/eval/{d}/{m}/seed{s}.json" for d in AVAILABLE for m in METHODS for s in seeds_of(d, m)]


def sensitivity_input():
    """The study the report shows beside the claims, once it has been run
    (`make sensitivity`): an input then, so that the report follows it."""
    folder = config.get("sensitivity_results")
    path = Path(folder) / "report" / "sensitivity.json" if folder else None
    return [str(path)] if path is not None and path.is_file() else []


def raw_input(wildcards):
    """A simulated dataset's generated raw folder, or a real one's files."""
    entry = ENTRIES[wildcards.dataset]
    if entry.simulated:
        return [f"{RESULTS}/raw/{wildcards.dataset}/r{wildcards.realisation}"]
    return [str(p) for p in registry.input_paths(entry, DATA_ROOT)]


def data_digest(wc):
    """The digest of a simulate or convert job's dataset folder (a variant's:
    its base's, and what it varies); the job adds its stage's code digest."""
    entry = ENTRIES[wc.dataset]
    if entry.variant_of is None:
        return dataset_digest(wc.dataset)
    return dataset_digest(entry.variant_of) + json.dumps(entry.overrides, sort_keys=True)


def variant_option(wc):
    entry = ENTRIES[wc.dataset]
    if entry.variant_of is None:
        return f"--dataset {wc.dataset}"
    spec = json.dumps({"name": wc.dataset} | entry.overrides, sort_keys=True)
    return f"--dataset {entry.variant_of} --variant '{spec}'"


def particles(wc):
    """The run's particle count (0 for methods without), as the runner
    resolves the method's params on this dataset."""
    return int(methods.dataset_params(config["methods"][wc.method], wc.dataset).get("particles", 0))
