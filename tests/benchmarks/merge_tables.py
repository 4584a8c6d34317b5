"""The tables of the merge-decision benchmark's `table` subcommand
(`bench_table`): single attempts, over the acceptance threshold, per robot
pair and per policy, the whole method; issue 29's goals line; the ROC
figure. What they count is classed in merge_classification.py;
bench_merge_decisions.py runs the benchmark, and its docstring tells the
whole story."""

from __future__ import annotations

import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

# the benchmark's other modules, beside this one (tests/benchmarks is not a package)
sys.path.insert(0, str(Path(__file__).resolve().parent))
from merge_classification import (
    CLASSES,
    CONFIRMED,
    DEFAULT,
    HELD_OUT_SEEDS,
    PAPER,
    Latency,
    Policy,
    RunMerges,
    _mergeable,
    classify,
    committed_at,
    is_held_out,
    merge_class,
    read_runs,
    source_group,
)

THRESHOLDS = (0.5, 0.6, 0.7, 0.8, 0.85, 0.9, 0.93, 0.95, 0.97, 0.98, 0.99)
# the whole method's policies (bench_merge_decisions.WHOLE_METHOD_PARAMS)
WHOLE_METHOD_POLICIES = ("literal", "default", "walls", "confirmed", "recheck")  # the tables' order


# ---------------------------------------------------------------- attempts and pairs


def _counts(classes: list[str]) -> dict:
    return {c: classes.count(c) for c in CLASSES}


def _rates(n: dict) -> tuple[str, str, str]:
    """False-merge rate (wrong and drift-limited over accepted), gross rate
    (wrong only) and recall (merges found over mergeable)."""
    found = n["correct merge"] + n["drift-limited merge"]
    wrong = n["wrong merge"] + n["gross wrong merge"]
    accepted = found + wrong
    mergeable = found + n["missed merge"]

    def f(a, b):
        return f"{a / b:.3f}" if b else "-"

    return f(wrong + n["drift-limited merge"], accepted), f(n["gross wrong merge"], accepted), f(found, mergeable)


def _matrix(groups: dict[str, list[str]]) -> list[str]:
    rows = [
        "| sources | " + " | ".join(CLASSES) + " | false-merge rate | gross rate | recall |",
        "|---|" + "---:|" * (len(CLASSES) + 3),
    ]
    everything = []
    for g, classes in sorted(groups.items()):
        everything += classes
        rows.append(_row(g, _counts(classes)))
    rows.append(_row("**all**", _counts(everything)))
    return rows


def _row(label: str, n: dict) -> str:
    return f"| {label} | " + " | ".join(str(n[c]) for c in CLASSES) + " | " + " | ".join(_rates(n)) + " |"


def _sweep(attempts: list[dict], label: str, policies: list[tuple[str, Policy]]) -> list[tuple]:
    print(
        f"| {label} | accepted | correct | drift-limited | wrong | gross wrong | false-merge rate | "
        "gross per attempt | recall |"
    )
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    curve = []
    for name, pol in policies:
        n = _counts([classify(r, pol) for r in attempts])
        acc = sum(n[c] for c in CLASSES[:4])
        fmr, _, rec = _rates(n)
        print(
            f"| {name} | {acc} | {n['correct merge']} | {n['drift-limited merge']} | {n['wrong merge']} | "
            f"{n['gross wrong merge']} | {fmr} | {n['gross wrong merge'] / len(attempts):.4f} | {rec} |"
        )
        curve.append((name, n["gross wrong merge"] / len(attempts), float(rec) if rec != "-" else float("nan")))
    print()
    return curve


def policy_table(pairs: dict, policies: list[tuple[str, Policy]], goals: bool = False) -> None:
    """Per policy, the matrix of what it commits per pair; with `goals`,
    issue 29's figures on the pairs as the whole-method table counts them
    (`goals_line`)."""
    for label, pol in policies:
        groups, delays, lat = {}, [], []
        mergeable = found = gross = 0
        for (src, _, _, _), seq in sorted(pairs.items()):
            cls, after, seconds = committed_at(seq, pol)
            groups.setdefault(source_group(src), []).append(cls)
            if cls in ("correct merge", "drift-limited merge") and after is not None:
                delays.append(after)
            gross += cls == "gross wrong merge"
            if any(_mergeable(r) for r in seq):
                mergeable += 1
                if cls in CLASSES[:3]:  # merged, and not grossly wrong
                    found += 1
                    lat.append(Latency(after, seconds) if after is not None and after >= 1 else Latency(None, None))
        print(f"{label}:\n")
        print("\n".join(_matrix(groups)))
        if delays:
            print(
                f"\nattempts from the first mergeable one to the merge: median {np.median(delays):g}, "
                f"90% {np.percentile(delays, 90):g}, max {max(delays)}"
            )
        if goals:
            print("\n" + goals_line("issue 29, per pair", mergeable, found, lat, gross))
        print()


