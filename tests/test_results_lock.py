"""The results-folder lock: one workflow run per results folder, whatever
other Snakemake runs do to .snakemake/locks; dry runs, queries, --unlock
and Snakemake's own job processes do not take it."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import pytest

from mrslam.pipelines import results_lock
from mrslam.records.errors import ConfigError

PYTHON = sys.executable
SNAKEMAKE = str(Path(sys.executable).parent / "snakemake")

HOLD = """
import sys, time
from mrslam.pipelines import results_lock
results_lock.acquire(sys.argv[1])
print("held", flush=True)
time.sleep(60)
"""

# `slow` is a `run:` job, which Snakemake runs as a sub-process that parses
# this file again (`--mode subprocess`); it waits for the test's gate file
# rather than for a fixed time, so the checks below never race its end.
# The lock is taken as pipelines/common.smk takes it.
SNAKEFILE = """
from mrslam.pipelines import results_lock

RESULTS = config.get("results", "res")
results_lock.hold(workflow, RESULTS)


rule all:
    input: f"{RESULTS}/slow"


rule slow:
    output: f"{RESULTS}/slow"
    run:
        import os, time
        end = time.monotonic() + 60
        while not os.path.exists("gate") and time.monotonic() < end:
            time.sleep(0.05)
        with open(output[0], "w") as fh:
            fh.write("done\\n")


rule quick:
    output: f"{RESULTS}/quick"
    shell: "echo quick > {output}"
