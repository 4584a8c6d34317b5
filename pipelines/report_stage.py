"""Stage `report`: evaluations -> metrics.json, claims.json, figures,
report.md, a self-contained report.html and each table as an HTML page of
its own under tables/ (all written atomically); with variants of a
sensitivity study, also sensitivity.json and its figure."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from mrslam.datasets.convert import converter_version
from mrslam.datasets.mcap_io import read_dataset
from mrslam.evaluation.map_metrics import map_agreement
from mrslam.records.atomic import atomic_dir
from mrslam.records.errors import ConfigError, FormatError, MissingFileError
from mrslam.records.estimates import read_trajectories
from mrslam.records.run_record import read_maps, read_run_info
from mrslam.reports import figures, render, render_html
from mrslam.reports.aggregate import flat_metrics, load_evaluations
from mrslam.reports.claims import evaluate_claims, load_claims, verdict_keys
from mrslam.reports.sensitivity import study

# the stages whose code a sensitivity study's numbers depend on
STUDY_STAGES = ("convert", "run", "evaluate")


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
                derived = k.endswith(("_whole_s", "_per_merge_s"))  # sums of phases, not phases
                if k.startswith("time.") and k != "time.total_s" and not derived and v is not None:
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


def realisation_note(per_seed: dict, dataset: str) -> str:
    """How many seeds and data realisations the dataset's runs cover."""
    runs = [ev for by_seed in per_seed[dataset].values() for ev in by_seed.values()]
    seeds = sorted({ev["seed"] for ev in runs})
    real = sorted({ev.get("realisation", 1) for ev in runs})
    if len(real) == 1 and len(seeds) > 1:
        return (
            f"{len(seeds)} seeds on one data realisation (recorded data, or synthetic noise drawn once): "
            "the seeds vary only the methods' own randomness"
        )
    return f"{len(seeds)} seeds, seed k on data realisation k ({len(real)} realisations of the synthetic noise)"


def _read_study(path: Path) -> dict:
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise MissingFileError(path, "sensitivity study not found (run `make sensitivity`)") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise FormatError(path, f"not a sensitivity study JSON ({exc})") from None
    if not isinstance(data, dict) or not {"claim", "points", "regions", "code"} <= set(data):
        raise FormatError(path, "not a sensitivity study JSON (needs claim, points, regions, code)")
    return data


def build_report(
    results: Path,
    evaluations: list[Path],
    comparisons: list[list[str]],
    out_dir: Path,
    claims_path: Path | None = None,
    variants: dict | None = None,
    studies: Sequence[Path] = (),
    code: dict[str, str] | None = None,
    study_expected: bool = False,
    study_duration: str | None = None,
) -> dict:
    """`code`: the digests of the STUDY_STAGES' code (`code_digest`), which a
    study records and a report that shows it compares. `study_expected`: the
    report has a sensitivity section whether or not a study is shown (a
    sentence saying it has not been run, with the command and
    `study_duration`, its measured duration, when none is)."""
    per_seed = load_evaluations(evaluations)
    flat = flat_metrics(per_seed, comparisons)
    claim_list = load_claims(claims_path) if claims_path else load_claims()
    claims = evaluate_claims(per_seed, claim_list)
    code = {k: (code or {}).get(k, "") for k in STUDY_STAGES}
    found = []
    if variants:
        wanted = next(iter(variants.values()))["claim"]
        claim = next((c for c in claim_list if c["id"] == wanted), None)
        if claim is None:
            raise ConfigError("--variants", f"claim {wanted!r} is not in reports/claims.yaml")
        found.append(study(claim, per_seed, variants) | {"code": code})
    shown = [data | {"stale": False} for data in found]
    for path in studies:
        data = _read_study(Path(path))
        shown.append(data | {"stale": data["code"] != code, "duration": study_duration})
    study_note = render.with_duration(render.NOT_RUN, study_duration) if study_expected and not shown else None
    with atomic_dir(out_dir) as tmp:
        figs: dict[str, list[Path]] = {}
        for data in found:
            (tmp / "sensitivity.json").write_text(json.dumps(data, indent=1, sort_keys=True))
        # drawn from the study's numbers, so a shown study needs only its JSON
        study_figs = [
            (data, figures.sensitivity(tmp / "figures" / f"sensitivity_{data['dataset']}.png", data)) for data in shown
        ]
        for c in claims:
            figures.claim_seeds(tmp / "figures" / render.CLAIM_FIGURE.format(id=c["id"]), c)
        notes = {d: realisation_note(per_seed, d) for d in per_seed}
        for dataset in sorted(per_seed):
            methods = sorted(per_seed[dataset])
            seed = min(min(r) for r in per_seed[dataset].values())
            realisation = next(iter(r[seed] for r in per_seed[dataset].values() if seed in r)).get("realisation", 1)
            ds = read_dataset(results / "mcap" / dataset / f"r{realisation}.mcap")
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
                fig = _map_figure(
                    fd / f"{dataset}_{m}_map.png",
                    f"{dataset}: {m} map (seed {seed})",
                    results / "runs" / dataset / m / f"seed{seed}" / "maps.npz",
                    ds,
                    runs.get(m),
                )
                if fig is not None:
                    figs[dataset].append(fig)
        seeds = sorted({s for d in per_seed.values() for r in d.values() for s in r})
        provenance = {
            "converter": converter_version(),
            "datasets": ", ".join(sorted(per_seed)),
            "seeds": ", ".join(str(s) for s in seeds),
        }
        md = render.markdown(
            flat, claims, figs, tmp, provenance, notes=notes, studies=study_figs, study_note=study_note
        )
        (tmp / "report.md").write_text(md)
        (tmp / "report.html").write_text(
            render_html.html_page(
                flat, claims, figs, tmp, provenance, notes=notes, studies=study_figs, study_note=study_note
            )
        )
        # each table as a page of its own, which Snakemake's report shows beside the figures
        for name, page in render_html.table_pages(flat, claims, notes=notes, studies=study_figs).items():
            (tmp / "tables").mkdir(exist_ok=True)
            (tmp / "tables" / f"{name}.html").write_text(page)
        # the verdicts too, so that the CI report diff fails when one changes
        flat = flat | verdict_keys(claims)
        (tmp / "metrics.json").write_text(json.dumps(flat, indent=1, sort_keys=True))
        (tmp / "claims.json").write_text(json.dumps(claims, indent=1, sort_keys=True))
    return {"metrics": flat, "claims": claims}
