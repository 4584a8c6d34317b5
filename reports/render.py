"""The report as Markdown and as one self-contained HTML page."""
from __future__ import annotations

import base64
import html
from pathlib import Path

from .metric_registry import PER_ROBOT, TABLE

TABLE_METRICS = tuple((m.name, m.heading) for m in TABLE)


def cell(flat: dict, prefix: str, metric: str) -> str:
    key = f"{prefix}.{metric}"
    # a mean over fewer robots than the dataset has is flagged (README, "Evaluation: partial teams")
    partial = f" (robots {flat[prefix + '.robots']})" if metric in PER_ROBOT and \
        f"{prefix}.robots" in flat else ""
    if f"{key}.mean" in flat:
        mean, n = flat[f"{key}.mean"], flat[f"{key}.n_seeds"]
        if n > 1:
            return (f"{mean:.4g} ± {flat[f'{key}.std']:.2g} "
                    f"[{flat[f'{key}.ci95_low']:.4g}, {flat[f'{key}.ci95_high']:.4g}] (n={n}){partial}")
        return f"{mean:.4g} (n=1){partial}"
    if f"{key}.unavailable" in flat:
        return f"n/a: {flat[f'{key}.unavailable']}"
    return "-"


def datasets_and_methods(flat: dict) -> dict[str, list[str]]:
    out: dict[str, set] = {}
    for key in flat:
        d, m = key.split(".")[:2]
        if m != "compare":
            out.setdefault(d, set()).add(m)
    return {d: sorted(ms) for d, ms in sorted(out.items())}


CLAIMS_INTRO = (
    "Each claim on every dataset it applies to, from paired seeds (seed k on data realisation k where the "
    "data are synthetic). Verdict: **reproduced** when the 95% interval lies on the paper's side of the rule, "
    "**contradicted** when it lies on the other side, **inconclusive** when it straddles it; overall: the "
    "verdict every evaluated dataset agrees on, else inconclusive. Ratios are summarised on the log scale "
    "(geometric mean); the effect (distance from the rule) and the interval's half-width are on the claim's "
    "scale; seeds for 80% power: how many paired seeds a t-test would need to decide the effect measured. "
    "Timing claims use the "
    "process CPU time; the wall time is shown beside it.")


def _num(x) -> str:
    return "-" if x is None else f"{x:.4g}"


def claim_rows(c: dict) -> list[str]:
    """The claim's section: its sentence, then one row per dataset and the overall line."""
    (side, rule), = c["decision"].items()
    pv = "-" if c["paper_value"] is None else f"{c['paper_value']:g}"
    lines = [f"### {c['id']}", "", f"> \"{c['quote']}\" ({c['paper']}; `{c['source_file']}`)", "",
             f"Measured: {c['meaning']}. Rule: {side} {rule:g}; paper value {pv}; {c['scale']} scale.", "",
             "| dataset | measured | 95% CI | seeds (realisations) | effect [95% CI] | half-width | "
             "seeds for 80% power | beside | verdict | reason |",
             "|---|---:|---|---:|---|---:|---:|---|---|---|"]
    for r in c["datasets"]:
        ci = "-" if r["ci95_low"] is None else f"[{r['ci95_low']:.4g}, {r['ci95_high']:.4g}]"
        eff = "-" if r["effect"] is None else f"{r['effect']:+.3g} [{r['effect_ci95'][0]:+.3g}, {r['effect_ci95'][1]:+.3g}]"
        beside = "; ".join(f"{k}: {_num(v)}" for k, v in (r.get("beside") or {}).items()) or "-"
        need = "-" if r["seeds_needed"] is None else str(r["seeds_needed"])
        lines.append(f"| {r['dataset']} | {_num(r['measured'])} | {ci} | {r['n_seeds']} ({r['n_realisations']}) | "
                     f"{eff} | {_num(r['half_width'])} | {need} | {beside} | **{r['verdict']}** | {r['reason']} |")
    o = c["overall"]
    lines.append(f"| **overall** | | | | | | | | **{o['verdict']}** | {o['reason']} |")
    return lines + [""]


def study_lines(data: dict, fig: Path | None, report_dir: Path) -> list[str]:
    lines = [f"## Sensitivity: {data['claim']} on variants of {data['dataset']}", ""]
    if data.get("stale"):
        lines += ["**Stale:** the code of the convert, run or evaluate stage changed since this study ran; "
                  "run `make sensitivity` again.", ""]
    lines += [f"- {r}" for r in data["regions"]] + [""]
    lines += ["| variant | detector noise | glimpse | measured | 95% CI | seeds | verdict |",
              "|---|---:|---|---:|---|---:|---|"]
    for p in data["points"]:
        r = p["record"]
        ci = "-" if r["ci95_low"] is None else f"[{r['ci95_low']:.4g}, {r['ci95_high']:.4g}]"
        lines.append(f"| {p['variant']} | {p['detector_noise']:g} | {'yes' if p['glimpse'] else 'no'} | "
                     f"{_num(r['measured'])} | {ci} | {r['n_seeds']} | **{r['verdict']}** |")
    if fig is not None:
        lines += ["", f"![sensitivity]({fig.relative_to(report_dir).as_posix()})"]
    return lines + [""]


