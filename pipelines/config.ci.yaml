# The CI configuration: the same rules on a small matrix.
# Its report is diffed against reports/baseline/metrics.json.
data_root: data
results: results/ci
datasets:
  - vicon_lab
  - landmark_field
  - csail
# The methods: names of the catalogue pipelines/methods.yaml, which
# defines each once with its params (docs/methods.md, "Methods").
methods:
  - odometry
  - odometry_local
  - ukf
  - ukf_unknown
  - ekf
  - ekf_unknown
  # Every method behind a claim: the grid RBPF engine, the hybrid method
  # (default and paper-literal), its baseline Howard (both
  # initialisations) and the pose-graph reference,
  # on the simulated vicon_lab and the real csail (landmark_field has no
  # laser: the particle filters are reported not applicable there).
  - rbpf
  - hybrid
  - hybrid_literal
  - howard
  - howard_known
  - posegraph
  # The worked example of external methods (docs/external.md, "Evaluating your own
  # SLAM system"): the runs of rbpf and odometry written as slam_toolbox's
  # bag and as TUM files, then imported as an outside system's results;
  # their metrics equal the runs' own (the comparisons).
  - rbpf_slam_toolbox
  - odometry_tum
# Overrides of the catalogue's params (pipelines/config.yaml): none, the
# CI matrix runs the methods of the default reproduction as they are.
method_params: {}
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
