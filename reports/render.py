"""The report as Markdown and as one self-contained HTML page.

Its tables are computed once, as rows of cells (`metric_table`,
`claim_table`, `comparison_rows`, `study_rows`); `markdown` writes them as
Markdown, and `render_html.html_page` fills the Jinja2 templates in
`templates/` with them. Text that is Markdown at its source (the
introductions, the data notes, a study's regions, a Markdown document
given to `render_html.to_html`) goes through Python-Markdown with raw HTML
switched off, so that it is escaped like everything else on the page."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from mrslam.evaluation.metric_registry import PER_ROBOT, TABLE

TABLE_METRICS = tuple((m.name, m.heading) for m in TABLE)
# the page splits a metric table in two: what a method got right, then what it cost
# (time and memory, which vary with the machine)
COST_METRICS = frozenset(m.name for m in TABLE if m.volatile)
TEMPLATES = Path(__file__).resolve().parent / "templates"
VERDICTS = ("reproduced", "contradicted", "inconclusive", "not evaluated")
TITLE = "Multi-robot SLAM reproduction report"

INTRO = (
    "This page tests the claims of two multi-robot SLAM papers, the hybrid particle filter of Saeedi, "
    "Trentini and Li (against Howard's algorithm) and the enhanced UKF of Dong, Lee and Han, by running "
    "every method on every dataset below with paired seeds. The claims table comes first: one verdict per "
    "claim, and per dataset it applies to. Each dataset then has its own section with the metrics of every "
    "method (mean ± standard deviation over seeds, the 95% interval below it) and its figures. The same "
    "report is in `report.md`; every number is in `metrics.json` and `claims.json`."
)

CLAIMS_INTRO = (
    "Each claim on every dataset it applies to, from paired seeds (seed k on data realisation k where the "
    "data are synthetic). Verdict: **reproduced** when the 95% interval lies on the paper's side of the rule, "
    "**contradicted** when it lies on the other side, **inconclusive** when it straddles it; overall: the "
    "verdict every evaluated dataset agrees on, else inconclusive. Ratios are summarised on the log scale "
    "(geometric mean); the effect (distance from the rule) and the interval's half-width are on the claim's "
    "scale; seeds for 80% power: how many paired seeds a t-test would need to decide the effect measured. "
    "Team errors are compared over the robots both results cover (coverage beside; a seed with fewer than two "
    "common robots is not comparable, and counted). Failures are counted per method, not averaged: runs with a "
    "gross wrong merge (over 1 m or 5 degrees off the truth) and with a robot left out, with exact 95% intervals; "
    "where a method fails, the measure is also given over the seeds where none does. The distribution-free "
    "check is the Hodges-Lehmann estimate with the Wilcoxon signed-rank 95% interval. Timing claims use the "
    "process CPU time; the wall time is shown beside it."
)

STALE = (
    "**Stale:** the code of the convert, run or evaluate stage changed since this study ran; "
    "run `make sensitivity` again."
)
NOT_RUN = (
    "**Not run:** the sensitivity study of the headline claim (the hybrid / Howard team APE ratio on variants "
    "of vicon_lab over the robot detector's noise, with and without an early glimpse) has not been run into "
    "this results folder's `sensitivity_results`. `make sensitivity` runs it "
    "(`pipelines/config.sensitivity.yaml`); this section then shows its figure and verdict per point, flagged "
    "stale when the code of its stages changes."
)


def with_duration(text: str, duration: str | None) -> str:
    """A study note with the measured duration of `make sensitivity`."""
    return f"{text} Measured duration: {duration}." if duration else text


CLAIM_COLUMNS = (
    "dataset",
    "measured",
    "95% CI",
    "seeds (realisations)",
    "effect [95% CI]",
    "half-width",
    "seeds for 80% power",
    "failures",
    "where no method fails",
    "distribution-free",
    "coverage",
    "beside",
    "verdict",
    "reason",
)
COMPARISON_COLUMNS = (
    "comparison",
    "metric",
    "mean difference",
    "ratio of means",
    "p-value",
    "pairs",
    "not comparable",
    "coverage (robots in the result)",
)
STUDY_COLUMNS = ("variant", "detector noise", "glimpse", "measured", "95% CI", "seeds", "verdict")

CLAIM_FIGURE = "claim_{id}.png"  # the figure of a claim's seeds (`figures.claim_seeds`), under figures/
# what a figure shows, from the end of its file name (report_stage names them)
FIGURE_KINDS = {
    "trajectories": "Trajectories over ground truth (first seed)",
    "error": "Position error over time (first seed)",
    "timing": "Time per phase (mean over seeds)",
}


# ------------------------------------------------------------------ cells


@dataclass(frozen=True)
class Cell:
    """One metric of one method: its summary over seeds, the reason it is
    unavailable, or nothing (the metric does not apply)."""

    mean: float | None = None
    std: float | None = None
    low: float | None = None
    high: float | None = None
    n: int = 0
    partial: str = ""
    unavailable: str | None = None

    @property
    def main(self) -> str:
        """The value as the HTML table shows it large: mean ± sd."""
        if self.unavailable is not None:
            return "n/a"
        if self.mean is None:
            return "-"
        return f"{self.mean:.4g} ± {self.std:.2g}" if self.n > 1 else f"{self.mean:.4g}"

    @property
    def detail(self) -> str:
        """What the HTML table shows small below it: interval, seeds, robots, or why n/a."""
        if self.unavailable is not None:
            return self.unavailable
        if self.mean is None:
            return ""
        ci = f"[{self.low:.4g}, {self.high:.4g}] " if self.n > 1 else ""
        return f"{ci}n={self.n}{self.partial}"

    def text(self) -> str:
        """The cell as the Markdown table writes it."""
        if self.unavailable is not None:
            return f"n/a: {self.unavailable}"
        if self.mean is None:
            return "-"
        if self.n > 1:
            return f"{self.mean:.4g} ± {self.std:.2g} [{self.low:.4g}, {self.high:.4g}] (n={self.n}){self.partial}"
        return f"{self.mean:.4g} (n=1){self.partial}"


def metric_cell(flat: dict, prefix: str, metric: str) -> Cell:
    """The cell of `metric` for the method `prefix` ("<dataset>.<method>")."""
    key = f"{prefix}.{metric}"
    # a mean over fewer robots than the dataset has is flagged (docs/evaluation.md, "Evaluation: partial teams")
    partial = f" (robots {flat[prefix + '.robots']})" if metric in PER_ROBOT and f"{prefix}.robots" in flat else ""
    if f"{key}.missing" in flat:  # fewer seeds than ran: which, and why
        partial += f" (missing: {flat[key + '.missing']})"
    if f"{key}.mean" in flat:
        n = flat[f"{key}.n_seeds"]
        if n > 1:
            return Cell(
                flat[f"{key}.mean"], flat[f"{key}.std"], flat[f"{key}.ci95_low"], flat[f"{key}.ci95_high"], n, partial
            )
        return Cell(flat[f"{key}.mean"], n=n, partial=partial)
    if f"{key}.unavailable" in flat:
        return Cell(unavailable=flat[f"{key}.unavailable"])
    return Cell()


def cell(flat: dict, prefix: str, metric: str) -> str:
    """The Markdown text of one metric cell."""
    return metric_cell(flat, prefix, metric).text()


def _num(x) -> str:
    return "-" if x is None else f"{x:.4g}"


def _ci(low, high) -> str:
    return "-" if low is None else f"[{low:.4g}, {high:.4g}]"


# ------------------------------------------------------------------ tables


def datasets_and_methods(flat: dict) -> dict[str, list[str]]:
    out: dict[str, set] = {}
    for key in flat:
        d, m = key.split(".")[:2]
        if m != "compare":
            out.setdefault(d, set()).add(m)
    return {d: sorted(ms) for d, ms in sorted(out.items())}


@dataclass(frozen=True)
class MethodRow:
    """One method's row of a dataset's metric table; `status` says why it did not run."""

    method: str
    name: str
    cells: tuple[Cell, ...] = ()
    status: str | None = None


@dataclass(frozen=True)
class MetricTable:
    """A dataset's metric table: the columns of `TABLE` that any of its methods has."""

    columns: tuple[tuple[str, str], ...]
    rows: tuple[MethodRow, ...]

    def part(self, cost: bool) -> MetricTable:
        """The columns of COST_METRICS (`cost`) or the others; rows that did
        not run only among the others."""
        keep = [i for i, (m, _) in enumerate(self.columns) if (m in COST_METRICS) == cost]
        rows = tuple(
            MethodRow(r.method, r.name, tuple(r.cells[i] for i in keep)) if r.status is None else r
            for r in self.rows
            if r.status is None or not cost
        )
        return MetricTable(tuple(self.columns[i] for i in keep), rows)


