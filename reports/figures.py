"""Figures of the report (matplotlib, Agg backend, PNG)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from mrslam.core.streams import Dataset, GridMap, Poses
from mrslam.evaluation import trajectory_metrics as tm
from mrslam.evaluation.map_metrics import MapAgreement

COLORS = plt.rcParams["axes.prop_cycle"].by_key()["color"]
# panels per row of the trajectory figure: a dozen methods in one row are
# too small to read on a page
TRAJECTORY_COLUMNS = 4


def team_alignment(refs: dict[str, Poses], est: dict[str, Poses]) -> tm.Alignment | None:
    """The one alignment of a common-frame estimate to the world, as the
    evaluate stage finds it; None without a robot that has ground truth."""
    robots = sorted(r for r in est if r in refs)
    if not robots:
        return None
    return tm.ape_team({r: tm.associate(refs[r], est[r]) for r in robots})[2]


def _aligned(refs: dict[str, Poses], est: dict[str, Poses], frame: str) -> dict[str, np.ndarray]:
    """Estimates mapped into the world frame: one team alignment when the
    method has a common frame, else each robot aligned on its own."""
    robots = [r for r in est if r in refs]
    if frame == "common" and robots:
        al = team_alignment(refs, est)
        assert al is not None  # robots with ground truth in one frame
        return {r: al.apply(est[r].pose) for r in robots}
    out = {}
    for r in robots:
        ref, e = tm.associate(refs[r], est[r])
        al = tm.se2_alignment(e.positions_xyz[:, :2], ref.positions_xyz[:, :2])
        out[r] = al.apply(est[r].pose)
    return out


def trajectories(path: Path, ds: Dataset, runs: dict[str, tuple[dict[str, Poses], str]]) -> Path:
    """One panel per method, TRAJECTORY_COLUMNS to a row: ground truth
    (grey) and the aligned estimate."""
    refs = {r: rs.ground_truth for r, rs in ds.robots.items() if rs.ground_truth is not None}
    n = max(len(runs), 1)
    cols = min(n, TRAJECTORY_COLUMNS)
    rows = -(-n // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 4.0 * rows + 0.4), squeeze=False)
    for ax in axes.flat[len(runs) :]:
        ax.set_visible(False)
    for ax, (method, (est, frame)) in zip(axes.flat, sorted(runs.items()), strict=False):
        if ds.grid_map is not None:
            g = ds.grid_map
            h, w = g.occupancy.shape
            ax.imshow(
                g.occupancy > 0,
                origin="lower",
                cmap="Greys",
                alpha=0.35,
                extent=(g.origin[0], g.origin[0] + w * g.resolution, g.origin[1], g.origin[1] + h * g.resolution),
            )
        for r in sorted(refs):
            ax.plot(refs[r].pose[:, 0], refs[r].pose[:, 1], color="0.6", lw=1.0)
        if refs:
            for k, (r, pose) in enumerate(sorted(_aligned(refs, est, frame).items())):
                ax.plot(pose[:, 0], pose[:, 1], color=COLORS[k % len(COLORS)], lw=1.0, label=r)
        ax.set_title(f"{method} ({'team frame' if frame == 'common' else 'per-robot alignment'})", fontsize=9)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.legend(fontsize=7, loc="best")
    for row in axes:
        row[0].set_ylabel("y [m]")
    fig.suptitle(f"{ds.name}: estimates (colour) over ground truth (grey)", fontsize=10)
    return _save(fig, path)


def error_over_time(path: Path, ds: Dataset, runs: dict[str, tuple[dict[str, Poses], str]]) -> Path:
    refs = {r: rs.ground_truth for r, rs in ds.robots.items() if rs.ground_truth is not None}
    fig, ax = plt.subplots(figsize=(10.0, 3.6))
    for k, (method, (est, frame)) in enumerate(sorted(runs.items())):
        for j, (r, pose) in enumerate(sorted(_aligned(refs, est, frame).items())):
            ref = refs[r]
            x = np.interp(est[r].t, ref.t, ref.pose[:, 0])
            y = np.interp(est[r].t, ref.t, ref.pose[:, 1])
            err = np.hypot(pose[:, 0] - x, pose[:, 1] - y)
            ax.plot(
                est[r].t,
                err,
                color=COLORS[k % len(COLORS)],
                lw=0.9,
                ls=["-", "--", ":", "-."][j % 4],
                label=f"{method} {r}",
            )
    ax.set_xlabel("time [s]")
    ax.set_ylabel("position error [m]")
    ax.set_title(f"{ds.name}: position error over time (after alignment)", fontsize=10)
    # beside the axes: inside, a dozen methods' entries hide the curves
    ax.legend(fontsize=7, ncol=2, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    return _save(fig, path)


def timing_bars(path: Path, dataset: str, phases: dict[str, dict[str, float]]) -> Path:
    """phases: {method: {phase: mean seconds}}"""
    methods = sorted(phases)
    names = sorted({p for m in phases.values() for p in m})
    # at most a page wide, the method names slanted to fit
    fig, ax = plt.subplots(figsize=(min(12.0, max(4.0, 0.9 * len(methods) + 3)), 3.8))
    bottom = np.zeros(len(methods))
    for k, name in enumerate(names):
        vals = np.array([phases[m].get(name, 0.0) for m in methods])
        ax.bar(methods, vals, bottom=bottom, label=name, color=COLORS[k % len(COLORS)])
        bottom += vals
    ax.set_ylabel("seconds (mean over seeds)")
    ax.tick_params(axis="x", labelrotation=25)
    plt.setp(ax.get_xticklabels(), ha="right", rotation_mode="anchor")
    ax.set_title(f"{dataset}: time per phase", fontsize=10)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    return _save(fig, path)


def grid(path: Path, title: str, occupancy: np.ndarray) -> Path:
    fig, ax = plt.subplots(figsize=(4, 4))
    shown = np.where(occupancy < 0, 0.5, np.where(occupancy > 0, 0.0, 1.0))
    ax.imshow(shown, origin="lower", cmap="gray", vmin=0, vmax=1)
    ax.set_title(title, fontsize=9)
    ax.set_xticks([])
    ax.set_yticks([])
    return _save(fig, path)


def map_against_truth(path: Path, title: str, truth: GridMap, agreement: MapAgreement) -> Path:
    """The estimated walls over the true map: those within the tolerance of
    a true wall, those that are not (precision's misses), and the true
    obstacle surface the estimate saw but did not map (recall's misses)."""
    fig, ax = plt.subplots(figsize=(5, 5.3))
    occupied = truth.occupancy > 0
    h, w = occupied.shape
    extent = (
        truth.origin[0],
        truth.origin[0] + w * truth.resolution,
        truth.origin[1],
        truth.origin[1] + h * truth.resolution,
    )
    ax.imshow(np.where(occupied, 0.8, 1.0), origin="lower", cmap="gray", vmin=0, vmax=1, extent=extent)
    size = max(0.5, min(4.0, 4000.0 / max(1, len(agreement.walls))))
    layers = (
        (agreement.walls[agreement.wall_true], COLORS[0], "estimated wall, true"),
        (agreement.walls[~agreement.wall_true], COLORS[1], "estimated wall, not in the true map"),
        (agreement.surface[~agreement.surface_found], "red", "true wall seen, not mapped"),
    )
    for xy, colour, label in layers:
        ax.scatter(xy[:, 0], xy[:, 1], s=size, color=colour, marker="s", linewidths=0, label=f"{label} ({len(xy)})")
    ax.set_title(f"{title}\nprecision {agreement.precision:.2f}, recall {agreement.recall:.2f}", fontsize=9)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.13), markerscale=4, frameon=False)
    return _save(fig, path)


