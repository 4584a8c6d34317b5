"""Benchmark of map-merge decisions (not a test): every relativePose the
hybrid method would try, on maps its single-robot filters build, classed
against the truth; and the merges the whole method commits, default and
paper-literal.

    .venv/bin/python tests/benchmarks/bench_merge_decisions.py run [--sources all] [--seeds 1,2] \
        [--jobs 2] [--out results/bench/merge_decisions.jsonl]
    .venv/bin/python tests/benchmarks/bench_merge_decisions.py table results/bench/merge_decisions.jsonl \
        [--figure results/bench/merge_roc.png]
    make bench-merge                       # both, on the default sources and seeds

Sources (`--sources`, comma-separated, or `all`):
- the simulated scenarios (vicon_lab, ap_hill), each seed on its own data
  realisation;
- the RADISH logs in the data root split into two robots at 30, 50 and
  70 % of the log and into three equal robots (`intel@0.3`, `intel@3`);
- generated worlds (`office-1`, `warehouse-2`, `outdoor-3`: kind and world
  seed; two robots on random tours of the roadmap, three in outdoor): world
  seeds 1-3, and 4-6 held out (the merge gate's settings were chosen on
  the decisions of the others);
- a poor filter on some of them (`office-1/poor`: 2 particles), whose
  maps bend.

Per source and seed, `decisions`: the method's filters run over the data
with every robot alone (nothing is ever merged), and every
`merge_interval_s` of data time relativePose is tried on every pair whose
maps took in new scans, as the method tries it, with the acceptance
threshold at 1e-6 so that one attempt gives the decision at every
threshold (the verdict's other checks do not depend on it). Each attempt
is classed at the default threshold:
- correct merge: accepted, within 0.3 m and 3 degrees of the true
  relative pose of the two start frames;
- drift-limited merge: accepted, off the truth, but within 0.3 m and 3
  degrees of the alignment the two maps themselves support near the truth
  (the filters' drift, not the decision);
- wrong merge: accepted, further off; gross when more than 1 m or 5
  degrees off the truth (the kind no drift explains);
- missed merge: refused although the maps justify a merge: the true
  transform (or the wall fit started from it) passes the verdict's
  evidence checks and no distinct hypothesis rivals it by the verdict's
  own rival rule;
- correct refusal: refused, and the maps do not justify a merge (too
  little overlap at the truth, or a rival as good: truly ambiguous).
Then, per pair, the decision a policy commits over the sequence of
attempts (`MergeGate`: paper-literal, the first acceptance; default, an
acceptance confirmed by a later agreeing one).

`hybrid`: the whole method, default and paper-literal
(`merge_confirmations: 0`), on the same data; every merge it commits
against the truth, and the robots it leaves out.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from dataclasses import dataclass, replace
from itertools import combinations
from pathlib import Path

import numpy as np

from mrslam.reports import run_outcome

REPO = Path(__file__).resolve().parents[2]
CORRECT_TRANS, CORRECT_ROT = 0.3, np.radians(3.0)
LOW_THRESHOLD = 1e-6
RADISH = ("intel", "csail", "fr079")
SPLITS = ("0.3", "0.5", "0.7", "3")
# the report's class of a gross wrong merge, shared (reports/run_outcome.py)
GROSS_TRANS, GROSS_ROT = run_outcome.GROSS_TRANS_M, np.radians(run_outcome.GROSS_ROT_DEG)
GENERATED = (
    "office-1",
    "office-2",
    "office-3",
    "warehouse-1",
    "warehouse-2",
    "warehouse-3",
    "outdoor-1",
    "outdoor-2",
    "outdoor-3",
)
# World seeds the merge gate's settings were not chosen on (README, "Merge safeguard").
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
POOR = ("office-1/poor", "warehouse-1/poor", "intel@0.5/poor")
POOR_PARTICLES = 2
THRESHOLDS = (0.5, 0.6, 0.7, 0.8, 0.85, 0.9, 0.93, 0.95, 0.97, 0.98, 0.99)


def default_sources(have_radish: bool) -> list[str]:
    out = ["vicon_lab", "ap_hill", *GENERATED, *HELD_OUT]
    if have_radish:
        out += [f"{d}@{s}" for d in RADISH for s in SPLITS]
    return out + [p for p in POOR if have_radish or "@" not in p]


def radish_root() -> Path | None:
    from mrslam.datasets import registry

    root = registry.resolve_data_root()
    return root if (root / "radish").is_dir() else None


# ---------------------------------------------------------------- sources

GENERATED_SCENARIO = """name: {name}
world: {{generate: {kind}, seed: {world_seed}}}
duration: {duration}
step: 0.01
grid_resolution: 0.1
defaults:
  radius: 0.25
  motion: {{v_max: 0.8, w_max_deg: 60, a_max: 0.5, alpha_max_deg: 90, sharp_turn_deg: 35, tolerance: 0.2}}
  sensors:
    odometry: {{rate: 10, a1: 0.05, a2: 0.02, a3: 0.05, a4: 0.01}}
    laser: {{rate: 5, fov_deg: 180, beams: 181, range_min: 0.05, range_max: {range_max}, range_sd: 0.02, dropout: 0.01}}
    ground_truth: {{rate: 10, xy_sd: 0.0, yaw_sd: 0.0}}
