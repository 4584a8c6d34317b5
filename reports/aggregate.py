"""Per-seed evaluations -> the flat `metrics.json` of the report.

Keys are `<dataset>.<method>.<metric>.<statistic>` with statistic one of
mean, std, ci95_low, ci95_high, n_seeds; a metric no seed could compute
has `<dataset>.<method>.<metric>.unavailable` with the reason instead, and
one summarised over fewer seeds than ran has `.missing`: which seeds, why.
Paired comparisons are `<dataset>.compare.<a>_vs_<b>.<metric>.<stat>` with
stat one of mean_difference, ratio_of_means, t_statistic, p_value, n_pairs.
Timing and memory metrics (`metric_registry`: volatile kinds) vary from run
to run; everything else is a deterministic function of configuration and
seeds.
"""

from __future__ import annotations

import math
import re
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path

from mrslam.evaluation.metric_registry import COMPARED, NOT_SUMMARISED, lookup
from mrslam.evaluation.statistics import paired, summarize
from mrslam.records.errors import FormatError
from mrslam.records.run_record import read_evaluation

from . import like_for_like


def is_volatile(key: str) -> bool:
    """A metrics.json key (`<dataset>.<method>.<metric>.<stat>`, or a paired
    comparison's) whose value depends on the machine's speed."""
    parts = key.split(".")
    start = 3 if len(parts) > 2 and parts[1] == "compare" else 2
    return any(
        m is not None and m.volatile
        for m in (lookup(".".join(parts[start:end])) for end in range(len(parts), start, -1))
    )


def load_evaluations(paths: list[Path]) -> dict:
    """{dataset: {method: {seed: evaluation}}}, each file validated as it is
    read (`run_record.read_evaluation`: FormatError on a damaged one) and
    against the others: one file per (dataset, method, seed), each where
    the workflow puts it, no metric below 0 (none can be)."""
    out: dict = defaultdict(lambda: defaultdict(dict))
    where: dict[tuple, Path] = {}
    for p in map(Path, paths):
        ev = read_evaluation(p)
        _check_evaluation(p, ev)
        run = (ev["dataset"], ev["method"], int(ev["seed"]))
        if run in where:
            raise FormatError(p, f"a second evaluation of {run[1]} seed {run[2]} on {run[0]} (the first: {where[run]})")
        where[run] = p
        out[run[0]][run[1]][run[2]] = ev
    return {d: dict(m) for d, m in out.items()}


def _check_evaluation(path: Path, ev: dict) -> None:
    """The evaluation agrees with its place (`eval/<dataset>/<method>/seed<k>.json`,
    where the file is in that layout) and its values are in range."""
    named = re.fullmatch(r"seed(\d+)\.json", path.name)
    if named and int(named[1]) != ev["seed"]:
        raise FormatError(path, f"records seed {ev['seed']}, but the file is named for seed {named[1]}")
    if len(path.parts) >= 4 and path.parts[-4] == "eval":
        folder = (path.parts[-3], path.parts[-2])
        if folder != (ev["dataset"], ev["method"]):
            raise FormatError(
                path,
                f"records {ev['method']} on {ev['dataset']}, but it is in the folder of {folder[1]} on {folder[0]}",
            )
    negative = next((k for k, x in sorted(ev["metrics"].items()) if x is not None and x < 0), None)
    if negative is not None:
        raise FormatError(path, f"metric {negative!r} is {ev['metrics'][negative]}: below 0, which no metric can be")


def coverage_keys(prefix: str, runs: dict) -> dict:
    """`<prefix>.robots` ("2/3", "2-3/3") and `<prefix>.robots_left_out`
    (who, in which seeds) when some seed's result covers fewer robots than
    the dataset has; nothing when every result covers the team."""
    cover = {s: ev["robots"] for s, ev in runs.items() if "robots" in ev}
    partial = {s: c for s, c in cover.items() if c["left_out"]}
    if not partial:
        return {}
    n = len(next(iter(cover.values()))["dataset"])
    counts = sorted({len(c["in_result"]) for c in cover.values()})
    shown = f"{counts[0]}" if len(counts) == 1 else f"{counts[0]}-{counts[-1]}"
    who: dict[str, list[int]] = {}
    for s, c in sorted(partial.items()):
        for r in c["left_out"]:
            who.setdefault(r, []).append(s)
    left = "; ".join(f"{r} in {_seeds(ss, len(cover))}" for r, ss in sorted(who.items()))
    return {f"{prefix}.robots": f"{shown}/{n}", f"{prefix}.robots_left_out": left}


