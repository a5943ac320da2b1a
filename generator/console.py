"""Command-line plumbing shared by gen-rp and gen-rp simulate.

Exit statuses (README): 0 success; 2 bad input, nothing written (also a path of the wrong
kind: --out naming a file, --csv naming a folder, an output that is a FIFO, socket, block
device or symlink loop (files.py); and for simulate any output it finds it cannot write
before the run); 1 the environment failed (gen-rp's --out folder cannot be made or
written, no working C compiler, an unwritable GEN_RP_CACHE, a write that failed: disk
full, I/O error) or the simulation failed; 130 interrupted (Ctrl-C). Every failure is
one line on stderr: `<prog>: error: <what>`.
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from .files import FileError

EXIT_ENVIRONMENT = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130  # 128 + SIGINT, as shells report it

NEGATIVE_VALUES = ("A value may start with '-': --alpha -pi/2,0,0 and --alpha=-pi/2,0,0\n"
                   "both work, as do --theta0 -0.5,0,0,... and --u -1,...")


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit 2) and option values that start with '-'.

    argparse reads `--u -1,2` as the option --u without its value followed by an option
    `-1,2` ("expected one argument"); it only lets plain negative numbers such as -1 or
    -0.5 through. Values of options that take one are attached first (`--u=-1,2`)."""

    def error(self, message):
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")

    def parse_args(self, args=None, namespace=None):
        args = sys.argv[1:] if args is None else list(args)
        return super().parse_args(attach_values(self, args), namespace)


def attach_values(parser: argparse.ArgumentParser, argv: list) -> list:
    """`--opt -x` -> `--opt=-x` (and `-o -x` -> `-o-x`) for options that take one value,
    when -x is not itself an option of the parser nor starts with `--`. Stops at `--`."""
    takes_value = {}
    for action in parser._actions:
        if action.option_strings and action.nargs is None and isinstance(action, argparse._StoreAction):
            for opt in action.option_strings:
                takes_value[opt] = True
    known = set(parser._option_string_actions)

    def resolve(opt):
        if opt in takes_value or not opt.startswith("--") or not parser.allow_abbrev:
            return opt
        hits = [o for o in known if o.startswith(opt)]  # argparse's unique-prefix rule
        return hits[0] if len(hits) == 1 else opt

    out, i = [], 0
    while i < len(argv):
        tok = argv[i]
        if tok == "--":
            out += argv[i:]
            break
        opt = resolve(tok) if tok.startswith("-") and "=" not in tok else None
        nxt = argv[i + 1] if i + 1 < len(argv) else None
        if (opt in takes_value and nxt is not None and nxt.startswith("-")
                and not nxt.startswith("--") and nxt.split("=", 1)[0] not in known):
            out.append(f"{opt}={nxt}" if opt.startswith("--") else f"{opt}{nxt}")
            i += 2
            continue
        out.append(tok)
        i += 1
    return out


def out_dir(text: str) -> Path:
    """--out: a folder, existing or to be made; not empty, not an existing file."""
    if not text.strip():
        raise argparse.ArgumentTypeError("an empty path is not a folder (write --out . for this one)")
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} exists and is not a folder")
    return path


def out_file(text: str) -> Path:
    """--csv, --png: a file to write; not empty, not an existing folder."""
    if not text.strip():
        raise argparse.ArgumentTypeError("an empty path is not a file name")
    path = Path(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is a folder, not a file name")
    return path


def file_error(prog: str, exc: FileError) -> int:
    """An output that cannot be written (files.FileError): its line, its status (2 a path
    of a refused kind, 1 a failed write)."""
    return fail(prog, str(exc), exc.status)


def fail(prog: str, message: str, status: int) -> int:
    """Print the one line and return the exit status."""
    print(f"{prog}: error: {' '.join(str(message).split())}", file=sys.stderr)
    return status


def os_error(exc: OSError) -> str:
    """An OSError as one short line: what went wrong and with which path."""
    if isinstance(exc, FileError):
        return str(exc)
    if getattr(exc, "filename", None):
        return f"cannot use {str(exc.filename)!r}: {exc.strerror or exc}"
    return str(exc.strerror or exc)


def quiet_broken_pipe():
    """stdout closed by the reader (`gen-rp ... | head -1`): no second complaint at exit."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass
