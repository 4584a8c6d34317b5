"""The workflow's stages, called by the Snakemake rules through `cli.py`:
convert, simulate, run, evaluate, report; chunks of seeds per job, the
code digests that decide re-runs, progress (README, "Workflow")."""