"""


def wait_for(predicate, timeout: float = 20.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError("timed out")


@pytest.fixture
def child(tmp_path):
    """A separate process that holds tmp_path/res until killed."""
    proc = subprocess.Popen([PYTHON, "-c", HOLD, str(tmp_path / "res")], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "held"
        yield proc
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait()


def test_holder_is_none_when_free(tmp_path):
    assert results_lock.holder(tmp_path / "missing") is None
    # a file left by a finished (or killed) run says nothing: only the lock counts
    (tmp_path / "res").mkdir()
    results_lock.lock_path(tmp_path / "res").write_text('{"pid": 1, "host": "gone"}\n')
    assert results_lock.holder(tmp_path / "res") is None


def test_acquire_twice_in_one_process_is_a_no_op(tmp_path):
    res = tmp_path / "res"
    try:
        results_lock.acquire(res)
        results_lock.acquire(res)
        results_lock.acquire(f"{tmp_path}/./res/")
        assert results_lock.holder(res)["pid"] == os.getpid()
    finally:
        results_lock.release(res)
    assert results_lock.holder(res) is None


def test_a_lock_file_that_is_a_symbolic_link_is_refused_and_its_target_untouched(tmp_path):
    target = tmp_path / "precious.txt"
    target.write_text("keep me\n")
    results = tmp_path / "results"
    results.mkdir()
    (results / results_lock.LOCK_NAME).symlink_to(target)
    with pytest.raises(ConfigError, match="is a symbolic link; remove it"):
        results_lock.acquire(results)
    with pytest.raises(ConfigError, match="is a symbolic link"):
        results_lock.holder(results)
    assert target.read_text() == "keep me\n"
    (results / results_lock.LOCK_NAME).unlink()
    os.link(target, results / results_lock.LOCK_NAME)
    with pytest.raises(ConfigError, match="has other names"):
        results_lock.acquire(results)
    assert target.read_text() == "keep me\n"


def test_a_live_holder_refuses_and_a_killed_one_frees(tmp_path, child):
    res = tmp_path / "res"
    info = results_lock.holder(res)
    assert info["pid"] == child.pid
    with pytest.raises(ConfigError) as exc:
        results_lock.acquire(res)
    message = str(exc.value)
    assert message.startswith(f"{res}/: in use by another workflow run (pid {child.pid} on ")
    assert message.endswith("wait for it to finish, or use another results folder")
    assert "\n" not in message
    os.kill(child.pid, signal.SIGKILL)
    child.wait()
    assert results_lock.holder(res) is None
    try:
        results_lock.acquire(res)
    finally:
        results_lock.release(res)


def test_check_command(tmp_path, child):
    res = tmp_path / "res"
    free = tmp_path / "free"

    def check(*dirs):
        return subprocess.run(
            [PYTHON, "-m", "mrslam.pipelines.results_lock", "check", *map(str, dirs)], capture_output=True, text=True
        )

    out = check(res, free)
    assert out.returncode == 2
    lines = (out.stdout + out.stderr).splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{res}/: in use by a running workflow (pid {child.pid}")
    assert check(free).returncode == 0
    # a results "folder" that is a file, and a bad command: one line, no traceback
    (tmp_path / "file").write_text("")
    assert check(tmp_path / "file").returncode == 0
    bad = subprocess.run([PYTHON, "-m", "mrslam.pipelines.results_lock", "frobnicate"], capture_output=True, text=True)
    assert bad.returncode == 1 and len(bad.stderr.splitlines()) == 1 and "Traceback" not in bad.stderr


def test_configured_results_are_the_default_folders():
    folders = results_lock.configured_results()
    assert "results" in folders and "results/ci" in folders


def _workflow(mode: str = "default", dryrun: bool = False, check_envvars: bool = True):
    return SimpleNamespace(
        is_main_process=mode == "default", output_settings=SimpleNamespace(dryrun=dryrun), check_envvars=check_envvars
    )


def _should_lock_from_cli(workflow, **flags):
    """should_lock as called while snakemake.cli.args_to_api runs with `flags`."""
    args = SimpleNamespace(**flags)
    scope = {"__name__": "snakemake.cli", "results_lock": results_lock}
    exec("def args_to_api(args, workflow):\n    return results_lock.should_lock(workflow)\n", scope)
    return scope["args_to_api"](args, workflow)


def test_should_lock_cases():
    assert results_lock.should_lock(_workflow())
    assert not results_lock.should_lock(_workflow(mode="subprocess"))
    assert not results_lock.should_lock(_workflow(mode="remote"))
    assert not results_lock.should_lock(_workflow(dryrun=True))
    assert not results_lock.should_lock(_workflow(check_envvars=False))
    w = _workflow()
    assert _should_lock_from_cli(w)
    assert _should_lock_from_cli(w, touch=True)
    for query in ("unlock", "summary", "list_rules", "list_untracked", "dag", "lint"):
        assert not _should_lock_from_cli(w, **{query: True}), query
    assert not _should_lock_from_cli(w, reporter="html")
    assert _should_lock_from_cli(w, reporter="html", report_after_run=True)
    assert not _should_lock_from_cli(w, containerize="dockerfile")
    assert _should_lock_from_cli(w, delete_all_output=True)
    # the first action in Snakemake's order decides, as it does in snakemake/cli.py
    assert not _should_lock_from_cli(w, unlock=True, delete_all_output=True)


@pytest.mark.slow
def test_snakemake_runs_on_one_results_folder(tmp_path):
    """(a) a real run holds the folder; (b) a second real run fails at once,
    naming it; (c) a dry run and a job process (as on Slurm) still work;
    (d) `snakemake --unlock` removes Snakemake's locks but leaves the folder
    held. Queries other than --unlock are covered by test_should_lock_cases."""
    (tmp_path / "Snakefile").write_text(SNAKEFILE)
    res = tmp_path / "res"
    env = os.environ | {"HOME": str(tmp_path)}

    def start(*args, cmd=(SNAKEMAKE,)):
        return subprocess.Popen(
            [*cmd, "--cores", "1", *args],
            cwd=tmp_path,
            env=env,
            text=True,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
        )

    def smk(*args, cmd=(SNAKEMAKE,)):
        proc = start(*args, cmd=cmd)
        log = proc.communicate(timeout=60)[0]
        return proc.returncode, log

    first = start()
    try:
        wait_for(lambda: (results_lock.holder(res) or {}).get("pid") == first.pid or first.poll() is not None)
        assert first.poll() is None, first.stdout.read()

        # independent of each other, so at the same time
        second = start()
        dry = start("-n")
        # a job's own Snakemake process, as the Slurm executor starts it (`--mode remote`)
        job = start("--mode", "remote", "--nolock", "--force", "res/quick", cmd=(PYTHON, "-m", "snakemake"))
        logs = {p: p.communicate(timeout=60)[0] for p in (second, dry, job)}
        assert second.returncode == 2, logs[second]
        refusal = [line for line in logs[second].splitlines() if line.startswith("error: ")]
        assert len(refusal) == 1 and refusal[0].startswith(
            f"error: res/: in use by another workflow run (pid {first.pid} on "
        ), logs[second]
        assert dry.returncode == 0, logs[dry]
        assert job.returncode == 0, logs[job]
        assert (res / "quick").read_text() == "quick\n"
        assert first.poll() is None

        rc, log = smk("--unlock")
        assert rc == 0, log
        assert not any((tmp_path / ".snakemake" / "locks").glob("*"))
        assert results_lock.holder(res)["pid"] == first.pid
        check = subprocess.run(
            [PYTHON, "-m", "mrslam.pipelines.results_lock", "check", str(res)], capture_output=True, text=True
        )
        assert check.returncode == 2

        (tmp_path / "gate").write_text("")
        log = first.communicate(timeout=20)[0]
        assert first.returncode == 0, log
        assert (res / "slow").read_text() == "done\n"
        assert results_lock.holder(res) is None
    finally:
        (tmp_path / "gate").write_text("")
        if first.poll() is None:
            try:
                first.wait(timeout=20)
            except subprocess.TimeoutExpired:
                first.kill()
                first.wait()


# A stage command as a workflow's job runs it (pipelines/cli.py), whose work
# waits; `working` on stdout once it holds the folder.
JOB = """
import sys, time
from mrslam.pipelines import cli