def bench_table(path: Path, figure: Path | None, explore: bool = False) -> None:
    recs = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    attempts = [r for r in recs if r["kind"] == "attempt"]
    runs = [r for r in recs if r["kind"] == "hybrid"]
    sources = sorted({r["source"] for r in recs})
    seeds = sorted({r["seed"] for r in recs})
    if not recs:
        sys.exit(f"{path}: no records")
    print(
        f"{len(attempts)} relativePose attempts and {len(runs)} whole-method runs on {len(sources)} sources x "
        f"seeds {seeds}\n"
    )
    if attempts:
        _attempt_tables(attempts, figure, explore)
    if runs:
        decided = {(r["source"], r["seed"]) for r in recs if r["kind"] in ("attempt", "decisions")}
        _run_table(runs, attempts, decided)


def _tuning_only(attempts: list[dict]) -> list[dict]:
    """The attempts settings may be chosen on: those of held-out world seeds left out, and said so."""
    kept = [r for r in attempts if not is_held_out(r["source"])]
    if len(kept) < len(attempts):
        print(
            f"Explore: {len(attempts) - len(kept)} attempts on held-out world seeds "
            f"({HELD_OUT_SEEDS.start}-{HELD_OUT_SEEDS.stop - 1}) left out of the sweeps below.\n"
        )
    return kept


def _attempt_tables(attempts: list[dict], figure: Path | None, explore: bool) -> None:
    cpu = [r["cpu_s"] for r in attempts]
    print(
        f"Mergeable at the truth: {sum(_mergeable(r) for r in attempts)} attempts; CPU per attempt median "
        f"{np.median(cpu):.2f} s, 95% {np.percentile(cpu, 95):.2f} s, max {max(cpu):.2f} s\n"
    )
    print("Single attempts, default verdict (acceptance index 0.9):\n")
    groups: dict[str, list[str]] = {}
    for r in attempts:
        groups.setdefault(source_group(r["source"]), []).append(classify(r))
    print("\n".join(_matrix(groups)) + "\n")
    print("Over the acceptance threshold (single attempts; the other checks at their defaults):\n")
    curve = _sweep(attempts, "threshold", [(f"{th:g}", Policy(threshold=th)) for th in THRESHOLDS])
    if explore:
        tuning = _tuning_only(attempts)
        _sweep(tuning, "min wall agreement", [(f"{w:g}", Policy(wall=w)) for w in (0.45, 0.55, 0.65, 0.75, 0.85)])
        _sweep(tuning, "rival ratio", [(f"{x:g}", Policy(rival=x)) for x in (2, 3, 5, 8, 12)])
    pairs: dict = {}
    for r in attempts:
        pairs.setdefault((r["source"], r["seed"], r["a"], r["b"]), []).append(r)
    pairs = {k: sorted(v, key=lambda r: r["t"]) for k, v in pairs.items()}
    print(f"Committed per robot pair over its attempts ({len(pairs)} pairs):\n")
    policy_table(
        pairs,
        [
            ("paper-literal (first acceptance)", PAPER),
            (
                "default (first acceptance neither aliased by wall evidence nor refuted by sightings, "
                "`merge_rule: evidence`)",
                DEFAULT,
            ),
            ("wall evidence only (`merge_sightings: false`)", replace(DEFAULT, sightings=False)),
            ("confirmed by a later agreeing attempt (`merge_rule: confirmed`)", CONFIRMED),
        ],
        goals=True,
    )
    if explore:
        # settings are chosen on these: no held-out world seed among them (`_tuning_only` said how many)
        pairs = {k: v for k, v in pairs.items() if not is_held_out(k[0])}
        deg = np.radians
        policy_table(
            pairs,
            [
                (f"explore: {name}", pol)
                for name, pol in (
                    ("confirm x1, stated covariance only", Policy()),
                    ("confirm x1, floor 0.3 m / 3 deg", Policy(floor_sd=(0.3, deg(3)))),
                    ("confirm x1, floor 0.3 m / 3 deg, gate wall 0.6", Policy(floor_sd=(0.3, deg(3)), gate_wall=0.6)),
                    ("confirm x1, floor 0.3 m / 3 deg, gate wall 0.7", Policy(floor_sd=(0.3, deg(3)), gate_wall=0.7)),
                    (
                        "confirm x2, floor 0.3 m / 3 deg, gate wall 0.6",
                        Policy(confirmations=2, floor_sd=(0.3, deg(3)), gate_wall=0.6),
                    ),
                    (
                        "confirm x1, floor, gate wall 0.6, growth 0.1",
                        Policy(floor_sd=(0.3, deg(3)), gate_wall=0.6, growth=0.1),
                    ),
                    (
                        "confirm x1, floor, gate wall 0.6, growth 0.2",
                        Policy(floor_sd=(0.3, deg(3)), gate_wall=0.6, growth=0.2),
                    ),
                    ("literal, wall 0.6", Policy(confirmations=0, wall=0.6)),
                    *(
                        (
                            f"evidence (walls only), alias share {x:g}, min evidence {n:g}",
                            Policy(confirmations=0, alias_share=x, min_evidence=n),
                        )
                        for x in (0.5, 0.6, 0.7, 0.8)
                        for n in (0, 100, 200, 300, 500)
                    ),
                    *(
                        (
                            f"evidence (walls only), alias share 0.7, rates e {e:g} q {q:g}",
                            Policy(confirmations=0, alias_share=0.7, wall_rates=(e, q)),
                        )
                        for e, q in ((0.02, 0.3), (0.05, 0.3), (0.1, 0.5), (0.2, 0.5), (0.05, 0.5))
                    ),
                )
            ],
            goals=True,
        )
    if figure is not None:
        _figure(curve, figure)
        print(f"ROC: {figure}\n")