def missing_seeds(runs: dict, name: str) -> str:
    """The seeds without a value of metric `name`, grouped by why: "seed 3:
    <reason>; seeds 4, 7: does not apply to the run"."""
    why: dict[str, list[int]] = {}
    for s, ev in sorted(runs.items()):
        if ev["metrics"].get(name) is None:
            reason = ev.get("unavailable", {}).get(name) if name in ev["metrics"] else "does not apply to the run"
            why.setdefault(reason or "no reason recorded", []).append(s)
    return "; ".join(
        f"{'seed' if len(ss) == 1 else 'seeds'} {', '.join(map(str, ss))}: {reason}" for reason, ss in why.items()
    )


def _seeds(seeds: list[int], of: int) -> str:
    if len(seeds) == of:
        return f"every seed ({of})"
    return f"{len(seeds)} of {of} seeds ({', '.join(map(str, seeds))})"


def flat_metrics(per_seed: dict, comparisons: Sequence[Sequence[str]] = ()) -> dict:
    flat: dict[str, object] = {}
    for dataset in sorted(per_seed):
        for method in sorted(per_seed[dataset]):
            runs = per_seed[dataset][method]
            prefix = f"{dataset}.{method}"
            statuses = {ev["status"] for ev in runs.values()}
            if statuses != {"ok"}:
                reasons = sorted({ev.get("reason", "") for ev in runs.values() if ev["status"] != "ok"})
                flat[f"{prefix}.status"] = "; ".join(reasons) or ",".join(sorted(statuses))
                continue
            names = sorted(
                {
                    k
                    for ev in runs.values()
                    for k in ev["metrics"]
                    if not any(k.startswith(m.key + ".") for m in NOT_SUMMARISED)
                }
            )
            for name in names:
                values = [runs[s]["metrics"].get(name) for s in sorted(runs)]
                summary = summarize(values)
                if summary is None:
                    why = sorted({ev.get("unavailable", {}).get(name, "not computed") for ev in runs.values()})
                    flat[f"{prefix}.{name}.unavailable"] = "; ".join(why)
                    continue
                for stat, v in summary.as_dict().items():
                    flat[f"{prefix}.{name}.{stat}"] = v
                if summary.n < len(runs):
                    flat[f"{prefix}.{name}.missing"] = missing_seeds(runs, name)
            labels = sorted({lab for ev in runs.values() for lab in ev.get("labels", [])})
            if labels:
                flat[f"{prefix}.labels"] = ",".join(labels)
            flat |= coverage_keys(prefix, runs)
        for a, b in comparisons:
            if a not in per_seed[dataset] or b not in per_seed[dataset]:
                continue
            flat |= comparison_keys(f"{dataset}.compare.{a}_vs_{b}", per_seed[dataset][a], per_seed[dataset][b])
    return flat


def comparison_keys(key: str, ra: dict, rb: dict) -> dict:
    """The paired comparisons of two methods' runs on one dataset, each
    metric like for like (`like_for_like`): `<key>.<metric>.<stat>`, with
    `<key>.<metric>.not_comparable` naming the seeds left out and why, and
    `<key>.coverage`: each side's robots over the seeds."""
    seeds = sorted(set(ra) & set(rb))
    out: dict[str, object] = {}
    if not seeds:
        return out
    ma, mb = next(iter(ra.values()))["method"], next(iter(rb.values()))["method"]
    out[f"{key}.coverage"] = f"{ma} {like_for_like.coverage(ra, seeds)}; {mb} {like_for_like.coverage(rb, seeds)}"
    unpaired = sorted(set(ra) ^ set(rb))
    if unpaired:
        out[f"{key}.unpaired_seeds"] = ", ".join(map(str, unpaired))
    for name in COMPARED:
        pairs = {s: like_for_like.paired(ra[s], rb[s], name) for s in seeds}
        left = {s: p.reason for s, p in pairs.items() if p.reason is not None}
        # seeds left out are counted where the metric applies to some seed, or
        # was refused for its robots, even when no seed is left to compare
        counted = bool(left) and any(p.reason is None or p.robots is not None for p in pairs.values())
        if counted:
            out[f"{key}.{name}.not_comparable"] = like_for_like.left_out_text(left, len(seeds))
        res = paired([p.a for p in pairs.values()], [p.b for p in pairs.values()])
        if res is None:
            if counted:
                out[f"{key}.{name}.n_pairs"] = len(seeds) - len(left)
            continue
        out |= {
            f"{key}.{name}.mean_difference": res.mean_difference,
            f"{key}.{name}.ratio_of_means": _finite_or_none(res.ratio_of_means),
            f"{key}.{name}.t_statistic": _finite_or_none(res.t_statistic),
            f"{key}.{name}.p_value": res.p_value,
            f"{key}.{name}.n_pairs": res.n,
        }
    return out


def _finite_or_none(x: float) -> float | None:
    """JSON has no infinity: an exact nonzero difference's t (no spread)
    and a ratio over a zero mean are null."""
    return x if math.isfinite(x) else None
