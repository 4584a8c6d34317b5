"""Sensitivity variants: generated from parameters, differing from the base
scenario only in what they vary; the study's verdict per point, regions and
figure."""

from __future__ import annotations

import numpy as np
import pytest

from mrslam.datasets import registry
from mrslam.datasets.simulator import Variation, dataset_scenario, simulate, vary
from mrslam.pipelines.sensitivity import variant_name, variants
from mrslam.records.errors import ConfigError
from mrslam.reports import figures, render, render_html
from mrslam.reports.claims import load_claims
from mrslam.reports.sensitivity import study

SPEC = {
    "claim": "hybrid_trajectory_error_vs_howard",
    "dataset": "vicon_lab",
    "detector_noise": [0, 0.5, 2],
    "glimpse": [True, False],
    "meeting_s": 45,
}


def test_variants_are_named_and_parameterised_from_the_spec():
    v = variants(SPEC)
    assert list(v) == [
        "vicon_lab_det0",
        "vicon_lab_det0p5",
        "vicon_lab_det2",
        "vicon_lab_det0_noglimpse",
        "vicon_lab_det0p5_noglimpse",
        "vicon_lab_det2_noglimpse",
    ]
    assert v["vicon_lab_det2_noglimpse"] == {
        "of": "vicon_lab",
        "claim": SPEC["claim"],
        "detector_noise": 2.0,
        "detector_off_before_s": 45.0,
        "glimpse": False,
    }
    assert v["vicon_lab_det0p5"]["detector_off_before_s"] == 0.0
    assert all(registry.NAME_RE.match(n) for n in v) and variant_name("x", 1, True) == "x_det1"


def test_a_variant_entry_keeps_the_base_folder_and_refuses_recorded_data():
    base = registry.load_entry("vicon_lab")
    entry = registry.variant(base, "vicon_lab_det2", {"detector_noise": 2.0})
    assert entry.folder == base.folder and entry.variant_of == "vicon_lab" and entry.has_realisations
    with pytest.raises(ConfigError, match="not simulated"):
        registry.variant(registry.load_entry("mrclam6"), "m_det2", {})
    with pytest.raises(ConfigError, match="unknown key"):
        Variation.from_dict({"detector_nois": 2})
    with pytest.raises(ConfigError, match=">= 0"):
        Variation.from_dict({"detector_noise": -1})


@pytest.fixture(scope="module")
def lab():
    _, scenario = dataset_scenario(registry.load_entry("vicon_lab").folder)
    return scenario


def _detections(result, robot):
    return result.robots[robot].detections


def test_zero_detector_noise_gives_exact_detections_and_leaves_other_streams_alone(lab):
    base = simulate(lab, 3)
    exact = simulate(vary(lab, Variation(detector_noise=0.0)), 3)
    for r in ("robot1", "robot2"):
        d0, d1 = _detections(exact, r), _detections(base, r)
        assert np.array_equal(d0.t, d1.t) and not np.allclose(d0.range, d1.range)
        assert np.array_equal(exact.robots[r].odom.pose, base.robots[r].odom.pose)
        assert np.array_equal(exact.robots[r].scans.ranges, base.robots[r].scans.ranges)
    # exact: the range is the true distance to the other robot's true position
    d = _detections(exact, "robot2")
    own, other = exact.robots["robot2"].trajectory.at(d.t), exact.robots["robot1"].trajectory.at(d.t)
    assert np.allclose(d.range, np.hypot(*(other[:, :2] - own[:, :2]).T), atol=1e-9)


def test_switching_the_glimpse_off_drops_early_detections_only(lab):
    base = simulate(lab, 3)
    late = simulate(vary(lab, Variation(detector_off_before_s=45.0)), 3)
    for r in ("robot1", "robot2"):
        d0, d1 = _detections(base, r), _detections(late, r)
        keep = d0.t >= 45.0
        assert np.all(d1.t >= 45.0) and np.array_equal(d1.t, d0.t[keep])
        assert np.array_equal(d1.range, d0.range[keep]) and np.array_equal(d1.heading, d0.heading[keep])
    # the scenario's glimpse: robot2 sees robot1 well before they meet
    assert np.any(_detections(base, "robot2").t < 40.0)


