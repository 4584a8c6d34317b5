"""Where a long run is: a line per finished job with the time left, and a
table of wall and CPU time by rule at the end (docs/workflow.md, "Progress").

A `logging.Handler` on Snakemake's logger (the Snakefile installs it in the
main process of a run), reading Snakemake 9's log events: JOB_INFO when a
job starts, JOB_FINISHED, PROGRESS. The time left is the expected duration
of the jobs still to finish, over the cores: a job's duration from the
benchmark file an earlier run left for it, else the median of this run's
finished jobs of the same method and stage, of its rule or of its stage
(all chunk rules of the runs are one stage), else of its stage's earlier
records; jobs with none of these yet are counted as of unknown duration.
"""

from __future__ import annotations

import csv
import logging
import statistics
import time
from collections import defaultdict
from pathlib import Path

from mrslam.pipelines.chunk import read_summary

log = logging.getLogger(__name__)
_EVENTS = ("job_info", "job_finished", "progress")


def read_benchmark(path: Path) -> dict[str, float] | None:
    """The last row of a Snakemake benchmark file as numbers (None if absent
    or unreadable)."""
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f, delimiter="\t"))
    except (OSError, csv.Error, UnicodeDecodeError):
        return None
    if not rows:
        return None
    out = {}
    for k, v in rows[-1].items():
        try:
            out[k] = float(v)
        except (TypeError, ValueError):
            pass
    return out if "s" in out else None


def stage_of(rule: str) -> str:
    """The stage a rule belongs to: chunk rules (`run_seeds_1_5`) by their
    prefix, the others by name."""
    head, sep, _ = rule.partition("_seeds_")
    return head if sep else rule


def _duration(seconds: float) -> str:
    seconds = max(int(round(seconds)), 0)
    if seconds < 60:
        return f"{seconds} s"
    if seconds < 3600:
        return f"{seconds // 60} min {seconds % 60:02d} s"
    return f"{seconds // 3600} h {seconds % 3600 // 60:02d} min"


class Progress(logging.Handler):
    """See the module docstring. `jobs_left()` returns the (rule, benchmark
    path) of every job not finished yet, or None when unknown. The lines go
    to `stream` where one is given, else to this module's logger."""

    def __init__(self, results: str, cores: int, jobs_left=None, stream=None, clock=time.monotonic):
        super().__init__(level=logging.INFO)
        self.cores = max(int(cores or 1), 1)
        self.jobs_left = jobs_left
        self.stream = stream
        self.clock = clock
        self.t0 = clock()
        self.earlier: dict[str, float] = {}
        for p in sorted(Path(results, "benchmarks").rglob("*.tsv")):
            row = read_benchmark(p)
            if row is not None:
                self.earlier[str(p)] = row["s"]
        self.running: dict[int, tuple[str, str | None, str, float]] = {}
        self.finished: list[tuple[str, str | None, float]] = []
        self._last: tuple[str, str, float] | None = None  # the job a progress event follows

    # --- events -------------------------------------------------------------
    def emit(self, record: logging.LogRecord) -> None:
        try:
            event = str(getattr(record, "event", "") or "")
            if event == "job_info":
                wildcards = getattr(record, "wildcards", None) or {}
                what = "/".join(str(v) for v in wildcards.values())
                bench = getattr(record, "benchmark", None)
                rule = str(getattr(record, "rule_name", ""))
                # Snakemake's log records carry these as extra attributes, which mypy cannot see
                jobid = int(getattr(record, "jobid", -1))
                self.running[jobid] = (rule, str(bench) if bench else None, what, self.clock())
            elif event == "job_finished":
                job = self.running.pop(int(getattr(record, "job_id", -1)), None)
                if job is not None:
                    rule, bench, what, start = job
                    self.finished.append((rule, bench, self.clock() - start))
                    self._last = (rule, what, self.clock() - start)
            elif event == "progress" and self._last is not None:
                self._show(self.line(int(getattr(record, "done", 0)), int(getattr(record, "total", 0))))
                self._last = None
        except Exception:  # a progress line must never stop the run
            self.handleError(record)

    def _show(self, text: str) -> None:
        if self.stream is None:
            # INFO, shown as it is: the text brings its own `[mrslam]` prefix
            log.info("%s", text, extra={"verbatim": True})
        else:
            self.stream.write(text + "\n")
            self.stream.flush()

    def show_table(self) -> None:
        """The end table (`table`), where the progress lines go."""
        self._show(self.table())

    # --- estimates -----------------------------------------------------------
    def _medians(self) -> dict[str, float]:
        """Median durations of this run's finished jobs by method and stage
        ('method:<stage>:<method>'), by rule and by stage ('stage:<stage>'),
        and of the earlier records by stage ('earlier:<stage>')."""
        groups = defaultdict(list)
        for rule, bench, s in self.finished:
            groups[rule].append(s)
            groups[f"stage:{stage_of(rule)}"].append(s)
            if bench:
                groups[f"method:{stage_of(rule)}:{_method_dir(bench)}"].append(s)
        for path, s in self.earlier.items():
            groups[f"earlier:{_stage_dir(path)}"].append(s)
        return {k: statistics.median(v) for k, v in groups.items()}

    def expected_left(self) -> tuple[float, int]:
        """(seconds of work left over the cores, jobs of unknown duration)."""
        left = self.jobs_left() if self.jobs_left is not None else None
        if left is None:
            return float("nan"), 0
        medians = self._medians()
        started = {bench: self.clock() - start for _, bench, _, start in self.running.values() if bench}
        total, unknown = 0.0, 0
        for rule, bench in left:
            if not bench:  # target rules (all): no work of their own
                continue
            guess = self.earlier.get(str(bench))
            for key in (
                f"method:{stage_of(rule)}:{_method_dir(bench)}",
                rule,
                f"stage:{stage_of(rule)}",
                f"earlier:{stage_of(rule)}",
            ):
                if guess is None:
                    guess = medians.get(key)
            if guess is None:
                unknown += 1
                continue
            total += max(guess - started.get(str(bench), 0.0), 0.0)
        return total / self.cores, unknown

    def line(self, done: int, total: int) -> str:
        assert self._last is not None  # called on the progress event after a finished job
        rule, what, seconds = self._last
        elapsed = self.clock() - self.t0
        left, unknown = self.expected_left()
        if left != left:  # nan: no estimate
            eta = "time left unknown"
        elif unknown:
            eta = f"about {_duration(left)} left + {unknown} jobs of unknown duration"
        else:
            eta = f"about {_duration(left)} left"
        pct = 100.0 * done / total if total else 100.0
        job = f"{rule} {what}" if what else rule
        return (
            f"[mrslam] {done}/{total} jobs ({pct:.0f} %), {_duration(elapsed)} elapsed, {eta}; "
            f"finished {job} in {_duration(seconds)}"
        )

    # --- the end table ---------------------------------------------------------
    def table(self) -> str:
        """Wall and CPU time by rule of the jobs this run finished (wall from
        their benchmark files, CPU as `_job_cpu` says), with the run's
        elapsed time."""
        rows: defaultdict[str, list[float]] = defaultdict(lambda: [0, 0.0, 0.0, 0.0])
        for rule, bench, seconds in self.finished:
            if not bench:  # target rules (all)
                continue
            row = rows[rule]
            bench_row = read_benchmark(Path(bench)) if bench else None
            row[0] += 1
            row[1] += bench_row["s"] if bench_row else seconds
            row[2] += _job_cpu(bench, bench_row)
            row[3] = max(row[3], bench_row["s"] if bench_row else seconds)
        elapsed = self.clock() - self.t0
        lines = [
            f"[mrslam] {len(self.finished)} jobs in {_duration(elapsed)} on {self.cores} cores; by rule "
            "(wall and CPU summed over jobs):",
            f"  {'rule':<24} {'jobs':>5} {'wall s':>9} {'CPU s':>9} {'max wall s':>11}",
        ]
        order = sorted(rows, key=lambda r: -rows[r][1])
        for rule in order:
            n, wall, cpu, top = rows[rule]
            lines.append(f"  {rule:<24} {n:>5} {wall:>9.1f} {_cpu(cpu):>9} {top:>11.1f}")
        n = sum(r[0] for r in rows.values())
        wall = sum(r[1] for r in rows.values())
        cpu = sum(r[2] for r in rows.values())
        lines.append(f"  {'all rules':<24} {n:>5} {wall:>9.1f} {_cpu(cpu):>9}")
        return "\n".join(lines)


