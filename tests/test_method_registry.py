"""Methods plug in: each adapter module declares its method once
(`interface.MethodDeclaration`), the registry lists the declarations
(`algorithms.registry.METHODS`) and the workflow looks methods up there,
so that a new method is one module plus one line."""

from __future__ import annotations

import importlib
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mrslam.algorithms import registry
from mrslam.algorithms.interface import MethodDeclaration
from mrslam.datasets.mcap_io import write_dataset
from mrslam.pipelines import catalogue, evaluate_stage, methods, run_stage
from mrslam.records.errors import ConfigError
from mrslam.records.run_record import read_run_info

from helpers import toy_dataset, toy_method

REPO = Path(__file__).resolve().parents[1]


def test_every_adapter_is_declared_once_with_valid_defaults():
    adapters = sorted((REPO / "algorithms").glob("*/method.py"))
    assert len(adapters) == len(registry.METHODS) == 6
    declared = [registry.find(name) for name in registry.names()]
    for path in adapters:
        module = importlib.import_module(f"mrslam.algorithms.{path.parent.name}.method")
        assert isinstance(module.METHOD, MethodDeclaration), path
        assert module.METHOD in declared, f"{path}: declared but not in registry.METHODS"
        module.METHOD.parse_params({})  # the defaults are valid
    assert registry.find("nothing") is None


def test_a_job_imports_the_adapter_of_its_method_only():
    code = (
        "import sys; from mrslam.pipelines import methods; "
        "methods.load_method('odometry', {'module': 'odometry'}); "
        "print(sorted(m for m in sys.modules if m.endswith('.method')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == str(["mrslam.algorithms.odometry.method"])


def test_an_adapter_declaring_another_name_is_refused(monkeypatch):
    monkeypatch.setitem(registry.METHODS, "toy2", lambda: toy_method)
    with pytest.raises(TypeError, match="the adapter of 'toy2' declares 'toy'"):
        registry.find("toy2")


def test_every_catalogue_entry_names_a_declared_method():
    for name, entry in catalogue.load().items():
        if not methods.is_external(entry):
            assert registry.find(entry["module"]) is not None, name


def test_ukf_and_ekf_are_one_adapter_told_apart_by_a_parameter():
    ukf = methods.parse("ukf", {"module": "ukf", "params": {}})
    ekf = methods.parse("ekf", {"module": "ukf", "params": {"filter": "ekf"}})
    assert (ukf.filter, ekf.filter) == ("ukf", "ekf")
    with pytest.raises(ConfigError, match=r"key 'methods\.x\.params\.filter'"):
        methods.parse("x", {"module": "ukf", "params": {"filter": "pf"}})


def test_a_method_not_declared_is_refused_naming_the_key_and_the_declared_ones():
    with pytest.raises(
        ConfigError, match=r"key 'methods\.mine\.module': 'toy' is not a declared method \(declared: odometry, ukf"
    ):
        methods.load_method("mine", {"module": "toy"})
    # the adapters' old top-level module names get the new name
    with pytest.raises(ConfigError, match=r"say 'rbpf'"):
        methods.load_method("rbpf", {"module": "rbpf_method"})
    with pytest.raises(ConfigError, match=r"module 'ukf' with params filter: ekf"):
        methods.load_method("ekf", {"module": "ekf_method"})


def test_a_new_method_is_one_module_plus_one_line(tmp_path, monkeypatch):
    # the one line: the toy adapter in METHODS
    monkeypatch.setitem(registry.METHODS, "toy", lambda: toy_method)
    entry = {"module": "toy", "params": {"scale": 2.0}}
    assert methods.parse("toy", entry).scale == 2.0
    with pytest.raises(ConfigError, match=r"key 'methods\.toy\.params\.scael': unknown parameter"):
        methods.parse("toy", {"module": "toy", "params": {"scael": 2.0}})
    methods.validate({"toy": entry}, ["toy"])

    ds = toy_dataset(robots=2)
    mcap = write_dataset(tmp_path / "toy.mcap", ds)
    info = run_stage.run(mcap, "toy", entry, 1, tmp_path / "run")  # the workflow's run stage runs it
    assert info["status"] == "ok" and info == read_run_info(tmp_path / "run" / "run.json")
    assert "scaling_s" in info["timing"] and "odometry scaled by 2.0" in info["notes"]
    out = evaluate_stage.evaluate(mcap, tmp_path / "run")  # and the evaluation reads its result
    assert np.isfinite(out["metrics"]["ape_rmse.robot1"])

    # its declared needs decide where it runs: without landmarks it is not applicable
    for rs in ds.robots.values():
        rs.landmarks = None
    bare = write_dataset(tmp_path / "bare.mcap", ds)
    skipped = run_stage.run(bare, "toy", entry, 1, tmp_path / "bare")
    assert skipped["status"] == "not_applicable" and "needs landmarks data" in skipped["reason"]
