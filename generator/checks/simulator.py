"""Pure-Python RK4 with the same joint-stop rules as templates/c/sim.c.jinja, over the
numpy reference dynamics: a check of the C loop (slow; for tests).  The helpers for the
rules (reduced solve, inelastic catch, which coordinates at a stop are held) also serve
the adaptive runner in simulate/engine.py.

Stops: lower[k] <= Theta_k <= upper[k] per coordinate, +-inf for none; lock[k] = -1 / +1
held at lower / upper, 0 free.
"""
from __future__ import annotations

import numpy as np

from ..params import Params
from ..stops import (HELD_FOR_STEP, HERMITE_DIP, MAX_EVENTS_BASE, MAX_EVENTS_PER_N, RELEASE_DT,  # noqa: F401
                     RELEASE_G, RELEASED, ROUND_OFF, SimError, default_stops, inelastic_catch, pulls,
                     reduced_accel, settle)
from . import reference


def hermite_exit(l0, v0, l1, v1, h, lo, hi):
    """(s, side): the first s in (0, 1] where the cubic Hermite curve of a coordinate over a
    step of length h leaves [lo, hi] (side -1 below, +1 above), or (None, 0).

    Independent of the C's arithmetic: the extrema from numpy's polynomial roots."""
    c = np.array([l0, h * v0, 3 * (l1 - l0) - h * (2 * v0 + v1), 2 * (l0 - l1) + h * (v0 + v1)])
    curve = np.polynomial.Polynomial(c)
    ext = curve.deriv().roots() if np.any(c[2:]) else []
    points = sorted(float(r.real) for r in np.atleast_1d(ext) if abs(r.imag) < 1e-300 and 0 < r.real < 1)
    dip = HERMITE_DIP * (abs(l1 - l0) + h * (abs(v0) + abs(v1)))  # extrema: beyond by more
    return _first_exit(curve, points + [1.0], l1, dip, lo, hi)


def _first_exit(curve, points, l1, dip, lo, hi):
    """(s where `curve` first leaves [lo, hi] among the sample points, bisected to the
    bound; -1 / +1 the side), or (None, 0); the last point is s = 1, where it is l1."""
    prev = 0.0
    for s in points:
        value, d = (l1, 0.0) if s == 1.0 else (curve(s), dip)
        side = -1 if value < lo - d else (1 if value > hi + d else 0)
        if side:
            bound = lo if side < 0 else hi
            s_in, s_out = prev, s
            for _ in range(60):
                m = (s_in + s_out) / 2
                inside = curve(m) >= bound if side < 0 else curve(m) <= bound
                s_in, s_out = (m, s_out) if inside else (s_in, m)
            return s_out, side
        prev = s
    return None, 0


def rest_exit(l0, a0, l1, v1, h, lo, hi):
    """hermite_exit for a coordinate at rest on a stop with known acceleration a0: the
    quartic through l0, 0, a0 at s = 0 and l1, v1 at s = 1, sampled at 32 points."""
    c2 = h * h * a0 / 2
    c4 = (h * v1 - 2 * c2) - 3 * (l1 - l0 - c2)
    curve = np.polynomial.Polynomial([l0, 0.0, c2, l1 - l0 - c2 - c4, c4])
    dip = HERMITE_DIP * (abs(l1 - l0) + h * abs(v1))
    return _first_exit(curve, [i / 32 for i in range(1, 33)], l1, dip, lo, hi)


