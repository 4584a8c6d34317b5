"""The Snakemake workflow end to end on a small matrix: outputs, stable
keys, determinism, resuming after an interruption, bad configuration."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from mrslam.reports.aggregate import is_volatile
from mrslam.reports.claims import load_claims

from helpers import find_data_root

REPO = Path(__file__).resolve().parents[1]
SNAKEMAKE = str(Path(sys.executable).parent / "snakemake")

SMALL = {
    "data_root": None,
    "datasets": ["landmark_field", "csail"],
    # methods of the catalogue (pipelines/methods.yaml); odometry_tum is the worked
    # example of an external method: odometry's runs as TUM files, imported
    "methods": ["odometry", "odometry_local", "odometry_tum"],
    "seeds": [1, 2],
    "comparisons": [["odometry", "odometry_local"], ["odometry_tum", "odometry"]],
}


def config_file(tmp_path: Path, results: Path, **changes) -> Path:
    root = find_data_root()
    cfg = SMALL | {"results": str(results), "data_root": str(root) if root else None} | changes
    path = tmp_path / f"config-{results.name}.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path


def snakemake(cfg: Path, *extra: str, check: bool = True) -> subprocess.CompletedProcess:
    cmd = [
        SNAKEMAKE,
        *extra,  # targets first: after -q they would be read as its values
        "--cores",
        "2",
        "--configfile",
        str(cfg),
        "--replace-workflow-config",
        "--rerun-incomplete",
        "-q",
    ]
    out = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, env=os.environ | {"HOME": str(cfg.parent)})
    if check:
        assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    return out


def stable(metrics: dict) -> dict:
    return {k: v for k, v in metrics.items() if not is_volatile(k)}


@pytest.fixture(scope="module")
def first_run(tmp_path_factory, data_root):
    tmp = tmp_path_factory.mktemp("wf")
    results = tmp / "results_a"
    # a study that was never run: the report says so, with the command and its duration
    snakemake(config_file(tmp, results, sensitivity_results=str(tmp / "no_study")))
    return tmp, results


def test_lint_is_clean():
    out = subprocess.run([SNAKEMAKE, "--lint"], cwd=REPO, capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr


def test_report_has_every_output_and_stable_flat_keys(first_run):
    _, results = first_run
    report = results / "report"
    for name in ("report.md", "report.html", "metrics.json", "claims.json"):
        assert (report / name).is_file(), name
    metrics = json.loads((report / "metrics.json").read_text())
    assert metrics["csail.odometry.team_ape_rmse.n_seeds"] == 2
    for stat in ("mean", "std", "ci95_low", "ci95_high"):
        assert isinstance(metrics[f"landmark_field.odometry.team_ape_rmse.{stat}"], float)
    # no merge, no team metric: shown as unavailable, never as a number
    assert "landmark_field.odometry_local.team_ape_rmse.mean" not in metrics
    assert "own frame" in metrics["landmark_field.odometry_local.team_ape_rmse.unavailable"]
    assert "csail.compare.odometry_vs_odometry_local.ape_rmse.p_value" in metrics
    html = (report / "report.html").read_text()
    assert "data:image/png;base64," in html and "<table>" in html
    md = (report / "report.md").read_text()
    duration = yaml.safe_load((REPO / "pipelines" / "config.sensitivity.yaml").read_text())["measured_duration"]
    assert "## Sensitivity\n\n**Not run:**" in md and f"Measured duration: {duration}." in md
    assert 'id="sensitivity"' in html and "make sensitivity" in html


def test_an_external_methods_results_are_imported_evaluated_and_labelled(first_run):
    _, results = first_run
    metrics = json.loads((results / "report" / "metrics.json").read_text())
    own = {k: v for k, v in metrics.items() if k.startswith("landmark_field.odometry.") and "ape" in k}
    assert own and metrics["landmark_field.odometry_tum.labels"] == "external"
    for key, value in own.items():
        imported = metrics[key.replace(".odometry.", ".odometry_tum.", 1)]
        assert imported == pytest.approx(value, rel=1e-6, abs=1e-9), key
    assert "not timed here" in metrics["landmark_field.odometry_tum.time.total_s.unavailable"]
    assert (results / "external" / "tum" / "landmark_field" / "seed1" / "robot1.tum").is_file()
    assert "odometry_tum (external)" in (results / "report" / "report.md").read_text()


def test_outputs_are_readable_by_group_and_others(first_run):
    _, results = first_run
    files = [p for p in results.rglob("*") if p.is_file()]
    assert any(p.suffix == ".mcap" for p in files) and any(p.name == "run.json" for p in files)
    private = [str(p.relative_to(results)) for p in files if p.stat().st_mode & 0o044 != 0o044]
    assert not private, private[:5]


def test_every_claim_is_present_with_a_reason(first_run):
    _, results = first_run
    claims = json.loads((results / "report" / "claims.json").read_text())
    assert [c["id"] for c in claims] == [c["id"] for c in load_claims()]
    for c, claim in zip(claims, load_claims(), strict=True):
        assert [r["dataset"] for r in c["datasets"]] == claim["datasets"]
        assert c["overall"]["verdict"] == "not evaluated" and c["overall"]["reason"]
        for r in c["datasets"]:
            assert set(r) >= {
                "paper_value",
                "measured",
                "ci95_low",
                "ci95_high",
                "verdict",
                "reason",
                "effect",
                "half_width",
                "seeds_needed",
                "n_realisations",
            }
            assert r["verdict"] == "not evaluated" and r["measured"] is None and r["reason"]


def test_seed_k_runs_on_data_realisation_k(first_run):
    _, results = first_run
    for dataset in ("landmark_field", "csail"):
        assert sorted(p.name for p in (results / "mcap" / dataset).iterdir()) == ["r1.mcap", "r2.mcap"]
        for seed in (1, 2):
            ev = json.loads((results / "eval" / dataset / "odometry" / f"seed{seed}.json").read_text())
            assert ev["realisation"] == seed
    report = (results / "report" / "report.md").read_text()
    assert "2 seeds, seed k on data realisation k (2 realisations" in report


def test_claim_runs_get_the_claim_seeds_and_the_others_the_seeds(tmp_path):
    cfg = config_file(
        tmp_path,
        tmp_path / "r",
        datasets=["vicon_lab"],
        methods=[*SMALL["methods"], "hybrid", "hybrid_literal"],
        method_params={"hybrid": {"particles": 5}, "hybrid_literal": {"particles": 5}},
        seeds=[1],
        claim_seeds=[1, 2],
    )
    out = subprocess.run(
        [SNAKEMAKE, "-n", "-p", "--configfile", str(cfg), "--replace-workflow-config"],
        cwd=REPO,
        capture_output=True,
        text=True,
        env=os.environ | {"HOME": str(tmp_path)},
    )
    assert out.returncode == 0, out.stderr[-3000:]
    jobs = out.stdout + out.stderr
    # the hybrid's claims are measured on both variants
    assert "runs/vicon_lab/hybrid_literal/seed2/run.json" in jobs and "mcap/vicon_lab/r2.mcap" in jobs
    assert "runs/vicon_lab/hybrid/seed2/run.json" in jobs
    assert "runs/vicon_lab/odometry/seed1/run.json" in jobs and "odometry/seed2" not in jobs


def test_same_configuration_gives_identical_metrics(first_run):
    tmp, results = first_run
    again = tmp / "results_b"
    snakemake(config_file(tmp, again))
    a = json.loads((results / "report" / "metrics.json").read_text())
    b = json.loads((again / "report" / "metrics.json").read_text())
    assert stable(a) == stable(b)
    assert (results / "mcap" / "csail" / "r2.mcap").read_bytes() == (again / "mcap" / "csail" / "r2.mcap").read_bytes()


def test_finished_workflow_has_nothing_left_to_do(first_run):
    """The stages' code digests are the same from one Snakemake process to
    the next, so an unchanged tree re-runs nothing."""
    tmp, results = first_run
    out = snakemake(config_file(tmp, results), "-n")
    assert "Nothing to be done" in out.stdout + out.stderr, out.stdout[-2000:]


def test_export_writes_every_configured_realisation_for_outside_systems(first_run):
    tmp, results = first_run
    snakemake(config_file(tmp, results), "export_all")
    for k in (1, 2):
        folder = results / "export" / "landmark_field" / f"r{k}"
        assert (folder / "ros2" / "metadata.yaml").is_file() and (folder / "tum" / "robot1.tum").is_file()
        assert sorted(p.name for p in (folder / "carmen").iterdir()) == ["robot1.log", "robot2.log"]


def test_a_changed_method_reruns_only_its_own_chunks(first_run):
    """A param overridden (`method_params`) re-runs that method's chunks and
    the report, nothing else."""
    tmp, results = first_run
    cfg = config_file(tmp, results, method_params={"odometry_local": {"init": "oracle"}})
    out = subprocess.run(
        [SNAKEMAKE, "-n", "--configfile", str(cfg), "--replace-workflow-config"],
        cwd=REPO,
        capture_output=True,
        text=True,
        env=os.environ | {"HOME": str(tmp)},
    )
    assert out.returncode == 0, out.stderr[-3000:]
    planned = [
        ln.split(":", 1)[1].strip() for ln in (out.stdout + out.stderr).splitlines() if ln.strip().startswith("output:")
    ]
    assert planned and all("odometry_local" in p or p.endswith("/report") for p in planned), planned


def test_interrupted_run_resumes_to_the_same_metrics(first_run):
    tmp, results = first_run
    resumed = tmp / "results_c"
    cfg = config_file(tmp, resumed)
    cmd = [SNAKEMAKE, "--cores", "1", "--configfile", str(cfg), "--replace-workflow-config", "-q"]
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.time() + 120
    while time.time() < deadline and not list((resumed / "runs").glob("*/*/*/run.json")):
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (resumed / "report").exists()
    # a hard kill leaves Snakemake's lock; the documented recovery is --unlock
    snakemake(cfg, "--unlock")
    snakemake(cfg)
    a = json.loads((results / "report" / "metrics.json").read_text())
    c = json.loads((resumed / "report" / "metrics.json").read_text())
    assert stable(a) == stable(c)


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"datasets": ["nosuch"]}, "unknown dataset 'nosuch'"),
        ({"seeds": ["one"]}, "seeds"),
        ({"methods": {"odometry": {"params": {}}}}, "module"),
        ({"methods": {"odometry": {"module": "no_such_module"}}}, "methods.odometry.module"),
        ({"methods": ["odometry", "nosuch"]}, "key 'methods': 'nosuch' is not in the catalogue pipelines/methods.yaml"),
        (
            {"methods": ["odometry", {"odometry_local": {"module": "odometry"}}]},
            "'odometry_local' is defined in the catalogue pipelines/methods.yaml; name it",
        ),
        ({"method_params": {"odometry": {"init": "sideways"}}}, "key 'method_params.odometry.init': must be one of"),
        ({"method_params": {"hybrid": {"particles": 5}}}, "key 'method_params.hybrid': 'hybrid' is not a method of"),
        ({"method_params": {"odometry_tum": {"init": "oracle"}}}, "'odometry_tum' is an external method"),
        ({"datasets": ["../etc"]}, "datasets"),
        ({"seeds": [0]}, "seeds"),
        ({"__use_yte__": True}, "__use_yte__"),
        (
            {
                "sensitivity": {
                    "claim": "nosuch",
                    "dataset": "vicon_lab",
                    "detector_noise": [1],
                    "glimpse": [True],
                    "meeting_s": 45,
                }
            },
            "sensitivity.claim",
        ),
        (
            {
                "sensitivity": {
                    "claim": "hybrid_trajectory_error_vs_howard",
                    "dataset": "csail",
                    "detector_noise": [1],
                    "glimpse": [True],
                    "meeting_s": 45,
                }
            },
            "csail is not simulated",
        ),
    ],
)
def test_bad_configuration_fails_at_start_naming_the_key(tmp_path, changes, message):
    out = snakemake(config_file(tmp_path, tmp_path / "r", **changes), "-n", check=False)
    assert out.returncode != 0
    errors = [ln for ln in (out.stdout + out.stderr).splitlines() if ln.startswith("error: ")]
    assert len(errors) == 1 and message in errors[0], out.stdout[-2000:] + out.stderr[-2000:]
    assert "Traceback" not in out.stderr
    assert not (tmp_path / "r").exists()


def test_a_results_folder_that_is_a_file_is_one_line_even_on_a_dry_run(tmp_path):
    (tmp_path / "r").write_text("not a folder\n")
    out = snakemake(config_file(tmp_path, tmp_path / "r"), "-n", check=False)
    errors = [ln for ln in (out.stdout + out.stderr).splitlines() if ln.startswith("error: ")]
    assert out.returncode != 0 and "Traceback" not in out.stderr
    assert len(errors) == 1 and "key 'results':" in errors[0] and "is not a folder" in errors[0], errors
    assert (tmp_path / "r").read_text() == "not a folder\n"


def planned_runs(tmp_path, *config, cfg: Path | None = None) -> tuple[set[str], str]:
    """The runs (dataset/method/seed) a dry run plans with `--config
    *config`, on `cfg` or else the default configuration, and its output."""
    files = ["--configfile", str(cfg), "--replace-workflow-config"] if cfg else []
    out = subprocess.run(
        [SNAKEMAKE, "-n", "-p", *files, "--config", *config],
        cwd=REPO,
        capture_output=True,
        text=True,
        env=os.environ | {"HOME": str(tmp_path)},
    )
    text = out.stdout + out.stderr
    assert out.returncode == 0, text[-3000:]
    found = re.findall(r"runs/([a-z_]+)/([a-z_]+)/seed(\d+)/run\.json", text)
    return {f"{d}/{m}/{s}" for d, m, s in found}, text


@pytest.mark.parametrize(
    "config",
    [
        ("datasets=vicon_lab", "methods=hybrid_literal,howard", "seeds=1,2"),
        ("datasets=[vicon_lab]", "methods=[hybrid_literal, howard]", "seeds=[1,2]"),
    ],
)
def test_config_narrows_the_default_matrix(tmp_path, config):
    """Only the datasets, methods and seeds named, the claim runs too, with
    each method's params from the configuration file."""
    runs, text = planned_runs(tmp_path, *config)
    assert runs == {f"vicon_lab/{m}/{s}" for m in ("hybrid_literal", "howard") for s in (1, 2)}
    assert '"merge_rule": "literal"' in text and '"init": "encounter"' in text


