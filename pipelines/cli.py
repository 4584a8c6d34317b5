"""Command-line entry points of the workflow stages (`python -m
mrslam.pipelines.cli ...`, or `mrslam ...` once installed).

Every expected error (a DataError: a bad input file, configuration or
option; an OSError, such as a full disk while writing an output) ends the
command with status 2 and one line `error: <file or option>: <problem>` on
stderr; a traceback means a bug.

A stage command that a workflow run started holds the results folder
while it runs, and stops when the workflow's process is gone
(`results_lock.join_workflow`).

Messages go through `logging` (the `mrslam.*` loggers), set up once here
(`configure_logging`): -v/-q before the command, else MRSLAM_LOG_LEVEL,
which the workflow's jobs inherit. What a command outputs (the `list` and
`diff` tables, the summary) goes to stdout.
"""

from __future__ import annotations

import argparse
import functools
import json
import logging
import os
import shlex
import signal
import sys
import time
from pathlib import Path

from mrslam.datasets import registry
from mrslam.records.errors import ConfigError, DataError

# by name: run as `python -m`, this module is __main__
log = logging.getLogger("mrslam.pipelines.cli")

# the level of the `mrslam` loggers when no -v/-q is given
ENV_LOG_LEVEL = "MRSLAM_LOG_LEVEL"
LEVELS = {"debug": logging.DEBUG, "info": logging.INFO, "warning": logging.WARNING, "error": logging.ERROR}


