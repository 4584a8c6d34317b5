"""The report as one self-contained HTML page: the Jinja2 templates in
`templates/` filled with the tables of `render` (docs/evaluation.md, "Report and
claims"); text that is Markdown at its source goes through
Python-Markdown with raw HTML switched off, so that it is escaped like
everything else on the page (the images embedded as data URIs)."""

from __future__ import annotations

import base64
import xml.etree.ElementTree as etree
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

import jinja2
import markdown as markdown_lib
from markdown.extensions import Extension
from markdown.treeprocessors import Treeprocessor
from markupsafe import Markup

from .render import (
    CLAIM_FIGURE,
    CLAIMS_INTRO,
    COMPARISON_COLUMNS,
    FIGURE_KINDS,
    INTRO,
    STALE,
    STUDY_COLUMNS,
    TEMPLATES,
    TITLE,
    VERDICTS,
    MetricTable,
    claim_rule,
    claim_table,
    comparison_rows,
    datasets_and_methods,
    metric_table,
    study_rows,
    with_duration,
)

# ------------------------------------------------------------------ HTML


class _NoRawHtml(Extension):
    """Markdown without raw HTML: a tag in the source is shown, escaped."""

    def extendMarkdown(self, md):
        md.preprocessors.deregister("html_block")
        md.inlinePatterns.deregister("html")


class _EmbedImages(Treeprocessor):
    """Every <img> whose source is a path under `report_dir` becomes a data URI."""

    def __init__(self, md, report_dir: Path):
        super().__init__(md)
        self.report_dir = report_dir

    def run(self, root: etree.Element) -> None:
        for img in root.iter("img"):
            src = img.get("src", "")
            if ":" not in src:  # a path, not a URL or data URI
                img.set("src", data_uri(self.report_dir / src))


class _EmbedImagesExtension(Extension):
    def __init__(self, report_dir: Path):
        super().__init__()
        self.report_dir = report_dir

    def extendMarkdown(self, md):
        md.treeprocessors.register(_EmbedImages(md, self.report_dir), "embed_images", 0)


def data_uri(path: Path) -> str:
    """The PNG at `path` as a data URI, so that the page stands alone."""
    return "data:image/png;base64," + base64.b64encode(Path(path).read_bytes()).decode()


def md_block(text: str) -> Markup:
    """Markdown source (paragraphs, lists, tables) as safe HTML."""
    return Markup(markdown_lib.markdown(text, extensions=["tables", _NoRawHtml()]))


def md_inline(text: str) -> Markup:
    """One line of Markdown source as safe inline HTML (no <p> around it)."""
    out = str(md_block(text)).strip()
    if out.startswith("<p>") and out.endswith("</p>"):
        out = out[3:-4]
    return Markup(out)


def verdict_class(verdict: str) -> str:
    """The CSS class of a verdict: verdict-reproduced, ..., verdict-not-evaluated."""
    return "verdict-" + verdict.replace(" ", "-")


@cache
def _env() -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(TEMPLATES),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
    )
    env.filters.update(md=md_inline, verdict_class=verdict_class, data_uri=data_uri)
    return env


@dataclass(frozen=True)
class Figure:
    """An embedded figure: its anchor id, caption and file; a wide one takes a row of its own."""

    id: str
    caption: str
    path: Path
    wide: bool = True


def figure_caption(dataset: str, path: Path) -> str:
    """What a dataset's figure shows, from its file name."""
    kind = path.stem.removeprefix(f"{dataset}_")
    if kind in FIGURE_KINDS:
        return FIGURE_KINDS[kind]
    if kind.endswith("_map"):
        return f"Map of {kind.removesuffix('_map')} (first seed)"
    return kind.replace("_", " ")


def _slug(text: str) -> str:
    return "".join(ch if ch.isalnum() else "-" for ch in text.lower())


@dataclass
class DatasetSection:
    """Everything the page shows of one dataset."""

    name: str
    note: str | None
    table: MetricTable
    comparisons: list[tuple[str, ...]]
    figures: list[Figure] = field(default_factory=list)

    @property
    def id(self) -> str:
        return "dataset-" + _slug(self.name)