def test_a_matrix_without_seed_1_plans_its_summary_from_its_own_realisation(tmp_path):
    runs, text = planned_runs(tmp_path, "datasets=vicon_lab", "methods=odometry", "seeds=2,3")
    assert runs == {"vicon_lab/odometry/2", "vicon_lab/odometry/3"}
    assert "mcap/vicon_lab/r2.mcap" in text and "mcap/vicon_lab/r1.mcap" not in text


def test_claim_seeds_follow_the_seeds_unless_given(tmp_path):
    cfg = config_file(
        tmp_path,
        tmp_path / "r",
        datasets=["vicon_lab"],
        seeds=[1, 2],
        claim_seeds=[1, 2, 3],
        methods=[*SMALL["methods"], "hybrid_literal"],
        method_params={"hybrid_literal": {"particles": 5}},
    )
    runs, _ = planned_runs(tmp_path, "methods=odometry,hybrid_literal", "seeds=1", cfg=cfg)
    assert runs == {"vicon_lab/odometry/1", "vicon_lab/hybrid_literal/1"}
    runs, _ = planned_runs(tmp_path, "methods=odometry,hybrid_literal", "seeds=1", "claim_seeds=2,3", cfg=cfg)
    assert runs == {"vicon_lab/odometry/1"} | {f"vicon_lab/hybrid_literal/{s}" for s in (1, 2, 3)}