def simulate(p: Params, x0, u, dt: float, steps: int, lower, upper, lock=None,
             dynamics=None, log=None):
    """States after each step, shape (steps, 2N), and (lock, stats) at the end.

    lower, upper: the stops per coordinate of Theta (N,), +-inf for none (for a robot's
    own: stops.default_stops(robot)).
    dynamics(theta, dtheta, u) -> (I, Re): default the numpy reference (reference.py);
    the compiled Model.dynamics makes it fast.  log: a list that gets (t, h) for every
    sub-step taken.  Raises SimError on a failure, as P_simulate returns it."""
    N = p.ndof
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    u = np.asarray(u, float)
    x = np.array(x0, float)
    lock = np.zeros(N, int) if lock is None else np.array(lock, int)
    stats = dict(contacts=0, releases=0, substeps=0, steps=0, t=0.0, min_substep=0.0)
    out = np.zeros((steps, 2 * N))

    def numpy_dynamics(theta, dtheta, uu):
        return reference.mass_matrix(p, theta)[0], reference.rhs(p, theta, dtheta, uu)[0]

    dyn = dynamics or numpy_dynamics
    memo = {}  # the same state and locks are asked for more than once (C: `valid`)

    def accel(y, lk):
        key = (y.tobytes(), lk.tobytes())
        if key not in memo:
            if len(memo) > 8:
                memo.clear()
            I, Re = dyn(y[:N], y[N:], u)
            memo[key] = reduced_accel(np.asarray(I, float), np.asarray(Re, float), lk)
        return memo[key]

    def rk4(y, h):
        def f(z):
            return np.r_[z[N:], accel(z, lock)[0]]
        k1 = f(y)
        k2 = f(y + h / 2 * k1)
        k3 = f(y + h / 2 * k2)
        k4 = f(y + h * k3)
        stats["substeps"] += 1
        return y + h / 6 * (k1 + 2 * (k2 + k3) + k4)

    def catch(k, side):
        x[k] = lower[k] if side < 0 else upper[k]
        inelastic_catch(np.asarray(dyn(x[:N], x[N:], u)[0], float), x, lock, k, side, x[k])
        stats["contacts"] += 1

    def took(h):
        if log is not None:
            log.append((t0 + dt - left, h))
        if h > 0 and (stats["min_substep"] <= 0 or h < stats["min_substep"]):
            stats["min_substep"] = h

    def check(y, t):
        if not np.all(np.isfinite(y)):
            raise SimError(1, t, "non-finite state")
        if np.abs(y).max() > 1e12:
            raise SimError(12, t, "state beyond 1e12 (blow-up)")

    def release_point(k, left, g0, g1, y1):
        # bracketed Illinois on the sub-step length; returns the pulling end (h, state)
        a, b, fa, fb, kept, yb = 0.0, left, g0, g1, 0, y1
        scale = g1 - g0
        for _ in range(60):
            if not (b - a > RELEASE_DT * left and fb > RELEASE_G * scale):
                break
            h = a + (b - a) * (fa / (fa - fb))
            if not a < h < b:
                h = (a + b) / 2
            y = rk4(x, h)
            g = lock[k] * accel(y, lock)[1][k]
            if g > 0:
                b, fb, yb = h, g, y
                fa, kept = (fa / 2 if kept > 0 else fa), 1
            else:
                a, fa = h, g
                fb, kept = (fb / 2 if kept < 0 else fb), -1
        return b, yb

    for step in range(steps):
        mark = np.zeros(N, int)
        left = dt
        t0 = step * dt
        for it in range(10**9):
            for k in range(N):  # beyond a stop, or on one and moving out: caught
                if lock[k]:
                    continue
                side = (-1 if x[k] < lower[k] or (x[k] <= lower[k] and x[N + k] < 0) else
                        1 if x[k] > upper[k] or (x[k] >= upper[k] and x[N + k] > 0) else 0)
                if side:
                    catch(k, side)
                    if mark[k] == RELEASED:
                        mark[k] = HELD_FOR_STEP
            if left <= 0:
                break
            if it >= MAX_EVENTS_PER_N * N + MAX_EVENTS_BASE:
                raise SimError(11, t0 + dt - left, "too many stop events within one step")
            c, r = settle(x, lock, lower, upper, accel, mark)
            stats["contacts"] += c
            stats["releases"] += r
            lam = accel(x, lock)[1] if lock.any() else None
            xn = rk4(x, left)
            hit, frac, side = -1, 1.0, 0
            for k in range(N):
                if lock[k] or not (np.isfinite(lower[k]) or np.isfinite(upper[k])):
                    continue
                if x[N + k] == 0 and (x[k] <= lower[k] or x[k] >= upper[k]):  # at rest on a stop
                    a0 = accel(x, lock)[0][k]
                    s, sd = rest_exit(x[k], a0, xn[k], xn[N + k], left, lower[k], upper[k])
                else:
                    s, sd = hermite_exit(x[k], x[N + k], xn[k], xn[N + k], left, lower[k], upper[k])
                if s is not None and s < frac:
                    hit, frac, side = k, s, sd
            if lock.any():
                lam1 = accel(xn, lock)[1]
                rel, s_rel = -1, 2.0
                for k in range(N):
                    if mark[k] == HELD_FOR_STEP or not pulls(lock[k], lam1[k]):
                        continue
                    a0, a1 = lock[k] * lam[k], lock[k] * lam1[k]
                    s = a0 / (a0 - a1) if a0 < 0 else 0.0
                    if s < s_rel:
                        rel, s_rel, g0, g1 = k, s, a0, a1
                if rel >= 0 and s_rel < frac:
                    h, y = release_point(rel, left, g0, g1, xn)
                    if hit < 0 or h < frac * left:
                        check(y, t0 + dt - left)
                        x[:] = y
                        took(h)
                        lock[rel] = 0
                        mark[rel] = RELEASED
                        stats["releases"] += 1
                        left = left - h if h < left else 0.0
                        continue
            if hit < 0:
                check(xn, t0 + dt - left)
                x[:] = xn
                took(left)
                left = 0.0
                continue
            h = frac * left
            y = rk4(x, h)
            check(y, t0 + dt - left)
            x[:] = y
            took(h)
            catch(hit, side)
            if mark[hit] == RELEASED:
                mark[hit] = HELD_FOR_STEP
            left = left - h if frac < 1 else 0.0
        out[step] = x
        stats["steps"] += 1
        stats["t"] += dt
    return out, lock, stats
