"""gen-rp simulate: the seed's section 7 run in C (RK4 with joint stops), CSV and plots.

    gen-rp simulate --links 3 [--duration 1.5] [--dt 1e-3] [--u 1,...] [--theta0 ...] ...

Stops: each coordinate k of Theta may have lower[k] <= Theta_k <= upper[k] (P_sim_stops;
+-inf for none).  Here the angles have none and extension i has [0, L_i], following --L.
The rules (templates/c/sim.h.jinja): a contact is located within the step and perfectly
inelastic, then the coordinate is held; which coordinates at a stop are held follows the
sign of the stops' reactions (held while pushed, let go where the reaction would pull,
located by root-finding); a coordinate let go and caught again within one step is held
to that step's end.  Every step ends inside the stops and time only moves forward.

Exit status: 0 done (CSV, and PNG unless --no-plot, both replaced); 2 bad options or an
output that cannot be written (nothing run, nothing written); 1 the run failed (a line
naming t and why: non-finite state, I not positive definite, more than 8N+16 stop events
in one step, or a state beyond 1e12) or the files could not be written, and nothing was
replaced.  The time grid is 0, dt, 2 dt, ... and duration itself (a shorter last step).
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from .description import MAX_LINKS, PARAMETERS, DescriptionError, Robot
from .console import NEGATIVE_VALUES, Parser, out_file
from .params import Params
from .stops import (MAX_EVENTS_BASE, MAX_EVENTS_PER_N, HELD_FOR_STEP, SimError,
                            default_stops, inelastic_catch, reduced_accel, settle, stops_or_default)

SEED_MATLAB_SECONDS = 38.23  # seed section 7: 1.5 s simulated on a Core 2 Duo E7500
CHUNK = 20000                # steps per C call; progress is shown between calls
MAX_STEPS = 1_000_000        # --duration / --dt at most this (the trace is kept in memory)


class _Parser(Parser):
    """One-line errors with exit status 2; values that start with '-' (options.py)."""


def _floats(text: str):
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None
    if not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"numbers must be finite, got {text!r}")
    return values


def _parser():
    p = _Parser(prog="gen-rp simulate", description="Integrate I Theta'' = Re with constant inputs "
                "by fixed-step RK4 in the generated C, keeping 0 <= l_i <= L_i (inelastic stops).",
                epilog=NEGATIVE_VALUES + "; exit status: 0 done; 2 bad input, an output that "
                "cannot be written included (nothing run); 1 the run or the environment failed "
                "(no C compiler, unwritable GEN_RP_CACHE, a write that failed); 130 interrupted. "
                "Every error is one line.")
    which = p.add_mutually_exclusive_group()
    which.add_argument("--links", "-n", type=int, help="the seed's chain of N links (default 3, "
                       "the seed's arm)")
    which.add_argument("--robot", "-r", type=Path, help="a robot file (TOML, README): its numbers, "
                       "stops and name")
    p.add_argument("--alpha", help="with --links: twists alpha_i, comma-separated radians "
                   "(0,pi/2,-0.3)")
    p.add_argument("--duration", type=float, default=1.5, help="simulated time, s (default 1.5; "
                   f"at most {MAX_STEPS} steps of dt)")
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
    p.add_argument("--csv", type=out_file, help="CSV of t, Theta, Theta' (default out/sim_<name>.csv)")
    p.add_argument("--png", type=out_file, help="plot of the four panels (default out/sim_<name>.png)")
    p.add_argument("--no-plot", action="store_true", help="write no PNG")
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
    from .robot_file import load_robot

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
    """An option's numbers in the shape of the table's field."""
    flag = f"--{prm.name.replace('_', '-')}"
    if prm.shape == (3, 3):
        if len(values) == 1:
            J = np.eye(3) * values[0]
            return np.tile(J, (n, 1, 1))
        if len(values) in (6, 6 * n):
            six = np.reshape(values, (-1, 6))
            out = np.array([[[a, b, c], [b, d, e], [c, e, f]] for a, b, c, d, e, f in six])
            return out if len(out) == n else np.tile(out[0], (n, 1, 1))
        parser.error(f"{flag} takes 1, 6 or {6 * n} values, got {len(values)}")
    if not prm.per_link:
        if len(values) != 3:
            parser.error(f"{flag} needs 3 values, got {len(values)}")
        return np.array(values, float)
    return _sized(parser, prm.name.replace("_", "-"), values, n, None)


def setup(args, parser):
    """(robot, Params, x0, u, lower, upper) from the options; one-line errors, exit 2."""
    robot = _robot(args, parser)
    n, N = robot.n, robot.ndof
    if not (args.dt > 0 and math.isfinite(args.dt)):
        parser.error(f"--dt must be a positive number of seconds, got {args.dt}")
    if not (args.duration > 0 and math.isfinite(args.duration)):
        parser.error(f"--duration must be a positive number of seconds, got {args.duration}")
    if args.dt > args.duration:
        parser.error(f"--dt {args.dt:g} s is longer than --duration {args.duration:g} s")
    if len(time_grid(args.dt, args.duration, limit=MAX_STEPS + 1)) > MAX_STEPS + 1:
        parser.error(f"--duration / --dt asks for more than {MAX_STEPS} steps "
                     f"({args.duration:g} s / {args.dt:g} s); use a larger --dt")
    p = robot.params()
    for prm in PARAMETERS:
        values = getattr(args, f"param_{prm.name}")
        if values is None:
            continue
        if prm.name == "tip_mass" and not robot.payload:
            parser.error("--tip-mass needs a robot with payloads (a robot file with tip_mass)")
        setattr(p, prm.name, _param_option(parser, prm, values, n))
    if (p.L <= 0).any() or (p.mu <= 0).any() or (p.tip_mass < 0).any():
        parser.error("--L and --mu must be positive, --tip-mass not negative")
    for J in p.J:
        if np.linalg.eigvalsh(J).min() < -1e-12 * max(1.0, np.abs(J).max()):
            parser.error("--J must be positive semi-definite (a cross-section inertia)")
    lower, upper = default_stops(p, robot)  # the default extension stops follow --L
    theta0 = _sized(parser, "theta0", args.theta0, N, default_state(robot, lower, upper))
    outside = [c.name for c, v, lo, hi in zip(robot.coords, theta0, lower, upper) if not lo <= v <= hi]
    if outside:
        parser.error(f"--theta0: {', '.join(outside)} outside its stops "
                     "(extensions default to [0, L_i])")
    dtheta0 = _sized(parser, "dtheta0", args.dtheta0, N, [0.0] * N)
    u = _sized(parser, "u", args.u, N, [1.0] * N)
    return robot, p, np.r_[theta0, dtheta0], u, lower, upper


def default_state(robot: Robot, lower, upper):
    """The seed's initial state for its 3-link arm; otherwise q = 0 and each extension a
    quarter of the way into its stops (both clipped into the stops)."""
    if robot.seed_chain and robot.n == 3:
        return [0.0, 0.0, math.pi / 2, 0.4, 0.25, 0.25]
    out = []
    for c, lo, hi in zip(robot.coords, lower, upper):
        v = 0.0 if c.kind == "q" else lo + (hi - lo) / 4
        out.append(float(np.clip(v, lo, hi)) if np.isfinite(lo) or np.isfinite(hi) else v)
    return out


def time_grid(dt: float, duration: float, limit=None):
    """0, dt, 2 dt, ... and duration itself: whole steps, then a shorter last one if
    duration is not a multiple of dt.  With limit, stops counting beyond it."""
    steps = int(math.floor(duration / dt * (1 + 1e-12)))
    if limit is not None and steps >= limit:
        return np.zeros(limit + 1)
    grid = np.arange(steps + 1) * dt
    if duration - grid[-1] > 1e-9 * dt:
        grid = np.r_[grid, duration]
    else:
        grid[-1] = duration
    return grid


def failure(code: int, t: float, dt: float) -> str:
    """One line for a failure status of P_simulate (P_sim.h), naming t."""
    what = {1: "the state or the dynamics became non-finite (NaN or infinite): RK4 unstable, "
               "try a smaller --dt",
            2: "I(Theta) is not positive definite (check --mu and --J)",
            10: "P_simulate refused its arguments",
            11: f"more than {MAX_EVENTS_PER_N}N+{MAX_EVENTS_BASE} contacts and releases within one "
                f"step of {dt:g} s (chatter at a stop); try a smaller --dt",
            12: "the state grew beyond 1e12 (RK4 blow-up); try a smaller --dt"}
    return f"the run failed at t = {t:.9g} s: {what.get(code, f'code {code}')}"


def _model(robot, p: Params, real: str, sim: bool):
    from .ffi import load

    model = load(robot if robot is not None else Robot(p.n, tuple(p.alpha)), real=real, sim=sim)
    model.params = p
    return model


def run(p: Params, x0, u, dt: float, duration: float, real="double", progress=None,
        lower=None, upper=None, robot=None):
    """RK4 in C: (t, X (len(t), 4n), stats, seconds spent in the C loop).

    t is time_grid(dt, duration); stops lower/upper per coordinate (default_stops(p, robot)).
    robot: the description (default: the seed's chain with p's twists).
    Raises SimError (code, t) when P_simulate fails."""
    model = _model(robot, p, real, True)
    lower, upper = stops_or_default(p, lower, upper, robot)
    grid = time_grid(dt, duration)
    steps = len(grid) - 1 if abs(grid[-1] - grid[-2] - dt) <= 1e-9 * dt else len(grid) - 2
    x, lock = np.array(x0, float), None
    rows, spent = [x.copy()], 0.0
    totals = dict(contacts=0, releases=0, substeps=0, min_substep=0.0)
    calls = [(dt, min(CHUNK, steps - k)) for k in range(0, steps, CHUNK)]
    if steps < len(grid) - 1:
        calls.append((grid[-1] - grid[-2], 1))  # the shorter last step
    t_done = 0.0
    for h, k in calls:
        t0 = time.perf_counter()
        status, trace, x, lock, stats = model.simulate(x, u, h, k, lock, lower=lower, upper=upper)
        spent += time.perf_counter() - t0
        for key in ("contacts", "releases", "substeps"):
            totals[key] += stats[key]
        if stats["min_substep"] > 0 and not 0 < totals["min_substep"] <= stats["min_substep"]:
            totals["min_substep"] = stats["min_substep"]
        if status:
            raise SimError(status, t_done + stats["t"], failure(status, t_done + stats["t"], dt))
        rows.append(trace.astype(float))
        t_done += h * k
        if progress:
            progress(t_done, duration)
    X = np.vstack(rows)
    return grid, X, totals, spent


def run_adaptive(p: Params, x0, u, dt: float, duration: float, real="double", rtol=1e-10,
                 atol=1e-12, progress=None, lower=None, upper=None, robot=None):
    """The same model by scipy's DOP853 over the compiled P_dynamics, the contacts and
    releases as located events, and the same rule for which coordinates a stop holds
    (stops.settle: by the sign of the reaction).

    Returns (t = time_grid(dt, duration), X on that grid, stats, seconds); for
    cross-checks and stiff cases.  Raises SimError on a failure."""
    from scipy.integrate import solve_ivp

    model = _model(robot, p, real, False)
    N = p.ndof
    lower, upper = stops_or_default(p, lower, upper, robot)
    u = np.asarray(u, float)
    grid = time_grid(dt, duration)
    lock = np.zeros(N, int)
    stats = dict(contacts=0, releases=0, substeps=0, min_substep=0.0)
    max_events = MAX_EVENTS_PER_N * N + MAX_EVENTS_BASE

    def accel(x, lk=None):
        return reduced_accel(*model.dynamics(x[:N], x[N:], u), lock if lk is None else lk)

    def rate(t, x):
        stats["substeps"] += 1
        return np.r_[x[N:], accel(x)[0]]

    def events():
        evs = []
        for k in range(N):
            if lock[k] == 0:
                if np.isfinite(lower[k]):
                    lo = lambda t, x, k=k: x[k] - lower[k]
                    lo.direction = -1
                    evs.append((lo, k, -1))
                if np.isfinite(upper[k]):
                    hi = lambda t, x, k=k: x[k] - upper[k]
                    hi.direction = 1
                    evs.append((hi, k, 1))
            else:  # released when the reaction turns to pull, as in sim.c.jinja
                pull = lambda t, x, k=k: lock[k] * accel(x)[1][k]
                pull.direction = 1
                evs.append((pull, k, 0))
        for fn, _, _ in evs:
            fn.terminal = True
        return evs

    def settle_here(x, t, mark=None):
        c, r = settle(x, lock, lower, upper, accel, mark)
        stats["contacts"] += c
        stats["releases"] += r

    t, x = 0.0, np.array(x0, float)
    X = [x.copy()]
    t0 = time.perf_counter()
    settle_here(x, t)
    segment = max(dt, duration / 50)  # progress after each
    burst, burst_t = 0, -1.0  # events within one output interval
    while t < grid[-1] - 1e-12 * duration:
        end = min(grid[-1], t + segment)
        end = grid[np.searchsorted(grid, end - 1e-12 * duration)]
        evs = events()
        later = grid[(grid > t + 1e-12 * duration) & (grid <= end)]
        sol = solve_ivp(rate, (t, end), x, method="DOP853", rtol=rtol, atol=atol,
                        t_eval=later, events=[e for e, _, _ in evs] or None)
        X += list(np.reshape(sol.y, (2 * N, -1)).T)
        if sol.status < 0:
            raise SimError(1, t, failure(1, t, dt))
        if sol.status == 0:
            t, x = end, np.array(sol.y[:, -1]) if sol.y.size else x
            if progress:
                progress(t, duration)
        else:
            which = next(k for k, te in enumerate(sol.t_events) if len(te))
            t, x = sol.t_events[which][0], sol.y_events[which][0].copy()
            _, k, side = evs[which]
            interval = np.searchsorted(grid, t)
            burst = burst + 1 if interval == burst_t else 1
            burst_t = interval
            if burst > max_events:
                raise SimError(11, t, failure(11, t, dt))
            if side:  # a stop reached: inelastic catch (as in sim.c.jinja)
                bound = lower[k] if side < 0 else upper[k]
                x[k] = bound
                inelastic_catch(model.mass_matrix(x[:N]), x, lock, k, side, bound)
                stats["contacts"] += 1
                settle_here(x, t)
            else:  # its reaction is zero here: let go, and do not hold it again at once
                lock[k] = 0
                stats["releases"] += 1
                mark = np.zeros(N, int)
                mark[k] = HELD_FOR_STEP  # settle leaves it as it is: free
                settle_here(x, t, mark)
        if not np.all(np.isfinite(x)) or np.abs(x).max() > 1e12:
            code = 1 if not np.all(np.isfinite(x)) else 12
            raise SimError(code, t, failure(code, t, dt))
    return grid[: len(X)], np.array(X), stats, time.perf_counter() - t0


def _stage(path: Path, write):
    """Write to a temporary file beside path; returns its name (os.replace it to commit)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o644)
    except BaseException:
        os.unlink(tmp)
        raise
    return tmp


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


