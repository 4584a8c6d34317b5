"""The evaluate stage: the metric registry (`metric_registry`), the metric
functions over trajectories and maps (`trajectory_metrics`, `map_metrics`),
the evaluator's view of a run (`run_view`) and the statistics over seeds
(`statistics`) (docs/evaluation.md, "Evaluation")."""