class _Stderr(logging.Handler):
    """Writes to whatever `sys.stderr` is when a record comes: a chunk's
    child points it at its own log (`pipelines/chunk.py`)."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            sys.stderr.write(self.format(record) + "\n")
            sys.stderr.flush()
        except Exception:
            self.handleError(record)


class _Lines(logging.Formatter):
    """`[mrslam HH:MM:SS] message` for notices (INFO, DEBUG); warnings and
    errors as they are, since their message is the whole line (`error: ...`,
    `note: ...`), so that they read the same where nothing configured logging
    (Python's last-resort handler prints them bare); and a record with
    `verbatim` set (the progress lines, `[mrslam] ...`) as it is."""

    def format(self, record: logging.LogRecord) -> str:
        text = record.getMessage()
        if record.exc_info:
            text += "\n" + self.formatException(record.exc_info)
        if record.levelno >= logging.WARNING or getattr(record, "verbatim", False):
            return text
        return f"[mrslam {time.strftime('%H:%M:%S', time.localtime(record.created))}] {text}"


def log_level(verbose: int = 0, quiet: int = 0, env: str | None = None) -> int:
    """The level of the `mrslam` loggers: -v/-q when given (each step one
    level: -v debug, -q warnings and errors, -qq errors only), else
    MRSLAM_LOG_LEVEL (a name of LEVELS), else info."""
    if verbose or quiet:
        return min(max(logging.INFO - 10 * verbose + 10 * quiet, logging.DEBUG), logging.ERROR)
    if not env:
        return logging.INFO
    level = LEVELS.get(env.strip().lower())
    if level is None:
        raise ConfigError(ENV_LOG_LEVEL, f"{env!r} is not a log level (use one of {', '.join(LEVELS)})")
    return level


def configure_logging(verbose: int = 0, quiet: int = 0) -> None:
    """Send the `mrslam` loggers' records to stderr as one line each, at
    `log_level` (ConfigError on a bad MRSLAM_LOG_LEVEL). The entry points
    call it, the `mrslam` command and the workflow (pipelines/common.smk);
    library code only logs. Calling it again replaces the earlier set-up."""
    level = log_level(verbose, quiet, os.environ.get(ENV_LOG_LEVEL))
    package = logging.getLogger("mrslam")
    for old in [h for h in package.handlers if isinstance(h, _Stderr)]:
        package.removeHandler(old)
    handler = _Stderr()
    handler.setFormatter(_Lines())
    package.addHandler(handler)
    package.setLevel(level)


def _json_option(option: str, text: str, kind: type, shape: str):
    """The JSON value of a command-line option, of type `kind`; ConfigError
    naming the option otherwise."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ConfigError(option, f"not valid JSON ({exc.msg}, column {exc.colno})") from None
    if not isinstance(value, kind):
        raise ConfigError(option, f"expected {shape}, got {type(value).__name__} {text.strip()[:60]!r}")
    return value


def _entry(args):
    """The dataset entry of --dataset, or its variant --variant (a JSON
    object: `name` and the `simulator.Variation` keys)."""
    entry = registry.load_entry(args.dataset)
    if not args.variant:
        return entry, None
    from mrslam.datasets.simulator import Variation

    spec = _json_option("--variant", args.variant, dict, "a JSON object {name, <variation keys>}")
    name = spec.pop("name", None)
    if not isinstance(name, str):
        raise ConfigError("--variant", "key 'name': the variant's dataset name is required")
    variation = Variation.from_dict(spec, where="--variant")
    return registry.variant(entry, name, variation.as_dict()), variation


def _which(entry, realisation: int) -> str:
    return f"{entry.name} realisation {realisation}" if entry.has_realisations else entry.name


def _each(args, names: tuple[str, ...], one, label=None, shared_mcaps=None) -> None:
    """`one(*values)` for each position of the per-call lists `names` of a
    stage command: in this process for a single call, else as a chunk
    (`pipelines/chunk.py`), whose failure ends the command with its status.
    In a chunk, `label(*values)` names a call, and the datasets that
    `shared_mcaps(calls)` lists more than once are read once beforehand and
    passed to `one` as `dataset=`."""
    calls = _chunk_lists(args, names)
    if len(calls) == 1 and calls[0][-1] is None:
        one(*calls[0][:-1])
        return
    from mrslam.pipelines.chunk import run_each
    from mrslam.records.mcap_types import prepare

    prepare()
    label = label or (lambda *values: f"{args.command} {' '.join(map(str, values))}")
    shared = _shared_datasets(shared_mcaps(calls)) if shared_mcaps else {}

    def call(values):
        extra = {"dataset": shared[str(values[0])]} if str(values[0]) in shared else {}
        return _guarded(lambda: one(*values, **extra))

    status = run_each([(label(*v[:-1]), functools.partial(call, v[:-1]), Path(v[-1])) for v in calls])
    if status:
        sys.exit(status)


def cmd_convert(args) -> None:
    from mrslam.datasets.convert import build
    from mrslam.datasets.mcap_io import write_dataset

    entry, _ = _entry(args)
    root = registry.resolve_data_root(args.data_root)
    if args.raw is None:
        args.raw = [None] * len(args.realisation)

    def one(realisation, out, raw):
        what = _which(entry, realisation)
        log.info("%s: reading %s input from %s", what, entry.format, raw if entry.simulated else root)
        t0 = time.perf_counter()
        ds = build(entry, root, Path(raw) if raw else None, realisation=realisation)
        log.info("%s: %d robots read in %.1f s; writing %s", what, len(ds.robots), time.perf_counter() - t0, out)
        write_dataset(out, ds)
        log.info("%s: done in %.1f s", what, time.perf_counter() - t0)

    _each(args, ("realisation", "out", "raw"), one)


def cmd_simulate(args) -> None:
    from mrslam.datasets.simulator import generate

    entry, variation = _entry(args)
    if not entry.simulated:
        raise DataError(entry.folder / "dataset.yaml", "not a simulated dataset (no 'simulate' key)")

    def one(realisation, out):
        seed = entry.data_seed(realisation)
        log.info("%s: simulating scenario %s (seed %d)", _which(entry, realisation), entry.simulate, seed)
        t0 = time.perf_counter()
        files = generate(entry.folder, Path(out), seed=seed, variation=variation)
        log.info("%s: wrote %d raw files in %.1f s", entry.name, len(files), time.perf_counter() - t0)

    _each(args, ("realisation", "out"), one)


def cmd_summary(args) -> None:
    from mrslam.records.atomic import write_text
    from mrslam.reports.conversion_summary import summary_table

    table = summary_table([Path(p) for p in args.mcap], skipped=args.skipped or [])
    write_text(args.out, table)
    print(table)


def _guarded(call) -> int:
    """`call()`'s outcome as an exit status: 0, or 2 with an expected error
    as one line on stderr, whatever a quoted library message holds (the
    command, and each child of a chunk, `pipelines/chunk.py`)."""
    try:
        call()
    except DataError as exc:
        log.error("error: %s", " ".join(str(exc).splitlines()))
        return 2
    except BrokenPipeError:
        raise  # the reader of stdout went away: main() ends quietly
    except OSError as exc:
        log.error("error: %s", os_error(exc))
        return 2
    return 0


def os_error(exc: OSError) -> str:
    """`<path>: <reason>` of an OSError (the writers in records/atomic.py
    name the output they were writing), or the reason alone."""
    reason = exc.strerror or str(exc)
    where = exc.filename
    if isinstance(where, (str, bytes, os.PathLike)):
        where = os.fsdecode(where)
    text = reason if where is None else f"{where}: {reason}"
    return " ".join(text.splitlines())


def _chunk_lists(args, names: tuple[str, ...]) -> list[tuple]:
    """The per-call lists of a stage command (one value each for a single
    call), checked to have the same length, with --log for several."""
    lists = [getattr(args, n) for n in names]
    n = len(lists[0])
    for name, values in zip(names, lists, strict=True):
        if len(values) != n:
            raise ConfigError(f"--{name.replace('_', '-')}", f"{len(values)} values for {n} calls")
    logs = args.log or []
    if n > 1 and len(logs) != n:
        raise ConfigError("--log", f"{len(logs)} logs for {n} calls: a chunk needs one log per call")
    return list(zip(*lists, logs or [None] * n, strict=True))


def _shared_datasets(mcaps) -> dict:
    """The datasets read by more than one call of a chunk, read once here
    (the forked children share them)."""
    from mrslam.datasets.mcap_io import read_dataset

    paths = [str(m) for m in mcaps]
    return {m: read_dataset(Path(m)) for m in sorted(set(paths)) if paths.count(m) > 1}


def cmd_run(args) -> None:
    from mrslam.datasets.registry import NAME_RE
    from mrslam.pipelines.methods import is_external, load_method
    from mrslam.pipelines.run_stage import run

    # as the workflow refuses them: a name becomes part of paths, seed k runs on realisation k >= 1
    if not NAME_RE.match(args.method):
        raise ConfigError("--method", f"{args.method!r} is not a method name: use lower-case letters, digits and _")
    bad = next((s for s in args.seed if s < 1), None)
    if bad is not None:
        raise ConfigError("--seed", f"{bad} is not a seed >= 1")
    cfg = _json_option("--method-config", args.method_config, dict, "a JSON object {module, params}")
    if not isinstance(cfg.get("params", {}), dict):
        raise ConfigError("--method-config", f"key 'params': expected a JSON object, got {cfg['params']!r}")

    def one(mcap, seed, out_dir, dataset=None):
        # nothing is logged before the run, so that a failure is the one line on stderr
        info = run(Path(mcap), args.method, cfg, seed, Path(out_dir), dataset=dataset)
        what = f"{args.method} (seed {seed}) on {mcap}"
        if "external" in info:
            log.info("%s: imported %s from %s", what, info["external"]["source"], info["external"]["folder"])
        elif info["status"] == "ok":
            log.info("%s: %.2f s, peak RSS %.0f MB", what, info["timing"]["total_s"], info["memory"]["peak_rss_mb"])
        else:
            log.info("%s: not applicable: %s", what, info["reason"])

    def shared(calls):
        if not is_external(cfg):
            load_method(args.method, cfg)  # imported once, before the children fork
        return [mcap for _, mcap, _, _ in calls]

    # the dataset MCAP first: _each passes a shared dataset by the first value
    _each(
        args,
        ("mcap", "seed", "out_dir"),
        one,
        label=lambda mcap, seed, out: f"{args.method} seed {seed}",
        shared_mcaps=shared,
    )


def _import_external(args) -> None:
    """`evaluate --external FOLDER`: the folder's results imported into
    --run-dir as a run of method --method (pipelines/import_stage.py)."""
    from mrslam.datasets.mcap_io import read_dataset
    from mrslam.datasets.registry import NAME_RE
    from mrslam.pipelines.import_stage import import_run

    if len(args.mcap) != 1 or len(args.run_dir) != 1 or len(args.out) != 1:
        raise ConfigError("--external", "evaluates one run: give one --mcap, --run-dir and --out")
    if not NAME_RE.match(args.method):
        raise ConfigError("--method", f"{args.method!r} is not a method name: use lower-case letters, digits and _")
    spec = {"path": args.external, "format": args.format, "frame": args.frame}
    ds = read_dataset(Path(args.mcap[0]))
    info = import_run(ds, args.method, {"external": spec}, args.seed, Path(args.run_dir[0]))
    log.info("imported %s from %s into %s", info["external"]["source"], args.external, args.run_dir[0])


def cmd_evaluate(args) -> None:
    from mrslam.pipelines.evaluate_stage import evaluate, write

    if args.external is not None:
        _import_external(args)

    def one(mcap, run_dir, out_path, dataset=None):
        out = evaluate(Path(mcap), Path(run_dir), dataset=dataset)
        write(out, Path(out_path))
        shown = {k: v for k, v in out["metrics"].items() if k in ("team_ape_rmse", "ape_rmse")}
        log.info("evaluated %s: %s", run_dir, shown or out["status"])

    def shared(calls):
        from mrslam.records.run_record import read_run_info

        # only runs that produced estimates read the dataset
        return [m for m, run_dir, _, _ in calls if read_run_info(Path(run_dir) / "run.json")["status"] == "ok"]

    _each(
        args,
        ("mcap", "run_dir", "out"),
        one,
        label=lambda mcap, run_dir, out: f"evaluate {run_dir}",
        shared_mcaps=shared,
    )


def cmd_write_external(args) -> None:
    from mrslam.pipelines.external_example import write_example

    out = write_example(Path(args.mcap), Path(args.run_dir), Path(args.out), args.format)
    log.info("wrote %s as %s results: %s", args.run_dir, args.format, out)


def cmd_report(args) -> None:
    from mrslam.pipelines.report_stage import build_report

    comparisons = _json_option("--comparisons", args.comparisons, list, "a JSON list of [method, method] pairs")
    for pair in comparisons:
        if not (isinstance(pair, list) and len(pair) == 2 and all(isinstance(m, str) for m in pair)):
            raise ConfigError("--comparisons", f"expected [method, method] pairs, got {json.dumps(pair)}")
    variants = _json_option("--variants", args.variants, dict, "a JSON object {variant: point}")
    studies = [Path(p) for p in args.sensitivity or []]
    evals = [Path(p) for p in args.evaluations if p.endswith(".json") and Path(p) not in studies]
    code = _json_option("--code", args.code, dict, "a JSON object {stage: digest}")
    res = build_report(
        Path(args.results),
        evals,
        comparisons,
        Path(args.out),
        variants=variants,
        studies=studies,
        code=code,
        study_expected=args.sensitivity_expected,
        study_duration=args.sensitivity_duration,
    )
    for c in res["claims"]:
        log.info("claim %s: %s (%s)", c["id"], c["overall"]["verdict"], c["overall"]["reason"])
        for row in c["datasets"]:
            log.info("  on %s: %s (%s)", row["dataset"], row["verdict"], row["reason"])
    log.info("report written to %s/report.md and report.html", args.out)


def _text_file(path: Path) -> None:
    """DataError unless `path`, where it exists, is readable UTF-8 text
    (reports.diff reads it as such and reports only JSON problems)."""
    if not path.is_file():
        return
    try:
        path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise DataError(path, f"not UTF-8 text (byte {exc.start}), not a metrics JSON") from None
    except OSError as exc:
        raise DataError(path, f"cannot read the file ({exc.strerror})") from None


def cmd_diff(args) -> None:
    from mrslam.reports.diff import ReportInputError, check

    _text_file(Path(args.baseline))
    _text_file(Path(args.fresh))
    try:
        ok, table = check(Path(args.baseline), Path(args.fresh), verbose=args.verbose)
    except ReportInputError as exc:
        log.error("error: %s", exc)
        raise SystemExit(2) from None
    print(table)
    if not ok:
        raise SystemExit(1)


def cmd_download(args) -> None:
    root = registry.resolve_data_root(args.data_root)
    names = args.datasets or registry.list_datasets()
    for name in names:
        entry = registry.load_entry(name)
        if entry.simulated:
            continue
        fetched = registry.download(entry, root)
        registry.verify_files(entry, root)
        log.info("%s: %d file(s) fetched, all checksums match (%s)", name, len(fetched), root)


def _list_row(name: str, root: Path) -> tuple[str, bool]:
    """A line of `mrslam list` for dataset `name`, and whether its entry
    loaded: a broken dataset.yaml (or an unreadable file) is its one-line
    error, so that the other entries are still listed."""
    try:
        entry = registry.load_entry(name)
        state = registry.file_state(entry, root)
    except DataError as exc:
        return f"{name:16s} error: {' '.join(str(exc).splitlines())}", False
    except OSError as exc:
        return f"{name:16s} error: {exc.filename}: cannot read the file ({exc.strerror})", False
    return f"{name:16s} {entry.format:13s} {entry.robots} robot(s)  {state:17s}  {entry.description}", True


def cmd_list(args) -> None:
    """The registry's entries and what the data root holds of each; exit
    status 2, after every entry, when an entry is broken."""
    root, how = registry.data_root_source(args.data_root, "--data-root")
    print(f"data root: {root} ({how})")
    rows = [_list_row(name, root) for name in registry.list_datasets()]
    for line, _ in rows:
        print(line)
    if not all(ok for _, ok in rows):
        raise SystemExit(2)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="mrslam", description=__doc__.splitlines()[0])
    # before the command (`mrslam -v convert ...`): `diff --verbose` has a meaning of its own
    p.add_argument(
        "-v",
        "--verbose",
        dest="log_verbose",
        action="count",
        default=0,
        help="more messages (debug); overrides MRSLAM_LOG_LEVEL",
    )
    p.add_argument(
        "-q",
        "--quiet",
        dest="log_quiet",
        action="count",
        default=0,
        help="fewer messages: warnings and errors (-qq: errors); overrides MRSLAM_LOG_LEVEL",
    )
    sub = p.add_subparsers(dest="command", required=True)
    c = sub.add_parser("convert", help="convert one dataset to canonical MCAP")
    c.add_argument("--dataset", required=True)
    c.add_argument("--out", nargs="+", required=True)
    c.add_argument("--raw", nargs="+", help="folder of generated raw files (simulated datasets), per realisation")
    c.add_argument("--data-root")
    s = sub.add_parser("simulate", help="generate the raw files of a simulated dataset")
    s.add_argument("--dataset", required=True)
    s.add_argument("--out", nargs="+", required=True)
    for stage in (c, s):
        stage.add_argument(
            "--realisation",
            type=int,
            nargs="+",
            default=[1],
            help="data realisation k >= 1 (synthetic noise drawn from the dataset's seed + k - 1); "
            "several: a chunk, with --out (and --raw) per realisation and --log",
        )
        stage.add_argument("--variant", help="JSON {name, detector_noise, detector_off_before_s}: a generated variant")
        stage.add_argument("--log", nargs="+", help="each realisation's log (required for several)")
    c.set_defaults(func=cmd_convert)
    s.set_defaults(func=cmd_simulate)
    m = sub.add_parser("summary", help="table of robots, messages per topic and duration")
    m.add_argument("--out", required=True)
    m.add_argument("--skipped", nargs="*", help="datasets skipped because their files are missing")
    m.add_argument("mcap", nargs="*")
    m.set_defaults(func=cmd_summary)
    # several values: a chunk, one call per position (pipelines/chunk.py)
    r = sub.add_parser("run", help="run one method on one dataset with one seed (or a chunk of seeds)")
    r.add_argument("--method", required=True)
    r.add_argument("--method-config", required=True, help="JSON: {module, params}")
    r.add_argument("--seed", type=int, nargs="+", required=True)
    r.add_argument("--mcap", nargs="+", required=True, help="the dataset MCAP of each seed")
    r.add_argument("--out-dir", nargs="+", required=True)
    r.add_argument("--log", nargs="+", help="each call's log (required for several)")
    r.set_defaults(func=cmd_run)
    e = sub.add_parser(
        "evaluate",
        help="metrics of one run against ground truth (or of a chunk of runs), or of an outside system's results",
        description="Metrics of runs against the dataset's ground truth. With --external, an outside SLAM "
        "system's results are first imported into --run-dir (docs/external.md, 'Evaluating your own SLAM system'). "
        "Formats: 'tum': one file per robot, <robot>.tum or <robot>.txt ('t x y z qx qy qz qw' per line); "
        "'ros2': a rosbag2 folder (MCAP or sqlite3 storage) or one MCAP file, with per robot a "
        "nav_msgs/Path /<robot>/path (its last message), geometry_msgs/PoseStamped /<robot>/pose, or /tf "
        "map -> <robot>/odom -> <robot>/base_link over time, and a nav_msgs/OccupancyGrid /map (or "
        "/<robot>/map); 'auto' tells them apart.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    e.add_argument("--mcap", nargs="+", required=True, help="the dataset MCAP of each run")
    e.add_argument("--run-dir", nargs="+", required=True, help="each run's folder (with --external: written)")
    e.add_argument("--out", nargs="+", required=True, help="each evaluation JSON")
    e.add_argument("--log", nargs="+", help="each call's log (required for several)")
    e.add_argument("--external", metavar="FOLDER", help="an outside system's results for this run, to import")
    e.add_argument("--format", default="auto", choices=("auto", "tum", "ros2"), help="with --external")
    e.add_argument(
        "--frame",
        default="per_robot",
        choices=("per_robot", "common"),
        help="with --external: each robot in its own frame, or all in one (a merged team)",
    )
    e.add_argument("--method", default="external", help="with --external: the method's name in the run")
    e.add_argument("--seed", type=int, default=1, help="with --external: the run's seed")
    e.set_defaults(func=cmd_evaluate)
    w = sub.add_parser(
        "write-external",
        help="write a run's results as an outside system would (the worked example of external methods)",
    )
    w.add_argument("--format", required=True, choices=("ros2", "tum"))
    w.add_argument("--mcap", required=True, help="the run's dataset MCAP (its odometry goes into /tf)")
    w.add_argument("--run-dir", required=True)
    w.add_argument("--out", required=True, help="the folder to write (replaced whole)")
    w.set_defaults(func=cmd_write_external)
    rp = sub.add_parser("report", help="statistics, claims, figures and the report")
    rp.add_argument("--results", required=True)
    rp.add_argument("--comparisons", default="[]")
    rp.add_argument("--out", required=True)
    rp.add_argument("--variants", default="{}", help="JSON: the variants of a sensitivity study")
    rp.add_argument("--sensitivity", action="append", help="sensitivity.json of a study to show (repeatable)")
    rp.add_argument("--code", default="{}", help="JSON: digests of the stages' code, to tell a stale study")
    rp.add_argument(
        "--sensitivity-expected",
        action="store_true",
        help="give the report a sensitivity section even when no study is shown (it says the study was not run)",
    )
    rp.add_argument("--sensitivity-duration", help="the measured duration of `make sensitivity`, said beside it")
    rp.add_argument("evaluations", nargs="*")
    rp.set_defaults(func=cmd_report)
    df = sub.add_parser("diff", help="compare a fresh metrics.json with the baseline")
    df.add_argument("--baseline", default="reports/baseline/metrics.json")
    df.add_argument("fresh")
    df.add_argument("--verbose", action="store_true", help="list the changes within tolerance too")
    df.set_defaults(func=cmd_diff)
    d = sub.add_parser("download", help="fetch missing real data sets and verify checksums")
    d.add_argument("datasets", nargs="*")
    d.add_argument("--data-root")
    d.set_defaults(func=cmd_download)
    from mrslam.pipelines import export_stage

    export_stage.add_parser(sub)
    ls = sub.add_parser("list", help="list the registry and what the data root holds")
    ls.add_argument("--data-root")
    ls.set_defaults(func=cmd_list)
    return p


def _drop_stdout() -> None:
    """After the reader of stdout went away (`mrslam list | head`): stdout
    to /dev/null, so that the flush at exit does not fail again."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    os.close(devnull)


# the commands a workflow's jobs run, which hold its results folder while they do
STAGES = ("convert", "simulate", "summary", "run", "evaluate", "write-external", "report")


def _stop(signum, _frame):
    # as an exception, so that the writers' `finally` removes their temporaries
    raise SystemExit(128 + signum)


def _join_workflow(argv: list[str]) -> None:
    from mrslam.pipelines import results_lock

    if results_lock.join_workflow(shlex.join(["python", "-m", "mrslam.pipelines.cli", *argv])):
        signal.signal(signal.SIGTERM, _stop)


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    status = _guarded(lambda: configure_logging(args.log_verbose, args.log_quiet))
    if status:
        return status
    if args.command in STAGES:
        status = _guarded(lambda: _join_workflow(sys.argv[1:] if argv is None else list(argv)))
        if status:
            return status
    try:
        status = _guarded(lambda: args.func(args))
        # a closed pipe shows here rather than in the flush at exit
        sys.stdout.flush()
    except BrokenPipeError:
        _drop_stdout()
        return 0
    return status


if __name__ == "__main__":
    sys.exit(main())