# ---------------------------------------------------------------- the whole method against the decisions


def _frac(k: int, n: int) -> str:
    return f"{k}/{n} ({k / n:.0%})" if n else "-"


def _latency_cells(lat: list[Latency]) -> tuple[str, str, str]:
    """Median attempts, median seconds, 90 % and max attempts of the latencies with a value."""
    att = [x.attempts for x in lat if x.attempts is not None]
    sec = [x.seconds for x in lat if x.seconds is not None]
    if not att:
        return "-", "-", "-"
    return f"{np.median(att):g}", f"{np.median(sec):.0f}", f"{np.percentile(att, 90):g} / {max(att)}"


def _counted_latencies(rs: list[RunMerges]) -> list[Latency]:
    """The latencies the issue counts: merges that are not gross wrong ones."""
    return [x for o in rs for m, x in zip(o.run["merges"], o.latencies, strict=True) if merge_class(m) != "gross"]


RUN_COLUMNS = (
    "policy",
    "sources",
    "runs",
    "merges committed",
    "correct",
    "drift-limited",
    "wrong",
    "gross wrong",
    "runs with a gross wrong merge",
    "runs leaving robots out",
    "robots left out",
    "mergeable robots left out",
    "never-overlapped robots left out",
    "runs merging every mergeable robot",
    "runs without decision records",
)


def _run_row(policy: str, group: str, rs: list[RunMerges]) -> str:
    ms = [m for o in rs for m in o.run["merges"]]
    n = {c: sum(merge_class(m) == c for m in ms) for c in ("correct", "drift-limited", "wrong", "gross")}
    wrong_runs = sum(any(merge_class(m) == "gross" for m in o.run["merges"]) for o in rs)
    decided = [o for o in rs if o.decided]

    def decided_count(f) -> str:
        return str(sum(f(o) for o in decided)) if decided else "-"

    cells = (
        policy,
        group,
        len(rs),
        len(ms),
        n["correct"],
        n["drift-limited"],
        n["wrong"],
        n["gross"],
        wrong_runs,
        sum(bool(o.left_out) for o in rs),
        sum(len(o.left_out) for o in rs),
        decided_count(lambda o: len(o.mergeable_left_out)),
        decided_count(lambda o: len(o.never_overlapped)),
        _frac(sum(bool(o.every_mergeable_merged) for o in decided), len(decided)),
        len(rs) - len(decided),
    )
    return "| " + " | ".join(str(c) for c in cells) + " |"


