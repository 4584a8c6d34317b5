# Default configuration of the reproduction (`make reproduce`).
# The data root holds the real data sets (see docs/datasets.md, "Data root"); the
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
# The methods to run, in the report's order: names of the catalogue,
# pipelines/methods.yaml, which defines each method once with its params
# (the calibrated ones included; docs/methods.md, "Methods").
methods:
  # dead reckoning: the team frame from the true initial poses, own frames
  - odometry
  - odometry_local
  # Dong, Lee, Han: multi-robot UKF SLAM and its EKF twin, with known and
  # unknown initial poses
  - ukf
  - ukf_unknown
  - ekf
  - ekf_unknown
  # the grid RBPF engine alone, the hybrid method of Saeedi et al. (its
  # default and the paper's Algorithm 3 as printed) and its baseline,
  # Howard 2006, on the same engine with the same particle count (docs/methods.md,
  # "Fairness")
  - rbpf
  - hybrid
  - hybrid_literal
  - howard
  - howard_known
  # GTSAM smoothing reference: the "best achievable" line of the report
  - posegraph
# Overrides of the catalogue's params for this configuration, e.g.
# `hybrid: {particles: 50}` (laid over the entry's params; a nested
# mapping such as per_dataset key by key). None: every method runs as the
# catalogue defines it.
method_params: {}
# Seed k runs on data realisation k where the data are synthetic (docs/evaluation.md,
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
