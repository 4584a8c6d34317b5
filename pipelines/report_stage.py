"""Stage `report`: evaluations -> metrics.json, claims.json, figures,
report.md and a self-contained report.html (all written atomically)."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from mrslam.datasets.atomic import atomic_dir
from mrslam.datasets.convert import converter_version
from mrslam.datasets.mcap_io import read_dataset, read_trajectories
from mrslam.datasets.run_record import read_maps, read_run_info
from mrslam.reports import figures, render
from mrslam.reports.aggregate import flat_metrics, load_evaluations
from mrslam.reports.claims import evaluate_claims, load_claims, verdict_keys
from mrslam.reports.map_metrics import map_agreement


def _runs_for_figures(results: Path, dataset: str, methods: list[str], seed: int) -> dict:
    runs = {}
    for m in methods:
        d = results / "runs" / dataset / m / f"seed{seed}"
        info = read_run_info(d / "run.json")
        if info["status"] != "ok":
            continue
        est, _ = read_trajectories(d / "estimate.mcap")
        runs[m] = (est, info["frame"])
    return runs


def _phases(per_seed: dict, dataset: str) -> dict[str, dict[str, float]]:
    out = {}
    for method, runs in per_seed[dataset].items():
        vals: dict[str, list] = {}
        for ev in runs.values():
            for k, v in ev.get("metrics", {}).items():
                if k.startswith("time.") and k != "time.total_s" and v is not None:
                    vals.setdefault(k.removeprefix("time.").removesuffix("_s"), []).append(v)
        if vals:
            out[method] = {k: float(np.mean(v)) for k, v in vals.items()}
    return out


def _map_figure(path: Path, title: str, maps: Path, ds, run) -> Path | None:
    """The run's occupancy grid: against the true map where the data set
    has one and the run a common frame (aligned as the evaluate stage
    aligns it), else on its own."""
    grid, _, _ = read_maps(maps)
    if grid is None:
        return None
    if ds.grid_map is not None and run is not None and run[1] == "common":
        refs = {r: rs.ground_truth for r, rs in ds.robots.items() if rs.ground_truth is not None}
        alignment = figures.team_alignment(refs, run[0])
        if alignment is not None:
            return figures.map_against_truth(path, title, ds.grid_map, map_agreement(grid, ds.grid_map, alignment))
    return figures.grid(path, title, grid.occupancy)


def build_report(results: Path, evaluations: list[Path], comparisons: list[list[str]], out_dir: Path,
                 claims_path: Path | None = None) -> dict:
    per_seed = load_evaluations(evaluations)
    flat = flat_metrics(per_seed, comparisons)
    claim_list = load_claims(claims_path) if claims_path else load_claims()
    claims = evaluate_claims(per_seed, claim_list)
    with atomic_dir(out_dir) as tmp:
        figs: dict[str, list[Path]] = {}
        for dataset in sorted(per_seed):
            methods = sorted(per_seed[dataset])
            seed = min(min(r) for r in per_seed[dataset].values())
            ds = read_dataset(results / "mcap" / f"{dataset}.mcap")
            runs = _runs_for_figures(results, dataset, methods, seed)
            fd = tmp / "figures"
            figs[dataset] = []
            has_truth = any(rs.ground_truth is not None for rs in ds.robots.values())
            if runs and has_truth:
                figs[dataset].append(figures.trajectories(fd / f"{dataset}_trajectories.png", ds, runs))
                figs[dataset].append(figures.error_over_time(fd / f"{dataset}_error.png", ds, runs))
            phases = _phases(per_seed, dataset)
            if phases:
                figs[dataset].append(figures.timing_bars(fd / f"{dataset}_timing.png", dataset, phases))
            for m in methods:
                fig = _map_figure(fd / f"{dataset}_{m}_map.png", f"{dataset}: {m} map (seed {seed})",
                                  results / "runs" / dataset / m / f"seed{seed}" / "maps.npz", ds, runs.get(m))
                if fig is not None:
                    figs[dataset].append(fig)
        provenance = {"converter": converter_version(), "datasets": ", ".join(sorted(per_seed)),
                      "seeds": ", ".join(str(s) for s in sorted({s for d in per_seed.values() for r in d.values() for s in r}))}
        md = render.markdown(flat, claims, figs, tmp, provenance)
        (tmp / "report.md").write_text(md)
        (tmp / "report.html").write_text(render.to_html(md, tmp))
        # the verdicts too, so that the CI report diff fails when one changes
        flat = flat | verdict_keys(claims, claim_list)
        (tmp / "metrics.json").write_text(json.dumps(flat, indent=1, sort_keys=True))
        (tmp / "claims.json").write_text(json.dumps(claims, indent=1, sort_keys=True))
    return {"metrics": flat, "claims": claims}