def _goal_row(policy: str, group: str, rs: list[RunMerges]) -> str:
    decided = [o for o in rs if o.decided]
    lat = _counted_latencies(decided)
    early = sum(x.attempts is None for x in lat)
    mergeable, found = sum(o.pairs_mergeable for o in decided), sum(o.pairs_found for o in decided)
    cells = (
        policy,
        group,
        len(decided),
        mergeable,
        f"{found / mergeable:.3f}" if mergeable else "-",
        sum(x.attempts is not None for x in lat),
        *_latency_cells(lat),
        early,
        _frac(sum(bool(o.every_mergeable_merged) for o in decided), len(decided)),
        _frac(*_nonvacuous(decided)),
        sum(merge_class(m) == "gross" for o in decided for m in o.run["merges"]),
    )
    return "| " + " | ".join(str(c) for c in cells) + " |"


def _nonvacuous(rs: list[RunMerges]) -> tuple[int, int]:
    """Runs merging every mergeable robot among those with a mergeable pair
    (a run with none meets the goal whatever it does)."""
    some = [o for o in rs if o.pairs_mergeable]
    return sum(bool(o.every_mergeable_merged) for o in some), len(some)


def _attempts_word(n: float) -> str:
    return f"{n:g} attempt" + ("" if n == 1 else "s")


def goals_line(
    label: str, mergeable: int, found: int, lat: list[Latency], gross: int, runs=None, nonvacuous=None
) -> str:
    """Issue 29's four figures and whether each meets it: recall of
    mergeable pairs >= 0.9, median latency <= 2 attempts, runs merging
    every mergeable robot >= 90 % (`runs`: (k, n); the pair replay has
    none; `nonvacuous`: the same among runs with a mergeable pair, said
    beside it), no gross wrong merge."""
    att = [x.attempts for x in lat if x.attempts is not None]

    def verdict(ok: bool | None) -> str:
        return "" if ok is None else (" (met)" if ok else " (not met)")

    recall = found / mergeable if mergeable else None
    median = float(np.median(att)) if att else None
    parts = [
        f"recall of mergeable pairs {found}/{mergeable}"
        + (f" = {recall:.3f}" if recall is not None else "")
        + verdict(None if recall is None else recall >= 0.9),
        (
            f"median latency {_attempts_word(median)}"
            if median is not None
            else "no latency (no merge of a mergeable pair)"
        )
        + verdict(None if median is None else median <= 2),
    ]
    if runs is not None:
        parts.append(
            f"runs merging every mergeable robot {_frac(*runs)}"
            + verdict(runs[0] >= 0.9 * runs[1] if runs[1] else None)
            + (f", {_frac(*nonvacuous)} of those with a mergeable pair" if nonvacuous else "")
        )
    parts.append(f"gross wrong merges {gross}" + verdict(gross == 0))
    return f"- {label}: " + "; ".join(parts)


