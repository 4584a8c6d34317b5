# The reproduction workflow: raw logs -> MCAP -> methods x seeds -> metrics
# -> report. Stages live in pipelines/*.smk; the configuration is narrowed
# by --config datasets=, methods=, seeds= and validated at start-up
# (pipelines/common.smk). `--configfile pipelines/config.ci.yaml` selects the
# CI matrix.


# Only when no --configfile is given: Slurm jobs restart Snakemake with the
# run's --configfile but without --replace-workflow-config, and the default
# file would then be merged into, say, the CI matrix.
if not workflow.overwrite_configfiles:

    configfile: "pipelines/config.yaml"


include: "pipelines/common.smk"
include: "pipelines/convert.smk"
include: "pipelines/run.smk"
include: "pipelines/external.smk"
include: "pipelines/evaluate.smk"
include: "pipelines/report.smk"


onsuccess:
    keep_outputs.succeeded(KEEP)
    if PROGRESS is not None:
        PROGRESS.show_table()


onerror:
    keep_outputs.failed(KEEP, workflow)
    if PROGRESS is not None:
        PROGRESS.show_table()


rule all:
    default_target: True
    input:
        f"{RESULTS}/mcap/summary.md",
        f"{RESULTS}/report",


# Once every rule is defined, before any job runs: the outputs of the last
# complete run stay until this run has replaced them (pipelines/keep_outputs.py).
KEEP = keep_outputs.start(workflow, RESULTS)
if KEEP is not None:
    logging.getLogger("snakemake").addHandler(keep_outputs.Release(KEEP, workflow))
