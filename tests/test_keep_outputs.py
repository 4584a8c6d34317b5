"""The backup of a results folder (pipelines/keep_outputs.py) without a
workflow: what a failed or killed run's jobs removed or left incomplete
comes back with its metadata record, what they completed stays, and a
folder comes back whole. The workflow runs are in test_nothing_lost."""

from __future__ import annotations

import json
import logging
import os
from types import SimpleNamespace

import pytest
from snakemake.persistence import MetadataRecord

from mrslam.pipelines.keep_outputs import BACKUP_NAME, Keeper, Release


class Persistence:
    """Snakemake's metadata store as keep_outputs uses it."""

    def __init__(self):
        self.records: dict[str, dict] = {}
        self.incomplete: set[str] = set()

    def _read_record(self, key):
        found = self.records.get(key)
        return None if found is None else MetadataRecord.model_validate(found)

    def _write_record(self, key, record):
        self.records[key] = json.loads(record.model_dump_json())

    def _delete_record(self, key):
        return self.records.pop(key, None) is not None

    def _filter_incomplete_keys(self, keys):
        return {k for k in keys if k in self.incomplete}

    def _unmark_incomplete(self, key):
        self.incomplete.discard(key)


class Patterns:
    """Files ending in .mcap or .json and the folder `report` are outputs."""

    def kind(self, key):
        if key.endswith("/report"):
            return "dir"
        return "file" if key.endswith((".mcap", ".json")) else None


def record(params: str) -> dict:
    return json.loads(MetadataRecord(rule="r", params=[params], incomplete=False).model_dump_json())


def write(path, text: str):
    """A new version of `path`, put in place by a rename as the stages do."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".new")
    tmp.write_text(text)
    os.replace(tmp, path)


@pytest.fixture
def folder(tmp_path):
    """A results folder of a complete run, its records, and the Keeper."""
    res = tmp_path / "res"
    for rel in ("mcap/r1.mcap", "mcap/r2.mcap", "runs/seed1/run.json", "report/report.md", "report/figures/a.png"):
        write(res / rel, f"old {rel}")
    write(res / "logs" / "x.log", "a log, not an output")
    write(res / "mcap" / ".r1.mcap.0123456789ab.tmp", "left by a killed job")
    store = Persistence()
    keeper = Keeper(str(res))
    for rel in ("mcap/r1.mcap", "mcap/r2.mcap", "runs/seed1/run.json", "report"):
        store.records[keeper.key(rel)] = record("old")
    return res, store, keeper


def tree(folder):
    return {str(p.relative_to(folder)): p.read_text() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_what_failed_jobs_removed_or_left_incomplete_comes_back_and_what_jobs_completed_stays(folder):
    res, store, keeper = folder
    assert keeper.take(Patterns(), store) == 4
    assert not (res / "mcap" / ".r1.mcap.0123456789ab.tmp").exists()
    before = {d: tree(res / d) for d in ("mcap", "runs", "report")}
    key = keeper.key
    # a failed job: Snakemake removed its output and recorded it as if complete
    (res / "mcap" / "r1.mcap").unlink()
    store.records[key("mcap/r1.mcap")] = record("new")
    # a completed job
    write(res / "mcap" / "r2.mcap", "new r2")
    store.records[key("mcap/r2.mcap")] = record("new")
    # a killed job: one output replaced, still marked incomplete
    write(res / "runs" / "seed1" / "run.json", "new, of a job that did not finish")
    store.incomplete.add(key("runs/seed1/run.json"))
    # the report job started (Snakemake removed the folder) and was killed
    for p in sorted((res / "report").rglob("*"), reverse=True):
        p.rmdir() if p.is_dir() else p.unlink()
    (res / "report").rmdir()
    store.incomplete.add(key("report"))

    restored = keeper.restore(store)
    assert sorted(restored) == sorted(key(r) for r in ("mcap/r1.mcap", "runs/seed1/run.json", "report"))
    assert tree(res / "mcap") == before["mcap"] | {"r2.mcap": "new r2"}
    assert tree(res / "runs") == before["runs"] and tree(res / "report") == before["report"]
    assert store.records[key("mcap/r1.mcap")] == record("old")  # so a changed param re-runs it
    assert store.records[key("mcap/r2.mcap")] == record("new")
    assert not store.incomplete
    # a restore cut short is done again from the start, to the same end
    assert keeper.restore(store) == [] and tree(res / "report") == before["report"]
    keeper.drop()
    assert not (res / BACKUP_NAME).exists()
    assert (res / "logs" / "x.log").read_text() == "a log, not an output"


def test_a_folder_comes_back_whole_never_mixed_with_the_new_one(folder):
    res, store, keeper = folder
    keeper.take(Patterns(), store)
    before = tree(res / "report")
    new = res / ".report.new"
    write(new / "other.md", "a new report, cut short")
    (res / "report" / "report.md").unlink()
    (res / "report" / "figures" / "a.png").unlink()
    (res / "report" / "figures").rmdir()
    (res / "report").rmdir()
    os.rename(new, res / "report")
    store.incomplete.add(keeper.key("report"))
    assert keeper.restore(store) == [keeper.key("report")]
    assert tree(res / "report") == before


def test_the_backup_of_a_completed_job_goes_as_it_finishes(folder):
    res, store, keeper = folder
    keeper.take(Patterns(), store)
    kept = res / BACKUP_NAME / "files" / "mcap" / "r1.mcap"
    assert os.stat(kept).st_ino == os.stat(res / "mcap" / "r1.mcap").st_ino  # a link, no copy
    write(res / "mcap" / "r1.mcap", "new r1")
    # Snakemake's event as the job finishes, on its logger
    job = SimpleNamespace(output=[keeper.key("mcap/r1.mcap"), keeper.key("not/an/output.json")])
    workflow = SimpleNamespace(dag=SimpleNamespace(jobs=[job], jobid=lambda j: 7))
    event = logging.LogRecord("snakemake", logging.INFO, __file__, 0, "Finished jobid: 7", None, None)
    event.__dict__.update(event="job_finished", job_id=7)
    Release(keeper, workflow).emit(event)
    assert not kept.exists() and (res / BACKUP_NAME / "files" / "mcap" / "r2.mcap").exists()
    assert keeper.restore(store) == [] and (res / "mcap" / "r1.mcap").read_text() == "new r1"


def test_outputs_no_job_touched_keep_their_records(folder):
    res, store, keeper = folder
    keeper.take(Patterns(), store)
    # a record Snakemake rewrote although the file is still the one kept (--keep-incomplete)
    store.records[keeper.key("mcap/r2.mcap")] = record("new")
    assert keeper.restore(store) == []
    assert store.records[keeper.key("mcap/r2.mcap")] == record("old")