robots:
{robots}
"""
GENERATED_SETTINGS = {"office": (2, 180, 10.0, 120), "warehouse": (2, 180, 12.0, 120), "outdoor": (3, 200, 20.0, 250)}


def generated_dataset(kind: str, world_seed: int, realisation: int, tmp: Path):
    """A dataset folder for a generated world (scenario naming the world),
    simulated and converted: two or three robots on tours of the roadmap."""
    from mrslam.datasets import registry
    from mrslam.datasets.convert import build
    from mrslam.datasets.simulator import generate

    robots, duration, range_max, length = GENERATED_SETTINGS[kind]
    name = f"gen_{kind}_{world_seed}"
    folder = tmp / name
    folder.mkdir(parents=True, exist_ok=True)
    tours = "\n".join(
        f"  robot{k}: {{route: {{tour: {length}, seed: {100 * world_seed + k}}}}}" for k in range(1, robots + 1)
    )
    (folder / "scenario.yaml").write_text(
        GENERATED_SCENARIO.format(
            name=name, kind=kind, world_seed=world_seed, duration=duration, range_max=range_max, robots=tours
        )
    )
    files = "\n".join(f"  - path: robot{k}.log" for k in range(1, robots + 1))
    (folder / "dataset.yaml").write_text(
        f"name: {name}\nformat: carmen\ndescription: generated {kind}, world seed {world_seed}\n"
        f"citation: generated by this package's world generator\n"
        f"robots: {robots}\nsimulate: scenario.yaml\nseed: 1\nfiles:\n{files}\n"
    )
    entry = registry.parse_entry(folder / "dataset.yaml")
    raw = folder / f"raw{realisation}"
    generate(entry.folder, raw, seed=entry.data_seed(realisation))
    return build(entry, None, raw_dir=raw, realisation=realisation)


def load_source(source: str, realisation: int, tmp: Path):
    """(dataset, particles) of a source name (module docstring)."""
    from mrslam.datasets import registry
    from mrslam.datasets.convert import build
    from mrslam.datasets.simulator import generate

    name, _, quality = source.partition("/")
    particles = POOR_PARTICLES if quality == "poor" else 30
    if "@" in name:
        base, _, split = name.partition("@")
        entry = registry.load_entry(base)
        protocol = json.loads(json.dumps(entry.protocol))
        protocol["split"] = (
            {"segments": int(split), "concurrent": True}
            if split.isdigit()
            else {"segments": 2, "concurrent": True, "boundaries": [0.0, float(split), 1.0]}
        )
        entry = replace(entry, name=f"{base}_split", protocol=protocol, robots=protocol["split"]["segments"])
        root = radish_root()
        if root is None:
            sys.exit(f"{source}: no data root with radish/ (set MRSLAM_DATA_ROOT)")
        return build(entry, root, realisation=realisation), particles
    if "-" in name:
        kind, _, world_seed = name.partition("-")
        return generated_dataset(kind, int(world_seed), realisation, tmp), particles
    entry = registry.load_entry(name)
    raw = tmp / name / f"raw{realisation}"
    generate(entry.folder, raw, seed=entry.data_seed(realisation))
    return build(entry, None, raw_dir=raw, realisation=realisation), particles


def true_between(ds, a: str, b: str) -> np.ndarray:
    from mrslam.core.se2 import between
    from mrslam.datasets.ground_truth import true_start_pose

    return between(true_start_pose(ds.robots[a]), true_start_pose(ds.robots[b]))


# ---------------------------------------------------------------- decisions


def ambiguous_at_truth(result, evidence, truth, p) -> bool:
    """A hypothesis distinct from the truth that the verdict's rival rule
    would call as good as the truth's own evidence."""
    from mrslam.algorithms.map_merging.merge import distinct, rivals

    return any(
        rivals(evidence.acceptance, h.acceptance, p.rival_ratio)
        for h in distinct(result.hypotheses, truth, evidence.need, p)
    )


