# The reproduction workflow: raw logs -> MCAP -> methods x seeds -> metrics
# -> report. Stages live in pipelines/*.smk; the configuration is validated
# at start-up. `--configfile pipelines/config.ci.yaml` selects the CI matrix.
from snakemake.utils import validate


# Only when no --configfile is given: Slurm jobs restart Snakemake with the
# run's --configfile but without --replace-workflow-config, and the default
# file would then be merged into, say, the CI matrix.
if not workflow.overwrite_configfiles:

    configfile: "pipelines/config.yaml"



validate(config, schema="pipelines/config.schema.yaml")


include: "pipelines/common.smk"
include: "pipelines/convert.smk"
include: "pipelines/run.smk"
include: "pipelines/evaluate.smk"
include: "pipelines/report.smk"


onsuccess:
    if PROGRESS is not None:
        print(PROGRESS.table(), file=sys.stderr)


onerror:
    if PROGRESS is not None:
        print(PROGRESS.table(), file=sys.stderr)


rule all:
    input:
        f"{RESULTS}/mcap/summary.md",
        f"{RESULTS}/report",
    default_target: True