def metric_table(flat: dict, dataset: str, methods: list[str]) -> MetricTable:
    """The metric table of `dataset`, one row per method."""
    shown = tuple(
        (m, label)
        for m, label in TABLE_METRICS
        if any(f"{dataset}.{me}.{m}.mean" in flat or f"{dataset}.{me}.{m}.unavailable" in flat for me in methods)
    )
    rows = []
    for method in methods:
        prefix = f"{dataset}.{method}"
        if f"{prefix}.status" in flat:
            rows.append(MethodRow(method, method, status=flat[prefix + ".status"]))
            continue
        label = flat.get(f"{prefix}.labels")
        name = f"{method} ({label})" if label else method
        if f"{prefix}.robots_left_out" in flat:
            name += f"; robots {flat[prefix + '.robots']}, left out: {flat[prefix + '.robots_left_out']}"
        rows.append(MethodRow(method, name, tuple(metric_cell(flat, prefix, m) for m, _ in shown)))
    return MetricTable(shown, tuple(rows))


def comparison_rows(flat: dict, dataset: str) -> list[tuple[str, ...]]:
    """The dataset's paired comparisons, one row of COMPARISON_COLUMNS each."""
    comps = sorted(
        k.removesuffix(".n_pairs") for k in flat if k.startswith(f"{dataset}.compare.") and k.endswith(".n_pairs")
    )
    rows: list[tuple[str, ...]] = []
    for key in comps:
        _, _, pair, metric = key.split(".", 3)
        compared = key + ".p_value" in flat  # else no seed was comparable
        rows.append(
            (
                pair.replace("_vs_", " vs "),
                metric,
                _num(flat[key + ".mean_difference"]) if compared else "-",
                _num(flat[key + ".ratio_of_means"]) if compared else "-",
                f"{flat[key + '.p_value']:.3g}" if compared else "-",
                str(flat[key + ".n_pairs"]),
                str(flat.get(key + ".not_comparable", "-")),
                str(flat.get(f"{dataset}.compare.{pair}.coverage", "-")),
            )
        )
    return rows


