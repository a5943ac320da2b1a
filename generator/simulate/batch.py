"""gen-rp simulate --batch FILE.csv: one run per row of FILE (batch_file.py), for
Monte-Carlo studies.  The runs share the command's robot, --dt, --duration, --u, --method,
--real and stops (the stops follow a row's L); each is the run `gen-rp simulate` makes
from the same start and numbers, by the same C model (its numbers set per run through
P_params), so its rows are the same text as that command's CSV.

Written through files.write_paths (every file or none): one long table, the column run
first, then the columns of the single run's CSV (--csv, default out/batch_<name>.csv), or
with --split one such CSV per run (<stem>_<run>.csv beside --csv); and the summary
(--summary, default <stem>_summary.csv): per run its status, the time and state of its
last row, its contacts and releases, whether it hit a stop and which coordinates a stop
holds at the end.  A run that fails (RK4 blow-up, I singular, chatter) ends at its last
whole block of rows; the others go on; the files are written and the exit status is 1.
"""
from __future__ import annotations

import csv as csvlib
import io
import sys
import time
from pathlib import Path

import numpy as np

from ..console import out_file
from ..description import DescriptionError
from ..files import FileError, write_paths
from ..stops import SimError
from . import derived, engine, outputs, trace
from .batch_file import read_runs
from .contacts import held


def add_options(p):
    p.add_argument("--batch", type=Path, metavar="FILE.csv", help="many runs in one command: one "
                   "per row of FILE (columns run, the coordinates q1,..,l1,.., their rates dq1,.., "
                   "the numbers L1, mu1, J1xx, gx, ..; docs/simulation.md); a long table to --csv "
                   "and a summary, no plot; exit 1 if a run failed (the files written, the "
                   "summary says which)")
    p.add_argument("--split", action="store_true", help="--batch: one CSV per run, <csv stem>_<run>.csv, "
                   "instead of the long table")
    p.add_argument("--summary", type=out_file, help="--batch: the per-run summary (default "
                   "<csv stem>_summary.csv)")


def refuse(args, parser):
    """Options that need --batch, or do not go with it: parser.error (2)."""
    if args.batch is None:
        if args.split or args.summary is not None:
            parser.error("--split and --summary are for --batch")
        return
    for opt, value in (("--png", args.png), ("--animate", args.animate)):
        if value is not None:
            parser.error(f"{opt} is not for --batch (a batch writes tables: its CSV and summary)")


def _paths(args, parser, robot, runs):
    table = args.csv or Path("out") / f"batch_{robot.name}.csv"
    summary = args.summary or table.with_name(f"{table.stem}_summary.csv")
    if args.split:
        tables = {r.label: table.with_name(f"{table.stem}_{r.label}{table.suffix or '.csv'}") for r in runs}
        named = [(f"--split (run {label})", path) for label, path in tables.items()]
    else:
        tables, named = table, [("--csv", table)]
    outputs.check(parser, named + [("--summary", summary)])
    return tables, summary


def main(args, parser, robot, x0, u) -> int:
    """The batch behind cli.main: the file read and checked, then every run, then the files."""
    try:
        runs = read_runs(args.batch, robot, x0, args.real)
    except DescriptionError as exc:
        parser.error(str(exc))
    tables, summary = _paths(args, parser, robot, runs)
    model = engine.model_for(robot, args.real, args.method)  # one model; each run sets its numbers
    results = [dict(label=r.label, error=None) for r in runs]
    started, shown = time.perf_counter(), [0.0]

    def progress(k):
        now = time.perf_counter() - started
        if not args.quiet and now - shown[0] >= 1.0:
            shown[0] = now
            print(f"  run {k + 1} of {len(runs)}, {now:.0f} s so far", file=sys.stderr, flush=True)

    def rows(k, header):  # a generator: run k goes when its file is written
        progress(k)
        yield from _rows(model, runs[k], u, args, results[k], None if args.split else runs[k].label, header)

    if args.split:
        files = {path: rows(k, True) for k, path in enumerate(tables.values())}
    else:
        files = {tables: (chunk for k in range(len(runs)) for chunk in rows(k, k == 0))}

    def summary_text():  # written last: every run is done by then
        yield _summary(robot, results)

    files[summary] = summary_text()
    try:
        write_paths(files)
    except FileError as exc:
        parser.exit(exc.status, f"gen-rp simulate: error: {exc}\n")
    except OSError as exc:
        parser.exit(1, f"gen-rp simulate: error: cannot write {exc.filename or summary}: {exc.strerror}\n")
    failed = [r for r in results if r["error"]]
    if not args.quiet:
        _report(args, robot, results, tables, summary)
    if failed:
        print(f"gen-rp simulate: error: {len(failed)} of {len(runs)} runs failed (first: run "
              f"{failed[0]['label']}: {failed[0]['error']}); {summary} names each", file=sys.stderr)
        return 1
    return 0