def _sections(flat: dict, figures: dict[str, list[Path]], notes: dict[str, str] | None) -> list[DatasetSection]:
    return [
        DatasetSection(
            d,
            (notes or {}).get(d),
            metric_table(flat, d, methods),
            comparison_rows(flat, d),
            [Figure(_slug(p.stem), figure_caption(d, p), p, not p.stem.endswith("_map")) for p in figures.get(d, [])],
        )
        for d, methods in datasets_and_methods(flat).items()
    ]


def _claim_views(claims: list[dict], report_dir: Path | None = None) -> list[dict]:
    views = []
    for c in claims:
        path = report_dir / "figures" / CLAIM_FIGURE.format(id=c["id"]) if report_dir else None
        fig = (
            Figure(_slug(path.stem), f"{c['id']}: every seed's value, failures in red, and the 95% intervals", path)
            if path is not None and path.is_file()
            else None
        )
        views.append(
            c | {"anchor": "claim-" + _slug(c["id"]), "rule": claim_rule(c), "rows": claim_table(c), "figure": fig}
        )
    return views


def _study_views(studies) -> list[dict]:
    return [
        {
            "data": data,
            "stale_text": with_duration(STALE, data.get("duration")),
            "rows": study_rows(data),
            "id": "sensitivity-" + _slug(data["dataset"]),
            "figure": None
            if fig is None
            else Figure(_slug(fig.stem), f"{data['claim']} against the detector noise", fig),
        }
        for data, fig in studies
    ]


def _tally(claims: list[dict]) -> dict[str, int]:
    return {v: sum(c["overall"]["verdict"] == v for c in claims) for v in VERDICTS}


def html_page(
    flat: dict,
    claims: list[dict],
    figures: dict[str, list[Path]],
    report_dir: Path,
    provenance: dict[str, str],
    notes: dict[str, str] | None = None,
    studies: Sequence[tuple[dict, Path | None]] = (),
    study_note: str | None = None,
) -> str:
    """The report as one self-contained HTML page (templates/report.html.j2):
    the claims table first, then the sensitivity studies, then one section
    per dataset with its tables and figures, every figure embedded."""
    return (
        _env()
        .get_template("report.html.j2")
        .render(
            title=TITLE,
            intro=INTRO,
            claims_intro=CLAIMS_INTRO,
            stale=STALE,
            provenance=provenance,
            claims=_claim_views(claims, report_dir),
            tally=_tally(claims),
            verdicts=VERDICTS,
            studies=_study_views(studies),
            study_note=None if studies else study_note,
            sections=_sections(flat, figures, notes),
            comparison_columns=COMPARISON_COLUMNS,
            study_columns=STUDY_COLUMNS,
        )
        + "\n"
    )


def table_pages(
    flat: dict,
    claims: list[dict],
    notes: dict[str, str] | None = None,
    studies: Sequence[tuple[dict, Path | None]] = (),
) -> dict[str, str]:
    """The report's tables as small HTML pages of their own, by name:
    `claims`, `dataset_<dataset>` per dataset, `sensitivity_<dataset>` per
    study (for Snakemake's report, which shows HTML files)."""
    env = _env()
    common = {"comparison_columns": COMPARISON_COLUMNS, "study_columns": STUDY_COLUMNS, "stale": STALE}
    pages = {
        "claims": env.get_template("claims_page.html.j2").render(
            title="Claims", claims_intro=CLAIMS_INTRO, claims=_claim_views(claims), verdicts=VERDICTS, **common
        )
    }
    for section in _sections(flat, {}, notes):
        pages[f"dataset_{section.name}"] = env.get_template("dataset_page.html.j2").render(
            title=section.name, section=section, **common
        )
    for view in _study_views([(data, None) for data, _ in studies]):
        pages[f"sensitivity_{view['data']['dataset']}"] = env.get_template("study_page.html.j2").render(
            title=f"Sensitivity on {view['data']['dataset']}", study=view, **common
        )
    return pages


def to_html(md: str, report_dir: Path, title: str = TITLE) -> str:
    """A Markdown document (e.g. report.md) as one self-contained HTML page
    in the report's style, its images embedded from `report_dir`."""
    body = markdown_lib.markdown(md, extensions=["tables", _NoRawHtml(), _EmbedImagesExtension(report_dir)])
    return _env().get_template("markdown_page.html.j2").render(title=title, body=Markup(body)) + "\n"
