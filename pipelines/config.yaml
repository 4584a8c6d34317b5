# Default configuration of the reproduction (`make reproduce`).
# The data root holds the real data sets (see README, "Data root"); the
# environment variable MRSLAM_DATA_ROOT overrides it.
data_root: data
results: results
# Datasets; real ones whose files are not in the data root are skipped with
# a notice, simulated ones are always generated.
datasets:
  - vicon_lab
  - ap_hill
  - landmark_field
  - intel
  - csail
  - fr079
  - mrclam6
  - loop5
# A method is a module under algorithms/ plus this entry. `params` reach
# the module's run(); the runner adds the oracle inputs a module declares.
methods:
  odometry:
    module: odometry_method
    params: {init: oracle}
  odometry_local:
    module: odometry_method
    params: {init: none}
  # Dong, Lee, Han: multi-robot UKF SLAM, and its EKF twin (same models).
  # The noise settings per dataset were calibrated once against each
  # dataset's ground truth (results are flat across a sweep around them).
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
  # Grid RBPF engine alone (each robot in its own frame), the hybrid method
  # of Saeedi et al. and its baseline, Howard 2006, on the same engine with
  # the same particle count (see README, "Fairness").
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
  # GTSAM smoothing reference: the "best achievable" line of the report.
  posegraph:
    module: posegraph_method
    params: {solver: batch}
# Seed k runs on data realisation k where the data are synthetic (README,
# "Report and claims"). The runs a claim uses (the methods it names, on the
# datasets it applies to: reports/claims.yaml) get `claim_seeds`, every
# other run `seeds`.
seeds: [1, 2, 3, 4, 5]
claim_seeds: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20]
# The sensitivity study (`make sensitivity`, pipelines/config.sensitivity.yaml)
# whose figure the report shows once it has been run.
sensitivity_results: results/sensitivity
# Paired comparisons reported per dataset (when both methods ran).
comparisons:
  - [hybrid, howard]
  - [hybrid_literal, howard]
  - [ukf, ekf]
  - [ukf_unknown, ekf_unknown]
  - [odometry, odometry_local]
