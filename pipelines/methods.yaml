# The catalogue of methods: every method a configuration of pipelines/ runs,
# defined once, with its parameters (the calibrated ones included). A
# configuration names the methods it runs (`methods: [odometry, ukf, ...]`)
# and may override a parameter here, visibly, under `method_params:`
# (pipelines/catalogue.py; docs/methods.md, "Methods"). tests/test_method_catalogue.py
# checks that no shipped configuration defines a method of its own, that
# each makes only the overrides it declares, and that every entry here is
# run by one of them.
#
# An entry is a declared method (`module:`, one of algorithms/registry.py's
# METHODS) with its `params` (which reach the method's run(); the runner
# adds the oracle inputs the method declares, and resolves `per_dataset`
# overrides), or an outside system's results
# (`external`, pipelines/methods.py; docs/external.md, "Evaluating your own SLAM
# system").
methods:
  # Dead reckoning: the team frame from the true initial relative poses
  # (oracle-initialised), and each robot in its own frame.
  odometry:
    module: odometry
    params: {init: oracle}
  odometry_local:
    module: odometry
    params: {init: none}
  # Dong, Lee, Han: multi-robot UKF SLAM, and its EKF twin (same models).
  # The noise settings per dataset were calibrated once against each
  # dataset's ground truth (results are flat across a sweep around them).
  ukf:
    module: ukf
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
    module: ukf
    params:
      <<: *ukf_params
      init: encounter
  ekf:
    module: ukf
    params:
      <<: *ukf_params
      filter: ekf
  ekf_unknown:
    module: ukf
    params:
      <<: *ukf_params
      filter: ekf
      init: encounter
  # Grid RBPF engine alone (each robot in its own frame), the hybrid method
  # of Saeedi et al. and its baseline, Howard 2006, on the same engine with
  # the same particle count (see docs/methods.md, "Fairness").
  rbpf:
    module: rbpf
    params: {particles: 30}
  hybrid:
    module: hybrid
    params: {particles: 30}
  # The hybrid as the seed's Algorithm 3 prints it: it merges at the first
  # successful relativePose. The hybrid's claims are measured on both; `hybrid` refuses
  # a success another placement explains almost as well by its walls (docs/methods.md,
  # "Merge safeguard").
  hybrid_literal:
    module: hybrid
    params: {particles: 30, merge_rule: literal}
  howard:
    module: howard
    params: {particles: 30, init: encounter}
  howard_known:
    module: howard
    params: {particles: 30, init: oracle}
  # GTSAM smoothing reference: the "best achievable" line of the report.
  posegraph:
    module: posegraph
    params: {solver: batch}
  # Particle-count variants of the methods that take `particles` (rbpf,
  # hybrid, howard) for the full matrix (pipelines/config.full.yaml): one
  # method per count, each its own column in the report and its own jobs on
  # a cluster. The 30-particle variant is the method itself (no duplicate
  # runs); these add 10 and 100. A new method that takes `particles` gets
  # its `<method>_p10` / `_p100` here and in config.full.yaml
  # (howard_known_p10 / _p100 too, if Howard with known poses should be
  # swept as well).
  rbpf_p10:
    module: rbpf
    params: {particles: 10}
  rbpf_p100:
    module: rbpf
    params: {particles: 100}
  hybrid_p10:
    module: hybrid
    params: {particles: 10}
  hybrid_p100:
    module: hybrid
    params: {particles: 100}
  howard_p10:
    module: howard
    params: {particles: 10, init: encounter}
  howard_p100:
    module: howard
    params: {particles: 100, init: encounter}
  # The worked example of external methods (docs/external.md, "Evaluating your own
  # SLAM system"), run by the CI configuration: the runs of rbpf and
  # odometry written as slam_toolbox's bag (/tf and /map) and as TUM files,
  # then imported as an outside system's results; their metrics equal the
  # runs' own (the comparisons).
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