def _save(fig, path: Path, whole: bool = False) -> Path:
    """`whole`: the image grows to hold what lies outside the axes (a legend below them)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    # no timestamp in the PNG metadata, so reruns give identical files
    fig.savefig(path, dpi=110, metadata={"Software": None}, bbox_inches="tight" if whole else None)
    plt.close(fig)
    return path


def sensitivity(path: Path, result: dict) -> Path:
    """The claim's measured value with its 95 % band against the detector
    noise, one line per glimpse setting, with the rule and the paper's value."""
    fig, ax = plt.subplots(figsize=(7, 4))
    ((side, rule),) = result["decision"].items()
    for k, glimpse in enumerate(sorted({p["glimpse"] for p in result["points"]}, reverse=True)):
        pts = sorted(
            (p for p in result["points"] if p["glimpse"] == glimpse and p["record"]["measured"] is not None),
            key=lambda p: p["detector_noise"],
        )
        if not pts:
            continue
        x = [p["detector_noise"] for p in pts]
        y = [p["record"]["measured"] for p in pts]
        lo = [p["record"]["ci95_low"] for p in pts]
        hi = [p["record"]["ci95_high"] for p in pts]
        label = "glimpse before meeting" if glimpse else "no glimpse before meeting"
        ax.plot(x, y, "o-", color=COLORS[k], label=label)
        ax.fill_between(x, lo, hi, color=COLORS[k], alpha=0.2)
    ax.axhline(rule, color="k", lw=1, label=f"rule ({side} {rule:g})")
    if result.get("paper_value") is not None:
        ax.axhline(result["paper_value"], color="k", lw=1, ls="--", label=f"paper ({result['paper_value']:g})")
    ax.set_xlabel("robot detector noise (multiple of the default range and heading sd)")
    log = any(p["record"].get("scale") == "log" for p in result["points"])
    ax.set_ylabel("geometric mean over seeds" if log else "mean over seeds")
    ax.set_title(f"{result['dataset']}: {result['claim']}, 95% band over paired seeds", fontsize=9)
    ax.legend(fontsize=8)
    return _save(fig, path)