def _run_table(runs: list[dict], attempts: list[dict] | None = None, decided: set | None = None) -> None:
    outcomes = read_runs(runs, attempts or [], decided or set())
    groups = sorted({source_group(r["source"]) for r in runs})

    def selected(policy: str, group: str) -> list[RunMerges]:
        return [
            o for o in outcomes if o.run["policy"] == policy and group in ("**all**", source_group(o.run["source"]))
        ]

    print("The whole method: every merge it commits, judged on the maps it merged:\n")
    print("| " + " | ".join(RUN_COLUMNS) + " |")
    print("|---|---|" + "---:|" * (len(RUN_COLUMNS) - 2))
    for policy in WHOLE_METHOD_POLICIES:
        for group in groups + ["**all**"]:
            if rs := selected(policy, group):
                print(_run_row(policy, group, rs))
    print()
    missing = sorted({(o.run["source"], o.run["seed"]) for o in outcomes if not o.decided})
    if missing:
        print(
            "No decision records in this file for "
            + ", ".join(f"{s} seed {k}" for s, k in missing)
            + ": their robots left out are not split into mergeable and never-overlapped, their merges "
            "have no latency, and the figures below leave them out.\n"
        )
    print(
        "Against issue 29's goals, over the runs with decision records (latency: of the merges that are not "
        "gross wrong ones, from the first mergeable attempt of the joining robot with a robot in the joint "
        "filter; a merge before any mergeable attempt is counted apart):\n"
    )
    print(
        "| policy | sources | runs | mergeable pairs | recall | merges with a latency | median latency (attempts) "
        "| median latency (s) | 90% / max latency (attempts) | merges before a mergeable attempt "
        "| runs merging every mergeable robot | of those with a mergeable pair | gross wrong merges |"
    )
    print("|---|---|" + "---:|" * 11)
    for policy in WHOLE_METHOD_POLICIES:
        for group in groups + ["**all**"]:
            if rs := [o for o in selected(policy, group) if o.decided]:
                print(_goal_row(policy, group, rs))
    print()
    for policy in WHOLE_METHOD_POLICIES:
        rs = [o for o in selected(policy, "**all**") if o.decided]
        if rs:
            print(
                goals_line(
                    f"{policy}, whole method, {len(rs)} runs",
                    sum(o.pairs_mergeable for o in rs),
                    sum(o.pairs_found for o in rs),
                    _counted_latencies(rs),
                    sum(merge_class(m) == "gross" for o in rs for m in o.run["merges"]),
                    (sum(bool(o.every_mergeable_merged) for o in rs), len(rs)),
                    _nonvacuous(rs),
                )
            )
    print()
    _per_run_table(outcomes)
    for policy in WHOLE_METHOD_POLICIES:
        for r in runs:
            for m in r["merges"]:
                if r["policy"] == policy and merge_class(m) != "correct":
                    print(
                        f"- {policy}, {merge_class(m)}: {r['source']} seed {r['seed']}, {m['robot']} into "
                        f"{m['into']} at t={m['t']:.0f} s: {m['trans_err']:.2f} m, "
                        f"{np.degrees(m['rot_err']):.1f} deg off the truth; {m['supported_trans_err']:.2f} m, "
                        f"{np.degrees(m['supported_rot_err']):.1f} deg off the maps' own alignment"
                    )
    print()


def _per_run_table(outcomes: list[RunMerges]) -> None:
    print("Per run (latency: attempts / data seconds from the first mergeable attempt):\n")
    print("| policy | source | seed | merges | mergeable robots left out | never-overlapped robots left out |")
    print("|---|---|---:|---|---|---|")
    order = {p: k for k, p in enumerate(WHOLE_METHOD_POLICIES)}
    for o in sorted(outcomes, key=lambda o: (order.get(o.run["policy"], 2), o.run["source"], o.run["seed"])):
        r = o.run
        merges = "; ".join(_merge_cell(m, x, o.decided) for m, x in zip(r["merges"], o.latencies, strict=True))
        if o.decided:
            mergeable, never = (", ".join(names) or "-" for names in (o.mergeable_left_out, o.never_overlapped))
        else:
            mergeable, never = (
                "no decision records",
                f"not split: {', '.join(o.left_out)} left out" if o.left_out else "-",
            )
        print(f"| {r['policy']} | {r['source']} | {r['seed']} | {merges or 'none'} | {mergeable} | {never} |")
    print()


def _merge_cell(m: dict, x: Latency, decided: bool) -> str:
    head = f"{m['robot']} into {m['into']} at {m['t']:.0f} s, {merge_class(m)}"
    if not decided:
        return head
    if x.attempts is None:
        return f"{head}, before any mergeable attempt"
    return f"{head}, {x.attempts} / {x.seconds:.0f} s"


def _figure(curve, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 4))
    ths, fpr, rec = zip(*curve, strict=True)
    ax.plot(fpr, rec, "o-")
    for th, x, y in curve:
        ax.annotate(th, (x, y), textcoords="offset points", xytext=(4, -10), fontsize=7)
    ax.set_xlabel("gross wrong merges per attempt (> 1 m or > 5 deg)")
    ax.set_ylabel("recall (correct merges / mergeable attempts)")
    ax.set_title("relativePose over the acceptance threshold")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
