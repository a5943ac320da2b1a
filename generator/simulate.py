"""gen-rp simulate: the seed's section 7 run in C (RK4 with joint stops), CSV and plots.

    gen-rp simulate --links 3 [--duration 1.5] [--dt 1e-3] [--u 1,...] [--theta0 ...] ...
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

from .description import MAX_LINKS, SEED_GRAVITY, SEED_J, SEED_L, SEED_MU
from .reference import Params

SEED_MATLAB_SECONDS = 38.23  # seed section 7: 1.5 s simulated on a Core 2 Duo E7500
RELEASE_FORCE = 1e-9         # N, adaptive method only
CHUNK = 20000                # steps per C call; progress is shown between calls


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        self.exit(2, f"gen-rp simulate: error: {message}\n")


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
                "by fixed-step RK4 in the generated C, keeping 0 <= l_i <= L_i (inelastic stops).")
    p.add_argument("--links", "-n", type=int, default=3, help="number of links (default 3, the seed's)")
    p.add_argument("--duration", type=float, default=1.5, help="simulated time, s (default 1.5)")
    p.add_argument("--dt", type=float, default=1e-3, help="RK4 step, s (default 1e-3)")
    p.add_argument("--u", type=_floats, help="constant [tau_1..tau_n, F_1..F_n] (N m, N); "
                   "one value for all; default 1 (the seed's)")
    p.add_argument("--theta0", type=_floats, help="initial [q (rad), l (m)]; default the seed's "
                   "state for n = 3, else q = 0, l = L/4")
    p.add_argument("--dtheta0", type=_floats, help="initial rates; default 0")
    p.add_argument("--L", type=_floats, help=f"link lengths, m (default {SEED_L})")
    p.add_argument("--mu", type=_floats, help=f"mass per length, kg/m (default {SEED_MU})")
    p.add_argument("--J", type=_floats, help=f"cross-section inertia per length, kg m: one value "
                   f"(isotropic) or xx,xy,xz,yy,yz,zz; default {SEED_J}")
    p.add_argument("--gravity", type=_floats, help="gravity vector in the base frame, m/s^2 "
                   "(default 0,-10,0)")
    p.add_argument("--method", choices=("rk4", "adaptive"), default="rk4",
                   help="rk4: fixed step in C (default); adaptive: scipy DOP853 over the C "
                   "dynamics with the stops as located events, output every dt")
    p.add_argument("--real", choices=("double", "float"), default="double")
    p.add_argument("--csv", type=Path, help="CSV of t, Theta, Theta' (default out/sim_rp<N>.csv)")
    p.add_argument("--png", type=Path, help="plot of the four panels (default out/sim_rp<N>.png)")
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


def setup(args, parser):
    n = args.links
    if not 1 <= n <= MAX_LINKS:
        parser.error(f"--links must be in 1..{MAX_LINKS}, got {n}")
    if not (args.dt > 0 and math.isfinite(args.dt)):
        parser.error(f"--dt must be a positive number of seconds, got {args.dt}")
    if not (args.duration > 0 and math.isfinite(args.duration)):
        parser.error(f"--duration must be a positive number of seconds, got {args.duration}")
    N = 2 * n
    L = _sized(parser, "L", args.L, n, [SEED_L] * n)
    mu = _sized(parser, "mu", args.mu, n, [SEED_MU] * n)
    if (L <= 0).any() or (mu <= 0).any():
        parser.error("--L and --mu must be positive")
    if args.J is None or len(args.J) == 1:
        j = SEED_J if args.J is None else args.J[0]
        J = np.tile(np.eye(3) * j, (n, 1, 1))
    elif len(args.J) == 6:
        xx, xy, xz, yy, yz, zz = args.J
        J = np.tile(np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]), (n, 1, 1))
    else:
        parser.error(f"--J takes 1 or 6 values, got {len(args.J)}")
    gravity = _sized(parser, "gravity", args.gravity, 3, list(SEED_GRAVITY))
    seed_state = [0.0, 0.0, math.pi / 2, 0.4, 0.25, 0.25]
    theta0 = _sized(parser, "theta0", args.theta0, N,
                    seed_state if n == 3 else [0.0] * n + list(L / 4))
    if ((theta0[n:] < 0) | (theta0[n:] > L)).any():
        parser.error("--theta0: every extension l_i must lie in [0, L_i]")
    dtheta0 = _sized(parser, "dtheta0", args.dtheta0, N, [0.0] * N)
    u = _sized(parser, "u", args.u, N, [1.0] * N)
    return Params(L, mu, J, gravity, np.zeros(n)), np.r_[theta0, dtheta0], u


def run(p: Params, x0, u, dt: float, duration: float, real="double", progress=None):
    """(t, X (steps+1, 4n), stats, seconds spent in the C loop)."""
    from .ffi import load

    model = load(p.n, real=real, sim=True)
    model.params = p
    steps = int(round(duration / dt))
    x, lock = np.array(x0, float), None
    rows, spent = [x.copy()], 0.0
    totals = dict(contacts=0, releases=0, substeps=0)
    done = 0
    while done < steps:
        k = min(CHUNK, steps - done)
        t0 = time.perf_counter()
        status, trace, x, lock, stats = model.simulate(x, u, dt, k, lock)
        spent += time.perf_counter() - t0
        if status:
            raise RuntimeError(f"the dynamics failed at t = {done * dt:.6g} s (code {status}: "
                               f"{'non-finite state' if status == 1 else 'I not positive definite'})")
        rows.append(trace.astype(float))
        for key in totals:
            totals[key] += stats[key]
        done += k
        if progress:
            progress(done, steps)
    X = np.vstack(rows)
    return np.arange(len(X)) * dt, X, totals, spent


def run_adaptive(p: Params, x0, u, dt: float, duration: float, real="double", rtol=1e-10, atol=1e-12):
    """The same model by scipy's DOP853 over the compiled P_dynamics, the stops as events.

    Returns (t, X on the grid of dt, stats, seconds); for cross-checks and stiff cases."""
    from scipy.integrate import solve_ivp

    from .ffi import load
    from .sim_reference import inelastic_catch, reduced_accel

    model = load(p.n, real=real)
    model.params = p
    n, N = p.n, 2 * p.n
    u = np.asarray(u, float)
    grid = np.arange(int(round(duration / dt)) + 1) * dt
    lock = np.zeros(n, int)
    stats = dict(contacts=0, releases=0, substeps=0)

    def accel(x):
        return reduced_accel(*model.dynamics(x[:N], x[N:], u), lock)

    def rate(t, x):
        stats["substeps"] += 1
        return np.r_[x[N:], accel(x)[0]]

    def events():
        evs = []
        for i in range(n):
            if lock[i] == 0:
                lo = lambda t, x, i=i: x[n + i]
                hi = lambda t, x, i=i: x[n + i] - p.L[i]
                lo.direction, hi.direction = -1, 1
                evs += [(lo, i, -1), (hi, i, 1)]
            else:
                # released once the stop would pull by more than RELEASE_FORCE: the
                # hysteresis keeps a release from being caught again at once
                pull = lambda t, x, i=i: accel(x)[1][i] - lock[i] * RELEASE_FORCE
                pull.direction = lock[i]
                evs.append((pull, i, 0))
        for fn, _, _ in evs:
            fn.terminal = True
        return evs

    t, x = 0.0, np.array(x0, float)
    X = [x.copy()]
    t0 = time.perf_counter()
    events_left = 10000  # a guard against endless stop-and-release
    while t < grid[-1] - 1e-12 and events_left:
        events_left -= 1
        evs = events()
        later = grid[grid > t + 1e-12]
        sol = solve_ivp(rate, (t, grid[-1]), x, method="DOP853", rtol=rtol, atol=atol,
                        t_eval=later, events=[e for e, _, _ in evs] or None)
        X += list(np.reshape(sol.y, (2 * N, -1)).T)
        if sol.status != 1:
            break
        which = next(k for k, te in enumerate(sol.t_events) if len(te))
        t, x = sol.t_events[which][0], sol.y_events[which][0].copy()
        _, i, side = evs[which]
        if side:  # a stop reached: inelastic catch (as in sim.c.jinja)
            x[n + i] = 0.0 if side < 0 else p.L[i]
            inelastic_catch(model.mass_matrix(x[:N]), x, lock, i, side, p.L[i])
            stats["contacts"] += 1
        else:
            lock[i] = 0
            stats["releases"] += 1
    return grid[: len(X)], np.array(X), stats, time.perf_counter() - t0


def _atomic(path: Path, write):
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise


def write_csv(path: Path, t, X, n: int):
    names = ([f"q{i}" for i in range(1, n + 1)] + [f"l{i}" for i in range(1, n + 1)]
             + [f"dq{i}" for i in range(1, n + 1)] + [f"dl{i}" for i in range(1, n + 1)])

    def write(tmp):
        np.savetxt(tmp, np.column_stack([t, X]), delimiter=",", fmt="%.12g",
                   header=",".join(["t"] + names), comments="")

    _atomic(path, write)


def plot(path: Path, t, X, n: int):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [("Fig. 3: joint angles", "q_i (rad)", 0), ("Fig. 4: angular rates", "q_i' (rad/s)", 2 * n),
              ("Fig. 5: extensions", "l_i (m)", n), ("Fig. 6: extension rates", "l_i' (m/s)", 3 * n)]
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
    for ax, (title, ylabel, col) in zip(axes.flat, panels):
        for i in range(n):
            ax.plot(t, X[:, col + i], label=f"link {i + 1}")
        ax.set_title(title)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("t (s)")
    axes[0, 0].legend()
    fig.suptitle(f"{n}-link revolute-prismatic arm, RK4 dt = {t[1] - t[0]:g} s, stops 0 <= l_i <= L_i")
    fig.tight_layout()
    _atomic(path, lambda tmp: fig.savefig(tmp, format="png", dpi=110))
    plt.close(fig)


def main(argv=None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    p, x0, u = setup(args, parser)
    n = args.links
    csv = args.csv or Path("out") / f"sim_rp{n}.csv"
    png = args.png or Path("out") / f"sim_rp{n}.png"
    steps = int(round(args.duration / args.dt))
    show = steps > 5 * CHUNK and not args.quiet

    def progress(done, total):
        if show:
            print(f"  {done}/{total} steps ({100 * done / total:.0f} %)", file=sys.stderr, flush=True)

    try:
        if args.method == "adaptive":
            t, X, stats, spent = run_adaptive(p, x0, u, args.dt, args.duration, args.real)
        else:
            t, X, stats, spent = run(p, x0, u, args.dt, args.duration, args.real, progress)
    except RuntimeError as exc:
        parser.exit(1, f"gen-rp simulate: error: {exc}\n")
    write_csv(csv, t, X, n)
    if not args.no_plot:
        plot(png, t, X, n)
    if not args.quiet:
        how = (f"{steps} RK4 steps of {args.dt:g} s" if args.method == "rk4"
               else f"DOP853 ({stats['substeps']} evaluations), output every {args.dt:g} s")
        print(f"simulated {t[-1]:g} s of the {n}-link arm by {how}")
        print(f"  {'C loop' if args.method == 'rk4' else 'integration'}: {spent * 1e3:.2f} ms wall ({stats['substeps']} substeps, {stats['contacts']} "
              f"contacts with a stop, {stats['releases']} releases)")
        if n == 3:
            print(f"  the seed's MATLAB took {SEED_MATLAB_SECONDS} s for 1.5 s: "
                  f"{SEED_MATLAB_SECONDS * (t[-1] / 1.5) / spent:.0f}x faster here")
        print(f"wrote {csv}" + ("" if args.no_plot else f"\nwrote {png}"))
    return 0
