# The CI configuration: the same rules on a small matrix.
# Its report is diffed against reports/baseline/metrics.json.
data_root: data
results: results/ci
datasets:
  - vicon_lab
  - landmark_field
  - csail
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
  # Every method behind a claim: the grid RBPF engine, the hybrid method
  # (default and paper-literal), its baseline Howard (both
  # initialisations) and the pose-graph reference,
  # on the simulated vicon_lab and the real csail (landmark_field has no
  # laser: the particle filters are reported not applicable there).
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
  # The worked example of external methods (README, "Evaluating your own
  # SLAM system"): the runs of rbpf and odometry written as slam_toolbox's
  # bag (/tf and /map) and as TUM files, then imported as an outside
  # system's results; their metrics equal the runs' own (the comparisons).
  rbpf_slam_toolbox:
    external:
      path: "{results}/external/slam_toolbox/{dataset}/seed{seed}"
      format: ros2
      frame: per_robot
      example_of: rbpf
  odometry_tum:
    external:
      path: "{results}/external/tum/{dataset}/seed{seed}"
      format: tum
      frame: common
      example_of: odometry
seeds: [1, 2, 3]
# the sensitivity study whose figure the report shows, or whose absence it states
sensitivity_results: results/sensitivity
comparisons:
  - [hybrid, howard]
  - [hybrid_literal, howard]
  - [ukf, ekf]
  - [ukf_unknown, ekf_unknown]
  - [odometry, odometry_local]
  - [rbpf_slam_toolbox, rbpf]
  - [odometry_tum, odometry]
