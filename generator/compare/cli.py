"""gen-rp compare's command line: the options, the run, the files it writes."""
from __future__ import annotations

import argparse
import datetime
import math
import os
import shlex
import sys
import time
from pathlib import Path

from ..console import EXIT_BAD_INPUT, EXIT_ENVIRONMENT, Parser, out_dir, out_file
from ..derive.methods import METHODS
from ..description import MAX_LINKS, DescriptionError, angle_text, angle_value
from . import report
from .worker import TIMING_RUNS, compare

DEFAULT_OUT = Path("out") / "compare"
DEFAULT_BUDGET = 120.0
FULL_LINKS, FULL_BUDGET = "1..8", 300  # the full table of docs/compare.md


def parse_links(text: str) -> list:
    """'1..8' -> [1..8]; '2,4,6' -> [2, 4, 6]; '1..3,6' -> [1, 2, 3, 6] (sorted, once each)."""
    out = set()
    for part in text.split(","):
        part = part.strip()
        lo, sep, hi = part.partition("..")
        try:
            a, b = int(lo), int(hi if sep else lo)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"--links wants whole numbers, a range 1..8 or a list 2,4,6; got {text!r}") from None
        if not (1 <= a <= b <= MAX_LINKS):
            raise argparse.ArgumentTypeError(f"--links must lie in 1..{MAX_LINKS} with ranges low..high, "
                                             f"got {part!r}")
        out.update(range(a, b + 1))
    return sorted(out)


def _methods(text: str) -> list:
    names = [m.strip() for m in text.split(",") if m.strip()]
    bad = [m for m in names if m not in METHODS]
    if bad or not names:
        raise argparse.ArgumentTypeError(f"--methods takes a list of {', '.join(METHODS)}; got {text!r}")
    # Gibbs-Appell first: the reference of the agreement columns
    return ["gibbs-appell"] + [m for m in METHODS[1:] if m in names]


def _positive(kind):
    def parse(text):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"wants a positive number, got {text!r}") from None
        if not (v > 0 and math.isfinite(v)):
            raise argparse.ArgumentTypeError(f"wants a positive number, got {text!r}")
        return v
    return parse


def _twist(text: str) -> str:
    try:
        return angle_text(angle_value(text))
    except DescriptionError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _markdown(text: str) -> Path:
    """--markdown: an existing Markdown file with one compare block."""
    path = out_file(text)
    try:
        report.check_block(path.read_text(encoding="utf-8"), text)
    except FileNotFoundError:
        raise argparse.ArgumentTypeError(f"{text!r} does not exist (it needs a block "
                                         f"{report.BEGIN} ... {report.END})") from None
    except (OSError, UnicodeDecodeError) as exc:
        reason = getattr(exc, "strerror", None) or exc
        raise argparse.ArgumentTypeError(f"cannot read {text!r}: {reason}") from None
    except report.BlockError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return path


def _parser() -> argparse.ArgumentParser:
    p = Parser(prog="gen-rp compare", description="Derive the seed's chain by Gibbs-Appell, "
               "Lagrange and Kane; generate, compile and time the C of each; compare.",
               epilog="Writes OUT/compare.{csv,txt,md,png} atomically and the C of each method under "
               "OUT/<method>/rp<n>/. exit status: 0 done (also with rows over budget), 1 environment "
               "failure (cannot write), 2 bad input; every error is one line on stderr.")
    p.add_argument("--links", "-n", type=parse_links, required=True,
                   help="numbers of links: a range 1..8, a list 2,4,6, or both 1..3,6")
    p.add_argument("--methods", type=_methods, default=list(METHODS),
                   help=f"comma-separated, of {', '.join(METHODS)} (default all; "
                   "gibbs-appell always runs, as the reference)")
    p.add_argument("--budget", type=_positive(float), default=DEFAULT_BUDGET,
                   help=f"seconds per method and n, derivation to timing (default {DEFAULT_BUDGET:g})")
    p.add_argument("--out", "-o", type=out_dir, default=DEFAULT_OUT,
                   help=f"output directory (default {DEFAULT_OUT})")
    p.add_argument("--twist", type=_twist, default="0",
                   help="twist alpha_i of every joint, e.g. pi/2 or 0.4 (default 0, the planar chain)")
    p.add_argument("--states", type=_positive(int), default=100, help="random states for the agreement")
    p.add_argument("--repeat", type=_positive(int), default=TIMING_RUNS,
                   help=f"runs of the timing harness, the least kept (default {TIMING_RUNS})")
    p.add_argument("--exact-up-to", type=int, default=3, metavar="N",
                   help="check the difference symbolically for n <= N (default 3)")
    p.add_argument("--markdown", type=_markdown, metavar="FILE",
                   help=f"also rewrite the table between {report.BEGIN} and {report.END} in FILE "
                   "(e.g. docs/compare.md), with the command, date and CPU of the run")
    return p


