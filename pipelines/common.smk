# Shared definitions: the configuration (its methods from the catalogue
# pipelines/methods.yaml, narrowed by --config, checked by
# pipelines/config_checks.py), which datasets exist, which are available,
# where results go. Names are validated before they reach a path or a command.
import json
import logging
import shlex
import sys
from pathlib import Path

from snakemake.common.configfile import load_configfile

from mrslam.datasets import registry
from mrslam.pipelines.cli import configure_logging
from mrslam.pipelines.code_digest import dataset_digest, stage_digests
from mrslam.pipelines import config_checks, keep_outputs, methods, progress
from mrslam.pipelines import results_lock, scheduler_wake, sensitivity
from mrslam.pipelines.chunk import chunk_label, seed_chunks
from mrslam.reports.claims import claim_runs, load_claims

from mrslam.records.errors import DataError

LOG = logging.getLogger("mrslam.pipelines.workflow")
# the configuration files and --config, for the checks and their error lines
SOURCES = config_checks.Sources(
    tuple(map(str, workflow.configfiles)),
    dict(workflow.config_settings.config or {}),
    given_first=not workflow.overwrite_configfiles,
)
try:
    configure_logging()
    # config["methods"] is from here on {name: entry}, as run.smk passes it
    _RESOLVED = config_checks.check_config(config, SOURCES)
    ENTRIES, DATA_ROOT = config_checks.check_start(config, _RESOLVED)
except DataError as exc:
    LOG.error("%s", config_checks.error_line(exc, SOURCES))
    sys.exit(2)
RESULTS = config.get("results", "results")
METHODS = list(config["methods"])
SEEDS = config["seeds"]
VARIANTS = sensitivity.variants(config.get("sensitivity"))
# the runs a claim uses get the claim seeds (docs/evaluation.md, "Report and claims")
CLAIM_SEEDS = sorted(set(SEEDS) | set(config.get("claim_seeds", SEEDS)))
CLAIM_RUNS = claim_runs(load_claims())
# one workflow run per results folder, whatever other Snakemake runs do to
# .snakemake/locks; dry runs, queries and job processes do not lock. The
# jobs hold it too, and end with this process (results_lock.join_workflow).
results_lock.hold(workflow, RESULTS)
# a line per finished job with the time left, a table by rule at the end
PROGRESS = (
    progress.install(workflow, RESULTS) if results_lock.should_lock(workflow) else None
)
CLI = f"{sys.executable} -m mrslam.pipelines.cli"
# one pending scheduler wake-up, not one more per finished job (pipelines/scheduler_wake.py)
scheduler_wake.install()
# a job re-runs when the source of its stage changed (pipelines/code_digest.py)
CODE = stage_digests()
AVAILABLE = [n for n, e in ENTRIES.items() if registry.is_available(e, DATA_ROOT)]
MISSING = [n for n in ENTRIES if n not in AVAILABLE]
SIMULATED = [n for n in AVAILABLE if ENTRIES[n].simulated]
REAL = [n for n in AVAILABLE if not ENTRIES[n].simulated]
if MISSING:
    LOG.warning(
        f"note: not in the data root {DATA_ROOT}, skipped: {', '.join(MISSING)}"
    )


def seeds_of(dataset, method):
    return CLAIM_SEEDS if (dataset, method) in CLAIM_RUNS else SEEDS


# one job runs (or evaluates) a chunk of seeds of one method on one dataset
# (docs/workflow.md, "Chunks of seeds"); one rule per chunk, named after its seeds
SEED_CHUNKS = seed_chunks(SEEDS, CLAIM_SEEDS, config.get("chunk_seeds", 5))


def seed_mcap(dataset, seed):
    """The dataset MCAP a run with `seed` reads: realisation k for seed k."""
    return (
        f"{RESULTS}/mcap/{dataset}/r{ENTRIES[dataset].realisation_of(int(seed))}.mcap"
    )


def chunk_mcaps(chunk):
    return lambda wc: [seed_mcap(wc.dataset, s) for s in chunk]


def run_dir(chunk_seed):
    """A run folder's pattern (wildcards dataset, method) for one seed."""
    return f"{RESULTS}/runs/{{dataset}}/{{method}}/seed{chunk_seed}"


def all_evaluations():
    return [
        f"{RESULTS}/eval/{d}/{m}/seed{s}.json"
        for d in AVAILABLE
        for m in METHODS
        for s in seeds_of(d, m)
    ]


