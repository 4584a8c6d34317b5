"""How the merge-decision benchmark classes what it recorded: a merge
against the truth (`merge_class`); the policies replayed on the recorded
attempts, each attempt's class and what a policy commits per robot pair;
the group a source is tabled in, and its world-seed range (tuning or held
out); a whole-method run read against the decisions of its source and seed
(robots left out, merge latencies). The tables are in merge_tables.py;
bench_merge_decisions.py runs the benchmark, and its docstring tells the
whole story (the classes, the policies, the seed ranges)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mrslam.reports import run_outcome

CORRECT_TRANS, CORRECT_ROT = 0.3, np.radians(3.0)
# the report's class of a gross wrong merge, shared (reports/run_outcome.py)
GROSS_TRANS, GROSS_ROT = run_outcome.GROSS_TRANS_M, np.radians(run_outcome.GROSS_ROT_DEG)
# World seeds the current merge gate's settings were not chosen on (docs/methods.md,
# "Merge safeguard"); they lie in the tuning range below, defined later.
HELD_OUT = (
    "office-4",
    "office-5",
    "office-6",
    "warehouse-4",
    "warehouse-5",
    "warehouse-6",
    "outdoor-4",
    "outdoor-5",
    "outdoor-6",
)
# Disjoint world-seed ranges (bench_merge_decisions.py's docstring): settings
# are chosen on the first only, the second measures them.
TUNING_SEEDS = range(1, 21)
HELD_OUT_SEEDS = range(101, 121)


def world_seed(source: str) -> int | None:
    """The world seed of a generated-world source (None for the others)."""
    name = source.partition("/")[0]
    if "@" in name or "-" not in name:
        return None
    return int(name.partition("-")[2])


def merge_class(m: dict) -> str:
    """correct, drift-limited, wrong or gross (bench_merge_decisions.py's docstring) from the errors of `judge`."""
    if m["trans_err"] <= CORRECT_TRANS and m["rot_err"] <= CORRECT_ROT:
        return "correct"
    if m["supported_trans_err"] <= CORRECT_TRANS and m["supported_rot_err"] <= CORRECT_ROT:
        return "drift-limited"
    return "gross" if m["trans_err"] > GROSS_TRANS or m["rot_err"] > GROSS_ROT else "wrong"


# ---------------------------------------------------------------- attempts and pairs


@dataclass(frozen=True)
class Policy:
    """A decision rule replayed on the recorded attempts: the verdict's
    thresholds (only ever stricter than the recorded run's, which applied
    the defaults of `MergeParams` but the acceptance threshold) and the
    merge gate."""

    threshold: float = 0.9  # acceptance index
    wall: float = 0.45  # min_wall_agreement
    rival: float = 2.0  # rival_ratio
    confirmations: int = 1
    floor_sd: tuple[float, float] = (0.0, 0.0)
    gate_wall: float = 0.0
    growth: float = 0.0
    alias_share: float | None = None  # the evidence rule's `merge_alias_share`; None: no such check
    min_evidence: float = 0.0  # explored only: the best's wall evidence must exceed it
    wall_rates: tuple[float, float] = (0.1, 0.3)  # explored only: `WallEvidence`'s two rates
    sightings: bool = False  # the evidence rule's `merge_sightings`: refuse what the robots' sightings refute

    def accepts(self, r: dict) -> bool:
        if not (
            r["success_low"] and r["verdict_acceptance"] >= self.threshold and r["best_wall_agreement"] >= self.wall
        ):
            return False
        from mrslam.algorithms.map_merging.merge import rivals

        rival = r["rival_acceptance"]
        if rival != 0.0 and rivals(r["verdict_acceptance"], rival, self.rival):
            return False
        if self.alias_share is not None and not _unaliased(r, self):
            return False
        return not self.sightings or not _refuted_by_sightings(r)


def _refuted_by_sightings(r: dict) -> bool:
    from mrslam.algorithms.hybrid.sightings import SightingRule, Sightings

    if "sight" not in r:
        raise SystemExit(
            f"{r['source']} seed {r['seed']}: recorded before attempts kept their sightings; "
            "run the decisions again to replay the sighting check"
        )
    return r["sight"] is not None and Sightings(*r["sight"]).refutes(SightingRule())


def _unaliased(r: dict, policy: Policy) -> bool:
    """The evidence rule's aliasing test on an attempt's recorded hypotheses."""
    from mrslam.algorithms.map_merging import Hypothesis, MergeParams
    from mrslam.algorithms.map_merging.alignment import Agreement
    from mrslam.algorithms.map_merging.wall_evidence import WallEvidence, unaliased

    if "hyps" not in r:
        raise SystemExit(
            f"{r['source']} seed {r['seed']}: recorded before attempts kept their hypotheses; "
            "run the decisions again to replay the evidence rule"
        )
    hyps = [Hypothesis(transform=np.array(h[:3]), score=Agreement(h[3], 0, 0, h[4], h[5], h[6])) for h in r["hyps"]]
    assert policy.alias_share is not None
    evidence = WallEvidence(*policy.wall_rates)
    ok = unaliased(hyps, policy.alias_share, MergeParams(), evidence)[0]
    return ok and evidence.log_ratio(*r["hyps"][0][5:7]) > policy.min_evidence


def _confirmed_policy() -> Policy:
    """The confirmation gate (`merge_rule: confirmed`), read from the hybrid's parameters."""
    from mrslam.algorithms.hybrid import HybridParams

    hp = HybridParams()
    return Policy(
        confirmations=hp.merge_confirmations,
        floor_sd=(hp.merge_gate_floor_m, float(np.radians(hp.merge_gate_floor_deg))),
        gate_wall=hp.merge_gate_wall,
        growth=hp.merge_gate_growth,
    )


def _evidence_policy() -> Policy:
    """The default hybrid's rule (`merge_rule: evidence`)."""
    from mrslam.algorithms.hybrid import HybridParams

    hp = HybridParams()
    return Policy(confirmations=0, alias_share=hp.merge_alias_share, sightings=hp.merge_sightings)


PAPER = Policy(confirmations=0)
CONFIRMED = _confirmed_policy()
DEFAULT = _evidence_policy()
CLASSES = (
    "correct merge",
    "drift-limited merge",
    "wrong merge",
    "gross wrong merge",
    "missed merge",
    "correct refusal",
)


def _mergeable(r: dict) -> bool:
    return r["truth_sufficient"] and not r["truth_ambiguous"]


def _merge_class(r: dict) -> str:
    from mrslam.algorithms.map_merging import transform_error

    s_trans, s_rot = transform_error(np.array(r["transform"]), np.array(r["truth_transform"]))
    c = merge_class(
        {
            "trans_err": r["trans_err"],
            "rot_err": r["rot_err"],
            "supported_trans_err": s_trans,
            "supported_rot_err": s_rot,
        }
    )
    return {
        "correct": "correct merge",
        "drift-limited": "drift-limited merge",
        "wrong": "wrong merge",
        "gross": "gross wrong merge",
    }[c]


def classify(r: dict, policy: Policy = DEFAULT) -> str:
    if policy.accepts(r):
        return _merge_class(r)
    return "missed merge" if _mergeable(r) else "correct refusal"


def committed(attempts: list[dict], policy: Policy) -> tuple[str, int | None]:
    """What a policy commits over one pair's attempts (time order): its
    class and the attempt that committed, counted from the first mergeable
    one (1: that one)."""
    cls, after, _ = committed_at(attempts, policy)
    return cls, after


def committed_at(attempts: list[dict], policy: Policy) -> tuple[str, int | None, float | None]:
    """`committed`, and the data seconds from the first mergeable attempt
    to the commit."""
    from mrslam.algorithms.map_merging import MergeGate

    gate = MergeGate(
        policy.confirmations, floor_sd=policy.floor_sd, min_wall_agreement=policy.gate_wall, min_growth=policy.growth
    )
    first = next((k for k, r in enumerate(attempts) if _mergeable(r)), None)
    for k, r in enumerate(attempts):
        if gate.offer(
            "pair",
            policy.accepts(r),
            np.array(r["transform"]),
            np.array(r["covariance"]),
            r["t"],
            r["best_wall_agreement"],
            r["best_agreeing"],
        ):
            if first is None:
                return _merge_class(r), None, None
            return _merge_class(r), k - first + 1, r["t"] - attempts[first]["t"]
    return ("missed merge" if first is not None else "correct refusal"), None, None


def source_group(source: str) -> str:
    name, _, quality = source.partition("/")
    if quality:
        return "poor filter"
    if "@" in name:
        return "RADISH splits"
    if "-" in name:
        return f"generated {name.partition('-')[0]}" + _seed_range_label(name)
    return "simulated scenarios"


def _seed_range_label(name: str) -> str:
    seed = world_seed(name)
    if seed in HELD_OUT_SEEDS:
        return " (held out)"
    if name in HELD_OUT:
        return " (tuning; unseen by the current gate)"
    return " (tuning)" if seed in TUNING_SEEDS else ""


def is_held_out(source: str) -> bool:
    return world_seed(source) in HELD_OUT_SEEDS


# ---------------------------------------------------------------- the whole method against the decisions

T_EPS = 1e-3  # [s] attempt times are written to the millisecond


@dataclass(frozen=True)
class Latency:
    """From the first mergeable attempt to the merge: attempts (1: the
    merge came at that attempt) and data seconds; both None when the merge
    came before any mergeable attempt, or with no decision records."""

    attempts: int | None
    seconds: float | None


@dataclass(frozen=True)
class RunMerges:
    """A whole-method run read against the decision records of its source
    and seed (bench_merge_decisions.py's docstring); `decided` False when
    there are none, and then only `joint` and `left_out` mean anything."""

    run: dict
    decided: bool
    joint: tuple[str, ...]  # in the joint filter at the end (empty: no merge)
    left_out: tuple[str, ...]
    mergeable_left_out: tuple[str, ...]
    never_overlapped: tuple[str, ...]
    latencies: tuple[Latency, ...]  # one per merge of run["merges"]
    pairs_mergeable: int
    pairs_found: int  # of those, both robots in the joint filter, neither joined by a gross wrong merge

    @property
    def every_mergeable_merged(self) -> bool | None:
        return not self.mergeable_left_out if self.decided else None


def first_mergeable(attempts: list[dict]) -> dict[frozenset, float]:
    """Each robot pair with a mergeable attempt: the time of its first."""
    out: dict[frozenset, float] = {}
    for r in sorted(attempts, key=lambda r: r["t"]):
        if _mergeable(r):
            out.setdefault(frozenset((r["a"], r["b"])), r["t"])
    return out


def merge_latencies(merges: list[dict], attempts: list[dict], first: dict[frozenset, float]) -> tuple[Latency, ...]:
    """Per merge (commit order), its latency from the first mergeable
    attempt of the joining robot with any robot already in the joint
    filter; attempts counted on the decisions' schedule, which is the
    method's own up to its first merge."""
    times: dict[frozenset, set[float]] = {}
    for r in attempts:
        times.setdefault(frozenset((r["a"], r["b"])), set()).add(r["t"])
    members: set[str] = set()
    out = []
    for m in merges:
        members = members or {m["into"]}
        pairs = [frozenset((m["robot"], j)) for j in members]
        t = m["t"] + T_EPS
        t0 = min((first[p] for p in pairs if p in first and first[p] <= t), default=None)
        if t0 is None:
            out.append(Latency(None, None))
        else:
            n = len({x for p in pairs for x in times.get(p, ()) if t0 <= x <= t})
            out.append(Latency(n, m["t"] - t0))
        members.add(m["robot"])
    return tuple(out)


def _team(run: dict, attempts: list[dict]) -> list[str]:
    """The run's robots; records older than the `team` field give what
    they name, and unnamed placeholders for the rest."""
    if "team" in run:
        return list(run["team"])
    named = set(run["in_result"]) | {n for m in run["merges"] for n in (m["robot"], m["into"])}
    named |= {n for r in attempts for n in (r["a"], r["b"])}
    team = sorted(named)
    return team + [f"(unnamed {k + 1})" for k in range(run["robots"] - len(team))]


def read_run(run: dict, attempts: list[dict] | None) -> RunMerges:
    """`run` against the decision records of its source and seed (None:
    there are none in the file)."""
    joint = tuple(sorted(run["in_result"])) if run["frame"] == "common" else ()
    team = _team(run, attempts or [])
    if attempts is None:
        kept = joint or tuple(team[:1])
        left = tuple(n for n in team if n not in kept)
        return RunMerges(run, False, joint, left, (), (), tuple(Latency(None, None) for _ in run["merges"]), 0, 0)
    first = first_mergeable(attempts)
    reached = sorted({n for pair in first for n in pair})
    # with no merge, one robot is the frame the others failed to join: one that overlapped someone if any did
    kept = joint or tuple((reached or team)[:1])
    left = tuple(n for n in team if n not in kept)
    gross = {m["robot"] for m in run["merges"] if merge_class(m) == "gross"}
    found = sum(pair <= set(joint) and not pair & gross for pair in first)
    return RunMerges(
        run,
        True,
        joint,
        left,
        tuple(n for n in left if n in reached),
        tuple(n for n in left if n not in reached),
        merge_latencies(run["merges"], attempts, first),
        len(first),
        found,
    )


def read_runs(runs: list[dict], attempts: list[dict], decided: set[tuple[str, int]]) -> list[RunMerges]:
    """Every run against its source's and seed's decisions; `decided`: the
    (source, seed) whose decisions the file holds (none may have attempts)."""
    by_run: dict[tuple[str, int], list[dict]] = {}
    for r in attempts:
        by_run.setdefault((r["source"], r["seed"]), []).append(r)
    return [
        read_run(r, by_run.get((r["source"], r["seed"]), []) if (r["source"], r["seed"]) in decided else None)
        for r in runs
    ]
