"""Pure-Python RK4 with the same joint-stop rules as templates/sim.c.jinja, over the
numpy reference dynamics: a check of the C loop (slow; for tests)."""
from __future__ import annotations

import numpy as np

from . import reference
from .reference import Params


def reduced_accel(I, Re, lock):
    """Theta'' with the locked extensions held, and the stop forces on them (numpy)."""
    n = len(lock)
    free = np.r_[np.ones(n, bool), lock == 0]
    acc = np.zeros(2 * n)
    acc[free] = np.linalg.solve(I[np.ix_(free, free)], Re[free])
    return acc, np.where(lock != 0, (I @ acc - Re)[n:], 0.0)


def inelastic_catch(I, x, lock, i, side, L):
    """Lock extension i at its stop (side -1: l = 0, +1: l = L) and apply the impulse that
    stops the locked rates with the least change in the kinetic metric, in place."""
    n, N = len(lock), 2 * len(lock)
    x[n + i] = 0.0 if side < 0 else L
    lock[i] = side
    free = np.r_[np.ones(n, bool), lock == 0]
    v = x[N:]
    v[free] += np.linalg.solve(I[np.ix_(free, free)], I[np.ix_(free, ~free)] @ v[~free])
    v[~free] = 0.0


# lock * lam > 0: the stop (-1 at l = 0, +1 at l = L) would have to pull


def _accel(p: Params, x, u, lock):
    N = 2 * p.n
    return reduced_accel(reference.mass_matrix(p, x[:N])[0], reference.rhs(p, x[:N], x[N:], u)[0], lock)


def _rk4(p, x, u, lock, h):
    N = 2 * p.n

    def f(y):
        return np.r_[y[N:], _accel(p, y, u, lock)[0]]

    k1 = f(x)
    k2 = f(x + h / 2 * k1)
    k3 = f(x + h / 2 * k2)
    k4 = f(x + h * k3)
    return x + h / 6 * (k1 + 2 * (k2 + k3) + k4)


def _catch(p, x, lock, i, side):
    # the impulse uses I at the stop itself
    x[p.n + i] = 0.0 if side < 0 else p.L[i]
    inelastic_catch(reference.mass_matrix(p, x[:2 * p.n])[0], x, lock, i, side, p.L[i])


def _contact(l0, v0, l1, v1, h, b):
    def e(s):
        return ((2 * s**3 - 3 * s**2 + 1) * l0 + (s**3 - 2 * s**2 + s) * h * v0
                + (3 * s**2 - 2 * s**3) * l1 + (s**3 - s**2) * h * v1) - b

    inside_above = l0 - b > 0
    lo, hi = 0.0, 1.0
    for k in range(1, 17):
        if (e(k / 16) > 0) != inside_above:
            hi = k / 16
            break
        lo = k / 16
    for _ in range(60):
        m = (lo + hi) / 2
        if (e(m) > 0) == inside_above:
            lo = m
        else:
            hi = m
    return hi


def simulate(p: Params, x0, u, dt: float, steps: int):
    """States after each step, shape (steps, 4n)."""
    n, N = p.n, 2 * p.n
    x, lock = np.array(x0, float), np.zeros(n, int)
    out = np.zeros((steps, 2 * N))
    for step in range(steps):
        left = dt
        fresh = np.zeros(n, bool)  # released within this step: not held again at rest
        for _ in range(4 * n + 8):
            if left <= 0:
                break
            for i in range(n):
                l, v = x[n + i], x[N + n + i]
                if lock[i]:
                    continue
                if l < 0 or (l <= 0 and v < 0):
                    _catch(p, x, lock, i, -1)
                elif l > p.L[i] or (l >= p.L[i] and v > 0):
                    _catch(p, x, lock, i, 1)
                elif not fresh[i] and (l <= 0 or l >= p.L[i]):  # at a stop, at rest: held if pushed on
                    a = _accel(p, x, u, lock)[0][n + i]
                    if (l <= 0 and a < 0) or (l >= p.L[i] and a > 0):
                        _catch(p, x, lock, i, -1 if l <= 0 else 1)
            if lock.any():
                _, lam = _accel(p, x, u, lock)
                pulled = lock * lam > 0
                if pulled.any():
                    lock[pulled] = 0
                    _, lam = _accel(p, x, u, lock)
            xn = _rk4(p, x, u, lock, left)
            hit, frac, side = -1, 1.0, 0
            for i in range(n):
                l1 = xn[n + i]
                if lock[i] or 0 <= l1 <= p.L[i]:
                    continue
                b = 0.0 if l1 < 0 else p.L[i]
                s = _contact(x[n + i], x[N + n + i], l1, xn[N + n + i], left, b)
                if s < frac:
                    hit, frac, side = i, s, (-1 if l1 < 0 else 1)
            if lock.any():
                _, lam1 = _accel(p, xn, u, lock)
                for i in np.flatnonzero(lock * lam1 > 0):
                    s = lam[i] / (lam[i] - lam1[i])
                    if s < frac:
                        hit, frac, side = i, s, 0
            if hit < 0:
                x, left = xn, 0.0
                break
            x = _rk4(p, x, u, lock, frac * left)
            if side:
                _catch(p, x, lock, hit, side)
            else:
                lock[hit] = 0
                fresh[hit] = True
            left -= frac * left
        out[step] = x
    return out
