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
  seed; two robots on random tours of the roadmap, three in the outdoor
  kinds), of every kind of `datasets/simulator/worldgen.py`, the harder
  ones included: `office_symmetric` (mirror-symmetric rooms and doors,
  a half turn maps the office onto itself), `warehouse_aisles` (every
  shelf row the same), `corridor` (a ring of two long bare corridors),
  `outdoor_sparse` (a few small objects far apart);
- a poor filter on some of them (`office-1/poor`: 2 particles), whose
  maps bend.

World seeds come in two disjoint ranges:
- tuning, 1-20 (`TUNING_SEEDS`): what settings may be chosen on;
- held out, 101-120 (`HELD_OUT_SEEDS`): never used for choosing; run
  them once the settings are fixed, to measure them. `table --explore`
  leaves them out of its sweeps.
The current gate's settings were chosen on seeds 1-3 of office,
warehouse and outdoor, with 4-6 held out (`all` still runs those); 4-6 lie
in the tuning range now, and the tables label them apart. A source list
takes ranges and groups: `office-1..20`, `corridor-tuning`,
`warehouse_aisles-held_out`, `tuning` and `held_out` (every kind over the
range), each with a `/poor` suffix if wanted (`office-1..3/poor`).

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
(`merge_confirmations: 0`), on the same data (`recheck`, named on its
own: the default with `merge_gate_recheck`); every merge it commits
against the truth, and the robots it leaves out. Read against the
decisions of the same source and seed (whose single-robot filters are
the whole method's until its first merge), a robot left out is a
mergeable robot left out when some pair of it with another robot had a
mergeable attempt (the class above) in the run, and a never-overlapped
one otherwise (with no merge at all, one robot of the team is the frame
the others failed to join, and the rest count); a run merges every
mergeable robot when it leaves none of the first kind out. A merge's
latency runs from the first mergeable attempt of the joining robot with
a robot already in the joint filter to the merge, in attempts (1: at that
attempt) and in data seconds. Per policy: the share of mergeable pairs
both of whose robots end in the joint filter, neither joined by a gross
wrong merge (recall; the pair replay counts a committed merge that is
not gross the same way), the median latency, the share of runs merging
every mergeable robot, and the gross wrong merges: issue 29 asks >= 0.9,
<= 2 attempts, >= 90 % and none. A run whose source and seed have no
decision records in the file says so instead.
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

from mrslam.datasets.simulator.worldgen import KINDS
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
# Disjoint world-seed ranges (module docstring): settings are chosen on the
# first only, the second measures them.
TUNING_SEEDS = range(1, 21)
HELD_OUT_SEEDS = range(101, 121)
SEED_RANGES = {"tuning": TUNING_SEEDS, "held_out": HELD_OUT_SEEDS}
POOR = ("office-1/poor", "warehouse-1/poor", "intel@0.5/poor")
POOR_PARTICLES = 2
THRESHOLDS = (0.5, 0.6, 0.7, 0.8, 0.85, 0.9, 0.93, 0.95, 0.97, 0.98, 0.99)


def default_sources(have_radish: bool) -> list[str]:
    out = ["vicon_lab", "ap_hill", *GENERATED, *HELD_OUT]
    if have_radish:
        out += [f"{d}@{s}" for d in RADISH for s in SPLITS]
    return out + [p for p in POOR if have_radish or "@" not in p]


def expand_sources(spec: str, have_radish: bool) -> list[str]:
    """The sources a `--sources` list names (module docstring), in order,
    each once."""
    out: list[str] = []
    for item in (x.strip() for x in spec.split(",") if x.strip()):
        if item == "all":
            out += default_sources(have_radish)
        elif item in SEED_RANGES:
            out += [f"{kind}-{seed}" for kind in KINDS for seed in SEED_RANGES[item]]
        else:
            out += _expand_one(item)
    return list(dict.fromkeys(out))


def _expand_one(item: str) -> list[str]:
    name, slash, quality = item.partition("/")
    if quality not in ("", "poor"):
        raise ValueError(f"{item}: unknown quality {quality!r} (known: poor)")
    if "-" not in name:
        return [item]
    kind, _, seeds = name.partition("-")
    if kind not in KINDS:
        raise ValueError(f"{item}: unknown world kind {kind!r} (known: {', '.join(KINDS)})")
    return [f"{kind}-{seed}{slash}{quality}" for seed in parse_seeds(seeds, item)]


def parse_seeds(text: str, what: str) -> list[int]:
    """`7`, `1..20`, `tuning` or `held_out` (a comma-separated list of them
    for `--seeds`)."""
    out: list[int] = []
    for part in text.split(","):
        if part in SEED_RANGES:
            out += list(SEED_RANGES[part])
            continue
        low, dots, high = part.partition("..")
        try:
            first, last = int(low), int(high if dots else low)
        except ValueError:
            raise ValueError(f"{what}: expected a seed, a range A..B, tuning or held_out, got {part!r}") from None
        if first < 0 or last < first:
            raise ValueError(f"{what}: empty or negative range {part!r}")
        out += list(range(first, last + 1))
    return out


def world_seed(source: str) -> int | None:
    """The world seed of a generated-world source (None for the others)."""
    name = source.partition("/")[0]
    if "@" in name or "-" not in name:
        return None
    return int(name.partition("-")[2])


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
# robots, duration [s], laser range [m], tour length [m] per world kind
GENERATED_SETTINGS = {
    "office": (2, 180, 10.0, 120),
    "warehouse": (2, 180, 12.0, 120),
    "outdoor": (3, 200, 20.0, 250),
    "office_symmetric": (2, 180, 10.0, 120),
    "warehouse_aisles": (2, 180, 12.0, 120),
    "corridor": (2, 180, 10.0, 120),
    "outdoor_sparse": (3, 200, 20.0, 250),
}


def generated_scenario(kind: str, world_seed: int) -> str:
    """The scenario file of a generated world: two or three robots on tours
    of the roadmap."""
    robots, duration, range_max, length = GENERATED_SETTINGS[kind]
    tours = "\n".join(
        f"  robot{k}: {{route: {{tour: {length}, seed: {100 * world_seed + k}}}}}" for k in range(1, robots + 1)
    )
    return GENERATED_SCENARIO.format(
        name=f"gen_{kind}_{world_seed}",
        kind=kind,
        world_seed=world_seed,
        duration=duration,
        range_max=range_max,
        robots=tours,
    )


def generated_dataset(kind: str, world_seed: int, realisation: int, tmp: Path):
    """A dataset folder for a generated world (`generated_scenario`),
    simulated and converted."""
    from mrslam.datasets import registry
    from mrslam.datasets.convert import build
    from mrslam.datasets.simulator import generate

    robots = GENERATED_SETTINGS[kind][0]
    name = f"gen_{kind}_{world_seed}"
    folder = tmp / name
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "scenario.yaml").write_text(generated_scenario(kind, world_seed))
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
    from mrslam.algorithms.hybrid import method as hybrid_method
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