def _rival_acceptance(result, p, need: int) -> float:
    """omega of the best hypothesis distinct from the best (0 if none)."""
    from mrslam.algorithms.map_merging.merge import distinct

    if result.best is None:
        return 0.0
    rival = next(iter(distinct(result.hypotheses[1:], result.best.transform, need, p)), None)
    return 0.0 if rival is None else rival.acceptance


def record_decisions(ds, particles: int, seed: int, source: str) -> list[dict]:
    from mrslam.algorithms import hybrid_method
    from mrslam.algorithms.hybrid import HybridSLAM
    from mrslam.algorithms.interface import without_ground_truth
    from mrslam.algorithms.map_merging import evidence_at, relative_pose, transform_error
    from mrslam.algorithms.rbpf import LaserGeometry

    hp = hybrid_method.parse_params({"particles": particles})
    low = replace(hp.merge, acceptance_threshold=LOW_THRESHOLD)
    hidden = without_ground_truth(ds)
    names = hidden.robot_names()
    slam = HybridSLAM({n: LaserGeometry.from_scans(hidden.robots[n].scans) for n in names}, hp, seed)
    truths = {(a, b): true_between(ds, a, b) for a, b in combinations(names, 2)}
    stamps: dict = {}
    out, due = [], hp.merge_interval_s
    for t, name, odom, ranges in hybrid_method.readings(hidden):
        slam.step(name, t, odom, ranges)
        if t < due:
            continue
        due = t + hp.merge_interval_s
        for a, b in combinations(names, 2):
            fa, fb = slam.robots[a].filter, slam.robots[b].filter
            stamp = (fa.robots[0].processed, fb.robots[0].processed)
            if min(stamp) < hp.min_scans or stamps.get((a, b)) == stamp:
                continue
            stamps[a, b] = stamp
            ma, mb = fa.map_of(), fb.map_of()
            c0 = time.process_time()
            res = relative_pose(ma, mb, low)
            cpu = time.process_time() - c0
            truth = truths[a, b]
            ev = evidence_at(ma, mb, truth, hp.merge)
            trans, rot = transform_error(res.transform, truth)
            best = res.best.score if res.best is not None and res.best.score is not None else None
            out.append(
                {
                    "kind": "attempt",
                    "source": source,
                    "seed": seed,
                    "a": a,
                    "b": b,
                    "t": round(t, 3),
                    "cpu_s": cpu,
                    "success_low": bool(res.success),
                    "verdict_acceptance": res.verdict_acceptance,
                    "reason": res.reason,
                    "transform": res.transform.tolist(),
                    "covariance": res.covariance.tolist(),
                    "trans_err": trans,
                    "rot_err": rot,
                    "truth_acceptance": ev.acceptance,
                    "truth_agreeing": ev.agreeing_occupied,
                    "truth_wall_agreement": ev.wall_agreement,
                    "truth_sufficient": ev.sufficient,
                    "truth_ambiguous": ambiguous_at_truth(res, ev, truth, hp.merge),
                    "need": ev.need,
                    "best_agreeing": best.agreeing_occupied if best else 0,
                    "best_wall_agreement": best.wall_agreement if best else 0.0,
                    "best_walls_contradicted": best.walls_contradicted if best else 0,
                    "best_walls_confirmed": best.walls_confirmed if best else 0,
                    "rival_acceptance": _rival_acceptance(res, hp.merge, ev.need),
                    "truth": truth.tolist(),
                    "truth_transform": ev.transform.tolist(),
                    "scans": list(stamp),
                }
            )
    return out


