# Shared definitions: which datasets exist, which are available, where
# results go. Names are validated before they reach a path or a command.
import json
import sys
from pathlib import Path

from mrslam.datasets import registry
from mrslam.pipelines.code_digest import stage_digests
from mrslam.pipelines.run_stage import load_method

RESULTS = config.get("results", "results")
METHODS = list(config["methods"])
SEEDS = config["seeds"]
DATA_ROOT = registry.resolve_data_root(config.get("data_root"))
CLI = f"{sys.executable} -m mrslam.pipelines.cli"
# a job re-runs when the source of its stage changed (pipelines/code_digest.py)
CODE = stage_digests()

ENTRIES = {name: registry.load_entry(name) for name in config["datasets"]}
for _name, _cfg in config["methods"].items():
    # fail at start-up, not hours later in the first job of that method
    load_method(_name, _cfg)
for _pair in config.get("comparisons", []):
    registry.check_name(_pair[0], "method")
    registry.check_name(_pair[1], "method")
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
