# Every claim of the two papers, with the expression that measures it and
# the datasets it applies to (docs/evaluation.md, "Report and claims").
#
# measure.kind:
#   ratio - per seed, metric of `numerator` over metric of `denominator`
#           (each "<method>.<metric>"), paired by seed (same seed, same data
#           realisation), summarised on the log scale (geometric mean);
#   value - one metric "<method>.<metric>", summarised on `scale` (linear
#           unless given; log for a metric that is itself a ratio).
# decision: the rule; `reproduced` when the 95% interval lies entirely below
#   `below` (or above `above`), `contradicted` when it lies entirely on the
#   other side, `inconclusive` when it straddles it (reports/claims.py).
# beside: metrics shown next to the measured value, not decided on.
# departure: where the method measured departs from the paper's algorithm,
#   named on its rows.
# The hybrid's claims are measured twice: on `hybrid_literal`, the method as
# the seed's Algorithm 3 prints it, and on the default `hybrid`, which adds
# the merge safeguard (docs/methods.md, "Merge safeguard"). Timing claims use
# the process CPU time (`cpu_time.*`), which moves far less with the
# machine's load than wall time; the wall time is shown beside.
- id: hybrid_trajectory_error_vs_howard
  paper: Saeedi, Trentini, Li - A Hybrid Approach for Multiple-robot SLAM with Particle Filtering
  source:
    file: 000_e18de6dee13d8fc9.txt
    quote: "The trajectory error of the Hybrid Algorithm is 3.5% less than A. Howard's algorithm."
  datasets: [vicon_lab, ap_hill, intel, csail, fr079]
  measure:
    kind: ratio
    numerator: hybrid_literal.team_ape_rmse
    denominator: howard.team_ape_rmse
  beside:
    Howard team APE [m]: howard.team_ape_rmse
  paper_value: 0.965
  decision: {below: 1.0}
  meaning: team APE of the hybrid (paper-literal) over Howard's, over the robots both place in their common frame; below 1 means the hybrid's trajectories are better

- id: hybrid_batch_update_time
  paper: Saeedi, Trentini, Li - A Hybrid Approach for Multiple-robot SLAM with Particle Filtering
  source:
    file: 000_e18de6dee13d8fc9.txt
    quote: "The time required to update the information in the batch mode was approx. 0.25 seconds"
  datasets: [vicon_lab, ap_hill, intel, csail, fr079]
  measure:
    kind: value
    metric: hybrid_literal.cpu_time.integration_whole_per_merge_s
  beside:
    wall time [s]: hybrid_literal.time.integration_whole_per_merge_s
    merge latency, integration alone (CPU, all merges) [s]: hybrid_literal.cpu_time.integration_s
  paper_value: 0.25
  decision: {below: 0.5}
  meaning: CPU seconds of the whole fusion per merge, the hybrid's integration (particle regeneration + batch update) plus the deferred fusion it leaves (fused tiles computed when first read, phase deferred_fusion); "about 0.25 s" is taken as at most twice that

- id: howard_integration_time
  paper: Saeedi, Trentini, Li - A Hybrid Approach for Multiple-robot SLAM with Particle Filtering
  source:
    file: 000_e18de6dee13d8fc9.txt
    quote: "The time required to update the maps using A. Howard's algorithm was approx. 12 seconds"
  datasets: [vicon_lab, ap_hill, intel, csail, fr079]
  measure:
    kind: ratio
    numerator: howard.cpu_time.integration_whole_per_merge_s
    denominator: hybrid_literal.cpu_time.integration_whole_per_merge_s
  beside:
    Howard wall time per merge [s]: howard.time.integration_whole_per_merge_s
    hybrid wall time per merge [s]: hybrid_literal.time.integration_whole_per_merge_s
  paper_value: 48.0
  decision: {above: 10.0}
  meaning: how many times more CPU time Howard's integration (backward replay) takes per merge than the hybrid's whole fusion (batch update plus deferred fusion; paper 12 s / 0.25 s = 48); reproduced when at least an order of magnitude