def run_hybrid(ds, particles: int, seed: int, source: str, policies=("default", "literal")) -> list[dict]:
    """The whole method, default and paper-literal; each merge it commits
    judged when it commits it, on the maps it merged: against the true
    relative pose of the two start frames, and against the alignment those
    maps support near it (`evidence_at`)."""
    from mrslam.algorithms import hybrid_method
    from mrslam.algorithms.hybrid import joint_filter
    from mrslam.algorithms.interface import without_ground_truth
    from mrslam.algorithms.map_merging import evidence_at

    out = []
    original = joint_filter.HybridSLAM.merge
    for policy, extra in (("default", {}), ("literal", {"merge_confirmations": 0})):
        if policy not in policies:
            continue
        merges = []

        def judged(slam, name, transform, covariance, t, into=None, acceptance=float("nan")):
            anchor = into if slam.joint is None else slam.anchor
            fa = slam.robots[anchor].filter if slam.joint is None else slam.joint
            truth = true_between(ds, anchor, name)
            ev = evidence_at(fa.map_of(), slam.robots[name].filter.map_of(), truth, slam.params.merge)
            merges.append({"robot": name, "into": anchor, "t": float(t)} | judge(transform, truth, ev.transform))  # noqa: B023 -- called within this iteration only
            return original(slam, name, transform, covariance, t, into=into, acceptance=acceptance)

        joint_filter.HybridSLAM.merge = judged
        try:
            c0 = time.process_time()
            res = hybrid_method.run(without_ground_truth(ds), {"particles": particles} | extra, seed)
        finally:
            joint_filter.HybridSLAM.merge = original
        out.append(
            {
                "kind": "hybrid",
                "source": source,
                "seed": seed,
                "policy": policy,
                "frame": res.frame,
                "robots": len(ds.robot_names()),
                "in_result": sorted(res.trajectories),
                "merges": merges,
                "labels": res.labels,
                "cpu_s": time.process_time() - c0,
            }
        )
    return out


def judge(transform, truth, supported) -> dict:
    """Errors of a transform against the truth and against the alignment the
    maps support near it; `class`: correct, drift-limited (off the truth
    but where the maps themselves align: the filters' drift, not the
    decision) or wrong."""
    from mrslam.algorithms.map_merging import transform_error

    trans, rot = transform_error(transform, truth)
    s_trans, s_rot = transform_error(transform, supported)
    m = {"trans_err": trans, "rot_err": rot, "supported_trans_err": s_trans, "supported_rot_err": s_rot}
    return m | {"class": merge_class(m)}


