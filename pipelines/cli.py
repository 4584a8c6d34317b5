"""Command-line entry points of the workflow stages (`python -m
mrslam.pipelines.cli ...`, or `mrslam ...` once installed).

Every expected error (a DataError: a bad input file, configuration or
option) ends the command with status 2 and one line `error: <file or
option>: <problem>` on stderr; a traceback means a bug.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from mrslam.datasets import registry
from mrslam.datasets.errors import ConfigError, DataError


def _log(msg: str) -> None:
    print(f"[mrslam {time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)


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


def cmd_convert(args) -> None:
    from mrslam.datasets.convert import build
    from mrslam.datasets.mcap_io import write_dataset

    entry, _ = _entry(args)
    root = registry.resolve_data_root(args.data_root)
    what = _which(entry, args.realisation)
    _log(f"{what}: reading {entry.format} input" + (f" from {args.raw}" if entry.simulated else f" from {root}"))
    t0 = time.perf_counter()
    ds = build(entry, root, Path(args.raw) if args.raw else None, realisation=args.realisation)
    _log(f"{what}: {len(ds.robots)} robots read in {time.perf_counter() - t0:.1f} s; writing {args.out}")
    write_dataset(args.out, ds)
    _log(f"{what}: done in {time.perf_counter() - t0:.1f} s")


def cmd_simulate(args) -> None:
    from mrslam.datasets.simulator import generate

    entry, variation = _entry(args)
    if not entry.simulated:
        raise DataError(entry.folder / "dataset.yaml", "not a simulated dataset (no 'simulate' key)")
    seed = entry.data_seed(args.realisation)
    _log(f"{_which(entry, args.realisation)}: simulating scenario {entry.simulate} (seed {seed})")
    t0 = time.perf_counter()
    files = generate(entry.folder, Path(args.out), seed=seed, variation=variation)
    _log(f"{entry.name}: wrote {len(files)} raw files in {time.perf_counter() - t0:.1f} s")


def cmd_summary(args) -> None:
    from mrslam.datasets.atomic import write_text
    from mrslam.reports.conversion_summary import summary_table

    table = summary_table([Path(p) for p in args.mcap], skipped=args.skipped or [])
    write_text(args.out, table)
    print(table)


def cmd_run(args) -> None:
    from mrslam.pipelines.run_stage import run

    cfg = _json_option("--method-config", args.method_config, dict, "a JSON object {module, params}")
    if not isinstance(cfg.get("params", {}), dict):
        raise ConfigError("--method-config", f"key 'params': expected a JSON object, got {cfg['params']!r}")
    # nothing is logged before the run, so that a failure is the one line on stderr
    info = run(Path(args.mcap), args.method, cfg, args.seed, Path(args.out_dir))
    what = f"{args.method} (seed {args.seed}) on {args.mcap}"
    if info["status"] == "ok":
        _log(f"{what}: {info['timing']['total_s']:.2f} s, peak RSS {info['memory']['peak_rss_mb']:.0f} MB")
    else:
        _log(f"{what}: not applicable: {info['reason']}")


def cmd_evaluate(args) -> None:
    from mrslam.pipelines.evaluate_stage import evaluate, write

    out = evaluate(Path(args.mcap), Path(args.run_dir))
    write(out, Path(args.out))
    shown = {k: v for k, v in out["metrics"].items() if k in ("team_ape_rmse", "ape_rmse")}
    _log(f"evaluated {args.run_dir}: {shown or out['status']}")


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
    res = build_report(Path(args.results), evals, comparisons, Path(args.out), variants=variants, studies=studies,
                       code=code)
    for c in res["claims"]:
        _log(f"claim {c['id']}: {c['overall']['verdict']} ({c['overall']['reason']})")
        for row in c["datasets"]:
            _log(f"  on {row['dataset']}: {row['verdict']} ({row['reason']})")
    _log(f"report written to {args.out}/report.md and report.html")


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
        print(f"error: {exc}", file=sys.stderr)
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
        _log(f"{name}: {len(fetched)} file(s) fetched, all checksums match ({root})")


def cmd_list(args) -> None:
    root = registry.resolve_data_root(args.data_root)
    for name in registry.list_datasets():
        entry = registry.load_entry(name)
        state = "simulated" if entry.simulated else ("available" if registry.is_available(entry, root) else "missing")
        print(f"{name:16s} {entry.format:13s} {entry.robots} robot(s)  {state:9s}  {entry.description}")


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="mrslam", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    c = sub.add_parser("convert", help="convert one dataset to canonical MCAP")
    c.add_argument("--dataset", required=True)
    c.add_argument("--out", required=True)
    c.add_argument("--raw", help="folder of generated raw files (simulated datasets)")
    c.add_argument("--data-root")
    s = sub.add_parser("simulate", help="generate the raw files of a simulated dataset")
    s.add_argument("--dataset", required=True)
    s.add_argument("--out", required=True)
    for stage in (c, s):
        stage.add_argument("--realisation", type=int, default=1,
                           help="data realisation k >= 1 (synthetic noise drawn from the dataset's seed + k - 1)")
        stage.add_argument("--variant", help="JSON {name, detector_noise, detector_off_before_s}: a generated variant")
    c.set_defaults(func=cmd_convert)
    s.set_defaults(func=cmd_simulate)
    m = sub.add_parser("summary", help="table of robots, messages per topic and duration")
    m.add_argument("--out", required=True)
    m.add_argument("--skipped", nargs="*", help="datasets skipped because their files are missing")
    m.add_argument("mcap", nargs="*")
    m.set_defaults(func=cmd_summary)
    r = sub.add_parser("run", help="run one method on one dataset with one seed")
    r.add_argument("--method", required=True)
    r.add_argument("--method-config", required=True, help="JSON: {module, params}")
    r.add_argument("--seed", type=int, required=True)
    r.add_argument("--mcap", required=True)
    r.add_argument("--out-dir", required=True)
    r.set_defaults(func=cmd_run)
    e = sub.add_parser("evaluate", help="metrics of one run against ground truth")
    e.add_argument("--mcap", required=True)
    e.add_argument("--run-dir", required=True)
    e.add_argument("--out", required=True)
    e.set_defaults(func=cmd_evaluate)
    rp = sub.add_parser("report", help="statistics, claims, figures and the report")
    rp.add_argument("--results", required=True)
    rp.add_argument("--comparisons", default="[]")
    rp.add_argument("--out", required=True)
    rp.add_argument("--variants", default="{}", help="JSON: the variants of a sensitivity study")
    rp.add_argument("--sensitivity", action="append", help="sensitivity.json of a study to show (repeatable)")
    rp.add_argument("--code", default="{}", help="JSON: digests of the stages' code, to tell a stale study")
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
    ls = sub.add_parser("list", help="list the registry and what the data root holds")
    ls.add_argument("--data-root")
    ls.set_defaults(func=cmd_list)
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        args.func(args)
    except DataError as exc:
        # one line, whatever a quoted library message holds
        print("error: " + " ".join(str(exc).splitlines()), file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
