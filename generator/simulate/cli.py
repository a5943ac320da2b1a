"""gen-rp simulate: the seed's section 7 run in C (RK4 with joint stops), CSV and plots.

    gen-rp simulate --links 3 [--duration 1.5] [--dt 1e-3] [--u 1,...] [--theta0 ...] ...
    gen-rp simulate --links 3 --batch runs.csv [--split] [--summary FILE]   (batch.py)

The options make a Robot (its numbers through the description's own rule, its stops
through stops.check_stops), the engine runs it block by block, and the CSV is streamed
to its file as the run goes (the plot from a bounded summary), both through
files.write_paths: every file or none (--animate too).

Exit status: 0 done (CSV, PNG unless --no-plot, the --animate file: all replaced); 2 bad
input that the command line can fix (an option, a robot file, a stop, an output path that
cannot name a file: empty, a folder, under a file, two outputs the same; an --animate
file not .gif or .mp4, an .mp4 without ffmpeg), nothing run or written;
1 the environment (no C compiler, an unwritable GEN_RP_CACHE, an output folder that may
not be written, a write that fails) or the run (a line naming t and why), nothing
replaced; 130 interrupted.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..console import NEGATIVE_VALUES, Parser, out_file
from ..description import MAX_LINKS, PARAMETERS, DescriptionError, Robot
from ..files import FileError, write_paths
from ..params import check_numbers, check_params
from ..stops import SimError, check_stops
from . import animate, batch, derived, engine, outputs, plots, trace

SEED_MATLAB_SECONDS = 38.23  # seed section 7: 1.5 s simulated on a Core 2 Duo E7500
EPILOG = (NEGATIVE_VALUES + ". Exit status: 0 done; 2 bad input that the command line can fix "
          "(an option, a robot file or its stops, an output path that cannot name a file), nothing "
          "run or written; 1 the environment (no C compiler, an unwritable GEN_RP_CACHE, an output "
          "folder that may not be written, a write that failed) or the run failed, nothing "
          "replaced; 130 interrupted. Every error is one line.")


def _floats(text: str):
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None
    if not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"numbers must be finite, got {text!r}")
    return values


def _parser():
    p = Parser(prog="gen-rp simulate", description="Integrate I Theta'' = Re with constant inputs "
               "by fixed-step RK4 in the generated C, keeping 0 <= l_i <= L_i (inelastic stops).",
               epilog=EPILOG)
    which = p.add_mutually_exclusive_group()
    which.add_argument("--links", "-n", type=int, help="the seed's chain of N links (default 3, "
                       "the seed's arm)")
    which.add_argument("--robot", "-r", type=Path, help="a robot file (TOML, README): its numbers, "
                       "stops and name")
    p.add_argument("--alpha", help="with --links: twists alpha_i, comma-separated radians "
                   "(0,pi/2,-0.3)")
    p.add_argument("--duration", type=float, default=1.5, help="simulated time, s (default 1.5; "
                   f"at most {engine.MAX_STEPS} steps of dt)")
    p.add_argument("--dt", type=float, default=1e-3, help="RK4 step and output interval, s "
                   "(default 1e-3; at most --duration)")
    p.add_argument("--u", type=_floats, help="constant [tau_1..tau_n, F_1..F_n] (N m, N), "
                   "e.g. -1,0.5,...; one value for all; default 1 (the seed's)")
    p.add_argument("--theta0", type=_floats, help="initial [q (rad), l (m)], e.g. -0.5,0,...; "
                   "default the seed's state for n = 3, else q = 0, l = L/4")
    p.add_argument("--dtheta0", type=_floats, help="initial rates; default 0")
    for prm in PARAMETERS:  # one option per field of P_params, from the table
        how = ("one value, or 6 per link (xx,xy,xz,yy,yz,zz) or 6 for all" if prm.shape == (3, 3)
               else "one value for all or one per link" if prm.per_link else "three values")
        p.add_argument(f"--{prm.name.replace('_', '-')}", dest=f"param_{prm.name}", type=_floats,
                       help=f"{prm.meaning}, {prm.unit} ({how}); default the robot's")
    p.add_argument("--method", choices=("rk4", "adaptive"), default="rk4",
                   help="rk4: fixed step in C (default); adaptive: scipy DOP853 over the C "
                   "dynamics with the stops as located events, output every dt")
    p.add_argument("--real", choices=("double", "float"), default="double")
    p.add_argument("--csv", type=out_file, help="CSV of t, Theta, Theta', the tip, T, V, T+V, W "
                   "(default out/sim_<name>.csv)")
    p.add_argument("--png", type=out_file, help="plot of the six panels (default out/sim_<name>.png)")
    p.add_argument("--no-plot", action="store_true", help="write no PNG")
    p.add_argument("--animate", type=out_file, metavar="FILE", help="also draw the arm moving: "
                   "FILE.gif, or FILE.mp4 where ffmpeg is on PATH")
    p.add_argument("--fps", type=float, default=animate.FPS, help=f"--animate: frames per second "
                   f"of video (default {animate.FPS:g}; a frame every --speed / --fps s of the run)")
    p.add_argument("--speed", type=float, default=1.0, help="--animate: simulated seconds per "
                   "second of video (default 1)")
    batch.add_options(p)
    p.add_argument("--quiet", "-q", action="store_true")
    return p


def _sized(parser, name, values, count, default):
    if values is None:
        return np.array(default, float)
    if len(values) == 1:
        return np.full(count, values[0])
    if len(values) != count:
        parser.error(f"--{name} needs {count} values (or one for all), got {len(values)}")
    return np.array(values, float)


def _robot(args, parser) -> Robot:
    from ..robot_file import load_robot

    try:
        if args.robot is not None:
            if args.alpha is not None:
                parser.error("--alpha is for --links; a robot file gives each link's twist")
            return load_robot(args.robot)
        n = 3 if args.links is None else args.links
        if not 1 <= n <= MAX_LINKS:
            parser.error(f"--links must be in 1..{MAX_LINKS}, got {n}")
        alpha = None if args.alpha is None else tuple(a.strip() for a in args.alpha.split(","))
        return Robot(n, alpha)
    except DescriptionError as exc:
        parser.error(str(exc))


def _param_option(parser, prm, values, n):
    """An option's numbers in the shape of the table's field: per link, or the global."""
    flag = f"--{prm.name.replace('_', '-')}"
    if prm.shape == (3, 3):
        if len(values) == 1:
            return [np.eye(3) * values[0]] * n
        if len(values) in (6, 6 * n):
            six = np.reshape(values, (-1, 6))
            out = [np.array([[a, b, c], [b, d, e], [c, e, f]]) for a, b, c, d, e, f in six]
            return out if len(out) == n else out * n
        parser.error(f"{flag} takes 1, 6 or {6 * n} values, got {len(values)}")
    if not prm.per_link:
        if len(values) != 3:
            parser.error(f"{flag} needs 3 values, got {len(values)}")
        return tuple(values)
    return list(_sized(parser, prm.name.replace("_", "-"), values, n, None))


def with_options(robot: Robot, args, parser) -> Robot:
    """The robot with the numbers of its options (--L, --mu, --J, --gravity, --tip-mass),
    each checked by the description's own rule, as a robot file's are."""
    for prm in PARAMETERS:
        values = getattr(args, f"param_{prm.name}")
        if values is None:
            continue
        flag = f"--{prm.name.replace('_', '-')}"
        if prm.name == "tip_mass" and not robot.payload:
            parser.error("--tip-mass needs a robot with payloads (a robot file with tip_mass)")
        new = _param_option(parser, prm, values, robot.n)
        try:
            if prm.per_link:
                links = []
                for i, (link, v) in enumerate(zip(robot.links, new)):
                    try:
                        links.append(replace(link, **{prm.name: v.tolist() if prm.shape else float(v)}))
                    except DescriptionError as exc:
                        raise DescriptionError(f"link {i + 1}: {exc}") from None
                gravity = robot.gravity_value
            else:
                links, gravity = robot.links, new
            robot = Robot(links=links, gravity=gravity, name=robot.name, source=robot.source,
                          payload=robot.payload)
        except DescriptionError as exc:
            parser.error(f"{flag}: {exc}")
    return robot


def setup(args, parser):
    """(robot, x0, u, lower, upper, seed) from the options (seed: the seed's arm, whatever
    its numbers); one-line errors, exit 2."""
    robot = _robot(args, parser)
    seed = robot.seed_chain and robot.n == 3  # the seed's arm, whatever numbers the options give
    for name in ("dt", "duration"):
        v = getattr(args, name)
        if not (v > 0 and math.isfinite(v)):
            parser.error(f"--{name} must be a positive number of seconds, got {v}")
    if args.dt > args.duration:
        parser.error(f"--dt {args.dt:g} s is longer than --duration {args.duration:g} s")
    if engine.plan(args.dt, args.duration)[0] > engine.MAX_STEPS:
        parser.error(f"--duration / --dt asks for more than {engine.MAX_STEPS} steps "
                     f"({args.duration:g} s / {args.dt:g} s); use a larger --dt")
    robot = with_options(robot, args, parser)
    try:  # params.py's one validation: the options' numbers, then every number for --real
        if any(getattr(args, f"param_{prm.name}") is not None for prm in PARAMETERS):
            check_params(robot.params(), robot, real=args.real, where="options")
        check_numbers(robot, args.real)
    except DescriptionError as exc:
        parser.error(str(exc))
    try:
        lower, upper = check_stops(robot)  # the extension stops follow --L
    except DescriptionError as exc:
        where = f"{robot.source}: " if robot.source else ""
        parser.error(where + str(exc) + (" (with --L)" if args.param_L is not None else ""))
    N = robot.ndof
    theta0 = _sized(parser, "theta0", args.theta0, N, default_state(robot, lower, upper, seed))
    outside = [c.name for c, v, lo, hi in zip(robot.coords, theta0, lower, upper) if not lo <= v <= hi]
    if outside:
        parser.error(f"--theta0: {', '.join(outside)} outside its stops "
                     "(extensions default to [0, L_i])")
    dtheta0 = _sized(parser, "dtheta0", args.dtheta0, N, [0.0] * N)
    u = _sized(parser, "u", args.u, N, [1.0] * N)
    return robot, np.r_[theta0, dtheta0], u, lower, upper, seed


def default_state(robot: Robot, lower, upper, seed=None):
    """The seed's initial state for its 3-link arm (seed: made from it; default: the robot
    is the seed's chain); otherwise q = 0 (within its stops) and each extension a quarter
    of the way into its stops."""
    if (robot.seed_chain and robot.n == 3) if seed is None else seed:
        return [0.0, 0.0, math.pi / 2, 0.4, 0.25, 0.25]
    out = []
    for c, lo, hi in zip(robot.coords, lower, upper):
        out.append(float(np.clip(0.0, lo, hi)) if c.kind == "q" else lo + (hi - lo) / 4)
    return out


def main(argv=None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    batch.refuse(args, parser)
    robot, x0, u, lower, upper, seed = setup(args, parser)
    if args.batch is not None:
        return batch.main(args, parser, robot, x0, u)
    csv, png, anim = outputs.paths(args, parser, robot)
    t_start, shown = time.perf_counter(), [0.0]

    def progress(t, total):  # at most once a second, from a second on
        now = time.perf_counter() - t_start
        if not args.quiet and t < total and now - shown[0] >= 1.0:
            shown[0] = now
            print(f"  t = {t:.6g} of {total:g} s ({100 * t / total:.0f} %), {now:.0f} s so far",
                  file=sys.stderr, flush=True)

    stats = engine.new_stats()
    run = engine.adaptive if args.method == "adaptive" else engine.rk4
    steps, last = engine.plan(args.dt, args.duration)
    # the model is built here, before any file is opened; the run goes as the CSV is written
    model = engine.model_for(robot, args.real, args.method)
    blocks = run(robot, x0, u, args.dt, args.duration, args.real, lower=lower, upper=upper,
                 progress=progress, stats=stats, model=model)
    more = derived.Derived(model, robot, x0, u, lower, upper, steps + 1 + (last > 0),
                           plot=png is not None, frame_stride=outputs.frame_stride(args))
    ends = []

    def noted():
        for block in blocks:
            ends[:] = [block[0][-1]]
            yield block
            del block  # not held while the next block is made

    def drawn():  # write_paths takes the files in order: the CSV, so the run, is whole by now
        yield plots.png(more, robot, args.dt)

    def moving(fh):
        fps = args.speed / (more.frames.stride * args.dt)  # frames are whole rows apart
        animate.render(fh, anim, model, robot, more.frames.rows(), fps, args.speed, args.quiet)

    files = {csv: trace.csv_text(robot, noted(), more, more.columns)}
    if png is not None:
        files[png] = drawn()
    if anim is not None:
        files[anim] = moving
    try:
        write_paths(files)
    except SimError as exc:
        parser.exit(1, f"gen-rp simulate: error: {exc}\n")
    except FileError as exc:  # a refused kind of output (2) or a failed write (1)
        parser.exit(exc.status, f"gen-rp simulate: error: {exc}\n")
    except OSError as exc:
        parser.exit(1, f"gen-rp simulate: error: cannot write {exc.filename or csv}: {exc.strerror}\n")
    if not args.quiet:
        _report(args, robot, seed, stats, ends[0], more, (csv, png, anim))
    return 0


def _report(args, robot, seed, stats, t_end, more, files):
    steps, last = engine.plan(args.dt, args.duration)
    how = (f"{steps + (last > 0)} RK4 steps of {args.dt:g} s" if args.method == "rk4"
           else f"DOP853 ({stats['substeps']} evaluations), output every {args.dt:g} s")
    print(f"simulated {t_end:g} s of {robot.name} ({robot.n} links) by {how}")
    smallest = f", smallest {stats['min_substep']:.3g} s" if args.method == "rk4" else ""
    spent = stats["seconds"]
    print(f"  {'C loop' if args.method == 'rk4' else 'integration'}: {spent * 1e3:.2f} ms wall "
          f"({stats['substeps']} substeps{smallest}; {stats['contacts']} "
          f"contacts with a stop, {stats['releases']} releases)")
    if seed:
        print(f"  the seed's MATLAB took {SEED_MATLAB_SECONDS} s for 1.5 s: "
              f"{SEED_MATLAB_SECONDS * (t_end / 1.5) / spent:.3g}x faster here")
    print("  " + more.report(stats["contacts"]))
    for path in files:
        if path is not None:
            print(f"wrote {path}" + (_frames(more, args) if path == files[2] else ""))


def _frames(more, args) -> str:
    count = len(more.frames.rows())
    fps = args.speed / (more.frames.stride * args.dt)
    return f" ({count} frames at {fps:.3g} fps, {os.path.getsize(args.animate) / 1024:.0f} KiB)"
