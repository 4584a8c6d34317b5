"""Methods of kind `external` in the configuration (pipelines/methods.py):
the entry is checked when the workflow starts, one line naming the key."""

from __future__ import annotations

from pathlib import Path

import pytest

from mrslam.pipelines import methods
from mrslam.records.errors import ConfigError

GOOD = {"external": {"path": "external/x/{dataset}/seed{seed}", "format": "tum", "frame": "common"}}


def test_an_external_entry_gives_its_folder_per_run():
    spec = methods.external_spec("mine", GOOD)
    assert methods.is_external(GOOD) and not methods.is_external({"module": "odometry"})
    assert (spec.format, spec.frame, spec.example_of) == ("tum", "common", None)
    assert spec.folder(dataset="csail", seed=3, realisation=3, results="r") == Path("external/x/csail/seed3")
    defaults = methods.external_spec("mine", {"external": {"path": "{results}/y/r{realisation}"}})
    assert (defaults.format, defaults.frame) == ("auto", "per_robot")
    assert defaults.folder(dataset="d", seed=2, realisation=1, results="res") == Path("res/y/r1")


@pytest.mark.parametrize(
    "entry, key, problem",
    [
        ({"external": GOOD["external"], "module": "x"}, "methods.mine.module", "only the key 'external'"),
        ({"external": "somewhere"}, "methods.mine.external", "must be a mapping"),
        ({"external": {"path": ""}}, "methods.mine.external.path", "results folder's pattern"),
        ({"external": {"path": "a/{run}"}}, "methods.mine.external.path", "{run} is not a field"),
        ({"external": {"path": "a/{seed"}}, "methods.mine.external.path", "is not a pattern"),
        ({"external": {"path": "a", "format": "bag"}}, "methods.mine.external.format", "'bag' is not one of"),
        ({"external": {"path": "a", "frame": "world"}}, "methods.mine.external.frame", "'world' is not one of"),
        ({"external": {"path": "a", "topics": ["x"]}}, "methods.mine.external.topics", "must map"),
        ({"external": {"path": "a", "colour": 1}}, "methods.mine.external.colour", "unknown"),
        (
            {"external": {"path": "a/{realisation}/{dataset}/{seed}", "example_of": "odometry"}},
            "methods.mine.external.path",
            "not {realisation}",
        ),
    ],
)
def test_a_bad_external_entry_names_its_key(entry, key, problem):
    with pytest.raises(ConfigError) as err:
        methods.validate({"mine": entry}, ["csail"])
    assert f"key '{key}'" in str(err.value) and problem in str(err.value)


def test_a_worked_example_must_be_of_an_internal_method_of_the_run():
    example = {"external": {"path": "{results}/e/{dataset}/seed{seed}", "example_of": "odometry"}}
    internal = {"module": "odometry", "params": {"init": "oracle"}}
    methods.validate({"odometry": internal, "mine": example}, ["csail"])
    for others in ({}, {"odometry": GOOD}):
        with pytest.raises(ConfigError, match="key 'methods.mine.external.example_of': 'odometry' is not an internal"):
            methods.validate({**others, "mine": example}, ["csail"])
