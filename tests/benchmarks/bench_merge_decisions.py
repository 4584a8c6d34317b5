"""Benchmark of map-merge decisions (not a test): every relativePose the
hybrid method would try, on maps its single-robot filters build, classed
against the truth; and the merges the whole method commits, default and
paper-literal.

    .venv/bin/python tests/benchmarks/bench_merge_decisions.py run [--sources all] [--seeds 1,2] \
        [--jobs 2] [--out results/bench/merge_decisions.jsonl] [--hybrid '{"merge_carry": 1}']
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
attempts, replayed on the recorded attempts (each keeps every hypothesis
of its search with its walls): paper-literal, the first acceptance;
default (`merge_rule: evidence`), the first acceptance that wall evidence
does not call aliased and the robots' sightings do not refute (each
attempt keeps the sighting check of its best hypothesis and of the truth);
confirmed (`merge_rule: confirmed`), an acceptance confirmed by a later
agreeing one (`MergeGate`).

`hybrid`: the whole method, default and paper-literal (`merge_rule:
literal`), on the same data (`confirmed` and `recheck`, named on their
own: `merge_rule: confirmed`, and it with `merge_gate_recheck`; `walls`, the
default without its sighting check, `merge_sightings: false`); every merge it commits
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
from dataclasses import astuple, replace
from itertools import combinations
from pathlib import Path

import numpy as np

from mrslam.datasets.simulator.worldgen import KINDS

# the benchmark's other modules, beside this one (tests/benchmarks is not a package)
sys.path.insert(0, str(Path(__file__).resolve().parent))
from merge_classification import HELD_OUT, HELD_OUT_SEEDS, TUNING_SEEDS, merge_class
from merge_tables import bench_table

REPO = Path(__file__).resolve().parents[2]
LOW_THRESHOLD = 1e-6
RADISH = ("intel", "csail", "fr079")
SPLITS = ("0.3", "0.5", "0.7", "3")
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
SEED_RANGES = {"tuning": TUNING_SEEDS, "held_out": HELD_OUT_SEEDS}
POOR = ("office-1/poor", "warehouse-1/poor", "intel@0.5/poor")
POOR_PARTICLES = 2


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


def record_decisions(ds, particles: int, seed: int, source: str, hybrid: dict | None = None) -> list[dict]:
    from mrslam.algorithms.hybrid import HybridSLAM
    from mrslam.algorithms.hybrid import method as hybrid_method
    from mrslam.algorithms.interface import without_ground_truth
    from mrslam.algorithms.map_merging import carried_forward, evidence_at, relative_pose, transform_error
    from mrslam.algorithms.rbpf import LaserGeometry

    hp = hybrid_method.parse_params({"particles": particles} | (hybrid or {}))
    low = replace(hp.merge, acceptance_threshold=LOW_THRESHOLD)
    hidden = without_ground_truth(ds)
    names = hidden.robot_names()
    lasers = {n: LaserGeometry.from_scans(hidden.robots[n].scans) for n in names}
    slam = HybridSLAM(lasers, hp, seed, sightings=hybrid_method.sighting_log(hidden))
    truths = {(a, b): true_between(ds, a, b) for a, b in combinations(names, 2)}
    stamps: dict = {}
    carried: dict = {}  # per pair, what its last attempt carries into the next (`merge_carry`)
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
            res = relative_pose(ma, mb, low, carried.get((a, b), []))
            cpu = time.process_time() - c0
            if hp.merge_carry:
                carried[a, b] = carried_forward(res, hp.merge_carry) or carried.get((a, b), [])
            truth = truths[a, b]
            ev = evidence_at(ma, mb, truth, hp.merge)
            trans, rot = transform_error(res.transform, truth)
            best = res.best.score if res.best is not None and res.best.score is not None else None
            sight = truth_sight = None
            if slam.sightings is not None:
                sight = list(astuple(slam.sighted(res.transform, [a], b)))
                truth_sight = list(astuple(slam.sighted(truth, [a], b)))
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
                    # every hypothesis of the search, best first: transform, omega,
                    # agreeing occupied cells, walls confirmed, walls contradicted
                    "hyps": [
                        [*map(float, h.transform), float(h.acceptance), int(h.agreeing_occupied)]
                        + [int(h.score.walls_confirmed), int(h.score.walls_contradicted)]
                        for h in res.hypotheses
                    ],
                    "truth_walls": [ev.walls_confirmed, ev.walls_contradicted],
                    # robot sightings of the best and of the truth: expected, missed,
                    # detected, stacked (`sightings.Sightings`; None: the dataset states no
                    # detector; records without stacked read it as 0)
                    "sight": sight,
                    "truth_sight": truth_sight,
                }
            )
    return out


# the whole method's policies: parameters over the hybrid's defaults
WHOLE_METHOD_PARAMS = {
    "default": {},
    "literal": {"merge_rule": "literal"},
    "walls": {"merge_sightings": False},
    "confirmed": {"merge_rule": "confirmed"},
    "recheck": {"merge_rule": "confirmed", "merge_gate_recheck": True},
}


def run_hybrid(
    ds, particles: int, seed: int, source: str, policies=("default", "literal"), hybrid: dict | None = None
) -> list[dict]:
    """The whole method, default and paper-literal; each merge it commits
    judged when it commits it, on the maps it merged: against the true
    relative pose of the two start frames, and against the alignment those
    maps support near it (`evidence_at`)."""
    from mrslam.algorithms.hybrid import joint_filter
    from mrslam.algorithms.hybrid import method as hybrid_method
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
            res = hybrid_method.run(without_ground_truth(ds), {"particles": particles} | (hybrid or {}) | extra, seed)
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


def task(args) -> list[dict]:
    source, seed, parts, hybrid = args
    try:
        with tempfile.TemporaryDirectory() as tmp:
            ds, particles = load_source(source, seed, Path(tmp))
        # `hybrid`: the two policies the claims measure; the others only when named
        policies = [p for p in WHOLE_METHOD_PARAMS if p in parts or ("hybrid" in parts and p in ("default", "literal"))]
        decided = []
        if "decisions" in parts:
            decided = record_decisions(ds, particles, seed, source, hybrid)
            # says the decisions were recorded, even when there were none to record
            decided.append({"kind": "decisions", "source": source, "seed": seed, "attempts": len(decided)})
        return decided + (run_hybrid(ds, particles, seed, source, policies, hybrid) if policies else [])
    except Exception as err:  # reported by the parent: exceptions need not survive pickling
        return [{"kind": "error", "source": source, "seed": seed, "error": f"{type(err).__name__}: {err}"}]


def bench_run(
    sources: list[str],
    seeds: list[int],
    jobs: int,
    out_path: Path,
    parts: tuple[str, ...] = ("decisions", "hybrid"),
    hybrid: dict | None = None,
) -> None:
    from multiprocessing import get_context

    tasks = [(s, k, parts, hybrid or {}) for s in sources for k in seeds]
    out_path.parent.mkdir(parents=True, exist_ok=True)
    # Inherited by the workers before they import numba: set later, a cold
    # numba cache's first compilation fails on the changed thread count.
    os.environ["NUMBA_NUM_THREADS"] = "1"
    t0 = time.time()
    with open(out_path, "w") as out, get_context("spawn").Pool(jobs) as pool:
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
        help="decisions and/or hybrid (module docstring); default, literal, walls, confirmed or recheck: one "
        "policy of hybrid (walls: default without sightings; recheck: confirmed with merge_gate_recheck)",
    )
    r.add_argument(
        "--hybrid",
        default="{}",
        help="JSON of hybrid parameters over its defaults, for the decisions and every policy "
        "(e.g. '{\"merge_carry\": 3}')",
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
            hybrid = json.loads(a.hybrid)
            if not isinstance(hybrid, dict):
                raise ValueError(f"--hybrid must be a JSON object, got {a.hybrid}")
        except ValueError as err:
            ap.error(str(err))
        bench_run(sources, seeds, a.jobs, a.out, tuple(a.parts.split(",")), hybrid)
    else:
        bench_table(a.path, a.figure, a.explore)
    return 0


if __name__ == "__main__":
    sys.exit(main())
