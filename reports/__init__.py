"""The claims table and verdicts, the aggregate over runs, figures, the
HTML report and the diff against the committed baseline
(docs/evaluation.md, "Report and claims"; docs/workflow.md, "CI report
diff"); the metrics they show come from `mrslam.evaluation`."""