def sensitivity_input():
    """The study the report shows beside the claims, once it has been run
    (`make sensitivity`): an input then, so that the report follows it."""
    folder = config.get("sensitivity_results")
    path = Path(folder) / "report" / "sensitivity.json" if folder else None
    return [str(path)] if path is not None and path.is_file() else []


def sensitivity_duration():
    """The measured duration of `make sensitivity`, from the study's own
    configuration (`measured_duration`), or ''."""
    path = Path(workflow.basedir) / "pipelines" / "config.sensitivity.yaml"
    return str(load_configfile(str(path)).get("measured_duration", ""))


def data_digest(wc):
    """The digest of a simulate or convert job's dataset folder (a variant's:
    its base's, and what it varies); the job adds its stage's code digest."""
    entry = ENTRIES[wc.dataset]
    if entry.variant_of is None:
        return dataset_digest(wc.dataset)
    return dataset_digest(entry.variant_of) + json.dumps(
        entry.overrides, sort_keys=True
    )


def variant_option(wc):
    entry = ENTRIES[wc.dataset]
    if entry.variant_of is None:
        return f"--dataset {wc.dataset}"
    spec = json.dumps({"name": wc.dataset} | entry.overrides, sort_keys=True)
    return f"--dataset {entry.variant_of} --variant '{spec}'"


def particles(wc):
    """The run's particle count (0 for methods without), as the runner
    resolves the method's params on this dataset."""
    return int(
        methods.dataset_params(config["methods"][wc.method], wc.dataset).get(
            "particles", 0
        )
    )


def chunk_runtime(chunk, per_seed):
    """Slurm time request of a chunk: `per_seed(wc)` minutes per seed,
    doubled on a retry."""
    return lambda wc, attempt: attempt * len(chunk) * per_seed(wc)


def run_paths(chunk, name):
    return [f"{run_dir(s)}/{name}" for s in chunk]


def dataset_names(names):
    """A wildcard pattern matching exactly these dataset names."""
    return "|".join(names) if names else "(?!)"


def raw_dirs(chunk):
    return [f"{RESULTS}/raw/{{dataset}}/r{k}" for k in chunk]


def chunk_mcap_outputs(chunk):
    return [f"{RESULTS}/mcap/{{dataset}}/r{k}.mcap" for k in chunk]


def chunk_raw_input(chunk):
    """The inputs of a chunk of realisations: the generated raw folders of a
    simulated dataset, the recorded files of another."""

    def inputs(wc):
        if ENTRIES[wc.dataset].simulated:
            return [f"{RESULTS}/raw/{wc.dataset}/r{k}" for k in chunk]
        return [str(p) for p in registry.input_paths(ENTRIES[wc.dataset], DATA_ROOT)]

    return inputs


REALISED = [n for n in AVAILABLE if ENTRIES[n].has_realisations]


# Methods of kind `external` import an outside system's results instead of
# running (pipelines/import_stage.py; docs/external.md, "Evaluating your own SLAM system").
EXTERNAL = {
    m: methods.external_spec(m, c)
    for m, c in config["methods"].items()
    if methods.is_external(c)
}


def method_config_json(method):
    """A method's entry for its run jobs; an external method's path with
    the results folder filled in."""
    cfg = config["methods"][method]
    if method in EXTERNAL:
        spec = dict(cfg["external"])
        spec["path"] = spec["path"].replace("{results}", RESULTS)
        cfg = {"external": spec}
    return json.dumps(cfg, sort_keys=True)


def external_folder(method, dataset, seed):
    return EXTERNAL[method].folder(
        dataset=dataset,
        seed=int(seed),
        realisation=ENTRIES[dataset].realisation_of(int(seed)),
        results=RESULTS,
    )


def external_inputs(chunk):
    """An external method's results of a chunk's runs, so that a change to
    them re-runs the import: the worked example's folders (written by rule
    external_example_<method>), or the files found in each run's folder (a
    missing folder is the import's one-line error)."""

    def inputs(wc):
        if wc.method not in EXTERNAL:
            return []
        folders = [external_folder(wc.method, wc.dataset, s) for s in chunk]
        if EXTERNAL[wc.method].example_of is not None:
            return [str(f) for f in folders]
        return sorted(
            str(p)
            for f in folders
            if f.is_dir()
            for p in f.rglob("*")
            if p.is_file() and not p.name.startswith(".")
        )

    return inputs