def _rows(model, run, u, args, result, label, header):
    """The CSV text of one run (trace.csv_text), its outcome put in result: stats, the
    last row's t and state, the coordinates held there, or the failure."""
    model.params = run.robot.params()  # P_params of this run: its numbers, checked again
    steps, last = engine.plan(args.dt, args.duration)
    stats = engine.new_stats()
    go = engine.adaptive if args.method == "adaptive" else engine.rk4
    blocks = go(run.robot, run.x0, u, args.dt, args.duration, args.real, lower=run.lower,
                upper=run.upper, stats=stats, model=model)
    more = derived.Derived(model, run.robot, run.x0, u, run.lower, run.upper,
                           steps + 1 + (last > 0), plot=False)
    result["stats"] = stats

    def noted():
        try:
            for block in blocks:
                result["t"], result["x"] = float(block[0][-1]), np.array(block[1][-1], float)
                yield block
        except SimError as exc:
            result["error"] = str(exc)
        result["held"] = held(result["x"][None, :], more.lower, more.upper)[0]

    yield from trace.csv_text(run.robot, noted(), None, more.columns, run=label, header=header)


def summary_columns(robot) -> list:
    names = [c.name for c in robot.coords]
    return (["run", "status", "t", "contacts", "releases", "hit_stop", "held"] + names
            + [f"d{n}" for n in names] + ["message"])


def _summary(robot, results) -> str:
    """The summary CSV: one row per run (summary_columns); %.12g numbers as the tables."""
    buf = io.StringIO()
    w = csvlib.writer(buf, lineterminator="\n")
    w.writerow(summary_columns(robot))
    names = [c.name for c in robot.coords]
    for r in results:
        s = r["stats"]
        held_names = ";".join(n for n, h in zip(names, r["held"]) if h)
        w.writerow([r["label"], "failed" if r["error"] else "ok", "%.12g" % r["t"], s["contacts"],
                    s["releases"], "yes" if s["contacts"] else "no", held_names]
                   + ["%.12g" % v for v in r["x"]] + [r["error"] or ""])
    return buf.getvalue()


def _report(args, robot, results, tables, summary):
    steps, last = engine.plan(args.dt, args.duration)
    seconds = sum(r["stats"]["seconds"] for r in results)
    how = (f"{steps + (last > 0)} RK4 steps of {args.dt:g} s" if args.method == "rk4"
           else f"DOP853, output every {args.dt:g} s")
    hit = sum(1 for r in results if r["stats"]["contacts"])
    failed = sum(1 for r in results if r["error"])
    print(f"simulated {len(results)} runs of {robot.name} ({robot.n} links), {args.duration:g} s "
          f"each by {how}")
    print(f"  {'C loop' if args.method == 'rk4' else 'integration'}: {seconds * 1e3:.2f} ms wall "
          f"in all ({seconds * 1e3 / len(results):.3g} ms a run); {hit} runs hit a stop; "
          f"{failed} failed")
    if isinstance(tables, dict):
        first = next(iter(tables.values()))
        print(f"wrote {len(tables)} CSV files, one per run ({first}, ..)")
    else:
        print(f"wrote {tables}")
    print(f"wrote {summary}")
