"""Joint stops: the defaults, and the rules of the simulator (templates/c/sim.c.jinja) for
which coordinates are held at a stop, the reduced solve and the inelastic catch.  The C
loop, its Python twin (checks/simulator.py) and the adaptive runner share them.

Stops: lower[k] <= Theta_k <= upper[k] per coordinate, +-inf for none; lock[k] = -1 / +1
held at lower / upper, 0 free.
"""
from __future__ import annotations

import numpy as np

from .params import Params

MAX_EVENTS_PER_N, MAX_EVENTS_BASE = 8, 16  # P_SIM_MAX_EVENTS = 8 N + 16
RELEASED, HELD_FOR_STEP = 1, 2               # per step: let go; caught again after that
ROUND_OFF = 1e-10                           # a reaction within this of its terms is 0 (double)
RELEASE_G, RELEASE_DT = 1e-6, 1e-8          # release root: g against its swing, bracket against h
HERMITE_DIP = 1e-6                          # an extremum beyond a stop by less: the cubic's error


class SimError(RuntimeError):
    """A run that cannot go on: code as in P_sim.h, t where it stopped (s)."""

    def __init__(self, code, t, what):
        super().__init__(what)
        self.code, self.t = code, t


def default_stops(p: Params, robot=None):
    """(lower, upper) per coordinate of Theta, each (N,): a robot's own (Robot.stops(),
    from its file) or, without one, none on the angles; the default extension stops
    [0, L_i] follow the lengths in p."""
    n, free = p.n, p.free
    lower = np.where(free < n, -np.inf, 0.0)
    upper = np.where(free < n, np.inf, np.asarray(p.L, float)[np.maximum(free - n, 0)])
    if robot is not None:
        for c in robot.coords:
            stops = robot.links[c.link].angle_stops if c.kind == "q" else robot.links[c.link].extension_stops
            if stops is not None:
                lower[c.index], upper[c.index] = stops
    return lower, upper


def stops_or_default(p: Params, lower, upper, robot=None):
    """The stops given, each side defaulting to default_stops(p, robot), as float arrays."""
    d_lo, d_hi = default_stops(p, robot)
    return (d_lo if lower is None else np.asarray(lower, float),
            d_hi if upper is None else np.asarray(upper, float))


def reduced_accel(I, Re, lock, tol=ROUND_OFF):
    """Theta'' with the held coordinates fixed, and the stop forces on them (row k of
    I Theta'' - Re; 0 for free ones, and 0 within tol of the size of its terms)."""
    free = np.asarray(lock) == 0
    acc = np.zeros(len(Re))
    acc[free] = np.linalg.solve(I[np.ix_(free, free)], Re[free])
    lam = I @ acc - Re
    size = np.abs(I * acc).sum(axis=1) + np.abs(Re)
    return acc, np.where(free | ~(np.abs(lam) > tol * size), 0.0, lam)


def inelastic_catch(I, x, lock, k, side, bound):
    """Hold coordinate k at its stop `bound` (side -1 lower, +1 upper) and apply the impulse
    that stops the held rates with the least change in the kinetic metric, in place."""
    N = len(lock)
    x[k] = bound
    lock[k] = side
    free = lock == 0
    v = x[N:]
    v[free] += np.linalg.solve(I[np.ix_(free, free)], I[np.ix_(free, ~free)] @ v[~free])
    v[~free] = 0.0


def pulls(side, lam):
    """The stop at `side` (-1 lower, +1 upper) would have to pull with force lam."""
    return side * lam > 0


def settle(x, lock, lower, upper, accel, mark=None):
    """Which coordinates at a stop are held (the contact LCP by Murty's least-index rule):
    a held one whose stop pulls is let go, a free one at rest on a stop that the motion
    pushes through is held; mark[k] == HELD_FOR_STEP is left as it is.  accel(x, lock) ->
    (acc, lam).  x, lock and mark in place; returns (contacts, releases)."""
    N = len(lock)
    mark = np.zeros(N, int) if mark is None else mark
    v = x[N:]
    at_rest = v == 0
    if not (lock.any() or (at_rest & ((x[:N] <= lower) | (x[:N] >= upper))).any()):
        return 0, 0
    contacts = releases = 0
    for _ in range(MAX_EVENTS_PER_N * N + MAX_EVENTS_BASE):
        acc, lam = accel(x, lock)
        band = ROUND_OFF * np.abs(acc).max()  # an outward acceleration within round-off does not hold
        flip, side = -1, 0
        for k in range(N):
            if mark[k] == HELD_FOR_STEP:
                continue
            if lock[k]:
                if pulls(lock[k], lam[k]):
                    flip = k
                    break
            elif v[k] == 0:
                if x[k] <= lower[k] and acc[k] < -band:
                    flip, side = k, -1
                    break
                if x[k] >= upper[k] and acc[k] > band:
                    flip, side = k, 1
                    break
        if flip < 0:
            return contacts, releases
        if side:
            x[flip] = lower[flip] if side < 0 else upper[flip]
            contacts += 1
        else:
            mark[flip] = RELEASED
            releases += 1
        lock[flip] = side
    raise SimError(11, None, "the stops did not settle (contact problem not solved)")