def columns(robot: Robot) -> list:
    """CSV columns: t, Theta, Theta' by the description's coordinate names."""
    return ["t"] + [c.name for c in robot.coords] + [f"d{c.name}" for c in robot.coords]


def write_csv(path: Path, t, X, robot: Robot) -> str:
    """Stage the CSV of t, Theta, Theta' beside path; returns the temporary name."""

    def write(tmp):
        np.savetxt(tmp, np.column_stack([t, X]), delimiter=",", fmt="%.12g",
                   header=",".join(columns(robot)), comments="")

    return _stage(path, write)


def plot(path: Path, t, X, robot: Robot, dt: float) -> str:
    """Stage the PNG of the seed's Figs. 3-6 beside path; returns the temporary name."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    N = robot.ndof
    panels = [("Fig. 3: joint angles", "q_i (rad)", "q", 0), ("Fig. 4: angular rates", "q_i' (rad/s)", "q", N),
              ("Fig. 5: extensions", "l_i (m)", "l", 0), ("Fig. 6: extension rates", "l_i' (m/s)", "l", N)]
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
    for ax, (title, ylabel, kind, offset) in zip(axes.flat, panels):
        for c in robot.coords:
            if c.kind == kind:
                ax.plot(t, X[:, offset + c.index], label=f"link {c.link + 1}")
        ax.set_title(title)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        if ax.lines:
            ax.legend()
    for ax in axes[1]:
        ax.set_xlabel("t (s)")
    fig.suptitle(f"{robot.name}: {robot.n}-link arm ({', '.join(robot.joints)}), dt = {dt:g} s, "
                 "inelastic stops")
    fig.tight_layout()
    try:
        return _stage(path, lambda tmp: fig.savefig(tmp, format="png", dpi=110))
    finally:
        plt.close(fig)


def write_outputs(items) -> list:
    """items: (path, stage function) pairs.  Every file or none: all are staged first,
    then renamed into place."""
    staged = []
    try:
        for path, stage in items:
            staged.append((stage(), path))
    except BaseException:
        for tmp, _ in staged:
            os.unlink(tmp)
        raise
    for tmp, path in staged:
        os.replace(tmp, path)
    return [path for _, path in staged]


def main(argv=None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    robot, p, x0, u, lower, upper = setup(args, parser)
    n = robot.n
    csv = args.csv or Path("out") / f"sim_{robot.name}.csv"
    png = None if args.no_plot else (args.png or Path("out") / f"sim_{robot.name}.png")
    if png is not None and csv.resolve() == png.resolve():
        parser.error(f"--csv and --png name the same file {csv}")
    for opt, path in (("--csv", csv), ("--png", png)):
        if path is None or _writable(path):
            continue
        if _under_a_file(path):  # a bad path, as gen-rp --out <file>: status 2
            parser.error(f"{opt} {path}: cannot write there (a parent is a file)")
        # the environment (permissions): status 1, as for gen-rp's --out
        parser.exit(1, f"gen-rp simulate: error: {opt} {path}: cannot write there (permission denied)\n")
    t_start, shown = time.perf_counter(), [0.0]

    def progress(t, total):  # at most once a second, from a second on
        now = time.perf_counter() - t_start
        if not args.quiet and t < total and now - shown[0] >= 1.0:
            shown[0] = now
            print(f"  t = {t:.6g} of {total:g} s ({100 * t / total:.0f} %), {now:.0f} s so far",
                  file=sys.stderr, flush=True)

    try:
        runner = run_adaptive if args.method == "adaptive" else run
        t, X, stats, spent = runner(p, x0, u, args.dt, args.duration, args.real, progress=progress,
                                    lower=lower, upper=upper, robot=robot)
    except SimError as exc:
        parser.exit(1, f"gen-rp simulate: error: {exc}\n")
    items = [(csv, lambda: write_csv(csv, t, X, robot))]
    if png is not None:
        items.append((png, lambda: plot(png, t, X, robot, args.dt)))
    try:
        write_outputs(items)
    except OSError as exc:
        parser.exit(1, f"gen-rp simulate: error: cannot write {exc.filename or csv}: {exc.strerror}\n")
    if not args.quiet:
        how = (f"{len(t) - 1} RK4 steps of {args.dt:g} s" if args.method == "rk4"
               else f"DOP853 ({stats['substeps']} evaluations), output every {args.dt:g} s")
        print(f"simulated {t[-1]:g} s of {robot.name} ({n} links) by {how}")
        smallest = f", smallest {stats['min_substep']:.3g} s" if args.method == "rk4" else ""
        print(f"  {'C loop' if args.method == 'rk4' else 'integration'}: {spent * 1e3:.2f} ms wall "
              f"({stats['substeps']} substeps{smallest}; {stats['contacts']} "
              f"contacts with a stop, {stats['releases']} releases)")
        if n == 3 and robot.seed_chain:
            print(f"  the seed's MATLAB took {SEED_MATLAB_SECONDS} s for 1.5 s: "
                  f"{SEED_MATLAB_SECONDS * (t[-1] / 1.5) / spent:.3g}x faster here")
        print(f"wrote {csv}" + ("" if png is None else f"\nwrote {png}"))
    return 0