def claim_rule(c: dict) -> str:
    """The claim's measure and decision rule, in one sentence."""
    ((side, rule),) = c["decision"].items()
    pv = "-" if c["paper_value"] is None else f"{c['paper_value']:g}"
    return f"Measured: {c['meaning']}. Rule: {side} {rule:g}; paper value {pv}; {c['scale']} scale."


def claim_table(c: dict) -> list[dict]:
    """The claim's rows, one per dataset: the cells of CLAIM_COLUMNS as text
    (the effect and its interval apart), the verdict as it is."""
    rows = []
    for r in c["datasets"]:
        none = r["effect"] is None
        beside = "; ".join(f"{k}: {_num(v)}" for k, v in (r.get("beside") or {}).items()) or "-"
        rows.append(
            {
                "dataset": r["dataset"],
                "measured": _num(r["measured"]),
                "ci": _ci(r["ci95_low"], r["ci95_high"]),
                "seeds": f"{r['n_seeds']} ({r['n_realisations']})",
                "effect": "-" if none else f"{r['effect']:+.3g}",
                "effect_ci": "-" if none else f"[{r['effect_ci95'][0]:+.3g}, {r['effect_ci95'][1]:+.3g}]",
                "half_width": _num(r["half_width"]),
                "seeds_needed": "-" if r["seeds_needed"] is None else str(r["seeds_needed"]),
                "failures": _failures(r.get("outcomes") or {}),
                "clean": _clean(r.get("clean")),
                "rank": _rank(r.get("distribution_free")),
                "coverage": "; ".join(f"{m}: {c}" for m, c in (r.get("coverage") or {}).items()) or "-",
                "beside": beside,
                "verdict": r["verdict"],
                "reason": r["reason"],
            }
        )
    return rows


