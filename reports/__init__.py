"""Metrics, statistics, the claims table and verdicts, figures, the HTML
report and the diff against the committed baseline (README, "Evaluation",
"Report and claims", "CI report diff")."""
