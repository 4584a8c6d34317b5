# The sensitivity study of the headline claim (`make sensitivity`; docs/evaluation.md,
# "Report and claims"): the paper-literal hybrid / Howard team-APE ratio on variants of
# vicon_lab generated from these parameters (pipelines/sensitivity.py):
# the robot detector's range and heading noise as multiples of the
# scenario's default, with and without robot 2's glimpse of robot 1 before
# the two meet (first mutual detection at about 51 s). Paired seeds, seed k
# on data realisation k of each variant. The default report
# (pipelines/config.yaml, `sensitivity_results`) shows its figure.
data_root: data
results: results/sensitivity
# said beside `make sensitivity` in the reports (tests/benchmarks/RESULTS.md,
# "Claims over data realisations")
measured_duration: 52 min of CPU over 428 jobs at commit e6de637, about 27 min on 2 cores at full use (its wall time was not measured on an idle machine)
datasets: []
sensitivity:
  claim: hybrid_trajectory_error_vs_howard
  dataset: vicon_lab
  detector_noise: [0, 1, 2, 4]
  glimpse: [true, false]
  meeting_s: 45
# the two methods of the claim, from the catalogue pipelines/methods.yaml
# with the params of the default reproduction (no overrides)
methods: [hybrid_literal, howard]
method_params: {}
seeds: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]
comparisons:
  - [hybrid_literal, howard]