def _failures(outcomes: dict) -> str:
    """Per method, the runs with a gross wrong merge and with a robot left
    out (each k/n and its 95% interval); "none" when no run failed."""
    parts = []
    for m, t in outcomes.items():
        said = [
            f"{what} {t[k]['n']}/{t['runs']} [{100 * t[k]['ci95'][0]:.0f}-{100 * t[k]['ci95'][1]:.0f}%]"
            for k, what in (("gross_wrong_merge", "gross wrong merge"), ("robot_left_out", "robot left out"))
        ]
        if t["run_failed"]["n"]:
            said.append(f"failed {t['run_failed']['n']}/{t['runs']}")
        if t["merges_unchecked"]["n"]:
            said.append(f"merges not checkable {t['merges_unchecked']['n']}/{t['runs']}")
        parts.append(f"{m}: " + ", ".join(said))
    return "; ".join(parts) or "-"


def _clean(clean: dict | None) -> str:
    if clean is None:
        return "no method fails: as measured"
    if clean["measured"] is None:
        return "no such seed"
    ci = _ci(clean["ci95_low"], clean["ci95_high"])
    return f"{_num(clean['measured'])} {ci} n={clean['n_seeds']}, {clean['verdict']}"


def _rank(rank: dict | None) -> str:
    if not rank or rank["estimate"] is None:
        return "-"
    ci = "unbounded" if rank["ci95_low"] is None else _ci(rank["ci95_low"], rank["ci95_high"])
    return f"{_num(rank['estimate'])} {ci}, {rank['verdict']}"


def study_rows(data: dict) -> list[dict]:
    """A sensitivity study's points, one row each."""
    return [
        {
            "variant": p["variant"],
            "noise": f"{p['detector_noise']:g}",
            "glimpse": "yes" if p["glimpse"] else "no",
            "measured": _num(p["record"]["measured"]),
            "ci": _ci(p["record"]["ci95_low"], p["record"]["ci95_high"]),
            "seeds": str(p["record"]["n_seeds"]),
            "verdict": p["record"]["verdict"],
        }
        for p in data["points"]
    ]


# ------------------------------------------------------------------ Markdown


def _md_row(cells) -> str:
    return "| " + " | ".join(cells) + " |"


def claim_rows(c: dict) -> list[str]:
    """The claim's Markdown section: its sentence, then one row per dataset and the overall line."""
    lines = [
        f"### {c['id']}",
        "",
        f'> "{c["quote"]}" ({c["paper"]}; `{c["source_file"]}`)',
        "",
        claim_rule(c),
        "",
        _md_row(CLAIM_COLUMNS),
        "|---|---:|---|---:|---|---:|---:|---|---|---|---|---|---|---|",
    ]
    if c.get("departure"):
        lines[4:4] = [f"Departs from the paper: {c['departure']}.", ""]
    for r in claim_table(c):
        effect = r["effect"] if r["effect_ci"] == "-" else f"{r['effect']} {r['effect_ci']}"
        lines.append(
            _md_row(
                (
                    r["dataset"],
                    r["measured"],
                    r["ci"],
                    r["seeds"],
                    effect,
                    r["half_width"],
                    r["seeds_needed"],
                    r["failures"],
                    r["clean"],
                    r["rank"],
                    r["coverage"],
                    r["beside"],
                    f"**{r['verdict']}**",
                    r["reason"],
                )
            )
        )
    o = c["overall"]
    lines.append(f"| **overall** | | | | | | | | | | | | **{o['verdict']}** | {o['reason']} |")
    return lines + [""]