# the whole method's policies: parameters over the hybrid's defaults
WHOLE_METHOD_PARAMS = {
    "default": {},
    "literal": {"merge_confirmations": 0},
    "recheck": {"merge_gate_recheck": True},
}
WHOLE_METHOD_POLICIES = ("literal", "default", "recheck")  # the tables' order


def run_hybrid(ds, particles: int, seed: int, source: str, policies=("default", "literal")) -> list[dict]:
    """The whole method, default and paper-literal; each merge it commits
    judged when it commits it, on the maps it merged: against the true
    relative pose of the two start frames, and against the alignment those
    maps support near it (`evidence_at`)."""
    from mrslam.algorithms.hybrid import method as hybrid_method
    from mrslam.algorithms.hybrid import joint_filter
    from mrslam.algorithms.interface import without_ground_truth
    from mrslam.algorithms.map_merging import evidence_at

    out = []
    original = joint_filter.HybridSLAM.merge
    for policy, extra in WHOLE_METHOD_PARAMS.items():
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
                "team": list(ds.robot_names()),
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
        # `hybrid`: the two policies the claims measure; `recheck` only when named
        policies = [p for p in WHOLE_METHOD_PARAMS if p in parts or ("hybrid" in parts and p != "recheck")]
        decided = []
        if "decisions" in parts:
            decided = record_decisions(ds, particles, seed, source)
            # says the decisions were recorded, even when there were none to record
            decided.append({"kind": "decisions", "source": source, "seed": seed, "attempts": len(decided)})
        return decided + (run_hybrid(ds, particles, seed, source, policies) if policies else [])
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
            ("default (confirmed by a later agreeing attempt, the hybrid's gate)", DEFAULT),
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
                )
            ],
        )
    if figure is not None:
        _figure(curve, figure)
        print(f"ROC: {figure}\n")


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
    and seed (module docstring); `decided` False when there are none, and
    then only `joint` and `left_out` mean anything."""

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
    order = {"literal": 0, "default": 1}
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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("--sources", default="all", help="comma-separated; ranges and groups (module docstring)")
    r.add_argument("--seeds", default="1,2", help="data realisations: 1,2 or 1..5")
    r.add_argument("--jobs", type=int, default=2)
    r.add_argument("--out", type=Path, default=REPO / "results" / "bench" / "merge_decisions.jsonl")
    r.add_argument(
        "--parts",
        default="decisions,hybrid",
        help="decisions and/or hybrid (module docstring); default, literal or recheck: one policy of hybrid "
        "(recheck: the default with merge_gate_recheck)",
    )
    t = sub.add_parser("table")
    t.add_argument("path", type=Path)
    t.add_argument("--figure", type=Path)
    t.add_argument("--explore", action="store_true", help="also sweep the wall agreement and the rival ratio")
    a = ap.parse_args(argv)
    if a.cmd == "run":
        try:
            sources = expand_sources(a.sources, radish_root() is not None)
            seeds = parse_seeds(a.seeds, "--seeds")
        except ValueError as err:
            ap.error(str(err))
        bench_run(sources, seeds, a.jobs, a.out, tuple(a.parts.split(",")))
    else:
        bench_table(a.path, a.figure, a.explore)
    return 0


if __name__ == "__main__":
    sys.exit(main())