def _fail(message: str, status: int):
    print(f"gen-rp compare: error: {message}", file=sys.stderr)
    sys.exit(status)


def _markdown_update(args, argv, rows, machine_text: str, load: float):
    """FILE with its compare block replaced by this run's: (name, text)."""
    path = args.markdown
    try:
        text = path.read_text(encoding="utf-8")  # again: it may have been edited during the run
    except (OSError, UnicodeDecodeError) as exc:
        _fail(f"cannot read {str(path)!r}: {getattr(exc, 'strerror', None) or exc}", EXIT_ENVIRONMENT)
    twist = [] if args.twist == "0" else ["--twist", args.twist]
    full = shlex.join(["gen-rp", "compare", "--links", FULL_LINKS, "--budget", str(FULL_BUDGET),
                       *twist, "--markdown", str(path)])
    block = report.block_text(rows, command=shlex.join(["gen-rp", "compare", *argv]),
                              date=datetime.date.today().isoformat(), cpu=report.cpu_model(),
                              load=load, twist=args.twist, machine_text=machine_text, full_command=full)
    try:
        return report.replace_block(text, block, str(path))
    except report.BlockError as exc:
        _fail(str(exc), EXIT_BAD_INPUT)


def _write(files: dict, folder: Path, shown: Path) -> list:
    """files.write_files, a failure one line with exit status 1."""
    from ..files import write_files

    try:
        return write_files(files, folder)
    except OSError as exc:
        _fail(f"cannot write to {shown}: {exc.strerror or exc}", EXIT_ENVIRONMENT)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = _parser()
    args = parser.parse_args(argv)
    if args.exact_up_to < 0:
        parser.error("--exact-up-to must not be negative")
    out = args.out
    try:
        out.mkdir(parents=True, exist_ok=True)
        if not os.access(out, os.W_OK):
            raise PermissionError(13, "Permission denied")
    except OSError as exc:
        _fail(f"cannot write to {out}: {exc.strerror}", EXIT_ENVIRONMENT)
    t0, load = time.perf_counter(), os.getloadavg()[0]

    def say(text):
        print(f"[{time.perf_counter() - t0:7.1f} s] {text}", file=sys.stderr, flush=True)

    say(f"comparing {', '.join(args.methods)} for n = {', '.join(map(str, args.links))}; "
        f"budget {args.budget:g} s per method and n; twist {args.twist}")
    rows = compare(args.links, args.methods, args.budget, out, args.twist, args.states,
                   args.exact_up_to, args.repeat, say)
    machine_text = report.machine()
    summary = report.summary_text(rows, args.twist, machine_text)
    files = {"compare.csv": report.csv_text(rows), "compare.txt": summary,
             "compare.md": report.markdown_text(rows, args.twist, machine_text),
             "compare.png": report.plot_png(rows)}
    page = _markdown_update(args, argv, rows, machine_text, load) if args.markdown else None
    paths = _write(files, out, out)
    if page is not None:
        paths += _write({args.markdown.name: page}, args.markdown.parent, args.markdown)
    print(summary, end="")
    for p in paths:
        print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
