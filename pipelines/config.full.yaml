# The full matrix: every dataset, every method of pipelines/config.yaml,
# the particle-count variants 10 / 30 / 100 of the particle-filter methods
# (rbpf, hybrid, howard), 20 seeds: 8 datasets x 18 methods x 20 seeds =
# 2880 runs, in 1193 jobs with chunks of 5 seeds and every real data set
# in the data root (seed k on data realisation k: 20 realisations of each
# of the 6 datasets that have them, the simulated ones and the recordings
# whose noise is synthesised, and one of each of the other 2 recordings).
# Locally:       make full-report        (pipelines/profiles/local)
# On a cluster:  make full-report-slurm  (pipelines/profiles/slurm)
# Measured wall time and per-job resources: tests/benchmarks/RESULTS.md,
# section "Cluster runs".
data_root: data
results: results/full
datasets:
  - vicon_lab
  - ap_hill
  - landmark_field
  - intel
  - csail
  - fr079
  - mrclam6
  - loop5
# The methods: names of the catalogue pipelines/methods.yaml, which
# defines each once with its params (docs/methods.md, "Methods").
methods:
  # every method of pipelines/config.yaml (tests/test_method_catalogue.py
  # checks that this list holds them all: a method config.yaml gains is
  # named here too)
  - odometry
  - odometry_local
  - ukf
  - ukf_unknown
  - ekf
  - ekf_unknown
  - rbpf
  - hybrid
  - hybrid_literal
  - howard
  - howard_known
  - posegraph
  # Particle-count variants of the methods that take `particles` (rbpf,
  # hybrid, howard): one method per count, each its own column in the
  # report and its own jobs on a cluster. The 30-particle variant is the
  # method above (no duplicate runs); these add 10 and 100. A new method
  # that takes `particles` gets its `<method>_p10` / `_p100` in the
  # catalogue and here.
  - rbpf_p10
  - rbpf_p100
  - hybrid_p10
  - hybrid_p100
  - howard_p10
  - howard_p100
# Overrides of the catalogue's params (pipelines/config.yaml): none, every
# method runs with the params of the default reproduction.
method_params: {}
seeds: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20]
# the sensitivity study whose figure the report shows, or whose absence it states
sensitivity_results: results/sensitivity
# Paired comparisons (reported per dataset when both methods ran): those of
# pipelines/config.yaml, the particle counts against each other, and
# hybrid against Howard at equal particle counts.
comparisons:
  - [hybrid, howard]
  - [hybrid_literal, howard]
  - [ukf, ekf]
  - [ukf_unknown, ekf_unknown]
  - [odometry, odometry_local]
  - [hybrid_p10, howard_p10]
  - [hybrid_p100, howard_p100]
  - [rbpf_p10, rbpf_p100]
  - [rbpf, rbpf_p100]
