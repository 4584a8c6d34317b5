# Snakemake profile: every job on this machine (the default; what
# `make reproduce` / `make ci-report` do with their command-line flags).
#
#   .venv/bin/snakemake --profile pipelines/profiles/local [--configfile ...]
#
# The rules declare threads, mem_mb and runtime for cluster runs (see
# pipelines/profiles/slurm/); locally only `cores` bounds the parallelism,
# plus the memory cap below, so that heavy jobs (RBPF with many particles)
# are never started together beyond what the machine holds.
cores: all
resources:
  - mem_mb=20000
show-failed-logs: true
rerun-incomplete: true
# as the Makefile's SCHEDULER: Snakemake stats every input of every ready
# job before each choice, which took most of a core with hundreds ready
scheduler: greedy
scheduler-subsample: 16
