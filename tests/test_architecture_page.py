"""docs/architecture.md is what the code says (`pipelines/architecture.py`
writes it), and the places it names exist."""

from __future__ import annotations

from pathlib import Path

import pytest

from mrslam.pipelines import architecture

REPO = Path(__file__).resolve().parents[1]


def test_the_architecture_page_is_current():
    page = REPO / "docs" / "architecture.md"
    assert page.read_text() == architecture.render(), "docs/architecture.md is stale: rewrite it with make docs"


def test_the_check_command_says_when_the_page_is_stale(tmp_path, monkeypatch):
    monkeypatch.setattr(architecture, "PAGE", tmp_path / "architecture.md")
    with pytest.raises(SystemExit, match="stale; rewrite it with make docs"):
        architecture.main(["--check"])
    assert architecture.main([]) == 0
    assert architecture.main(["--check"]) == 0
    assert (tmp_path / "architecture.md").read_text() == architecture.render()


def test_every_plug_in_point_names_a_place_that_exists():
    for what, path, place, _ in architecture.PLUG_INS:
        assert (REPO / path).exists(), what
        if place:
            assert place.strip("`") in (REPO / path).read_text(), what
