"""Format adapters: the raw logs (CARMEN, MRCLAM, VICON-lab recordings,
the simulator) to the typed streams of `streams.py`, the canonical MCAP
files and the run record in and out, and the registry of data sets and the
data root (docs/datasets.md, "Datasets"; docs/mcap.md, "Canonical MCAP")."""
