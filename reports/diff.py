"""Compare a fresh metrics.json with a baseline, metric by metric.

Prints a Markdown table of what changed; `check` is False when any metric
moved beyond its tolerance or disappeared.

Rules are tried in order; the first whose pattern (fnmatch) matches
"<metric>.<statistic>" (the key without "<dataset>.<method>.") applies:
- abs/rel: |fresh - baseline| <= abs + rel * |baseline|;
- ratio: baseline / ratio <= fresh <= baseline * ratio, or the two within
  `floor` of each other (a difference too small to time reliably);
- ignore: not compared.
Each metric's own rule comes from its declaration
(`metric_types.Metric.tolerance`); the rules of the statistics below
apply to every metric."""

from __future__ import annotations

import fnmatch
import json
import math
from dataclasses import dataclass
from pathlib import Path

from mrslam.evaluation.metric_registry import diff_rules

# t statistics of paired comparisons are not compared (their p-values are,
# loosely); seed and pair counts must not change; spreads move more than
# means; anything else, including strings, verdicts and the keys no metric
# declares, by the default.
STATISTIC_RULES_FIRST = (
    {"pattern": "*.t_statistic", "ignore": True},
    {"pattern": "*.p_value", "abs": 0.25},
)
STATISTIC_RULES_LAST = (
    {"pattern": "*.n_seeds", "abs": 0},
    {"pattern": "*.n_pairs", "abs": 0},
    {"pattern": "*.std", "abs": 0.01, "rel": 0.25},
    {"pattern": "*", "abs": 0.005, "rel": 0.05},
)


class ReportInputError(Exception):
    """A metrics file that is missing or unreadable; the message names it."""


@dataclass
class Change:
    key: str
    baseline: object
    fresh: object
    rule: str
    ok: bool


def load_rules() -> list[dict]:
    """Every rule in the order tried: comparisons of volatile metrics
    between methods (ignored) first, then the statistics', then the
    metrics' own, then the defaults."""
    own = diff_rules()
    between = [r for r in own if r["pattern"].startswith("*_vs_*.")]
    return between + list(STATISTIC_RULES_FIRST) + [r for r in own if r not in between] + list(STATISTIC_RULES_LAST)


def _metric_part(key: str) -> str:
    parts = key.split(".")
    return ".".join(parts[2:]) if len(parts) > 2 else key


def _rule_for(key: str, rules: list[dict]) -> dict:
    tail = _metric_part(key)
    return next(r for r in rules if fnmatch.fnmatchcase(tail, r["pattern"]))


def _within(b, f, rule: dict) -> bool:
    if isinstance(b, str) or isinstance(f, str) or b is None or f is None:
        return b == f
    if math.isnan(b) or math.isnan(f):
        return math.isnan(b) and math.isnan(f)
    if "ratio" in rule:
        if abs(f - b) <= rule.get("floor", 0.0):
            return True
        lo, hi = sorted((b / rule["ratio"], b * rule["ratio"]))
        return lo <= f <= hi
    return abs(f - b) <= rule.get("abs", 0.0) + rule.get("rel", 0.0) * abs(b)


MACHINE_VERDICT_RULE = "machine-dependent claim: fails only between reproduced and contradicted"


def _machine_dependent_verdict(key: str, baseline: dict) -> bool:
    """A verdict key of a claim the baseline marks as timing-based."""
    if not (key.startswith("claims.") and key.endswith(".verdict")):
        return False
    claim = key.split(".")[1]
    return baseline.get(f"claims.{claim}.machine_dependent") == "yes"


def tolerated_verdict_move(key: str, a, b, baseline: dict) -> bool:
    """Whether verdict `a` -> `b` of `key` is a timing verdict moving to or
    from inconclusive, which no comparison of two runs counts as a change."""
    return _machine_dependent_verdict(key, baseline) and {a, b} != {"reproduced", "contradicted"}


