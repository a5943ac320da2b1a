"""gen-rp: the command line.

    gen-rp --links 3 | --robot arm.toml [--out DIR] [--prefix NAME] [--real double|float]
           [--alpha A,B,C] [--bake] [--sim] [--casadi] [--casadi-params]
           [--batch-route auto|vector|loop] [--fd-route auto|recursion|solve]
    gen-rp simulate ...                (generator/simulate/cli.py)
    gen-rp compare --links 1..8 ...    (generator/compare/)

Exit statuses and the one-line errors: generator/options.py.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from . import __version__
from .description import MAX_LINKS, DescriptionError, Robot
from .backends.c.printer import NumberError
from .backends.c.batch import BATCH_VECTOR_MAX
from .backends.c.derivatives import FD_RECURSION_MAX
from .ffi import BuildError
from .derive.methods import METHODS, derive_with
from .console import (EXIT_ENVIRONMENT, EXIT_INTERRUPTED, NEGATIVE_VALUES, Parser, fail, file_error,
                      os_error, out_dir, quiet_broken_pipe)
from .options import BATCH_ROUTES, FD_ROUTES, FUNCTIONS, Options, check_prefix
from .pipeline import generate, seed_ops
from .files import FileError, write_files
from .params import check_numbers
from .robot_file import load_robot

PROGRESS_FROM = 6  # links; smaller robots generate in well under a second


def _links(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--links wants a whole number, got {text!r}") from None
    if not 1 <= n <= MAX_LINKS:
        raise argparse.ArgumentTypeError(f"--links must be in 1..{MAX_LINKS}, got {n}")
    return n


def _prefix(text: str) -> str:
    try:
        return check_prefix(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _functions(text: str) -> tuple:
    names = tuple(t.strip() for t in text.split(","))
    unknown = [t for t in names if t not in FUNCTIONS]
    if unknown or not names:
        raise argparse.ArgumentTypeError(f"unknown function {unknown[0] if unknown else text!r}; "
                                         f"choose from {', '.join(FUNCTIONS)}")
    return names


def _parser() -> argparse.ArgumentParser:
    p = Parser(prog="gen-rp", description="Generate C for the equations of motion I(Theta) "
               "Theta'' = Re of an n-link revolute-prismatic arm (recursive Gibbs-Appell).",
               usage="gen-rp --links N | --robot FILE [options]\n       gen-rp simulate [options]\n"
               "       gen-rp compare [options]",
               formatter_class=argparse.RawDescriptionHelpFormatter,
               epilog="subcommands:\n  simulate    run the seed's example (RK4 with joint stops in the "
               "generated C),\n              write a CSV and a plot; see `gen-rp simulate --help`\n"
               "  compare     Gibbs-Appell against Lagrange and Kane: ops, time, agreement;\n"
               "              see `gen-rp compare --help`\n\n"
               + NEGATIVE_VALUES + "\n\nexit status: 0 done, 1 environment failure (cannot write, "
               "no C compiler), 2 bad input,\n130 interrupted; every error is one line on stderr.")
    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument("--links", "-n", type=_links, help=f"the seed's chain of N links (Table 1 "
                       f"numbers), 1..{MAX_LINKS}")
    which.add_argument("--robot", "-r", type=Path, help="a robot file (TOML, see README)")
    p.add_argument("--out", "-o", type=out_dir, help="output directory (default generated/<prefix>)")
    p.add_argument("--prefix", type=_prefix, help="C name prefix (default rp<N>, or the robot's name)")
    p.add_argument("--real", choices=("double", "float"), default="double", help="C real type")
    p.add_argument("--alpha", help="twists alpha_i about x_{i-1}, comma-separated radians "
                   "(e.g. -pi/2,0,0.3); default all 0, the seed's planar arm")
    p.add_argument("--functions", type=_functions, help="comma-separated subset of "
                   f"{','.join(FUNCTIONS)} (default all; what --sim and --casadi need is added)")
    p.add_argument("--method", choices=METHODS, default="gibbs-appell", help="how I and Re are "
                   "derived (default gibbs-appell), for P_mass_matrix, P_rhs, P_dynamics and the "
                   "LDL^T route; the O(n) recursions and the interface are the same either way")
    p.add_argument("--bake", action="store_true", help="fold the description's numbers into the "
                   "code (fewer operations); P_params is then not read and p may be NULL")
    p.add_argument("--sim", action="store_true", help="also write <prefix>_sim.h/.c: the RK4 loop "
                   "with joint stops that `gen-rp simulate` runs")
    p.add_argument("--casadi", action="store_true", help="also write <prefix>_casadi.c: CasADi "
                   "external functions (forward and inverse dynamics, the RK4 step, the tip "
                   "position), each with its jac_ from the analytical derivatives (docs/casadi.md); "
                   "what they call is added to --functions")
    p.add_argument("--casadi-params", action="store_true", help="with --casadi: the numbers of "
                   "P_params as a last input p of each CasADi function (implies --casadi; not with "
                   "--bake)")
    p.add_argument("--batch-route", choices=BATCH_ROUTES, default="auto", help="how the batch "
                   "functions run their states: vector (vectorised across states), loop (a loop of "
                   f"single calls, no extra compile cost) or auto (default: vector up to "
                   f"{BATCH_VECTOR_MAX} coordinates, loop beyond)")
    p.add_argument("--fd-route", choices=FD_ROUTES, default="auto", help="how "
                   "P_forward_dynamics_derivatives is computed: recursion (forward mode through the "
                   "articulated-body recursion: fewer instructions, 3-4x the C), solve (the inverse-dynamics derivatives "
                   f"and an LDL^T solve: compact, O(N^3)) or auto (default: recursion up to "
                   f"{FD_RECURSION_MAX} coordinates, solve beyond)")
    p.add_argument("--quiet", "-q", action="store_true", help="print nothing on success")
    p.add_argument("--version", action="version", version=f"gen-rp {__version__}")
    return p


def main(argv=None) -> int:
    """gen-rp and gen-rp simulate: every failure one line, with the status of options.py."""
    argv = sys.argv[1:] if argv is None else list(argv)
    sub = argv[0] if argv and argv[0] in ("simulate", "compare") else None
    prog = f"gen-rp {sub}" if sub else "gen-rp"
    try:
        if sub == "simulate":
            from .simulate import main as simulate_main
            return simulate_main(argv[1:])
        if sub == "compare":
            from .compare import main as compare_main
            return compare_main(argv[1:])
        return _generate(argv)
    except KeyboardInterrupt:
        return fail(prog, "interrupted", EXIT_INTERRUPTED)
    except BrokenPipeError:
        quiet_broken_pipe()
        return EXIT_ENVIRONMENT
    except OSError as exc:
        return fail(prog, os_error(exc), EXIT_ENVIRONMENT)
    except MemoryError:
        return fail(prog, "out of memory", EXIT_ENVIRONMENT)
    except BuildError as exc:  # no working C compiler, unwritable cache
        return fail(prog, exc, EXIT_ENVIRONMENT)
    except Exception as exc:  # a bug: still one line; GEN_RP_DEBUG=1 shows the traceback
        if os.environ.get("GEN_RP_DEBUG"):
            raise
        return fail(prog, f"internal error ({type(exc).__name__}: {exc}); please report it "
                    "(GEN_RP_DEBUG=1 shows where)", EXIT_ENVIRONMENT)


def _generate(argv) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        if args.robot is not None:
            if args.alpha is not None:
                parser.error("--alpha is for --links; a robot file gives each link's twist")
            robot = load_robot(args.robot)
        else:
            alpha = None if args.alpha is None else tuple(a.strip() for a in args.alpha.split(","))
            robot = Robot(args.links, alpha)
        check_numbers(robot, args.real)  # each number fits --real (also in pipeline.generate)
    except DescriptionError as exc:
        parser.error(str(exc))
    n = robot.n
    prefix = args.prefix or robot.name
    out = args.out or Path("generated") / prefix
    t0 = time.perf_counter()
    show = n >= PROGRESS_FROM and not args.quiet

    def progress(stage):
        if show:
            print(f"  [{time.perf_counter() - t0:6.2f} s] {stage}", file=sys.stderr, flush=True)

    source = ["--robot", args.robot.name] if args.robot is not None else ["--links", str(n)]
    command = " ".join(["gen-rp"] + source + (["--prefix", prefix] if args.prefix else [])
                       + (["--real", args.real] if args.real != "double" else [])
                       + (["--alpha", robot.alpha_text(",")] if args.alpha else [])
                       + (["--method", args.method] if args.method != "gibbs-appell" else [])
                       + (["--functions", ",".join(args.functions)] if args.functions else [])
                       + (["--bake"] if args.bake else []) + (["--sim"] if args.sim else [])
                       + (["--casadi"] if args.casadi and not args.casadi_params else [])
                       + (["--casadi-params"] if args.casadi_params else [])
                       + (["--batch-route", args.batch_route] if args.batch_route != "auto" else [])
                       + (["--fd-route", args.fd_route] if args.fd_route != "auto" else []))
    if args.casadi_params and args.bake:
        parser.error("--casadi-params passes P_params at run time, which --bake folds into the code")
    options = Options(prefix=prefix, real=args.real, bake=args.bake, sim=args.sim,
                      casadi=args.casadi or args.casadi_params, casadi_params=args.casadi_params,
                      batch_route=args.batch_route, fd_route=args.fd_route, command=command,
                      **({"functions": args.functions} if args.functions else {}))
    derivation = None if args.method == "gibbs-appell" else derive_with(robot, args.method, progress)
    try:
        gen = generate(robot, options, derivation=derivation, progress=progress)
    except NumberError as exc:  # e.g. 1e300 with --real float, or overflowing with --bake
        parser.error(f"{exc}: the description's numbers do not fit --real {args.real}"
                     + (" once folded by --bake" if args.bake else ""))
    files = dict(gen.files)
    progress("writing files")
    try:
        paths = write_files(files, out)
    except FileError as exc:  # an output of a refused kind (2), a failed write (1)
        return file_error("gen-rp", exc)
    except OSError as exc:
        parser.exit(1, f"gen-rp: error: cannot write to {out}: {exc.strerror}\n")
    if not args.quiet:
        pair = [gen.ops[f"{prefix}_{f}"] for f in ("mass_matrix", "rhs") if f"{prefix}_{f}" in gen.ops]
        for path in paths:
            print(f"wrote {path}")
        print(f"  Theta = [{', '.join(c.name for c in robot.coords)}]")
        for name, count in gen.ops.items():
            print(f"  {name}: {count}")
        if len(pair) == 2:
            print(f"  arithmetic of mass_matrix + rhs: {(pair[0] + pair[1]).arithmetic} "
                  f"(the seed's algorithm: {seed_ops(n)})")
        print(f"  {time.perf_counter() - t0:.2f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