# The same three claims on the default `hybrid` (merge safeguard).
- id: hybrid_default_trajectory_error_vs_howard
  paper: Saeedi, Trentini, Li - A Hybrid Approach for Multiple-robot SLAM with Particle Filtering
  source:
    file: 000_e18de6dee13d8fc9.txt
    quote: "The trajectory error of the Hybrid Algorithm is 3.5% less than A. Howard's algorithm."
  departure: &departure "merges checked for aliasing by wall evidence and robot sightings (not in Algorithm 3): a relativePose success is committed only when no distinct hypothesis explains the walls nearly as well, and not when it places a robot where another's line-of-sight detector, where the dataset states one, should have seen it and did not"
  datasets: [vicon_lab, ap_hill, intel, csail, fr079]
  measure:
    kind: ratio
    numerator: hybrid.team_ape_rmse
    denominator: howard.team_ape_rmse
  beside:
    Howard team APE [m]: howard.team_ape_rmse
  paper_value: 0.965
  decision: {below: 1.0}
  meaning: team APE of the default hybrid (merge safeguard) over Howard's, over the robots both place in their common frame; below 1 means the hybrid's trajectories are better

- id: hybrid_default_batch_update_time
  paper: Saeedi, Trentini, Li - A Hybrid Approach for Multiple-robot SLAM with Particle Filtering
  source:
    file: 000_e18de6dee13d8fc9.txt
    quote: "The time required to update the information in the batch mode was approx. 0.25 seconds"
  departure: *departure
  datasets: [vicon_lab, ap_hill, intel, csail, fr079]
  measure:
    kind: value
    metric: hybrid.cpu_time.integration_whole_per_merge_s
  beside:
    wall time [s]: hybrid.time.integration_whole_per_merge_s
    merge latency, integration alone (CPU, all merges) [s]: hybrid.cpu_time.integration_s
  paper_value: 0.25
  decision: {below: 0.5}
  meaning: CPU seconds of the default hybrid's whole fusion per merge (as for the paper-literal one); "about 0.25 s" is taken as at most twice that

- id: howard_integration_time_vs_hybrid_default
  paper: Saeedi, Trentini, Li - A Hybrid Approach for Multiple-robot SLAM with Particle Filtering
  source:
    file: 000_e18de6dee13d8fc9.txt
    quote: "The time required to update the maps using A. Howard's algorithm was approx. 12 seconds"
  departure: *departure
  datasets: [vicon_lab, ap_hill, intel, csail, fr079]
  measure:
    kind: ratio
    numerator: howard.cpu_time.integration_whole_per_merge_s
    denominator: hybrid.cpu_time.integration_whole_per_merge_s
  beside:
    Howard wall time per merge [s]: howard.time.integration_whole_per_merge_s
    hybrid wall time per merge [s]: hybrid.time.integration_whole_per_merge_s
  paper_value: 48.0
  decision: {above: 10.0}
  meaning: how many times more CPU time Howard's integration takes per merge than the default hybrid's whole fusion (paper 12 s / 0.25 s = 48); reproduced when at least an order of magnitude

- id: ukf_transformed_landmarks_worse_after_merge
  paper: Dong, Lee, Han - Multi-robot SLAM based on Enhanced UKF
  source:
    file: 001_b486eab2892c7fa5.txt
    quote: "After the transformation, the transformed landmarks will get bigger errors than the landmarks of robot1"
  datasets: [landmark_field, mrclam6]
  measure:
    kind: value
    metric: ukf_unknown.merge_landmark_error_ratio
    scale: log
  paper_value: null
  decision: {above: 1.0}
  meaning: RMSE of robot 2's transformed landmarks over robot 1's, right after the merge

- id: ukf_landmark_error_decreases_after_merge
  paper: Dong, Lee, Han - Multi-robot SLAM based on Enhanced UKF
  source:
    file: 001_b486eab2892c7fa5.txt
    quote: "then let the robots go on performing the algorithm, we get the better result"
  datasets: [landmark_field, mrclam6]
  measure:
    kind: value
    metric: ukf_unknown.transformed_landmark_error_final_over_merge
    scale: log
  paper_value: null
  decision: {below: 1.0}
  meaning: RMSE of the transformed landmarks at the end of the run over the RMSE right after the merge