def _split(bench: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """A benchmark file's path as (the part up to the results folder, the
    part under its benchmarks/), the latter empty when it has none."""
    parts = Path(bench).parts
    if "benchmarks" not in parts:
        return parts, ()
    i = len(parts) - 1 - parts[::-1].index("benchmarks")
    return parts[:i], parts[i + 1 :]


def _job_cpu(bench: str, bench_row: dict | None) -> float:
    """A job's CPU seconds: for a chunk, what its log's last line says (the
    children's CPU from wait4, which Snakemake's sampling of the process tree
    misses for short children); else the benchmark file's cpu_time."""
    root, rest = _split(bench)
    summary = read_summary(Path(*root, "logs", *rest).with_suffix(".log")) if rest else None
    if summary is not None:
        return summary[1]
    return bench_row.get("cpu_time", float("nan")) if bench_row else float("nan")


def _method_dir(bench: str) -> str:
    """The method of a run or evaluation benchmark file
    (benchmarks/<stage>/<dataset>/<method>/<chunk>.tsv), else ''."""
    rest = _split(bench)[1]
    return rest[2] if len(rest) == 4 else ""


def _stage_dir(bench: str) -> str:
    """The stage of a benchmark file: its folder under benchmarks/ (run,
    evaluate, convert, simulate) or its name (report, summary)."""
    rest = _split(bench)[1]
    return rest[0] if len(rest) > 1 else Path(rest[0]).stem


def _cpu(seconds: float) -> str:
    return "-" if seconds != seconds else f"{seconds:.1f}"


def install(workflow, results: str):
    """The handler on Snakemake's logger for this run (None if Snakemake's
    logger cannot be found); `pipelines/common.smk` calls it."""

    def jobs_left():
        dag = workflow.dag
        if dag is None:
            return None
        return [(job.rule.name, job.benchmark) for job in dag.needrun_jobs(exclude_finished=True)]

    settings = workflow.resource_settings
    # a cluster run's parallelism is its jobs at once (`nodes`)
    cores = getattr(settings, "cores", None) or getattr(settings, "nodes", None) or 1
    handler = Progress(results, cores, jobs_left)
    logging.getLogger("snakemake").addHandler(handler)
    return handler
