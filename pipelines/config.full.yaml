# The full matrix: every dataset, every method of pipelines/config.yaml,
# the particle-count variants 10 / 30 / 100 of the particle-filter methods
# (rbpf, hybrid, howard), 20 seeds: 8 x 17 x 20 = 2720 runs, 5625 jobs
# (seed k on data realisation k: 20 realisations of each of the 6 synthetic
# datasets, one of each recording).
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
methods:
  # Every method of pipelines/config.yaml, with its parameters.
  odometry:
    module: odometry_method
    params: {init: oracle}
  odometry_local:
    module: odometry_method
    params: {init: none}
  ukf:
    module: ukf_method
    params: &ukf_params
      init: oracle
      association: known
      duplicates: ignore
      per_dataset:
        mrclam6: {trans_var_rate: 1.0e-4, trans_var_dist: 5.0e-3, rot_var_rate: 1.5e-3, rot_var_dist: 1.0e-3,
                  rot_var_turn: 1.0e-3, range_sd: 0.05, range_sd_per_m: 0.05, bearing_sd: 0.02}
        landmark_field: {trans_var_rate: 1.0e-6, trans_var_dist: 1.0e-4, rot_var_rate: 1.0e-6, rot_var_dist: 1.0e-4,
                         rot_var_turn: 1.0e-4, range_sd: 0.05, bearing_sd: 0.035}
  ukf_unknown:
    module: ukf_method
    params:
      <<: *ukf_params
      init: encounter
  ekf:
    module: ekf_method
    params: *ukf_params
  ekf_unknown:
    module: ekf_method
    params:
      <<: *ukf_params
      init: encounter
  # Grid RBPF, hybrid, Howard (known and unknown initial poses) and the
  # GTSAM reference, as in pipelines/config.yaml (30 particles).
  rbpf:
    module: rbpf_method
    params: {particles: 30}
  hybrid:
    module: hybrid_method
    params: {particles: 30}
  # The hybrid as the seed's Algorithm 3 prints it: it merges at the first
  # successful relativePose. The hybrid's claims are measured on both; `hybrid` waits for
  # a later attempt that agrees (README, "Merge safeguard").
  hybrid_literal:
    module: hybrid_method
    params: {particles: 30, merge_confirmations: 0}
  howard:
    module: howard_method
    params: {particles: 30, init: encounter}
  howard_known:
    module: howard_method
    params: {particles: 30, init: oracle}
  posegraph:
    module: posegraph_method
    params: {solver: batch}
  # Particle-count variants of the methods that take `particles` (rbpf,
  # hybrid, howard): one method entry per count, each its own column in the
  # report and its own jobs on a cluster. The 30-particle variant is the
  # entry above (no duplicate runs); these add 10 and 100.
  rbpf_p10:
    module: rbpf_method
    params: {particles: 10}
  rbpf_p100:
    module: rbpf_method
    params: {particles: 100}
  hybrid_p10:
    module: hybrid_method
    params: {particles: 10}
  hybrid_p100:
    module: hybrid_method
    params: {particles: 100}
  howard_p10:
    module: howard_method
    params: {particles: 10, init: encounter}
  howard_p100:
    module: howard_method
    params: {particles: 100, init: encounter}
  # TO ADD when they land: every method that pipelines/config.yaml gains,
  # with the same parameters (keep every entry of config.yaml here and
  # identical: Slurm jobs merge config.yaml into this file, see
  # pipelines/profiles/slurm/config.yaml), and
  # `<method>_p10` / `_p100` for any new method that takes `particles`
  # (howard_known_p10 / _p100 too, if Howard with known poses should be
  # swept as well).
seeds: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20]
# Paired comparisons (reported per dataset when both methods ran): those of
# pipelines/config.yaml, the particle counts against each other, and
# hybrid against Howard at equal particle counts.
# the sensitivity study whose figure the report shows, or whose absence it states
sensitivity_results: results/sensitivity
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