def method_configs(text: str) -> dict[str, dict]:
    """{method: its --method-config} of the run jobs a dry run printed."""
    found = re.findall(r"run --method ([a-z_]+) --method-config '([^']+)'", text)
    return {m: json.loads(c) for m, c in found}


def test_a_methods_mapping_given_to_config_is_merged_into_the_configured_entries(tmp_path):
    """`--config 'methods={...}'` merges into the entries, as Snakemake
    merges any mapping: the method it changes keeps the rest of its entry,
    the others stay; in the default configuration's order, it first."""
    cfg = config_file(tmp_path, tmp_path / "r", datasets=["landmark_field"], seeds=[1])
    _, text = planned_runs(tmp_path, "methods={odometry_local: {params: {init: oracle}}}", cfg=cfg)
    found = method_configs(text)
    assert found["odometry_local"] == {"module": "odometry", "params": {"init": "oracle"}}
    assert found["odometry"] == {"module": "odometry", "params": {"init": "oracle"}}
    assert set(found) == set(SMALL["methods"])
    _, text = planned_runs(tmp_path, "datasets=vicon_lab", "seeds=1", "methods={howard: {params: {init: oracle}}}")
    found = method_configs(text)
    assert found["howard"] == {"module": "howard", "params": {"init": "oracle", "particles": 30}}
    report = re.search(r"cli report .* --out \S+ (.*) 2>", text)
    assert report and report.group(1).split()[0] == "results/eval/vicon_lab/howard/seed1.json"


