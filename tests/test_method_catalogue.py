"""One catalogue of methods (pipelines/methods.yaml; docs/methods.md, "Methods"):
every method the shipped configurations run is defined there once, each
configuration names the methods it runs and overrides a param only where
it says so (`method_params`), and the prose that counts them agrees."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pytest
import yaml

from mrslam.pipelines import catalogue

REPO = Path(__file__).resolve().parents[1]
CONFIGS = sorted(p for p in (REPO / "pipelines").glob("config*.yaml") if p.name != "config.schema.yaml")
CATALOGUE = catalogue.load()
# The overrides of the catalogue's params each shipped configuration makes:
# an override is a decision, recorded here as well as in the file.
OVERRIDES: dict[str, dict[str, Any]] = {
    "config.yaml": {},
    "config.ci.yaml": {},
    "config.full.yaml": {},
    "config.sensitivity.yaml": {},
}


def raw(path: Path) -> dict:
    return yaml.safe_load(path.read_text())


def body(entry: dict) -> str:
    return json.dumps(entry, sort_keys=True)


def differing_definitions(configs: dict[str, tuple[dict[str, Any], dict[str, Any]]]) -> list[str]:
    """The methods two configurations define differently: {configuration:
    (its methods {name: entry}, its method_params)}; a param that a
    configuration declares it overrides may differ, nothing else may."""
    found = []
    names = sorted({m for methods, _ in configs.values() for m in methods})
    for name in names:
        declared = {key for _, overrides in configs.values() for key in overrides.get(name, {})}
        bodies: dict[str, list[str]] = {}
        for config, (methods, _) in configs.items():
            if name in methods:
                entry = json.loads(body(methods[name]))
                for key in declared:
                    entry.get("params", {}).pop(key, None)
                bodies.setdefault(body(entry), []).append(config)
        if len(bodies) > 1:
            found.append(f"{name}: " + " / ".join(", ".join(c) for c in bodies.values()))
    return found


def test_the_check_finds_two_configurations_defining_one_method_differently():
    hybrid = {"module": "hybrid", "params": {"particles": 30}}
    other = {"module": "hybrid", "params": {"particles": 50}}
    assert differing_definitions({"a": ({"hybrid": hybrid}, {}), "b": ({"hybrid": hybrid}, {})}) == []
    assert differing_definitions({"a": ({"hybrid": hybrid}, {}), "b": ({"hybrid": other}, {})}) == ["hybrid: a / b"]
    # declared, it is an override, not a second definition; any other difference is one
    declared = {"hybrid": {"particles": 50}}
    assert differing_definitions({"a": ({"hybrid": hybrid}, {}), "b": ({"hybrid": other}, declared)}) == []
    module = {"module": "howard", "params": {"particles": 50}}
    assert differing_definitions({"a": ({"hybrid": hybrid}, {}), "b": ({"hybrid": module}, declared)}) != []


def test_no_two_shipped_configurations_define_one_method_differently():
    configs = {p.name: (catalogue.configured_methods(p), raw(p).get(catalogue.OVERRIDES) or {}) for p in CONFIGS}
    assert differing_definitions(configs) == []


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: p.name)
def test_a_shipped_configuration_names_catalogue_methods_and_defines_none(path):
    """No method body outside the catalogue: `methods` is a list of names
    (no `{name: entry}` item, no mapping of entries), each of the catalogue."""
    methods = raw(path)["methods"]
    assert isinstance(methods, list) and all(isinstance(m, str) for m in methods), methods
    assert [m for m in methods if m not in CATALOGUE] == []
    assert len(set(methods)) == len(methods)


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: p.name)
def test_a_shipped_configuration_makes_only_the_overrides_it_declares(path):
    """Its method_params are the ones recorded above, and its methods differ
    from the catalogue's entries in those params and nowhere else."""
    declared = raw(path).get(catalogue.OVERRIDES) or {}
    assert declared == OVERRIDES[path.name]
    for name, entry in catalogue.configured_methods(path).items():
        expected = json.loads(body(CATALOGUE[name]))
        if name in declared:
            expected["params"] = catalogue.merge(expected.get("params") or {}, declared[name])
        assert entry == expected, name


def test_every_catalogue_method_is_run_by_a_shipped_configuration():
    run = {m for p in CONFIGS for m in raw(p)["methods"]}
    assert [m for m in CATALOGUE if m not in run] == []


def test_the_full_matrix_runs_every_default_method_and_the_particle_variants():
    full = raw(REPO / "pipelines" / "config.full.yaml")["methods"]
    default = raw(REPO / "pipelines" / "config.yaml")["methods"]
    assert full[: len(default)] == default
    variants = [m for m in CATALOGUE if re.fullmatch(r"[a-z_]+_p\d+", m)]
    assert variants and [m for m in variants if m not in full] == []
    for name in variants:
        base, particles = name.rsplit("_p", 1)
        entry = json.loads(body(CATALOGUE[base]))
        entry["params"]["particles"] = int(particles)
        assert CATALOGUE[name] == entry, name  # the base method at another particle count


def test_the_ci_configurations_worked_examples_are_written_from_methods_it_runs():
    ci = raw(REPO / "pipelines" / "config.ci.yaml")["methods"]
    examples = [m for m in ci if "external" in CATALOGUE[m]]
    assert examples == ["rbpf_slam_toolbox", "odometry_tum"]
    assert all(CATALOGUE[m]["external"]["example_of"] in ci for m in examples)


def test_the_prose_counts_the_full_matrix_as_it_is():
    """docs/workflow.md ("Running on a cluster") and config.full.yaml's own comment
    give the matrix's size: datasets x methods x seeds = runs."""
    cfg = raw(REPO / "pipelines" / "config.full.yaml")
    sizes = (len(cfg["datasets"]), len(cfg["methods"]), len(cfg["seeds"]))
    runs = sizes[0] * sizes[1] * sizes[2]
    page = " ".join((REPO / "docs" / "workflow.md").read_text().split())
    said = re.search(r"`pipelines/config\.full\.yaml` is the full matrix: (\d+) datasets x (\d+) methods", page)
    assert said and (int(said[1]), int(said[2])) == sizes[:2]
    assert re.search(rf"x {sizes[2]} seeds, {runs} runs", page)
    comment = " ".join(
        line.lstrip("# ") for line in (REPO / "pipelines" / "config.full.yaml").read_text().splitlines()[:6]
    )
    assert f"{sizes[0]} datasets x {sizes[1]} methods x {sizes[2]} seeds = {runs} runs" in comment


def test_the_methods_page_lists_every_method_of_the_default_configuration():
    page = " ".join((REPO / "docs" / "methods.md").read_text().split())
    listed = page.split("Methods in the default configuration:", 1)[1].split("Benchmarks and the commands", 1)[0]
    named = set(re.findall(r"`([a-z_]+)`", listed))
    default = raw(REPO / "pipelines" / "config.yaml")["methods"]
    assert [m for m in default if m not in named] == []
