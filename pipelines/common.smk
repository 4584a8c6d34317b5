# Shared definitions: which datasets exist, which are available, where
# results go. Names are validated before they reach a path or a command.
import json
import sys
from pathlib import Path

from mrslam.datasets import registry
from mrslam.pipelines.code_digest import dataset_digest, stage_digests
from mrslam.pipelines import methods, results_lock

from mrslam.datasets.errors import DataError


def _checked_start():
    """Every name, entry and method parameter checked before any job runs:
    one line naming the key and exit 2 on a problem, no traceback."""
    try:
        entries = {name: registry.load_entry(name) for name in config["datasets"]}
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


def raw_input(wildcards):
    """A simulated dataset's generated raw folder, or a real one's files."""
    entry = ENTRIES[wildcards.dataset]
    if entry.simulated:
        return [f"{RESULTS}/raw/{wildcards.dataset}"]
    return [str(p) for p in registry.input_paths(entry, DATA_ROOT)]


def particles(wc):
    """The run's particle count (0 for methods without), as the runner
    resolves the method's params on this dataset."""
    return int(methods.dataset_params(config["methods"][wc.method], wc.dataset).get("particles", 0))