def compare(baseline: dict, fresh: dict, rules: list[dict] | None = None) -> tuple[list[Change], list[str]]:
    """Changes of compared keys (ok or not), and keys new in `fresh`. The
    verdict of a machine-dependent claim may move to or from inconclusive
    (a timing verdict from a few seeds sits near its rule on some
    machines); reproduced against contradicted still fails."""
    rules = rules or load_rules()
    changes = []
    for key in sorted(baseline):
        rule = _rule_for(key, rules)
        if rule.get("ignore"):
            continue
        if key not in fresh:
            changes.append(Change(key, baseline[key], None, "missing", False))
            continue
        b, f = baseline[key], fresh[key]
        if b != f and _machine_dependent_verdict(key, baseline):
            changes.append(Change(key, b, f, MACHINE_VERDICT_RULE, tolerated_verdict_move(key, b, f, baseline)))
        elif b != f:
            desc = ", ".join(f"{k}={v}" for k, v in rule.items() if k != "pattern")
            changes.append(Change(key, b, f, desc, _within(b, f, rule)))
    new = sorted(set(fresh) - set(baseline))
    return changes, new


def _fmt(v) -> str:
    return f"{v:.6g}" if isinstance(v, float) else str(v)


def markdown(changes: list[Change], new: list[str], verbose: bool = False) -> str:
    """The changed keys (only those beyond tolerance unless `verbose`), the
    summary line first and again last, where a truncated CI log still shows
    it."""
    bad = [c for c in changes if not c.ok]
    summary = f"Report diff: {len(bad)} beyond tolerance, {len(changes) - len(bad)} within, {len(new)} new keys"
    shown = sorted(changes if verbose else bad, key=lambda c: (c.ok, c.key))
    lines = [summary, ""]
    verdicts = [c for c in changes if c.key.startswith("claims.") and c.key.endswith(".verdict")]
    for c in sorted(verdicts, key=lambda c: (c.ok, c.key)):
        claim, _, dataset = c.key.removeprefix("claims.").removesuffix(".verdict").partition(".")
        where = f" on {dataset}" if dataset else " (overall)"
        what = "Verdict changed" if not c.ok else "Timing verdict moved (machine-dependent, not failing)"
        lines.append(f"{what}: claim {claim}{where}: {c.baseline} -> {c.fresh or 'missing'}")
    if verdicts:
        lines.append("")
    if shown:
        lines += ["| metric | baseline | fresh | tolerance | within |", "|---|---:|---:|---|---|"]
        for c in shown:
            within = "yes" if c.ok else "**NO**"
            lines.append(f"| {c.key} | {_fmt(c.baseline)} | {_fmt(c.fresh)} | {c.rule} | {within} |")
    if new:
        lines += ["", "New keys (not in the baseline): " + ", ".join(new)]
    if shown:
        lines += ["", summary]
    return "\n".join(lines) + "\n"


def _load(path: Path, what: str) -> dict:
    path = Path(path)
    if not path.is_file():
        raise ReportInputError(f"{path}: {what} not found")
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise ReportInputError(f"{path}: line {e.lineno}: not valid JSON ({e.msg})") from None
    if not isinstance(data, dict):
        raise ReportInputError(f"{path}: expected a JSON object of metric keys, found {type(data).__name__}")
    return data


def coverage(baseline: dict) -> str:
    """What the baseline guards, per dataset: the methods whose metrics it
    holds, and how many claim verdicts."""
    methods: dict[str, set[str]] = {}
    for key in baseline:
        dataset, _, rest = key.partition(".")
        method = rest.partition(".")[0]
        if dataset != "claims" and method != "compare":
            methods.setdefault(dataset, set()).add(method)
    parts = [f"{d}: {', '.join(sorted(m))}" for d, m in sorted(methods.items())]
    verdicts = [k for k in baseline if k.startswith("claims.") and k.endswith(".verdict")]
    return (
        f"Compared {len(baseline)} baseline keys; methods per dataset: "
        + "; ".join(parts)
        + f"; {len(verdicts)} claim verdicts (overall and per dataset)"
    )


def check(baseline_path: Path, fresh_path: Path, verbose: bool = False) -> tuple[bool, str]:
    baseline = _load(baseline_path, "baseline metrics (record one with `make baseline`)")
    fresh = _load(fresh_path, "fresh metrics (run `make ci-report` first)")
    changes, new = compare(baseline, fresh)
    return all(c.ok for c in changes), markdown(changes, new, verbose) + coverage(baseline) + "\n"
