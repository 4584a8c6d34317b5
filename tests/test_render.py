"""The report's HTML page (reports/render.py and its Jinja2 templates): the
claims table first with a class per verdict, one section per dataset, every
figure embedded, proper lists, everything escaped; and the table pages
Snakemake's report shows."""

from __future__ import annotations

import base64
from html.parser import HTMLParser

import pytest
from PIL import Image

from mrslam.reports import render, render_html
from mrslam.reports.claims import evaluate_claim

QUOTE = "A is 3.5% better than <b>B</b> & C."
CLAIM = {
    "id": "acc",
    "paper": "P & Q",
    "source": {"file": "p.txt", "quote": QUOTE},
    "datasets": ["d1", "d2", "d3", "d4"],
    "measure": {"kind": "ratio", "numerator": "a.err", "denominator": "b.err"},
    "paper_value": 0.965,
    "decision": {"below": 1.0},
    "meaning": "error of A over B",
}
PAIRS = {
    "d1": [(0.90, 1.0), (0.91, 1.0), (0.89, 1.0)],  # reproduced
    "d2": [(1.20, 1.0), (1.21, 1.0), (1.19, 1.0)],  # contradicted
    "d3": [(0.70, 1.0), (1.30, 1.0), (1.00, 1.0)],
}  # inconclusive; d4 not evaluated


def _per_seed(pairs_by_dataset):
    ev = lambda v, s: {"status": "ok", "metrics": {"err": v}, "unavailable": {}, "realisation": s}  # noqa: E731
    return {
        d: {
            "a": {s: ev(a, s) for s, (a, _) in enumerate(pairs, 1)},
            "b": {s: ev(b, s) for s, (_, b) in enumerate(pairs, 1)},
        }
        for d, pairs in pairs_by_dataset.items()
    }


def _summary(prefix: str, metric: str, mean: float) -> dict:
    k = f"{prefix}.{metric}"
    return {
        f"{k}.mean": mean,
        f"{k}.std": 0.01,
        f"{k}.ci95_low": mean - 0.02,
        f"{k}.ci95_high": mean + 0.02,
        f"{k}.n_seeds": 3,
    }


FLAT = {
    **_summary("d1.a", "team_ape_rmse", 0.25),
    **_summary("d1.a", "time.total_s", 4.0),
    "d1.b.team_ape_rmse.unavailable": "the method <never> merged",
    **_summary("d1.b", "time.total_s", 2.0),
    "d1.b.labels": "oracle-initialised & co",
    **_summary("d2.a", "ape_rmse", 0.5),
    "d2.c.status": "needs scan data",
    "d1.compare.a_vs_b.time.total_s.mean_difference": 2.0,
    "d1.compare.a_vs_b.time.total_s.ratio_of_means": 2.0,
    "d1.compare.a_vs_b.time.total_s.p_value": 0.01,
    "d1.compare.a_vs_b.time.total_s.n_pairs": 3,
}

STUDY = {
    "claim": "acc",
    "dataset": "d1",
    "stale": True,
    "decision": {"below": 1.0},
    "paper_value": 0.965,
    "regions": ["with the glimpse: reproduced at 0, 0.5", "without it: **inconclusive** at 2"],
    "points": [
        {
            "variant": f"d1_det{n}",
            "detector_noise": n,
            "glimpse": True,
            "record": {"measured": 0.9, "ci95_low": 0.8, "ci95_high": 1.0, "n_seeds": 10, "verdict": "reproduced"},
        }
        for n in (0, 0.5)
    ],
}


class Page(HTMLParser):
    """The tags of a page in order, each with its attributes and the open
    tags around it (name and class, innermost last)."""

    def __init__(self, text: str):
        super().__init__()
        self.tags: list[tuple[str, dict, tuple[tuple[str, str], ...]]] = []
        self.stack: list[tuple[str, str]] = []
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        self.tags.append((tag, attrs, tuple(self.stack)))
        if tag not in ("img", "meta", "br", "hr", "link", "input"):
            self.stack.append((tag, attrs.get("class") or ""))

    def handle_endtag(self, tag):
        while self.stack and self.stack.pop()[0] != tag:
            pass

    def find(self, tag: str, **attrs) -> list[dict]:
        return [a for t, a, _ in self.tags if t == tag and all(v in (a.get(k) or "").split() for k, v in attrs.items())]

    def index(self, tag: str, **attrs) -> int:
        return next(
            i for i, (t, a, _) in enumerate(self.tags) if t == tag and all(a.get(k) == v for k, v in attrs.items())
        )


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    """A report folder with figures for two datasets and a study, and its page."""
    tmp = tmp_path_factory.mktemp("report")
    figs = {}
    for d, kinds in (("d1", ("trajectories", "a_map")), ("d2", ("error",))):
        figs[d] = []
        for k, kind in enumerate(kinds):
            path = tmp / "figures" / f"{d}_{kind}.png"
            path.parent.mkdir(exist_ok=True)
            Image.new("RGB", (20 + k, 10), "white").save(path)
            figs[d].append(path)
    study_fig = tmp / "figures" / "sensitivity_d1.png"
    Image.new("RGB", (30, 10), "white").save(study_fig)
    claims = [evaluate_claim(CLAIM, _per_seed(PAIRS))]
    provenance = {"converter": "test", "datasets": "d1, d2"}
    page = render_html.html_page(
        FLAT, claims, figs, tmp, provenance, notes={"d1": "3 seeds"}, studies=[(STUDY, study_fig)]
    )
    return {
        "dir": tmp,
        "figures": figs,
        "study_figure": study_fig,
        "claims": claims,
        "html": page,
        "page": Page(page),
        "provenance": provenance,
    }


