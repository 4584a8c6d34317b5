"""Nothing of the last complete run is lost (pipelines/keep_outputs.py): a
workflow run that fails on a nearly full disk, or is killed mid-write,
leaves the outputs of the run before it as they were, and its metadata
such that the next run re-runs what changed; a job outlives its killed
workflow only as long as it takes to notice, and holds the results folder
meanwhile (pipelines/results_lock.py).

The full disk is a small tmpfs mounted for the test (root only; skipped
with the reason elsewhere)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from helpers import find_data_root
from helpers.disk import fill, small_disk

REPO = Path(__file__).resolve().parents[1]
SNAKEMAKE = str(Path(sys.executable).parent / "snakemake")
# landmark_field is simulated: no data root needed; one seed
TINY = {
    "datasets": ["landmark_field"],
    "methods": {
        "odometry": {"module": "odometry", "params": {"init": "oracle"}},
        "odometry_local": {"module": "odometry", "params": {"init": "none"}},
    },
    "seeds": [1],
    "comparisons": [["odometry", "odometry_local"]],
}

pytestmark = pytest.mark.slow


def config_file(tmp_path: Path, results: Path, name: str = "cfg", **changes) -> Path:
    root = find_data_root()
    cfg = TINY | {"results": str(results), "data_root": str(root) if root else None} | changes
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path


def command(cfg: Path, *targets: str, cores: int = 2) -> list[str]:
    return [
        SNAKEMAKE,
        *targets,
        "--cores",
        str(cores),
        "--configfile",
        str(cfg),
        "--replace-workflow-config",
        "--rerun-incomplete",
        "-q",
    ]


def env(cfg: Path) -> dict:
    return os.environ | {"HOME": str(cfg.parent)}


def snakemake(cfg: Path, *targets: str, ok: bool = True) -> subprocess.CompletedProcess:
    out = subprocess.run(command(cfg, *targets), cwd=REPO, capture_output=True, text=True, env=env(cfg))
    assert (out.returncode == 0) == ok, out.stdout[-3000:] + out.stderr[-3000:]
    return out


def planned(cfg: Path) -> dict[str, int]:
    """The jobs a dry run plans, by rule."""
    out = subprocess.run(
        [SNAKEMAKE, "-n", "--configfile", str(cfg), "--replace-workflow-config"],
        cwd=REPO,
        capture_output=True,
        text=True,
        env=env(cfg),
    )
    assert out.returncode == 0, out.stderr[-3000:]
    table = (out.stdout + out.stderr).split("Job stats:")[1].split("total")[0]
    rows = [ln.split() for ln in table.splitlines()]
    return {r[0]: int(r[1]) for r in rows if len(r) == 2 and r[1].isdigit()}


def tree(folder: Path) -> dict[str, bytes]:
    """Every file under `folder` by relative path, with its bytes."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def job_pids(results: Path) -> list[int]:
    """The stage commands (`mrslam.pipelines.cli`) writing into `results`,
    and the children they forked (the same command line)."""
    pids = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            argv = (proc / "cmdline").read_bytes().split(b"\0")
            state = (proc / "stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if state != "Z" and b"mrslam.pipelines.cli" in argv and any(str(results).encode() in a for a in argv):
            pids.append(int(proc.name))
    return sorted(pids)


def wait_for(predicate, timeout: float = 60.0, step: float = 0.02):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(step)
    raise AssertionError("timed out")


def check(results: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "mrslam.pipelines.results_lock", "check", str(results)], capture_output=True, text=True
    )


@pytest.fixture
def disk(tmp_path):
    with small_disk(tmp_path / "disk") as mnt:
        yield mnt


def run_filling(cfg: Path, disk: Path, started, leave: int, *targets: str):
    """A workflow run on `disk`, which fills to `leave` bytes free once
    `started()` (Snakemake removes a job's outputs as the job starts, and
    today's code thereby freed the space the job then used)."""
    proc = subprocess.Popen(
        command(cfg, *targets), cwd=REPO, env=env(cfg), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        wait_for(lambda: started() or proc.poll() is not None, step=0.005)
        filler = fill(disk, leave)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr), filler