def merge_class(m: dict) -> str:
    """correct, drift-limited, wrong or gross (module docstring) from the errors of `judge`."""
    if m["trans_err"] <= CORRECT_TRANS and m["rot_err"] <= CORRECT_ROT:
        return "correct"
    if m["supported_trans_err"] <= CORRECT_TRANS and m["supported_rot_err"] <= CORRECT_ROT:
        return "drift-limited"
    return "gross" if m["trans_err"] > GROSS_TRANS or m["rot_err"] > GROSS_ROT else "wrong"


def task(args) -> list[dict]:
    source, seed, parts = args
    try:
        with tempfile.TemporaryDirectory() as tmp:
            ds, particles = load_source(source, seed, Path(tmp))
        policies = [p for p in ("default", "literal") if "hybrid" in parts or p in parts]
        return (record_decisions(ds, particles, seed, source) if "decisions" in parts else []) + (
            run_hybrid(ds, particles, seed, source, policies) if policies else []
        )
    except Exception as err:  # reported by the parent: exceptions need not survive pickling
        return [{"kind": "error", "source": source, "seed": seed, "error": f"{type(err).__name__}: {err}"}]


def bench_run(
    sources: list[str], seeds: list[int], jobs: int, out_path: Path, parts: tuple[str, ...] = ("decisions", "hybrid")
) -> None:
    from multiprocessing import get_context

    tasks = [(s, k, parts) for s in sources for k in seeds]
    out_path.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    with open(out_path, "w") as out, get_context("spawn").Pool(jobs, initializer=_one_thread) as pool:
        for k, recs in enumerate(pool.imap_unordered(task, tasks), 1):
            for r in recs:
                print(json.dumps(r), file=out, flush=True)
            if recs and recs[0]["kind"] == "error":
                sys.exit(f"{recs[0]['source']} seed {recs[0]['seed']}: {recs[0]['error']}")
            src = recs[0]["source"] if recs else "?"
            print(
                f"[{k}/{len(tasks)}] {src}: {sum(r['kind'] == 'attempt' for r in recs)} attempts, "
                f"{time.time() - t0:.0f} s",
                file=sys.stderr,
                flush=True,
            )


def _one_thread():
    os.environ["NUMBA_NUM_THREADS"] = "1"


# ---------------------------------------------------------------- table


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

    def accepts(self, r: dict) -> bool:
        if not (
            r["success_low"] and r["verdict_acceptance"] >= self.threshold and r["best_wall_agreement"] >= self.wall
        ):
            return False
        from mrslam.algorithms.map_merging.merge import rivals

        rival = r["rival_acceptance"]
        return rival == 0.0 or not rivals(r["verdict_acceptance"], rival, self.rival)


def _default_policy() -> Policy:
    """The default hybrid's gate, read from its parameters."""
    from mrslam.algorithms.hybrid import HybridParams

    hp = HybridParams()
    return Policy(
        confirmations=hp.merge_confirmations,
        floor_sd=(hp.merge_gate_floor_m, float(np.radians(hp.merge_gate_floor_deg))),
        gate_wall=hp.merge_gate_wall,
        growth=hp.merge_gate_growth,
    )


PAPER = Policy(confirmations=0)
DEFAULT = _default_policy()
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
            return _merge_class(r), (None if first is None else k - first + 1)
    return ("missed merge" if first is not None else "correct refusal"), None


def source_group(source: str) -> str:
    name, _, quality = source.partition("/")
    if quality:
        return "poor filter"
    if "@" in name:
        return "RADISH splits"
    if "-" in name:
        kind = name.partition("-")[0]
        return f"generated {kind}" + (" (held out)" if name in HELD_OUT else "")
    return "simulated scenarios"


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


