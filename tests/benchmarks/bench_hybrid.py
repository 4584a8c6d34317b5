"""Benchmark of the hybrid method (not a test): map merging accuracy on its
own, the time of the integration (regeneration + batch update), and whole
runs of the method.

    .venv/bin/python tests/benchmarks/bench_hybrid.py merge [--datasets ...] [--out FILE]
    .venv/bin/python tests/benchmarks/bench_hybrid.py integration [--datasets ...] [--particles 30] \
        [--pools mapped,numpy] [--fusion eager,lazy] [--repeats 5]
    .venv/bin/python tests/benchmarks/bench_hybrid.py fused-use [--datasets ...] [--at 0.5]
    .venv/bin/python tests/benchmarks/bench_hybrid.py run [--datasets ...] [--seeds 1,2,3]
    .venv/bin/python tests/benchmarks/bench_hybrid.py table FILE...      # Markdown from the JSON lines

merge: for every pair of robots of a dataset, maps built by inserting the
scans at their TRUE poses (simulator ground truth; for the RADISH splits
the reference trajectory) into a one-particle grid, each in its robot's
start frame, robot b's in addition re-expressed in a random frame (so that
rotations cover the full circle). Snapshots at `--times` fractions of the
run. relativePose on each (a, b) snapshot; the true transform is known.
Non-overlapping pairs: final maps of robots of two different datasets.
Reported: success rate, rotation and translation error of the successes,
false successes (success with an error over 0.3 m or 3 degrees, or any
success on the non-overlapping pairs), and consistency: the share of
successes whose true transform lies inside the stated covariance
(Mahalanobis distance^2 < chi2(3, 0.95) = 7.81), for each covariance
method.

integration: the method with `--particles` runs until `--at` (a fraction
of the data); then robot2 (and robot3 ...) is joined with the TRUE
relative pose and a 5 cm / 1 degree covariance, so that the integration is
timed on every dataset whether or not map merging would have succeeded
there by then. Wall and CPU seconds (the machine may be shared: CPU seconds
are this process's), map tiles written.

fused-use: joined as for integration, then run to the end of the data:
the share of the fused tiles the joint filter ever reads or writes, and of
those whose particles all die first (`FusedUse`).

run: the method as the pipeline runs it (config defaults, 30 particles);
team APE (one shared alignment), per-robot APE, merge times and errors,
map precision/recall, integration seconds, relativePose attempts.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
SIMULATED = ("vicon_lab", "ap_hill")
RADISH = ("intel", "csail", "fr079")
CHI2_3_95 = 7.814727903251178
CORRECT_TRANS, CORRECT_ROT = 0.3, np.radians(3.0)


def data_root() -> Path:
    from mrslam.datasets import registry

    return registry.data_root_holding("radish") or sys.exit("no data root with radish/: set MRSLAM_DATA_ROOT")


def load(name: str, tmp: Path):
    from mrslam.datasets import registry
    from mrslam.datasets.convert import build
    from mrslam.datasets.simulator import generate

    entry = registry.load_entry(name)
    if entry.simulated:
        raw = tmp / name / "raw"
        generate(entry.folder, raw)
        return build(entry, None, raw_dir=raw)
    return build(entry, data_root())


def truth_between(ds, a: str, b: str) -> np.ndarray:
    from mrslam.core.se2 import between
    from mrslam.datasets.ground_truth import true_start_pose

    return between(true_start_pose(ds.robots[a]), true_start_pose(ds.robots[b]))


# ---------------------------------------------------------------- merge accuracy


def true_map_snapshots(rs, times, frame, usable_range: float, every: int = 2):
    """Maps from the robot's scans at its true poses (in its start frame,
    then in `frame`), one per time in `times`."""
    from mrslam.algorithms.rbpf import LaserGeometry, ParticleFilter, RBPFParams
    from mrslam.core.se2 import between, compose
    from mrslam.datasets.detections import interpolate_poses
    from mrslam.datasets.ground_truth import true_start_pose

    pf = ParticleFilter(RBPFParams(particles=1, usable_range=usable_range), LaserGeometry.from_scans(rs.scans))
    sel = np.arange(0, len(rs.scans), every)
    pose, inside = interpolate_poses(rs.ground_truth, rs.scans.t[sel])
    poses = compose(np.asarray(frame, float), between(true_start_pose(rs), pose))
    out, k = [], 0
    for t_snap in times:
        while k < len(sel) and rs.scans.t[sel[k]] <= t_snap:
            if inside[k]:
                pf.insert_scan(rs.scans.ranges[sel[k]], poses=poses[k : k + 1])
            k += 1
        out.append(pf.map_of(0))
    return out


def _mahalanobis2(est, truth, cov) -> float:
    from mrslam.algorithms.map_merging.confirmation import mahalanobis2

    return mahalanobis2(truth, np.zeros((3, 3)), est, cov)


def _merge_record(res, truth, **info) -> dict:
    from mrslam.algorithms.map_merging import transform_error

    rec = dict(info, success=bool(res.success), reason=res.reason, acceptance=res.acceptance)
    if res.best is not None and res.best.score is not None:
        rec["wall_agreement"] = res.best.score.wall_agreement
        rec["agreeing_occupied"] = res.best.score.agreeing_occupied
    if truth is not None:
        trans, rot = transform_error(res.transform, truth)
        rec.update(
            trans_err=trans,
            rot_err=rot,
            m2={k: _mahalanobis2(res.transform, truth, c) for k, c in res.covariances.items()},
        )
    return rec


def bench_merge(datasets, times, out, seed: int = 0):
    from mrslam.algorithms.map_merging import relative_pose
    from mrslam.core.se2 import compose, inverse

    rng = np.random.default_rng(seed)
    finals = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in datasets:
            ds = load(name, Path(tmp))
            names = ds.robot_names()
            end = min(float(ds.robots[r].scans.t[-1]) for r in names)
            snap_t = [f * end for f in times]
            reach = min(30.0, min(float(ds.robots[r].scans.range_max) for r in names))
            frames = {r: np.zeros(3) for r in names}
            maps = {}
            for r in names:
                maps[r, "own"] = true_map_snapshots(ds.robots[r], snap_t, frames[r], reach)
            for i, a in enumerate(names):
                for b in names[i + 1 :]:
                    frame = np.array([rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-np.pi, np.pi)])
                    mb = true_map_snapshots(ds.robots[b], snap_t, frame, reach)
                    truth = compose(truth_between(ds, a, b), inverse(frame))
                    for k, t in enumerate(snap_t):
                        c0 = time.process_time()
                        res = relative_pose(maps[a, "own"][k], mb[k])
                        rec = _merge_record(
                            res,
                            truth,
                            kind="overlap",
                            dataset=name,
                            a=a,
                            b=b,
                            t=t,
                            fraction=times[k],
                            cpu_s=time.process_time() - c0,
                        )
                        print(json.dumps(rec), file=out, flush=True)
            finals[name] = {r: maps[r, "own"][-1] for r in names}
    keys = sorted(finals)
    for i, x in enumerate(keys):
        for y in keys[i + 1 :]:
            for ra in sorted(finals[x])[:2]:
                for rb in sorted(finals[y])[:2]:
                    c0 = time.process_time()
                    res = relative_pose(finals[x][ra], finals[y][rb])
                    rec = _merge_record(
                        res, None, kind="disjoint", dataset=f"{x}/{y}", a=ra, b=rb, cpu_s=time.process_time() - c0
                    )
                    print(json.dumps(rec), file=out, flush=True)


# ---------------------------------------------------------------- integration and runs


def _hide(ds):
    from mrslam.algorithms.interface import without_ground_truth

    return without_ground_truth(ds)


JOIN_COV = np.diag([0.05**2, 0.05**2, np.radians(1.0) ** 2])  # of the known transform a join is given


def _state_at(ds, particles: int, seed: int, at: float):
    """The hybrid method (`particles`, else config defaults) run on `ds`
    (ground truth hidden) up to the fraction `at` of the shortest robot's
    data: (the method's state, the last stamp it took in)."""
    from mrslam.algorithms.hybrid import HybridSLAM
    from mrslam.algorithms.hybrid import method as hybrid_method
    from mrslam.algorithms.interface import PhaseTimer
    from mrslam.algorithms.rbpf import LaserGeometry

    names = ds.robot_names()
    lasers = {n: LaserGeometry.from_scans(ds.robots[n].scans) for n in names}
    slam = HybridSLAM(lasers, hybrid_method.parse_params({"particles": particles}), seed, PhaseTimer())
    end = at * min(float(ds.robots[n].scans.t[-1]) for n in names)
    t_last = 0.0
    for t, n, odom, ranges in hybrid_method.readings(_hide(ds)):
        if t > end:
            break
        slam.step(n, t, odom, ranges)
        t_last = t
    slam.timer = None
    return slam, t_last


def bench_integration(
    datasets, particles: int, at: float, out, seed: int = 1, pools=("mapped",), repeats: int = 1, fusions=("lazy",)
):
    """The filter runs once to `at`; then, `repeats` times and alternating
    over the pool kinds `pools` and the fusion options `fusions`, a copy of
    that state (its tile pools rebuilt as that kind) joins the other
    robots. Prints the paired ratio of the two variants' integration wall
    times when there are two."""
    import copy
    import dataclasses

    from mrslam.algorithms.rbpf import tile_memory

    with tempfile.TemporaryDirectory() as tmp:
        for name in datasets:
            tile_memory.MAPPED = True
            ds = load(name, Path(tmp))
            names = ds.robot_names()
            start, t_last = _state_at(ds, particles, seed, at)
            walls: dict = {}
            variants = [(pool, fusion) for pool in pools for fusion in fusions]
            for rep in range(repeats):
                for pool, fusion in variants:
                    tile_memory.MAPPED = pool == "mapped"
                    slam = copy.deepcopy(start)
                    slam.params = dataclasses.replace(slam.params, fusion=fusion)
                    for b in names[1:]:
                        dst = slam.robots[names[0]].filter.maps if slam.joint is None else slam.joint.maps
                        tiles_before = dst.slots_used
                        src = slam.robots[b].filter.maps
                        src_refs = int(np.count_nonzero(src.tables >= 0))  # b's tile references
                        src_distinct = len(src.unique_slots())
                        ev = slam.merge(b, truth_between(ds, names[0], b), JOIN_COV, t_last, into=names[0])
                        walls.setdefault((b, pool, fusion), []).append(ev.integration_s)
                        tiles_b = int(np.count_nonzero(slam.joint.maps.tables >= 0))
                        rec = dict(
                            dataset=name,
                            robot=b,
                            t=t_last,
                            particles=particles,
                            pool=pool,
                            fusion=fusion,
                            repeat=rep,
                            wall_s=ev.integration_s,
                            cpu_s=ev.integration_cpu_s,
                            tiles_held=tiles_b,
                            source_refs=src_refs,
                            source_distinct=src_distinct,
                            tiles_computed=ev.tiles_computed,
                            pool_slots_used=slam.joint.maps.slots_used - tiles_before,
                            load=os.getloadavg()[0],
                        )
                        print(json.dumps(rec), file=out, flush=True)
                    del slam
            tile_memory.MAPPED = True
            for b in names[1:]:
                summary = {"/".join(v): float(np.median(walls[(b,) + v])) for v in variants}
                line = f"# {name} {b}: median wall " + ", ".join(f"{k} {v:.3f} s" for k, v in summary.items())
                if len(variants) == 2:
                    ratio = np.array(walls[(b,) + variants[1]]) / np.array(walls[(b,) + variants[0]])
                    line += (
                        f"; {'/'.join(variants[1])} over {'/'.join(variants[0])} paired median "
                        f"{np.median(ratio):.2f} (range {ratio.min():.2f}-{ratio.max():.2f}, {repeats} repeats)"
                    )
                print(line, file=sys.stderr, flush=True)


class FusedUse:
    """Which of the tiles the batch update fused the joint filter later
    reads or writes. Hooks: the fill (`pool_transfer._fill`: its jobs'
    target slots are the fused tiles, the old slots it reads count as a
    use by a later join), and the joint filter's `update` (before each
    scan, every particle's slots under the scan count as used) and
    `select` (a fused slot without references has died).

    Under the scan: the cells along each beam (sampled every 1/64 of its
    length, up to where the insertion stops: the usable range, or the
    range limit for beams without a return) and a square of `margin` m
    around each endpoint (the scan matcher's kernel and the few cells its
    hill climbing moves), at the pose the particle holds before matching."""

    def __init__(self, margin: float = 0.25):
        self.margin = margin
        self.state: dict[int, str] = {}  # slot -> "pending", "used" or "died"

    def hook_fill(self, fill):
        def hooked(*args):
            jobs = args[11]
            for s in jobs[:, 1]:
                if self.state.get(int(s)) == "pending":
                    self.state[int(s)] = "used"
            fill(*args)
            for s in jobs[:, 0]:
                self.state[int(s)] = "pending"

        return hooked

    def watch(self, joint) -> None:
        select, update = joint.select, joint.update
        maps = joint.maps

        def died():
            for s, st in self.state.items():
                if st == "pending" and maps.refcount[s] == 0:
                    self.state[s] = "died"

        def hooked_select(idx):
            select(idx)
            died()

        def hooked_update(ranges, t=0.0, robot=0):
            self.mark(joint, robot, ranges)
            update(ranges, t, robot)
            died()

        joint.select, joint.update = hooked_select, hooked_update

    def mark(self, joint, robot: int, ranges) -> None:
        slot, maps, p = joint.robots[robot], joint.maps, joint.params
        laser = slot.laser
        r = np.minimum(np.asarray(ranges, float), min(p.usable_range, laser.range_max))
        keep = r > laser.range_min
        r, ang = r[keep], laser.angles[keep]
        along = np.linspace(0.0, 1.0, 65)
        box = np.linspace(-self.margin, self.margin, 3)
        ex, ey = (a.ravel() for a in np.meshgrid(box, box))
        res, shift = maps.resolution, maps.shift
        tx0, ty0 = (int(v) for v in maps.tile_origin)
        h, w = maps.tables.shape[1:]
        for k, (x, y, th) in enumerate(slot.poses):
            c, s = np.cos(th + ang), np.sin(th + ang)
            px = np.concatenate([(x + np.outer(r, along) * c[:, None]).ravel(), ((x + r * c)[:, None] + ex).ravel()])
            py = np.concatenate([(y + np.outer(r, along) * s[:, None]).ravel(), ((y + r * s)[:, None] + ey).ravel()])
            jx = (np.floor(px / res).astype(np.int64) >> shift) - tx0
            jy = (np.floor(py / res).astype(np.int64) >> shift) - ty0
            inside = (jx >= 0) & (jx < w) & (jy >= 0) & (jy < h)
            for used in np.unique(maps.tables[k, jy[inside], jx[inside]]):
                if self.state.get(int(used)) == "pending":
                    self.state[int(used)] = "used"

    def shares(self) -> dict:
        v = list(self.state.values())
        return {k: v.count(k) / max(len(v), 1) for k in ("used", "died", "pending")}


def bench_fused_use(datasets, particles: int, at: float, out, seed: int = 1):
    """The method runs to `at`; the other robots join with the true
    relative pose (as for `integration`); then the run goes on to the end
    of the data, and at marks after the join the shares of the fused tiles
    the joint filter has used, those whose particles all died unused, and
    those still held unused: what fusing each tile only on first use would
    have computed, and skipped (what `fusion: lazy` does: counted here with
    eager fusion, whose fill the hooks see)."""
    import dataclasses

    from mrslam.algorithms.hybrid import method as hybrid_method
    from mrslam.algorithms.rbpf import pool_transfer

    marks = (1.0, 2.0, 5.0, 10.0, 20.0, 40.0, 80.0)
    with tempfile.TemporaryDirectory() as tmp:
        for name in datasets:
            ds = load(name, Path(tmp))
            names = ds.robot_names()
            slam, t_last = _state_at(ds, particles, seed, at)
            slam.params = dataclasses.replace(slam.params, fusion="eager")
            use = FusedUse()
            fill = pool_transfer._fill
            pool_transfer._fill = use.hook_fill(fill)
            try:
                for b in names[1:]:
                    slam.merge(b, truth_between(ds, names[0], b), JOIN_COV, t_last, into=names[0])
            finally:
                pool_transfer._fill = fill
            fused = len(use.state)
            use.watch(slam.joint)
            pending = list(marks)

            def record(after):
                rec = dict(dataset=name, t_join=t_last, after_s=after, fused_tiles=fused, **use.shares())  # noqa: B023 -- called within this iteration only
                print(json.dumps(rec), file=out, flush=True)

            t = t_last
            for t, n, odom, ranges in hybrid_method.readings(_hide(ds)):
                if t <= t_last:
                    continue
                while pending and t - t_last > pending[0]:
                    record(pending.pop(0))
                slam.step(n, t, odom, ranges)
            record(round(t - t_last, 1))


def bench_runs(datasets, seeds, particles: int, out, extra: dict | None = None):
    from mrslam.algorithms.hybrid import method as hybrid_method
    from mrslam.datasets.ground_truth import true_start_pose
    from mrslam.evaluation import map_metrics as mm
    from mrslam.evaluation import trajectory_metrics as tm

    with tempfile.TemporaryDirectory() as tmp:
        for name in datasets:
            ds = load(name, Path(tmp))
            for seed in seeds:
                c0, w0 = time.process_time(), time.perf_counter()
                params = {"particles": particles} | dict(extra or {})
                res = hybrid_method.run(_hide(ds), params, seed)
                rec = dict(
                    dataset=name,
                    seed=seed,
                    params=params,
                    frame=res.frame,
                    wall_s=time.perf_counter() - w0,
                    cpu_s=time.process_time() - c0,
                    phases=res.phases,
                    notes=res.notes,
                    load=os.getloadavg()[0],
                )
                refs = {r: rs.ground_truth for r, rs in ds.robots.items()}
                pairs = {r: tm.associate(refs[r], res.trajectories[r]) for r in res.trajectories}
                rec["ape"] = {r: tm.ape_per_robot(p) for r, p in pairs.items()}
                if res.frame == "common" and len(pairs) > 1:
                    team, _, al = tm.ape_team(pairs)
                    rec["team_ape"] = team
                    if res.grid_map is not None and ds.grid_map is not None:
                        rec["map_precision"], rec["map_recall"] = mm.occupancy_precision_recall(
                            res.grid_map, ds.grid_map, al
                        )
                # as the evaluate stage: relative to the run's frame origin
                starts = {r: true_start_pose(rs) for r, rs in ds.robots.items()}
                errors = tm.merge_errors(
                    [{"robot": m.robot, "start_in_common": m.start_in_common, "via": m.via} for m in res.merges],
                    starts,
                    res.frame_origin,
                )
                rec["merges"] = [
                    dict(robot=m.robot, t=m.t, trans_err=errors[m.robot][0], rot_err=errors[m.robot][1])
                    for m in res.merges
                    if m.robot in errors
                ]
                print(json.dumps(rec), file=out, flush=True)


# ---------------------------------------------------------------- tables


def _q(values, q):
    return float(np.quantile(values, q)) if len(values) else float("nan")


def _cpu_of(note: str) -> float:
    """Integration CPU seconds from a merge note of the method."""
    m = re.search(r"\(([0-9.]+) s CPU\)", note)
    return float(m.group(1)) if m else 0.0


def table(paths) -> str:
    recs = [json.loads(line) for p in paths for line in Path(p).read_text().splitlines() if line.strip()]
    lines = []
    merge = [r for r in recs if "kind" in r]
    if merge:
        lines += [
            "| dataset | pairs | success | rot err median / 95% [deg] | trans err median / 95% [m] "
            "| false success | consistent (jackknife / alignment / hough) | mean d^2 (jackknife) |",
            "|---|---:|---:|---:|---:|---:|---:|---:|",
        ]
        for name in sorted({r["dataset"] for r in merge if r["kind"] == "overlap"}):
            rs = [r for r in merge if r["dataset"] == name]
            ok = [r for r in rs if r["success"]]
            correct = [r for r in ok if r["trans_err"] < CORRECT_TRANS and r["rot_err"] < CORRECT_ROT]
            rot = np.degrees([r["rot_err"] for r in correct])
            tr = [r["trans_err"] for r in correct]
            cons = {
                k: np.mean([r["m2"][k] < CHI2_3_95 for r in ok]) if ok else float("nan")
                for k in ("jackknife", "alignment", "hough")
            }
            d2 = [r["m2"]["jackknife"] for r in ok]
            lines.append(
                f"| {name} | {len(rs)} | {len(ok)} | {_q(rot, 0.5):.2f} / {_q(rot, 0.95):.2f} | "
                f"{_q(tr, 0.5):.3f} / {_q(tr, 0.95):.3f} | {len(ok) - len(correct)} | "
                f"{cons['jackknife']:.2f} / {cons['alignment']:.2f} / {cons['hough']:.2f} | "
                f"{np.mean(np.minimum(d2, 1e6)) if d2 else float('nan'):.1f} |"
            )
        dis = [r for r in merge if r["kind"] == "disjoint"]
        if dis:
            lines.append(
                f"| different datasets (no overlap) | {len(dis)} | {sum(r['success'] for r in dis)} "
                f"| | | {sum(r['success'] for r in dis)} | | |"
            )
        lines.append("")
    integ = [r for r in recs if "tiles_held" in r]
    if integ:
        lines += [
            "| dataset | robot joined | at t [s] | particles | pool | joins | integration wall [s] "
            "(median, range) | CPU [s] | b's tile refs / distinct | fused tiles computed | new pool tiles "
            "| load avg |",
            "|---|---|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|",
        ]
        keys = list(dict.fromkeys((r["dataset"], r["robot"], r.get("pool", "numpy")) for r in integ))
        for key in keys:
            rs = [r for r in integ if (r["dataset"], r["robot"], r.get("pool", "numpy")) == key]
            r, walls = rs[0], [x["wall_s"] for x in rs]
            refs = f"{r['source_refs']} / {r['source_distinct']}" if "source_refs" in r else "-"
            lines.append(
                f"| {r['dataset']} | {r['robot']} | {r['t']:.0f} | {r['particles']} | {key[2]} | {len(rs)} "
                f"| {np.median(walls):.3f} ({min(walls):.3f}-{max(walls):.3f}) "
                f"| {np.median([x['cpu_s'] for x in rs]):.3f} | {refs} | {r.get('tiles_computed', '-')} "
                f"| {r['pool_slots_used']} | {max(x['load'] for x in rs):.1f} |"
            )
        lines.append("")
    runs = [r for r in recs if "seed" in r and "frame" in r]
    if runs:
        lines += [
            "| dataset | params | seed | frame | team APE [m] | APE per robot [m] "
            "| merges (t [s], error m / deg) | map P / R | integration wall / CPU [s] | run wall / CPU [s] |",
            "|---|---|---:|---|---:|---|---|---|---:|---:|",
        ]
        for r in runs:
            ape = ", ".join(f"{v:.3f}" for _, v in sorted(r["ape"].items()))
            merges = (
                "; ".join(
                    f"{m['robot']} {m['t']:.0f} ({m['trans_err']:.2f} / {np.degrees(m['rot_err']):.1f})"
                    for m in r["merges"]
                )
                or "none"
            )
            pr = f"{r['map_precision']:.2f} / {r['map_recall']:.2f}" if "map_precision" in r else "-"
            team = f"{r['team_ape']:.3f}" if "team_ape" in r else "-"
            extra = {k: v for k, v in r.get("params", {}).items() if k != "particles"}
            cpu = sum(_cpu_of(n) for n in r["notes"])
            shown = json.dumps(extra) if extra else "defaults"
            lines.append(
                f"| {r['dataset']} | {shown} | {r['seed']} | {r['frame']} "
                f"| {team} | {ape} | {merges} | {pr} | {r['phases'].get('integration', 0.0):.3f} / {cpu:.3f} "
                f"| {r['wall_s']:.0f} / {r['cpu_s']:.0f} |"
            )
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("part", choices=("merge", "integration", "fused-use", "run", "table"))
    ap.add_argument("files", nargs="*")
    ap.add_argument("--datasets", default=",".join(SIMULATED + RADISH))
    ap.add_argument("--times", default="0.3,0.45,0.6,0.75,0.9,1.0")
    ap.add_argument("--particles", type=int, default=30)
    ap.add_argument("--at", type=float, default=0.5)
    ap.add_argument("--seeds", default="1")
    ap.add_argument("--params", default="{}", help="run: extra method params, JSON")
    ap.add_argument("--out", default=None)
    ap.add_argument(
        "--pools", default="mapped", help="integration: tile pool kinds to compare side by side (mapped, numpy)"
    )
    ap.add_argument("--repeats", type=int, default=1, help="integration: joins per pool kind")
    ap.add_argument(
        "--fusion", default="lazy", help="integration: fusion options to compare side by side (lazy, eager)"
    )
    args = ap.parse_args()
    if args.part == "table":
        print(table(args.files))
        return
    out = open(args.out, "a") if args.out else sys.stdout
    datasets = args.datasets.split(",")
    if args.part == "merge":
        bench_merge(datasets, [float(x) for x in args.times.split(",")], out)
    elif args.part == "integration":
        pools = tuple(args.pools.split(","))
        if not set(pools) <= {"mapped", "numpy"}:
            sys.exit(f"--pools: mapped and/or numpy, got {args.pools}")
        fusions = tuple(args.fusion.split(","))
        if not set(fusions) <= {"lazy", "eager"}:
            sys.exit(f"--fusion: lazy and/or eager, got {args.fusion}")
        bench_integration(datasets, args.particles, args.at, out, pools=pools, repeats=args.repeats, fusions=fusions)
    elif args.part == "fused-use":
        bench_fused_use(datasets, args.particles, args.at, out)
    else:
        bench_runs(datasets, [int(s) for s in args.seeds.split(",")], args.particles, out, json.loads(args.params))


if __name__ == "__main__":
    main()