def test_the_study_gives_a_verdict_per_point_regions_and_a_figure(tmp_path):
    claim = next(c for c in load_claims() if c["id"] == SPEC["claim"])
    v = variants(SPEC)
    rng = np.random.default_rng(1)
    per_seed = {}
    for name, point in v.items():
        centre = 0.9 if point["detector_noise"] < 1 else (1.0 if point["detector_noise"] == 2 else 1.2)
        hyb, how = {}, {}
        for s in range(1, 11):
            b = 0.1 + 0.01 * s
            ratio = (
                centre * np.exp(0.01 * rng.standard_normal()) if centre != 1.0 else np.exp(0.2 * rng.standard_normal())
            )
            team = {
                "dataset": ["robot1", "robot2"],
                "in_result": ["robot1", "robot2"],
                "left_out": [],
                "frame": "common",
            }
            hyb[s] = {"status": "ok", "metrics": {"team_ape_rmse": ratio * b}, "realisation": s, "robots": team}
            how[s] = {"status": "ok", "metrics": {"team_ape_rmse": b}, "realisation": s, "robots": team}
        per_seed[name] = {"hybrid_literal": hyb, "howard": how}
    res = study(claim, per_seed, v)
    verdicts = {p["variant"]: p["record"]["verdict"] for p in res["points"]}
    assert verdicts["vicon_lab_det0"] == "reproduced" and verdicts["vicon_lab_det2"] == "inconclusive"
    assert all(p["record"]["n_realisations"] == 10 for p in res["points"])
    assert res["regions"][0].startswith("with the glimpse") and "reproduced at 0, 0.5" in res["regions"][0]
    fig = figures.sensitivity(tmp_path / "s.png", res)
    assert fig.read_bytes()[:4] == b"\x89PNG"
    md = "\n".join(render.study_lines(res | {"stale": True}, fig, tmp_path))
    assert "Stale" in md and "| vicon_lab_det2_noglimpse | 2 | no |" in md and "![sensitivity](s.png)" in md


def test_the_default_report_has_a_sensitivity_section_in_each_of_three_states(tmp_path):
    """Present (its table), stale (flagged, with the command and its measured
    duration), not run (a sentence with both)."""
    claim = next(c for c in load_claims() if c["id"] == SPEC["claim"])
    point = {"status": "ok", "metrics": {"team_ape_rmse": 0.1}, "realisation": 1}
    per_seed = {n: {"hybrid_literal": {1: point}, "howard": {1: point}} for n in variants(SPEC)}
    res = study(claim, per_seed, variants(SPEC))
    duration = "31 min on 2 idle cores"
    fresh = res | {"stale": False, "duration": duration}
    stale = res | {"stale": True, "duration": duration}
    note = render.with_duration(render.NOT_RUN, duration)
    for data, stale_said in ((fresh, False), (stale, True)):
        md = render.markdown({}, [], {}, tmp_path, {}, studies=[(data, None)], study_note=None)
        assert "## Sensitivity: hybrid_trajectory_error_vs_howard on variants of vicon_lab" in md
        assert ("**Stale:**" in md and f"Measured duration: {duration}." in md) == stale_said
        html = render_html.html_page({}, [], {}, tmp_path, {}, studies=[(data, None)], study_note=None)
        assert ('class="stale"' in html) == stale_said and "Not run" not in html
    md = render.markdown({}, [], {}, tmp_path, {}, studies=[], study_note=note)
    assert "## Sensitivity\n\n**Not run:**" in md and "`make sensitivity`" in md and duration in md
    html = render_html.html_page({}, [], {}, tmp_path, {}, studies=[], study_note=note)
    assert 'id="sensitivity"' in html and "Not run" in html and duration in html