def claim_seeds(path: Path, claim: dict) -> Path | None:
    """Every seed's value of one claim, a row per dataset evaluated: the
    seeds where a method committed a gross wrong merge in red, the
    t-interval of every comparable seed (black), of the seeds where no
    method failed (green) and the distribution-free interval (blue), the
    rule and the paper's value; so that two modes are seen as two modes.
    None when no dataset has a value."""
    rows = [r for r in claim["datasets"] if r.get("values")]
    if not rows:
        return None
    fig, ax = plt.subplots(figsize=(7.0, 1.4 + 0.8 * len(rows)))
    log = claim["scale"] == "log"
    for k, r in enumerate(reversed(rows)):
        failed = set(r.get("failed_seeds", []))
        for seed, v in r["values"]:
            bad = seed in failed
            ax.plot(v, k, "o", ms=4, color="tab:red" if bad else "0.35", alpha=0.8, zorder=3)
        bars = [(r["ci95_low"], r["ci95_high"], r["measured"], "k", 0.22, "all comparable seeds (t)")]
        if r.get("clean") and r["clean"]["measured"] is not None:
            c = r["clean"]
            bars.append((c["ci95_low"], c["ci95_high"], c["measured"], "tab:green", 0.36, "no gross wrong merge (t)"))
        df = r.get("distribution_free") or {}
        if df.get("ci95_low") is not None:
            bars.append((df["ci95_low"], df["ci95_high"], df["estimate"], "tab:blue", -0.22, "distribution-free"))
        for lo, hi, mid, color, dy, label in bars:
            if lo is None or hi is None:
                continue
            ax.plot([lo, hi], [k + dy, k + dy], "-", color=color, lw=2, label=label if k == 0 else None)
            ax.plot(mid, k + dy, "|", color=color, ms=9)
    ((side, rule),) = claim["decision"].items()
    ax.axvline(rule, color="k", lw=1, ls=":", label=f"rule ({side} {rule:g})")
    if claim.get("paper_value") is not None:
        ax.axvline(claim["paper_value"], color="0.5", lw=1, ls="--", label=f"paper ({claim['paper_value']:g})")
    ax.plot([], [], "o", color="tab:red", ms=4, label="seed with a gross wrong merge")
    if log:
        ax.set_xscale("log")
    ax.set_yticks(range(len(rows)), [r["dataset"] for r in reversed(rows)])
    ax.set_ylim(-0.6, len(rows) - 0.4)
    ax.set_xlabel("per-seed value" + (" (log scale)" if log else ""))
    ax.set_title(f"{claim['id']}: every seed, and the 95% intervals", fontsize=9)
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles, strict=True))
    ax.legend(unique.values(), unique.keys(), fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
    return _save(fig, path, whole=True)