def test_a_report_that_fails_on_a_full_disk_or_is_killed_mid_write_leaves_the_last_one(tmp_path, disk):
    results = disk / "results"
    cfg = config_file(tmp_path, results)
    snakemake(cfg)
    before = {d: tree(results / d) for d in ("report", "mcap", "runs", "eval", "raw")}

    # the report's params change, so it alone re-runs; the disk fills as it starts
    changed = config_file(tmp_path, results, "changed", comparisons=[])
    out, filler = run_filling(changed, disk, lambda: not (results / "report").exists(), 64 * 1024)
    assert out.returncode == 1, out.stderr[-3000:]
    assert tree(results / "report") == before["report"], out.stderr[-3000:]
    assert "note: jobs of this run failed; put back 1 output(s) of the last complete run: " in out.stderr
    log = (results / "logs" / "report.log").read_text()
    assert [ln for ln in log.splitlines() if ln.startswith("error: ")] == [
        f"error: {results}/report: No space left on device"
    ], log[-3000:]
    assert "Traceback" not in log
    assert sorted(p.name for p in results.iterdir() if p.name.startswith(".")) == [".mrslam.jobs", ".mrslam.lock"]
    # it is the old report, recorded with its old params: the next run re-runs it
    filler.unlink()
    assert planned(changed).get("report") == 1

    # killed (workflow and jobs) while the report's new folder is being written
    proc = subprocess.Popen(
        command(changed),
        cwd=REPO,
        env=env(changed),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        wait_for(lambda: list(results.glob(".report.tmp-*/figures/*.png")) or proc.poll() is not None)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    assert not (results / "report").exists()
    # the next run, with the configuration of the report kept, puts it back first: nothing to re-run
    subprocess.run([SNAKEMAKE, "--unlock", "--configfile", str(cfg)], cwd=REPO, env=env(cfg), capture_output=True)
    out = snakemake(cfg)
    assert "note: the last run on this folder was killed; put back 1 output(s)" in out.stderr, out.stderr[-3000:]
    assert "Nothing to be done" in out.stdout + out.stderr, out.stderr[-3000:]
    assert {d: tree(results / d) for d in before} == before
    assert not list(results.glob(".report.*"))


def test_a_recut_conversion_chunk_that_fails_on_a_full_disk_keeps_the_earlier_mcap(tmp_path, disk, data_root):
    results = disk / "results"
    r1 = results / "mcap" / "csail" / "r1.mcap"
    one = config_file(tmp_path, results, "one", datasets=["csail"])
    snakemake(one, str(r1))
    before = r1.read_bytes()

    # seeds 1 and 2 are one chunk now: its job writes r1.mcap again, and r2.mcap
    two = config_file(tmp_path, results, "two", datasets=["csail"], seeds=[1, 2])
    r2 = str(results / "mcap" / "csail" / "r2.mcap")
    out, filler = run_filling(two, disk, lambda: not r1.exists(), len(before) // 2, r2)
    assert out.returncode == 1, out.stderr[-3000:]
    assert r1.is_file() and r1.read_bytes() == before
    assert not (results / "mcap" / "csail" / "r2.mcap").exists()

    filler.unlink()
    snakemake(two, r2)
    assert r1.read_bytes() == before and Path(r2).is_file()


def test_an_orphaned_job_holds_the_folder_until_it_ends_and_ends_soon(tmp_path):
    results = tmp_path / "results"
    cfg = config_file(tmp_path, results)
    proc = subprocess.Popen(
        command(cfg, cores=1),
        cwd=REPO,
        env=env(cfg),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        # the first job (the simulation), frozen with the child it forked once
        # that has begun (its log exists), then its workflow killed
        wait_for(lambda: (results / "logs" / "simulate" / "landmark_field" / "r1.log").exists())
        job = job_pids(results)
        for pid in job:
            os.kill(pid, signal.SIGSTOP)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()

        refused = check(results)
        assert refused.returncode == 2, refused.stderr
        lines = refused.stderr.splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"{results}/: ") and f"pid {job[0]}" in lines[0], lines
        assert "mrslam.pipelines.cli simulate" in lines[0]
        # Snakemake's own lock, left by the kill, goes; the job's stays
        subprocess.run([SNAKEMAKE, "--unlock", "--configfile", str(cfg)], cwd=REPO, env=env(cfg), capture_output=True)
        second = snakemake(cfg, ok=False)
        assert second.returncode == 2, second.stderr[-3000:]
        errors = [ln for ln in (second.stdout + second.stderr).splitlines() if ln.startswith("error: ")]
        assert len(errors) == 1 and f"pid {job[0]}" in errors[0], second.stderr[-3000:]
        assert job_pids(results) == job  # no second job beside the first

        # let it go on: it sees its workflow gone and stops without finishing
        for pid in job:
            os.kill(pid, signal.SIGCONT)
        wait_for(lambda: not job_pids(results), timeout=30)
        log = (results / "logs" / "simulate" / "landmark_field" / "seeds_1_1.log").read_text()
        assert "has ended; stopping" in log, log
        assert not (results / "raw" / "landmark_field" / "r1").exists()

        assert check(results).returncode == 0
        snakemake(cfg, str(results / "raw" / "landmark_field" / "r1"))
    finally:
        for pid in job_pids(results):
            os.kill(pid, signal.SIGKILL)
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