def markdown(flat: dict, claims: list[dict], figures: dict[str, list[Path]], report_dir: Path,
             provenance: dict[str, str], notes: dict[str, str] | None = None,
             studies: list[tuple[dict, Path | None]] = ()) -> str:
    lines = ["# Multi-robot SLAM reproduction report", ""]
    lines += [f"- {k}: {v}" for k, v in provenance.items()] + [""]
    lines += ["## Claims", "", CLAIMS_INTRO, "",
              "| claim | overall verdict | per dataset |", "|---|---|---|"]
    for c in claims:
        per = ", ".join(f"{r['dataset']} {r['verdict']}" for r in c["datasets"])
        lines.append(f"| {c['id']} | **{c['overall']['verdict']}** | {per} |")
    lines.append("")
    for c in claims:
        lines += claim_rows(c)
    for data, fig in studies:
        lines += study_lines(data, fig, report_dir)
    for dataset, methods in datasets_and_methods(flat).items():
        lines += [f"## {dataset}", ""]
        if notes and dataset in notes:
            lines += [f"Data: {notes[dataset]}.", ""]
        shown = [(m, label) for m, label in TABLE_METRICS
                 if any(f"{dataset}.{me}.{m}.mean" in flat or f"{dataset}.{me}.{m}.unavailable" in flat
                        for me in methods)]
        lines.append("| method | " + " | ".join(label for _, label in shown) + " |")
        lines.append("|---|" + "---|" * len(shown))
        for method in methods:
            prefix = f"{dataset}.{method}"
            if f"{prefix}.status" in flat:
                lines.append(f"| {method} | not run: {flat[prefix + '.status']} |" + " |" * (len(shown) - 1))
                continue
            label = flat.get(f"{prefix}.labels")
            name = f"{method} ({label})" if label else method
            if f"{prefix}.robots_left_out" in flat:
                name += f"; robots {flat[prefix + '.robots']}, left out: {flat[prefix + '.robots_left_out']}"
            lines.append(f"| {name} | " + " | ".join(cell(flat, prefix, m) for m, _ in shown) + " |")
        comps = sorted({k.rsplit(".", 1)[0] for k in flat if k.startswith(f"{dataset}.compare.")})
        if comps:
            lines += ["", "Paired comparisons over seeds (paired t-test):", "",
                      "| comparison | metric | mean difference | ratio of means | p-value | pairs |",
                      "|---|---|---:|---:|---:|---:|"]
            for key in comps:
                _, _, pair, metric = key.split(".", 3)
                lines.append(f"| {pair.replace('_vs_', ' vs ')} | {metric} | {flat[key + '.mean_difference']:.4g} | "
                             f"{flat[key + '.ratio_of_means']:.4g} | {flat[key + '.p_value']:.3g} | {flat[key + '.n_pairs']} |")
        for fig in figures.get(dataset, []):
            lines += ["", f"![{fig.stem}]({fig.relative_to(report_dir).as_posix()})"]
        lines.append("")
    return "\n".join(lines) + "\n"


def _inline(md_line: str) -> str:
    text = html.escape(md_line)
    while "**" in text:
        text = text.replace("**", "<b>", 1).replace("**", "</b>", 1)
    return text


def to_html(md: str, report_dir: Path) -> str:
    """A small Markdown subset (headings, lists, tables, images) to HTML,
    with figures embedded so the page stands alone."""
    out = ["<!doctype html><html><head><meta charset='utf-8'><title>mrslam-eval report</title>",
           "<style>body{font-family:sans-serif;max-width:1200px;margin:2em auto;font-size:14px}"
           "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:3px 6px;font-size:12px}"
           "img{max-width:100%}</style></head><body>"]
    rows: list[str] = []

    def flush():
        if rows:
            out.append("<table>" + "".join(rows) + "</table>")
            rows.clear()

    for line in md.splitlines():
        if line.startswith("|"):
            cells = [c.strip() for c in line.strip("|").split("|")]
            if all(set(c) <= set("-:") for c in cells):
                continue
            tag = "th" if not rows else "td"
            rows.append("<tr>" + "".join(f"<{tag}>{_inline(c)}</{tag}>" for c in cells) + "</tr>")
            continue
        flush()
        if line.startswith("#"):
            level = len(line) - len(line.lstrip("#"))
            out.append(f"<h{level}>{_inline(line[level:].strip())}</h{level}>")
        elif line.startswith("- "):
            out.append(f"<li>{_inline(line[2:])}</li>")
        elif line.startswith("> "):
            out.append(f"<blockquote>{_inline(line[2:])}</blockquote>")
        elif line.startswith("!["):
            src = line[line.index("(") + 1:-1]
            data = base64.b64encode((report_dir / src).read_bytes()).decode()
            out.append(f"<p><img alt='{html.escape(src)}' src='data:image/png;base64,{data}'></p>")
        elif line.strip():
            out.append(f"<p>{_inline(line)}</p>")
    flush()
    out.append("</body></html>")
    return "\n".join(out) + "\n"
