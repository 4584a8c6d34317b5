"""The workflow's configuration checks, called directly (pipelines/
config_checks.py): the methods resolved from the catalogue and merged as
Snakemake merges, the matrix narrowed by --config, and every problem one
line naming its key. tests/test_workflow.py runs the same through
Snakemake."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml

from mrslam.pipelines import catalogue, config_checks
from mrslam.pipelines.config_checks import Sources
from mrslam.records.errors import ConfigError, DataError

REPO = Path(__file__).resolve().parents[1]
CATALOGUE = catalogue.load()
BASE = {"datasets": ["vicon_lab"], "seeds": [1, 2], "claim_seeds": [1, 2, 3]}


def write(tmp_path: Path, name: str, cfg: dict) -> str:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(cfg))
    return str(path)


def checked(tmp_path: Path, cfg: dict, given: dict | None = None, **sources) -> tuple[dict, catalogue.Expanded]:
    """The configuration `cfg`, written to a file, as the workflow would see
    it with `--config given`: (config, where its methods came from)."""
    path = write(tmp_path, "c.yaml", cfg)
    merged = copy.deepcopy(cfg) | (given or {})  # Snakemake's merge, for the keys these tests give
    resolved = config_checks.check_config(merged, Sources((path,), given or {}, **sources))
    return merged, resolved


def problem(tmp_path: Path, cfg: dict, given: dict | None = None, start: bool = False) -> str:
    """The one line the workflow prints for `cfg` (and --config `given`)."""
    path = write(tmp_path, "c.yaml", cfg)
    sources = Sources((path,), given or {})
    merged = copy.deepcopy(cfg) | (given or {})
    with pytest.raises(DataError) as err:
        resolved = config_checks.check_config(merged, sources)
        if start:
            config_checks.check_start(merged, resolved)
    line = config_checks.error_line(err.value, sources)
    assert "\n" not in line
    return line.replace(path, "c.yaml")


@pytest.mark.parametrize(
    "value, items",
    [("1,2", ["1", "2"]), (["1", " 2 "], ["1", "2"]), (1, ["1"]), (None, []), (" a , ,b ", ["a", "b"])],
)
def test_config_values_come_as_text_lists_or_numbers(value, items):
    assert config_checks.items(value) == items


def test_seeds_name_the_key_and_the_first_bad_one():
    assert config_checks.seeds("seeds", ["1", "3"]) == [1, 3]
    with pytest.raises(ConfigError, match=r"key 'seeds': '0' is not a seed >= 1 \(seeds=1,2 or 'seeds=\[1,2\]'\)"):
        config_checks.seeds("seeds", ["1", "0"])
    with pytest.raises(ConfigError, match="key 'claim_seeds': none given; give a seed >= 1"):
        config_checks.seeds("claim_seeds", [])


def test_a_mapping_given_for_methods_is_no_narrowing():
    given = {"methods": {"hybrid": {}}, "seeds": "1,2", "results": "r"}
    assert config_checks.given_matrix(given) == {"seeds": ["1", "2"]}


def test_a_configuration_names_its_methods_and_gets_the_catalogues_entries(tmp_path):
    cfg, resolved = checked(tmp_path, BASE | {"methods": ["hybrid_literal", "odometry", "ukf"]})
    assert list(cfg["methods"]) == ["hybrid_literal", "odometry", "ukf"]
    assert cfg["methods"] == {m: CATALOGUE[m] for m in cfg["methods"]}
    assert resolved.named == {"hybrid_literal", "odometry", "ukf"} and resolved.overridden == {}
    assert cfg["claim_seeds"] == [1, 2, 3]


def test_an_override_is_laid_over_the_catalogues_params_and_changes_nothing_else(tmp_path):
    """ukf and ekf share their params in the catalogue (a YAML alias): an
    override of one is not one of the other; a nested mapping merges key by key."""
    overrides = {"ukf": {"init": "encounter", "per_dataset": {"mrclam6": {"range_sd": 0.1}}}, "hybrid": {}}
    cfg, resolved = checked(tmp_path, BASE | {"methods": ["ukf", "ekf", "hybrid"], "method_params": overrides})
    ukf, ekf = cfg["methods"]["ukf"]["params"], cfg["methods"]["ekf"]["params"]
    assert ukf["init"] == "encounter" and ekf["init"] == "oracle"
    assert ukf["per_dataset"]["mrclam6"]["range_sd"] == 0.1 and ekf["per_dataset"]["mrclam6"]["range_sd"] == 0.05
    assert ukf["per_dataset"]["mrclam6"]["bearing_sd"] == 0.02 and "landmark_field" in ukf["per_dataset"]
    assert cfg["methods"]["hybrid"] == CATALOGUE["hybrid"] and cfg["methods"]["ekf"] == CATALOGUE["ekf"]
    assert CATALOGUE["ukf"]["params"]["init"] == "oracle"  # the catalogue itself is untouched
    assert resolved.overridden == {"ukf": ("init", "per_dataset")}


def test_a_configuration_may_define_a_method_of_its_own_but_not_one_of_the_catalogue(tmp_path):
    mine = {"external": {"path": "external/mine/{dataset}/seed{seed}", "format": "tum"}}
    cfg, resolved = checked(tmp_path, BASE | {"methods": ["rbpf", {"mine": mine}]})
    assert cfg["methods"] == {"rbpf": CATALOGUE["rbpf"], "mine": mine} and resolved.named == {"rbpf"}
    line = problem(tmp_path, BASE | {"methods": ["rbpf", {"hybrid": {"module": "hybrid"}}]})
    assert line == (
        "error: c.yaml: key 'methods.1.hybrid': 'hybrid' is defined in the catalogue pipelines/methods.yaml; "
        "name it, and override its params under 'method_params.hybrid'"
    )


def test_a_mapping_of_entries_is_taken_as_written(tmp_path):
    """The form the workflow sees (and what configurations wrote before the
    catalogue): every method in full, the catalogue not consulted."""
    own = {"hybrid": {"module": "hybrid", "params": {"particles": 5}}}
    cfg, resolved = checked(tmp_path, BASE | {"methods": own})
    assert cfg["methods"] == own and resolved.named == set()


@pytest.mark.parametrize(
    "cfg, line",
    [
        (
            {"methods": ["odometry", "hybird"]},
            "error: c.yaml: key 'methods': 'hybird' is not in the catalogue pipelines/methods.yaml (catalogue: odom",
        ),
        ({"methods": ["odometry", "odometry"]}, "error: c.yaml: key 'methods': 'odometry' is named twice"),
        ({"methods": ["odometry", 3]}, "error: c.yaml: key 'methods.1': give a method name, or {name: entry}"),
        ({"methods": "odometry"}, "error: c.yaml: key 'methods': name the methods to run, a list of names"),
        ({"methods": ["odometry"], "method_params": [1]}, "error: c.yaml: key 'method_params': must map method names"),
        (
            {"methods": ["odometry"], "method_params": {"hybrid": {"particles": 5}}},
            "error: c.yaml: key 'method_params.hybrid': 'hybrid' is not a method of this configuration (odometry)",
        ),
        (
            {"methods": ["odometry"], "method_params": {"odometry": 5}},
            "error: c.yaml: key 'method_params.odometry': must map the params to override to values",
        ),
        (
            {"methods": ["odometry", "odometry_tum"], "method_params": {"odometry_tum": {"format": "ros2"}}},
            "error: c.yaml: key 'method_params.odometry_tum': 'odometry_tum' is an external method, which has no",
        ),
        (
            {"methods": [{"mine": {"module": "odometry"}}], "method_params": {"mine": {"init": "none"}}},
            "error: c.yaml: key 'method_params.mine': 'mine' is defined in the configuration, not the catalogue",
        ),
        ({"methods": ["odometry"], "seeds": [0]}, "error: c.yaml: key 'seeds.0': 0 is less than the minimum of 1"),
        ({"methods": ["odometry"], "colour": 1}, "error: c.yaml: unknown key 'colour'"),
    ],
)
def test_a_bad_configuration_is_one_line_naming_the_key(tmp_path, cfg, line):
    assert problem(tmp_path, BASE | cfg).startswith(line)


@pytest.mark.parametrize(
    "cfg, line",
    [
        # an override's problem names its key under method_params ...
        (
            {"methods": ["hybrid"], "method_params": {"hybrid": {"particles": 0}}},
            "error: c.yaml: key 'method_params.hybrid.particles': must be >= 1, got 0",
        ),
        (
            {"methods": ["ukf"], "method_params": {"ukf": {"per_dataset": {"landmark_feild": {}}}}},
            "error: c.yaml: key 'method_params.ukf.per_dataset.landmark_feild': no dataset 'landmark_feild'",
        ),
        # ... a method of the configuration's own its key under methods, as before the catalogue
        (
            {"methods": {"hybrid": {"module": "hybrid", "params": {"particles": 0}}}},
            "error: c.yaml: key 'methods.hybrid.params.particles': must be >= 1, got 0",
        ),
        # a worked example without the method it is written from: the configuration's
        (
            {"methods": ["odometry_tum"]},
            "error: c.yaml: key 'methods.odometry_tum.external.example_of': 'odometry' is not an internal method",
        ),
        ({"methods": ["odometry"], "comparisons": [["odometry", "Bad"]]}, "error: c.yaml: key 'comparisons.0.1'"),
        ({"methods": ["odometry"], "datasets": ["nosuch"]}, "error: c.yaml: unknown dataset 'nosuch' (known: "),
        ({"methods": ["odometry"], "datasets": []}, "error: c.yaml: no datasets: name some under 'datasets'"),
    ],
)
def test_a_bad_method_or_name_is_one_line_at_start(tmp_path, cfg, line):
    assert problem(tmp_path, BASE | cfg, start=True).startswith(line)


def test_a_bad_catalogue_entry_is_named_in_the_catalogue(tmp_path):
    broken = copy.deepcopy(CATALOGUE)
    broken["hybrid"]["params"]["particles"] = 0
    path = tmp_path / "methods.yaml"
    path.write_text(yaml.safe_dump({"methods": broken}))
    cfg = BASE | {"methods": ["hybrid"]}
    sources = Sources((write(tmp_path, "c.yaml", cfg),))
    resolved = config_checks.check_config(cfg, sources, catalogue_path=path)
    with pytest.raises(ConfigError) as err:
        config_checks.check_start(cfg, resolved)
    assert err.value.path == str(path) and err.value.problem.startswith("key 'methods.hybrid.params.particles': ")


def test_a_results_folder_that_is_a_file_is_named(tmp_path):
    (tmp_path / "r").write_text("")
    line = problem(tmp_path, BASE | {"methods": ["odometry"], "results": str(tmp_path / "r")}, start=True)
    assert line == f"error: c.yaml: key 'results': {tmp_path / 'r'} exists and is not a folder"


def test_config_names_choose_among_the_configured_methods_in_their_order(tmp_path):
    cfg = BASE | {"methods": ["odometry", "hybrid", "howard"], "method_params": {"hybrid": {"particles": 5}}}
    got, _ = checked(tmp_path, cfg, {"methods": "howard,hybrid"})
    assert list(got["methods"]) == ["howard", "hybrid"] and got["methods"]["hybrid"]["params"]["particles"] == 5
    got, _ = checked(tmp_path, cfg, {"methods": ["odometry"], "datasets": "csail,intel"})
    assert list(got["methods"]) == ["odometry"] and got["datasets"] == ["csail", "intel"]


def test_config_seeds_alone_set_the_claim_seeds_too(tmp_path):
    cfg = BASE | {"methods": ["odometry"]}
    got, _ = checked(tmp_path, cfg, {"seeds": "4"})
    assert got["seeds"] == [4] and "claim_seeds" not in got
    got, _ = checked(tmp_path, cfg, {"seeds": "4", "claim_seeds": ["5", "6"]})
    assert got["seeds"] == [4] and got["claim_seeds"] == [5, 6]
    got, _ = checked(tmp_path, cfg, {"claim_seeds": 7})
    assert got["seeds"] == [1, 2] and got["claim_seeds"] == [7]


@pytest.mark.parametrize(
    "given, line",
    [
        (
            {"methods": "odometry,nosuch"},
            "error: --config: key 'methods': 'nosuch' is not configured in c.yaml (configured: odometry, hybrid)",
        ),
        ({"methods": ""}, "error: --config: key 'methods': none given; name configured ones (methods=a,b)"),
        ({"seeds": ["1", "0"]}, "error: --config: key 'seeds': '0' is not a seed >= 1"),
        ({"claim_seeds": "x"}, "error: --config: key 'claim_seeds': 'x' is not a seed >= 1"),
    ],
)
def test_a_bad_narrowing_is_one_line_naming_the_key(tmp_path, given, line):
    assert problem(tmp_path, BASE | {"methods": ["odometry", "hybrid"]}, given).startswith(line)


def test_a_methods_mapping_given_to_config_merges_as_snakemake_merges(tmp_path):
    """Into the entries, key by key; a new method added. With the Snakefile's
    own configuration file Snakemake reads the file into what --config gave,
    and the methods --config names come first."""
    cfg = BASE | {"methods": ["odometry", "howard"], "method_params": {"howard": {"particles": 5}}}
    given = {"methods": {"howard": {"params": {"init": "oracle"}}, "mine": {"module": "odometry"}}}
    got, resolved = checked(tmp_path, cfg, given)
    assert list(got["methods"]) == ["odometry", "howard", "mine"]
    assert got["methods"]["howard"] == {"module": "howard", "params": {"particles": 5, "init": "oracle"}}
    assert got["methods"]["mine"] == {"module": "odometry"}
    # what --config changed is its own: its problems are named as the workflow's
    assert resolved.named == {"odometry"} and resolved.overridden == {}
    got, _ = checked(tmp_path, cfg, given, given_first=True)
    assert list(got["methods"]) == ["howard", "mine", "odometry"]


def test_configuration_files_merge_their_methods_as_snakemake_merges_them(tmp_path):
    """Each file's methods expanded, then merged into the earlier ones' as
    the mappings they stand for; an override applies whichever file gives it."""
    first = write(tmp_path, "a.yaml", BASE | {"methods": ["odometry", "hybrid"]})
    second = write(tmp_path, "b.yaml", {"methods": ["howard", "hybrid"], "method_params": {"hybrid": {"particles": 5}}})
    third = write(tmp_path, "c.yaml", {"methods": {"odometry": {"params": {"init": "none"}}}})
    cfg = BASE | {"methods": ["howard", "hybrid"], "method_params": {"hybrid": {"particles": 5}}}
    resolved = config_checks.check_config(cfg, Sources((first, second, third)))
    assert list(cfg["methods"]) == ["odometry", "hybrid", "howard"]
    assert cfg["methods"]["odometry"] == {"module": "odometry", "params": {"init": "none"}}
    assert cfg["methods"]["hybrid"]["params"] == {"particles": 5}
    assert resolved.named == {"hybrid", "howard"}


def test_a_templated_configuration_file_is_refused_first(tmp_path):
    line = problem(tmp_path, BASE | {"methods": ["odometry"], "__use_yte__": True})
    assert line.startswith("error: c.yaml: key '__use_yte__': YTE templating")


def test_where_names_the_files_and_config():
    assert Sources(("a.yaml", "b.yaml"), {"seeds": 1}).where() == "a.yaml, b.yaml, --config"
    assert Sources().where() == "the configuration"
    err = ConfigError(None, "key 'x': bad")
    assert config_checks.error_line(err, Sources(("a.yaml",))) == "error: a.yaml: key 'x': bad"
    assert config_checks.error_line(ConfigError("--config", "key 'x': bad"), Sources(("a.yaml",))) == (
        "error: --config: key 'x': bad"
    )


@pytest.mark.parametrize("name", ["config.yaml", "config.ci.yaml", "config.full.yaml", "config.sensitivity.yaml"])
def test_every_shipped_configuration_passes_the_checks(name):
    path = REPO / "pipelines" / name
    cfg = yaml.safe_load(path.read_text())
    resolved = config_checks.check_config(cfg, Sources((str(path),)))
    entries, _ = config_checks.check_start(cfg, resolved)
    assert cfg["methods"] == catalogue.configured_methods(path)
    assert set(cfg["datasets"]) <= set(entries)
