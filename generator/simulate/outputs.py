"""The output paths of `gen-rp simulate` (--csv, --png, --animate), checked before the run:
a path that cannot name a file is the command line's (exit 2), a folder that may not be
written the environment's (exit 1); nothing is written here."""
from __future__ import annotations

import os
from pathlib import Path

from ..files import FileError, check_output
from . import animate, engine


def _under_a_file(path: Path) -> bool:
    """Some existing parent of path is not a directory."""
    parent = path.parent
    while not parent.exists():
        parent = parent.parent
    return not parent.is_dir()


def _writable(path: Path) -> bool:
    """path could be created or replaced: not a directory, nearest existing parent writable."""
    if path.is_dir():
        return False
    parent = path.parent.resolve()
    while not parent.exists():
        parent = parent.parent
    return parent.is_dir() and os.access(parent, os.W_OK | os.X_OK)


def frame_stride(args):
    """Rows of the trace per frame of --animate, or None without it."""
    return None if args.animate is None else animate.stride(args.dt, args.fps, args.speed)


def paths(args, parser, robot):
    """(csv, png or None, animation or None), each checked: parser.error (2) or parser.exit(1)."""
    csv = args.csv or Path("out") / f"sim_{robot.name}.csv"
    png = None if args.no_plot else (args.png or Path("out") / f"sim_{robot.name}.png")
    anim = args.animate
    if anim is None and (args.fps != animate.FPS or args.speed != 1.0):
        parser.error("--fps and --speed are for --animate")
    if anim is not None:
        steps, last = engine.plan(args.dt, args.duration)
        bad = animate.problem(anim, args.fps, args.speed, args.dt, steps + 1 + (last > 0))
        if bad:
            parser.error(bad)
    check(parser, [("--csv", csv), ("--png", png), ("--animate", anim)])
    return csv, png, anim


def check(parser, named):
    """Each (option, path or None) can be written, no two the same file: else
    parser.error (2: the command line's) or parser.exit(1) (a folder that may not be written)."""
    seen = {}
    for opt, path in named:
        if path is None:
            continue
        if path.resolve() in seen:
            parser.error(f"{seen[path.resolve()]} and {opt} name the same file {path}")
        seen[path.resolve()] = opt
    for opt, path in named:
        if path is None:
            continue
        if not path.exists() and _under_a_file(path):  # a path that cannot name a file: the command line's, 2
            parser.error(f"{opt} {path}: cannot write there (a parent is a file)")
        try:  # a FIFO, socket or folder is refused (2), a device written in place
            check_output(path)
        except FileError as exc:
            parser.exit(exc.status, f"gen-rp simulate: error: {opt} {exc}\n")
        if not (_writable(path) or path.exists()):
            # a folder that may not be written: the environment's, 1 (as gen-rp --out)
            parser.exit(1, f"gen-rp simulate: error: {opt} {path}: cannot write there (permission denied)\n")