def study_lines(data: dict, fig: Path | None, report_dir: Path) -> list[str]:
    """A sensitivity study's Markdown section."""
    lines = [f"## Sensitivity: {data['claim']} on variants of {data['dataset']}", ""]
    if data.get("stale"):
        lines += [with_duration(STALE, data.get("duration")), ""]
    lines += [f"- {r}" for r in data["regions"]] + [""]
    lines += [_md_row(STUDY_COLUMNS), "|---|---:|---|---:|---|---:|---|"]
    for r in study_rows(data):
        lines.append(
            _md_row((r["variant"], r["noise"], r["glimpse"], r["measured"], r["ci"], r["seeds"], f"**{r['verdict']}**"))
        )
    if fig is not None:
        lines += ["", f"![sensitivity]({fig.relative_to(report_dir).as_posix()})"]
    return lines + [""]


def dataset_lines(
    flat: dict, dataset: str, methods: list[str], figures: list[Path], report_dir: Path, note: str | None
) -> list[str]:
    """A dataset's Markdown section: data note, metric table, comparisons, figures."""
    lines = [f"## {dataset}", ""]
    if note:
        lines += [f"Data: {note}.", ""]
    table = metric_table(flat, dataset, methods)
    lines.append("| method | " + " | ".join(label for _, label in table.columns) + " |")
    lines.append("|---|" + "---|" * len(table.columns))
    for row in table.rows:
        if row.status is not None:
            lines.append(f"| {row.method} | not run: {row.status} |" + " |" * (len(table.columns) - 1))
        else:
            lines.append(f"| {row.name} | " + " | ".join(c.text() for c in row.cells) + " |")
    comps = comparison_rows(flat, dataset)
    if comps:
        lines += [
            "",
            "Paired comparisons over seeds (paired t-test; team APE and APE per robot over the robots both "
            "results cover):",
            "",
            _md_row(COMPARISON_COLUMNS),
            "|---|---|---:|---:|---:|---:|---|---|",
        ]
        lines += [_md_row(r) for r in comps]
    for fig in figures:
        lines += ["", f"![{fig.stem}]({fig.relative_to(report_dir).as_posix()})"]
    return lines + [""]


def markdown(
    flat: dict,
    claims: list[dict],
    figures: dict[str, list[Path]],
    report_dir: Path,
    provenance: dict[str, str],
    notes: dict[str, str] | None = None,
    studies: Sequence[tuple[dict, Path | None]] = (),
    study_note: str | None = None,
) -> str:
    """The report as Markdown (report.md), figures linked relative to
    `report_dir`. `study_note`: the sensitivity section's sentence when no
    study is shown (`NOT_RUN`)."""
    lines = [f"# {TITLE}", ""]
    lines += [f"- {k}: {v}" for k, v in provenance.items()] + [""]
    lines += ["## Claims", "", CLAIMS_INTRO, "", "| claim | overall verdict | per dataset |", "|---|---|---|"]
    for c in claims:
        per = ", ".join(f"{r['dataset']} {r['verdict']}" for r in c["datasets"])
        lines.append(f"| {c['id']} | **{c['overall']['verdict']}** | {per} |")
    lines.append("")
    for c in claims:
        lines += claim_rows(c)
        claim_fig = report_dir / "figures" / CLAIM_FIGURE.format(id=c["id"])
        if claim_fig.is_file():
            lines += [f"![{claim_fig.stem}]({claim_fig.relative_to(report_dir).as_posix()})", ""]
    for data, fig in studies:
        lines += study_lines(data, fig, report_dir)
    if not studies and study_note:
        lines += ["## Sensitivity", "", study_note, ""]
    for dataset, methods in datasets_and_methods(flat).items():
        lines += dataset_lines(flat, dataset, methods, figures.get(dataset, []), report_dir, (notes or {}).get(dataset))
    return "\n".join(lines) + "\n"
