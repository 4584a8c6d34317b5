"""The workflow's stages, called by the Snakemake rules through `cli.py`:
convert, simulate, run, evaluate, report; chunks of seeds per job, the
code digests that decide re-runs, progress (docs/workflow.md, "Workflow").

Importing the package pins NumPy's SIMD kernels before NumPy is loaded
(`numeric_env.py`; docs/workflow.md, "Same numbers on every machine")."""

from mrslam.pipelines import numeric_env

numeric_env.pin()