@pytest.mark.parametrize(
    "config, message",
    [
        (("methods=odometry,nosuch",), "error: --config: key 'methods': 'nosuch' is not configured in "),
        (("seeds=[1,0]",), "error: --config: key 'seeds': '0' is not a seed >= 1"),
        (("datasets=nosuch",), "--config: unknown dataset 'nosuch'"),
    ],
)
def test_a_bad_narrowing_is_one_line_naming_the_key(tmp_path, config, message):
    cfg = config_file(tmp_path, tmp_path / "r")
    out = snakemake(cfg, "-n", "--config", *config, check=False)
    errors = [ln for ln in (out.stdout + out.stderr).splitlines() if ln.startswith("error: ")]
    assert out.returncode == 2 and len(errors) == 1 and message in errors[0], out.stderr[-2000:]


def test_runs_and_evaluations_are_chunked_by_seed(tmp_path):
    """A job per chunk of `chunk_seeds` seeds (the claim seeds beyond the
    seeds in chunks of their own), a job per seed with chunk_seeds 1."""

    def stats(**changes):
        cfg = config_file(tmp_path, tmp_path / "r", **changes)
        out = subprocess.run(
            [SNAKEMAKE, "-n", "--configfile", str(cfg), "--replace-workflow-config"],
            cwd=REPO,
            capture_output=True,
            text=True,
            env=os.environ | {"HOME": str(tmp_path)},
        )
        assert out.returncode == 0, out.stderr[-3000:]
        table = (out.stdout + out.stderr).split("Job stats:")[1].split("total")[0]
        rows = [ln.split() for ln in table.splitlines()]
        return {r[0]: int(r[1]) for r in rows if len(r) == 2 and r[1].isdigit()}

    n = len(SMALL["methods"])  # a run job per method and chunk, the external one's an import
    jobs = stats(datasets=["landmark_field"], seeds=[1, 2, 3], chunk_seeds=2)
    assert jobs["run_seeds_1_2"] == jobs["run_seeds_3_3"] == n and jobs["evaluate_seeds_1_2"] == n
    assert jobs["simulate_seeds_1_2"] == jobs["convert_seeds_1_2"] == 1
    jobs = stats(datasets=["landmark_field"], seeds=[1, 2], chunk_seeds=1)
    assert jobs["run_seeds_1_1"] == jobs["run_seeds_2_2"] == n and "run_seeds_1_2" not in jobs