def waits(args):
    print("working", flush=True)
    time.sleep(60)

cli.cmd_summary = waits
sys.exit(cli.main(["summary", "--out", sys.argv[1]]))
"""


def _job(res: Path, workflow: subprocess.Popen) -> subprocess.Popen:
    """The job of `workflow` (any process: it stands for Snakemake's), as
    `results_lock.hold` tells its jobs."""
    env = os.environ | {
        results_lock.ENV_FOLDER: str(res),
        results_lock.ENV_WORKFLOW: f"{socket.gethostname()} {workflow.pid} {results_lock._start_time(workflow.pid)}",
    }
    return subprocess.Popen(
        [PYTHON, "-c", JOB, str(res / "out.md")], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


@pytest.fixture
def workflow():
    proc = subprocess.Popen([PYTHON, "-c", "import time; time.sleep(60)"])
    yield proc
    proc.kill()
    proc.wait()


def _check(*dirs) -> subprocess.CompletedProcess:
    return subprocess.run(
        [PYTHON, "-m", "mrslam.pipelines.results_lock", "check", *map(str, dirs)], capture_output=True, text=True
    )


def test_a_job_holds_the_folder_until_it_ends(tmp_path, workflow):
    res = tmp_path / "res"
    job = _job(res, workflow)
    try:
        assert job.stdout.readline().strip() == "working"
        out = _check(res)
        lines = out.stderr.splitlines()
        assert out.returncode == 2 and len(lines) == 1, out.stderr
        assert lines[0].startswith(f"{res}/: a job whose workflow run has ended still runs (pid {job.pid} on ")
        assert "python -m mrslam.pipelines.cli summary --out" in lines[0] and "not unlocking" in lines[0]
        with pytest.raises(ConfigError, match=rf"a job of an earlier workflow run still runs \(pid {job.pid} on "):
            results_lock.acquire(res)
    finally:
        job.kill()
        job.wait()
    # a killed job's file stays, and counts for nothing
    assert len(list((res / results_lock.JOBS_NAME).iterdir())) == 1
    assert _check(res).returncode == 0
    try:
        results_lock.acquire(res)
        results_lock.remove_stale_jobs(res)
        assert not list((res / results_lock.JOBS_NAME).iterdir())
    finally:
        results_lock.release(res)


def test_a_job_stops_once_its_workflow_is_gone(tmp_path, workflow):
    res = tmp_path / "res"
    job = _job(res, workflow)
    try:
        assert job.stdout.readline().strip() == "working"
        workflow.kill()
        workflow.wait()
        assert job.wait(timeout=20) == 143  # SIGTERM, ended as an exception (temporaries removed)
        assert job.stderr.read().splitlines() == [
            f"error: {res}/: the workflow run that started this job (pid {workflow.pid}) has ended; stopping"
        ]
        assert not list((res / results_lock.JOBS_NAME).iterdir())
    finally:
        job.kill()
        job.wait()


def test_a_job_whose_workflow_has_gone_does_not_start(tmp_path, workflow):
    res = tmp_path / "res"
    workflow.kill()
    workflow.wait()
    job = _job(res, workflow)
    out, err = job.communicate(timeout=20)
    assert job.returncode == 2 and out == ""
    assert err.splitlines() == [
        f"error: {res}/: the workflow run that started this job (pid {workflow.pid}) has ended; not starting"
    ]