def test_the_claims_table_comes_first_with_every_verdict_coloured(report):
    page = report["page"]
    sections = page.find("section")
    assert sections[0]["id"] == "claims"
    summary_rows = [
        a for t, a, around in page.tags if t == "tr" and any("claims-summary" in cls.split() for _, cls in around)
    ]
    assert [(a["id"], a["data-verdict"]) for a in summary_rows if "id" in a] == [("summary-claim-acc", "inconclusive")]
    classes = {c for a in page.find("span", **{"class": "chip"}) for c in a["class"].split()}
    assert {"verdict-reproduced", "verdict-contradicted", "verdict-inconclusive", "verdict-not-evaluated"} <= classes
    row = report["claims"][0]
    assert [r["verdict"] for r in row["datasets"]] == ["reproduced", "contradicted", "inconclusive", "not evaluated"]
    assert page.index("section", id="claims") < page.index("section", id="dataset-d1")
    assert "<table>" in report["html"]


def test_the_quote_is_beside_the_claim_and_on_hover(report):
    page = report["page"]
    link = next(a for a in page.find("a") if a.get("href") == "#claim-acc")
    assert link["title"] == QUOTE
    assert page.find("td", **{"class": "quote"})


def test_one_section_per_dataset_with_its_figures(report):
    page = report["page"]
    assert [a["id"] for a in page.find("section", **{"class": "dataset"})] == ["dataset-d1", "dataset-d2"]
    figure_ids = [a["id"] for a in page.find("figure")]
    assert figure_ids == ["figure-sensitivity-d1", "figure-d1-trajectories", "figure-d1-a-map", "figure-d2-error"]
    assert (
        page.index("figure", id="figure-d1-a-map")
        < page.index("section", id="dataset-d2")
        < page.index("figure", id="figure-d2-error")
    )


def test_every_figure_is_embedded(report):
    sources = [a["src"] for a in report["page"].find("img")]
    files = [report["study_figure"]] + [p for d in ("d1", "d2") for p in report["figures"][d]]
    assert len(sources) == len(files)
    for src, path in zip(sources, files, strict=True):
        assert src.startswith("data:image/png;base64,")
        assert base64.b64decode(src.split(",", 1)[1]) == path.read_bytes()


def test_lists_are_proper_lists(report):
    md = render.markdown(
        FLAT,
        report["claims"],
        report["figures"],
        report["dir"],
        report["provenance"],
        studies=[(STUDY, report["study_figure"])],
    )
    for html in (report["html"], render_html.to_html(md, report["dir"])):
        page = Page(html)
        items = [around for t, _, around in page.tags if t == "li"]
        assert items and all(around[-1][0] in ("ul", "ol") for around in items)


def test_text_is_escaped_and_markdown_rendered(report):
    html = report["html"]
    assert "<b>B</b>" not in html and "&lt;b&gt;B&lt;/b&gt; &amp; C." in html
    assert "<never>" not in html and "the method &lt;never&gt; merged" in html
    assert "oracle-initialised &amp; co" in html
    assert "<strong>inconclusive</strong> at 2" in html  # a study region is Markdown
    escaped = "x &lt;script&gt;alert(1)&lt;/script&gt; <code>y</code>"
    assert render_html.md_inline("x <script>alert(1)</script> `y`") == escaped


def test_the_metric_table_splits_accuracy_from_time_and_keeps_the_registry_order():
    table = render.metric_table(FLAT, "d1", ["a", "b"])
    shown = [m for m, _ in render.TABLE_METRICS if m in ("team_ape_rmse", "time.total_s")]
    assert [m for m, _ in table.columns] == shown
    accuracy, cost = table.part(cost=False), table.part(cost=True)
    assert [m for m, _ in accuracy.columns] == ["team_ape_rmse"] and [m for m, _ in cost.columns] == ["time.total_s"]
    a, b = accuracy.rows
    assert (a.cells[0].main, a.cells[0].detail) == ("0.25 ± 0.01", "[0.23, 0.27] n=3")
    assert b.name == "b (oracle-initialised & co)" and b.cells[0].main == "n/a"
    not_run = render.metric_table(FLAT, "d2", ["a", "c"])
    assert [r.status for r in not_run.part(cost=False).rows] == [None, "needs scan data"]
    assert [r.method for r in not_run.part(cost=True).rows] == ["a"]


def test_the_table_pages_for_snakemakes_report(report):
    pages = render_html.table_pages(FLAT, report["claims"], studies=[(STUDY, report["study_figure"])])
    assert sorted(pages) == ["claims", "dataset_d1", "dataset_d2", "sensitivity_d1"]
    assert all(p.startswith("<!doctype html>") and "<img" not in p for p in pages.values())
    assert "verdict-contradicted" in pages["claims"] and "needs scan data" in pages["dataset_d2"]
