"""Every method's parameters: one strict loader, checked when the workflow
starts, errors naming the configuration key."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path
from typing import Literal

import pytest
import yaml

from mrslam.algorithms.params import ParamError, coerce, for_dataset, load, load_flat
from mrslam.datasets import registry
from mrslam.pipelines import catalogue, methods
from mrslam.records.errors import ConfigError

REPO = Path(__file__).resolve().parents[1]
CONFIGS = sorted(p for p in (REPO / "pipelines").glob("config*.yaml") if p.name != "config.schema.yaml")


@dataclasses.dataclass(frozen=True)
class Inner:
    gain: float = 1.0


@dataclasses.dataclass(frozen=True)
class Outer:
    count: int = 3
    flag: bool = False
    name: str = "a"
    mode: Literal["x", "y"] = "x"
    sigma: tuple[float, float] = (0.1, 0.2)
    limit: int | None = None
    inner: Inner = dataclasses.field(default_factory=Inner)

    def __post_init__(self):
        if self.count < 1:
            raise ValueError(f"count must be >= 1, got {self.count}")


def test_loader_takes_defaults_ints_as_floats_lists_as_tuples_and_nested_mappings():
    assert load(Outer, None) == Outer()
    p = load(Outer, {"count": 5, "sigma": [1, 2], "limit": None, "inner": {"gain": 2}, "mode": "y"})
    assert p == Outer(count=5, sigma=(1.0, 2.0), inner=Inner(gain=2.0), mode="y")
    assert isinstance(p.inner.gain, float) and isinstance(p.sigma, tuple)
    assert load(Outer, {"initial_poses": {"robot1": [0, 0, 0]}}) == Outer()  # the runner's input


@pytest.mark.parametrize(
    "params, key, problem",
    [
        ({"cont": 1}, "cont", "unknown parameter"),
        ({"count": "3"}, "count", "must be an integer, got the string '3'"),
        ({"count": 2.5}, "count", "must be an integer, got 2.5"),
        ({"count": True}, "count", "must be an integer"),
        ({"count": 0}, "count", "must be >= 1, got 0"),
        ({"flag": 1}, "flag", "must be true or false"),
        ({"name": 3}, "name", "must be a string"),
        ({"mode": "z"}, "mode", "must be one of 'x', 'y'"),
        ({"sigma": [1]}, "sigma", "must be a list of 2 values"),
        ({"sigma": [1, "b"]}, "sigma[1]", "must be a number"),
        ({"limit": 1.5}, "limit", "must be an integer"),
        ({"inner": {"gian": 1}}, "inner.gian", "unknown parameter"),
        ({"inner": 3}, "inner", "must be a mapping"),
    ],
)
def test_loader_names_the_key_and_the_problem(params, key, problem):
    with pytest.raises(ParamError) as err:
        load(Outer, params)
    assert err.value.key == key and problem in err.value.problem


def test_numbers_yaml_reads_as_strings_are_numbers_only_where_a_float_is_declared():
    assert coerce(float, "1e-4", "k") == 1e-4
    with pytest.raises(ParamError):
        coerce(float, "0.5", "k")  # quoted on purpose: a string
    with pytest.raises(ParamError):
        coerce(int, "1e3", "k")


def test_flat_params_go_to_the_method_and_the_rest_to_the_nested_engine():
    @dataclasses.dataclass(frozen=True)
    class Method:
        name: str = "a"
        engine: Inner = dataclasses.field(default_factory=Inner)

    assert load_flat(Method, {"name": "b", "gain": 3}, rest="engine") == Method(name="b", engine=Inner(3.0))
    with pytest.raises(ParamError, match="unknown parameter .*gain, name"):
        load_flat(Method, {"gian": 3}, rest="engine")


def test_per_dataset_overrides_lie_over_the_shared_params():
    params = {"a": 1, "b": 2, "per_dataset": {"d1": {"b": 3}}}
    assert for_dataset(params, "d1") == {"a": 1, "b": 3}
    assert for_dataset(params, "d2") == {"a": 1, "b": 2}
    assert for_dataset(params, None) == {"a": 1, "b": 2}
    with pytest.raises(ParamError, match="per_dataset"):
        for_dataset({"per_dataset": [1]}, "d1")


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: p.name)
def test_every_shipped_configuration_is_valid(path):
    methods.validate(catalogue.configured_methods(path), registry.list_datasets())


def test_every_method_of_the_catalogue_is_valid():
    methods.validate(catalogue.load(), registry.list_datasets())


def test_missing_init_means_what_the_method_declares():
    assert methods.parse("h", {"module": "howard", "params": {}}).init == "encounter"
    assert methods.parse("o", {"module": "odometry", "params": {}}).init == "oracle"
    assert methods.parse("u", {"module": "ukf", "params": {}}).init == "oracle"


UKF = {"module": "ukf", "params": {"range_sd": 0.1, "per_dataset": {"landmark_field": {"range_sd": 0.2}}}}


@pytest.mark.parametrize(
    "name, entry, key",
    [
        ("hybrid", {"module": "hybrid", "params": {"particles": 0}}, "methods.hybrid.params.particles"),
        ("hybrid", {"module": "hybrid", "params": {"particles": -5}}, "methods.hybrid.params.particles"),
        ("hybrid", {"module": "hybrid", "params": {"particles": "30"}}, "methods.hybrid.params.particles"),
        ("hybrid", {"module": "hybrid", "params": {"particles": 2.5}}, "methods.hybrid.params.particles"),
        ("rbpf", {"module": "rbpf", "params": {"particls": 30}}, "methods.rbpf.params.particls"),
        ("howard", {"module": "howard", "params": {"init": "known"}}, "methods.howard.params.init"),
        (
            "hybrid",
            {"module": "hybrid", "params": {"merge": {"rival_ratio": 0.5}}},
            "methods.hybrid.params.merge.rival_ratio",
        ),
        (
            "posegraph",
            {"module": "posegraph", "params": {"odom_noise": [1, 2]}},
            "methods.posegraph.params.odom_noise",
        ),
        (
            "ukf",
            {"module": "ukf", "params": {"per_dataset": {"landmark_field": {"range_sd": -1.0}}}},
            "methods.ukf.params.per_dataset.landmark_field.range_sd",
        ),
        (
            "ukf",
            {"module": "ukf", "params": {"per_dataset": {"landmark_feild": {}}}},
            "methods.ukf.params.per_dataset.landmark_feild",
        ),
        ("ukf", {"module": "ukf", "parms": {}}, "methods.ukf.parms"),
    ],
)
def test_bad_method_params_name_the_configuration_key(name, entry, key):
    with pytest.raises(ConfigError, match=f"key '{key}'"):
        methods.validate({name: entry}, registry.list_datasets())


def test_the_runner_resolves_per_dataset_overrides_for_every_method():
    assert methods.dataset_params(UKF, "landmark_field") == {"range_sd": 0.2}
    assert methods.parse("ukf", UKF, "landmark_field").range_sd == 0.2
    assert methods.parse("ukf", UKF, "mrclam6").range_sd == 0.1


@pytest.mark.parametrize(
    "methods_key, key",
    [
        # a method the configuration defines itself
        ({"methods": {"hybrid": {"module": "hybrid", "params": {"particles": "30"}}}}, "methods.hybrid.params"),
        # a catalogue method's param overridden: named where it was written
        ({"methods": ["hybrid"], "method_params": {"hybrid": {"particles": "30"}}}, "method_params.hybrid"),
    ],
    ids=["own-entry", "override"],
)
def test_workflow_refuses_bad_params_before_any_job_in_one_line(tmp_path, methods_key, key):
    cfg = {"results": str(tmp_path / "r"), "datasets": ["vicon_lab"], "seeds": [1]} | methods_key
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(cfg))
    out = subprocess.run(
        [
            str(Path(sys.executable).parent / "snakemake"),
            "-n",
            "--cores",
            "1",
            "--configfile",
            str(path),
            "--replace-workflow-config",
        ],
        cwd=REPO,
        capture_output=True,
        text=True,
    )
    assert out.returncode == 2
    errors = [line for line in out.stderr.splitlines() if line.startswith("error:")]
    assert errors == [f"error: {path}: key '{key}.particles': must be an integer, got the string '30'"]
    assert "Traceback" not in out.stderr and 'File "' not in out.stderr
    assert not (tmp_path / "r").exists()
