"""The runs of `gen-rp simulate`: fixed-step RK4 in the generated C (P_simulate, called in
blocks of steps), and scipy's DOP853 over the compiled dynamics with the same stop rules.

Both take the Robot (its numbers, joints and stops) and yield the trace in blocks
(t (k,), X (k, 2N); a contacts.Block, whose .contacts counts the contacts per row) so
that a caller can stream it: the memory of a run is a few blocks (BLOCK_BYTES of trace
each), whatever its length.  run() and run_adaptive() gather the
blocks for the Python API, up to MAX_STEPS steps.
"""
from __future__ import annotations

import itertools
import math
import time

import numpy as np

from ..description import Robot
from ..options import Options
from ..params import check_numbers
from ..stops import (HELD_FOR_STEP, MAX_EVENTS_BASE, MAX_EVENTS_PER_N, SimError, check_stops,
                     inelastic_catch, reduced_accel, settle)
from . import contacts
from .contacts import Block

BLOCK_ROWS = 20000           # steps per C call at most; progress is shown between calls
BLOCK_BYTES = 4 << 20        # and at most this much trace per call (2N reals a row)
MAX_STEPS = 1_000_000        # run(), run_adaptive() and the command line: at most this many steps


def plan(dt: float, duration: float):
    """(whole steps of dt, the shorter last step or 0.0): the time grid 0, dt, 2 dt, ...
    and duration itself, without making it.  ValueError for a dt or duration that is not
    a positive number of seconds."""
    for name, v in (("dt", dt), ("duration", duration)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be a positive number of seconds, got {v!r}")
    steps = int(math.floor(duration / dt * (1 + 1e-12)))  # 1.5 / 1e-3 = 1499.9999.. is 1500
    if steps * dt - duration > 1e-9 * dt:  # but that nudge is a whole step at 1e12 steps
        steps -= 1
    last = duration - steps * dt
    return steps, (last if last > 1e-9 * dt else 0.0)


def time_grid(dt: float, duration: float, limit=None):
    """0, dt, 2 dt, ... and duration itself: whole steps, then a shorter last one if
    duration is not a multiple of dt.  With limit, stops counting beyond it."""
    steps, last = plan(dt, duration)
    if limit is not None and steps >= limit:
        return np.zeros(limit + 1)
    grid = np.arange(steps + 1) * dt
    if last:
        return np.r_[grid, duration]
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


# What a run calls: the dynamics (SIM_NEEDS, adaptive too), the derived columns
# (derived.py) and the animation; not the derivatives nor the batches, which would
# only lengthen the generation (most of it at n >= 4).
FUNCTIONS = ("mass_matrix", "dynamics", "forward_dynamics", "tip_pose", "energy", "frame_origins")


def _model(robot: Robot, real: str, sim: bool):
    from ..ffi import load

    return load(robot, options=Options(real=real, sim=sim, functions=FUNCTIONS))


def new_stats() -> dict:
    """contacts, releases, substeps, min_substep (s, 0 before the first) and seconds (the
    wall time of the integration itself)."""
    return dict(contacts=0, releases=0, substeps=0, min_substep=0.0, seconds=0.0)


def model_for(robot: Robot, real: str, method: str):
    """The loaded model that `method` ("rk4" or "adaptive") runs: a caller that also wants
    the kinematic functions (they are in both) loads it once and passes it as model=."""
    return _model(robot, real, method == "rk4")


def rk4(robot: Robot, x0, u, dt: float, duration: float, real="double", lower=None, upper=None,
        progress=None, stats=None, model=None):
    """RK4 in C: an iterator of trace blocks (t, X), the first row t = 0 and x0.

    Builds (or finds) the C first, so that BuildError comes before the first block; or
    runs model (model_for(robot, real, "rk4")).  stats (new_stats()) is added to as the
    run goes.  Raises SimError (code, t) from the block
    where P_simulate fails; progress(t, duration) after each block."""
    check_numbers(robot, real)  # params.py: the one validation, for the real type of the run
    lower, upper = check_stops(robot, lower, upper)
    steps, last = plan(dt, duration)
    model = _model(robot, real, True) if model is None else model
    x0 = np.array(x0, float)
    rows = max(1, min(BLOCK_ROWS, BLOCK_BYTES // max(1, x0.size * model.dtype.itemsize)))
    stats = new_stats() if stats is None else stats
    return _rk4_blocks(model, x0, u, dt, duration, steps, last, rows, lower, upper, progress, stats)


def _rk4_blocks(model, x, u, dt, duration, steps, last, rows, lower, upper, progress, totals):
    yield Block(np.zeros(1), x[None, :].copy(), np.zeros(1, int))
    calls = itertools.chain(((dt, min(rows, steps - k)) for k in range(0, steps, rows)),
                            [(last, 1)] if last else [])  # made as they are used: any length
    lock, done, t_done = None, 0, 0.0
    for h, k in calls:
        t0 = time.perf_counter()
        start = (x, lock)
        status, trace, x, lock, stats = model.simulate(x, u, h, k, lock, lower=lower, upper=upper)
        totals["seconds"] += time.perf_counter() - t0
        for key in ("contacts", "releases", "substeps"):
            totals[key] += stats[key]
        if stats["min_substep"] > 0 and not 0 < totals["min_substep"] <= stats["min_substep"]:
            totals["min_substep"] = stats["min_substep"]
        if status:
            raise SimError(status, t_done + stats["t"], failure(status, t_done + stats["t"], dt))
        if h == dt:
            t = (done + 1 + np.arange(k)) * dt
            done += k
            if done == steps and not last:
                t[-1] = duration
        else:
            t = np.array([duration])
        t_done += h * k
        hits = (contacts.per_step(model, *start, u, h, trace, stats["contacts"], lower, upper)
                if stats["contacts"] else np.zeros(k, int))
        yield Block(t, trace.astype(float), hits)
        if progress:
            progress(t_done, duration)


def adaptive(robot: Robot, x0, u, dt: float, duration: float, real="double", rtol=1e-10, atol=1e-12,
             lower=None, upper=None, progress=None, stats=None, model=None):
    """The same model by scipy's DOP853 over the compiled P_dynamics, the contacts and
    releases as located events, and the same rule for which coordinates a stop holds
    (stops.settle: by the sign of the reaction): an iterator of blocks (t, X) on the grid
    time_grid(dt, duration), as rk4().  For cross-checks and stiff cases."""
    check_numbers(robot, real)  # params.py: the one validation, for the real type of the run
    lower, upper = check_stops(robot, lower, upper)
    steps, _ = plan(dt, duration)
    model = _model(robot, real, False) if model is None else model
    stats = new_stats() if stats is None else stats
    return _adaptive_blocks(model, np.array(x0, float), np.asarray(u, float), dt, duration, steps,
                            rtol, atol, lower, upper, progress, stats)


def _adaptive_blocks(model, x, u, dt, duration, steps, rtol, atol, lower, upper, progress, stats):
    from scipy.integrate import solve_ivp

    N = model.N
    lock = np.zeros(N, int)
    max_events = MAX_EVENTS_PER_N * N + MAX_EVENTS_BASE
    grid = time_grid(dt, duration)

    def accel(y, lk=None):
        theta, dtheta = y[:N], y[N:]
        return reduced_accel(*model.dynamics(theta, dtheta, u), lock if lk is None else lk)

    def rate(t, y):
        stats["substeps"] += 1
        return np.r_[y[N:], accel(y)[0]]

    def events():
        evs = []
        for k in range(N):
            if lock[k] == 0:
                if np.isfinite(lower[k]):
                    lo = lambda t, y, k=k: y[k] - lower[k]
                    lo.direction = -1
                    evs.append((lo, k, -1))
                if np.isfinite(upper[k]):
                    hi = lambda t, y, k=k: y[k] - upper[k]
                    hi.direction = 1
                    evs.append((hi, k, 1))
            else:  # released when the reaction turns to pull, as in sim.c.jinja
                pull = lambda t, y, k=k: lock[k] * accel(y)[1][k]
                pull.direction = 1
                evs.append((pull, k, 0))
        for fn, _, _ in evs:
            fn.terminal = True
        return evs

    pending = {}  # row of the grid -> contacts in the interval that ends there

    def hit(t, count=1):  # at t: first seen in the row after t (a row at t is before it)
        if count:
            row = int(np.searchsorted(grid, t, side="right"))
            pending[row] = pending.get(row, 0) + count
            stats["contacts"] += count

    def settle_here(y, t, mark=None):
        c, r = settle(y, lock, lower, upper, accel, mark)
        hit(t, c)
        stats["releases"] += r

    t = 0.0
    yield Block(np.zeros(1), x[None, :].copy(), np.zeros(1, int))
    t0 = time.perf_counter()
    settle_here(x, t)
    # progress after each segment; a segment's output is one block
    segment = min(max(dt, duration / 50), BLOCK_ROWS * dt)
    burst, burst_t = 0, -1.0  # events within one output interval
    while t < grid[-1] - 1e-12 * duration:
        end = min(grid[-1], t + segment)
        end = grid[np.searchsorted(grid, end - 1e-12 * duration)]
        evs = events()
        later = grid[(grid > t + 1e-12 * duration) & (grid <= end)]
        sol = solve_ivp(rate, (t, end), x, method="DOP853", rtol=rtol, atol=atol,
                        t_eval=later, events=[e for e, _, _ in evs] or None)
        Y = np.reshape(sol.y, (len(x), -1)).T  # at the output times reached (before an event)
        if len(Y):
            rows = np.searchsorted(grid, later[:len(Y)])
            yield Block(later[:len(Y)].copy(), Y.copy(), np.array([pending.pop(r, 0) for r in rows]))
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
                inelastic_catch(model.mass_matrix(x[:N]), x, lock, k, side, bound)
                hit(t)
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
        stats["seconds"] = time.perf_counter() - t0


def _gather(blocks, stats):
    ts, Xs = [], []
    for t, X in blocks:
        ts.append(t)
        Xs.append(X)
    return np.concatenate(ts), np.vstack(Xs), stats, stats["seconds"]


def _whole_trace(dt, duration):
    steps, _ = plan(dt, duration)
    if steps > MAX_STEPS:
        raise ValueError(f"duration / dt asks for {steps} steps, more than the {MAX_STEPS} that a "
                         "whole trace in memory may hold; use a larger dt, or stream the blocks "
                         "of simulate.rk4()")


def run(robot: Robot, x0, u, dt: float, duration: float, real="double", progress=None,
        lower=None, upper=None):
    """RK4 in C: (t, X (len(t), 2N), stats, seconds spent in the C loop).

    t is time_grid(dt, duration); stops lower/upper per coordinate of Theta (default: the
    robot's own, stops.default_stops).  ValueError (DescriptionError for the robot's
    numbers and stops) before anything runs; SimError (code, t) when P_simulate fails."""
    _whole_trace(dt, duration)
    stats = new_stats()
    blocks = rk4(robot, x0, u, dt, duration, real, lower, upper, progress, stats)
    return _gather(blocks, stats)


def run_adaptive(robot: Robot, x0, u, dt: float, duration: float, real="double", rtol=1e-10,
                 atol=1e-12, progress=None, lower=None, upper=None):
    """adaptive() gathered: (t = time_grid(dt, duration), X on that grid, stats, seconds),
    as run().  Raises SimError on a failure."""
    _whole_trace(dt, duration)
    stats = new_stats()
    blocks = adaptive(robot, x0, u, dt, duration, real, rtol, atol, lower, upper, progress, stats)
    return _gather(blocks, stats)