def policy_table(pairs: dict, policies: list[tuple[str, Policy]]) -> None:
    for label, pol in policies:
        groups, delays = {}, []
        for (src, _, _, _), seq in sorted(pairs.items()):
            cls, after = committed(seq, pol)
            groups.setdefault(source_group(src), []).append(cls)
            if cls in ("correct merge", "drift-limited merge") and after is not None:
                delays.append(after)
        print(f"{label}:\n")
        print("\n".join(_matrix(groups)))
        if delays:
            print(
                f"\nattempts from the first mergeable one to the merge: median {np.median(delays):g}, "
                f"90% {np.percentile(delays, 90):g}, max {max(delays)}"
            )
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
        _run_table(runs)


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
        _sweep(attempts, "min wall agreement", [(f"{w:g}", Policy(wall=w)) for w in (0.45, 0.55, 0.65, 0.75, 0.85)])
        _sweep(attempts, "rival ratio", [(f"{x:g}", Policy(rival=x)) for x in (2, 3, 5, 8, 12)])
    pairs: dict = {}
    for r in attempts:
        pairs.setdefault((r["source"], r["seed"], r["a"], r["b"]), []).append(r)
    pairs = {k: sorted(v, key=lambda r: r["t"]) for k, v in pairs.items()}
    print(f"Committed per robot pair over its attempts ({len(pairs)} pairs):\n")
    policy_table(
        pairs,
        [
            ("paper-literal (first acceptance)", PAPER),
            ("default (confirmed by a later agreeing attempt, the hybrid's gate)", DEFAULT),
        ],
    )
    if explore:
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
                )
            ],
        )
    if figure is not None:
        _figure(curve, figure)
        print(f"ROC: {figure}\n")


def _run_row(policy: str, group: str, rs: list[dict]) -> str:
    ms = [m for r in rs for m in r["merges"]]
    n = {c: sum(merge_class(m) == c for m in ms) for c in ("correct", "drift-limited", "wrong", "gross")}
    wrong_runs = {(r["source"], r["seed"]) for r in rs for m in r["merges"] if merge_class(m) == "gross"}
    left = [r["robots"] - (len(r["in_result"]) if r["frame"] == "common" else 1) for r in rs]
    return (
        f"| {policy} | {group} | {len(rs)} | {len(ms)} | {n['correct']} | {n['drift-limited']} | {n['wrong']} | "
        f"{n['gross']} | {len(wrong_runs)} | {sum(x > 0 for x in left)} | {sum(left)} |"
    )


def _run_table(runs: list[dict]) -> None:
    if runs:
        print("The whole method: every merge it commits, judged on the maps it merged:\n")
        print(
            "| policy | sources | runs | merges committed | correct | drift-limited | wrong | gross wrong | "
            "runs with a gross wrong merge | runs leaving robots out | robots left out |"
        )
        print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
        groups = sorted({source_group(r["source"]) for r in runs})
        for policy in ("literal", "default"):
            for group in groups + ["**all**"]:
                rs = [r for r in runs if r["policy"] == policy and group in ("**all**", source_group(r["source"]))]
                if rs:
                    print(_run_row(policy, group, rs))
        print()
        for policy in ("literal", "default"):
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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("--sources", default="all")
    r.add_argument("--seeds", default="1,2")
    r.add_argument("--jobs", type=int, default=2)
    r.add_argument("--out", type=Path, default=REPO / "results" / "bench" / "merge_decisions.jsonl")
    r.add_argument(
        "--parts",
        default="decisions,hybrid",
        help="decisions and/or hybrid (module docstring); default or literal: one policy of hybrid",
    )
    t = sub.add_parser("table")
    t.add_argument("path", type=Path)
    t.add_argument("--figure", type=Path)
    t.add_argument("--explore", action="store_true", help="also sweep the wall agreement and the rival ratio")
    a = ap.parse_args(argv)
    if a.cmd == "run":
        sources = default_sources(radish_root() is not None) if a.sources == "all" else a.sources.split(",")
        bench_run(sources, [int(s) for s in a.seeds.split(",")], a.jobs, a.out, tuple(a.parts.split(",")))
    else:
        bench_table(a.path, a.figure, a.explore)
    return 0


if __name__ == "__main__":
    sys.exit(main())
