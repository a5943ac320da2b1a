"""Joint stops: the defaults, the rule for which stops a robot may have, and the rules of
the simulator (templates/c/sim.c.jinja) for which coordinates are held at a stop, the
reduced solve and the inelastic catch.  The C loop, its Python twin (checks/simulator.py)
and the adaptive runner share them.

Stops: lower[k] <= Theta_k <= upper[k] per coordinate of Theta (robot.coords), +-inf for
none; lock[k] = -1 / +1 held at lower / upper, 0 free.
"""
from __future__ import annotations

import math

import numpy as np

from .description import DescriptionError, Robot

MAX_EVENTS_PER_N, MAX_EVENTS_BASE = 8, 16  # P_SIM_MAX_EVENTS = 8 N + 16
RELEASED, HELD_FOR_STEP = 1, 2               # per step: let go; caught again after that
ROUND_OFF = 1e-10                           # a reaction within this of its terms is 0 (double)
RELEASE_G, RELEASE_DT = 1e-6, 1e-8          # release root: g against its swing, bracket against h
HERMITE_DIP = 1e-6                          # an extremum beyond a stop by less: the cubic's error
KEYS = {"q": "angle_stops", "l": "extension_stops"}  # the robot file's key of each kind


class SimError(RuntimeError):
    """A run that cannot go on: code as in P_sim.h, t where it stopped (s)."""

    def __init__(self, code, t, what):
        super().__init__(what)
        self.code, self.t = code, t


def default_stops(robot: Robot):
    """(lower, upper) per coordinate of Theta, each (N,): the robot's own (its file's
    angle_stops / extension_stops), else none on the angles and [0, L_i] on the
    extensions, with the lengths of the robot's links."""
    lower, upper = robot.stops()
    return np.array(lower, float), np.array(upper, float)


def stops_or_default(robot: Robot, lower=None, upper=None):
    """The stops given, each side defaulting to default_stops(robot), as float arrays."""
    d_lo, d_hi = default_stops(robot)
    return (d_lo if lower is None else np.array(lower, float),
            d_hi if upper is None else np.array(upper, float))


def _text(v) -> str:
    return f"{v:g}" if math.isfinite(v) else str(v)


def _check_pair(kind: str, lo: float, hi: float, L: float, name: str):
    """One coordinate's stops against the model: an extension within [0, L] (the rod is
    L long: outside that the model means nothing), an angle finite on each side or none."""
    pair = f"{name} [{_text(lo)}, {_text(hi)}]"
    if math.isnan(lo) or math.isnan(hi):
        raise DescriptionError(f"{pair}: not a number (use +-inf, or no key, for no stop)")
    if kind == "l":
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise DescriptionError(f"{pair}: an extension needs finite stops within [0, L = {L:g}]")
        if not (0.0 <= lo and hi <= L):
            raise DescriptionError(f"{pair}: must lie within [0, L = {L:g}] (the rod is L long)")
    elif lo == math.inf or hi == -math.inf:
        raise DescriptionError(f"{pair}: an angle stop is finite, or -inf below / +inf above for none")
    if not lo < hi:
        raise DescriptionError(f"{pair}: need lower < upper")


def check_stops(robot: Robot, lower=None, upper=None):
    """Refuse stops that disagree with the model, naming the key (DescriptionError):
    a link's angle_stops / extension_stops on a fixed coordinate (the angle of a P joint,
    the extension of an R one), and every coordinate's stops (the robot's own, or
    lower / upper (N,) where given) by the rule of _check_pair, with the robot's lengths
    (after any change of L).  Returns the stops as float arrays (stops_or_default)."""
    for i, link in enumerate(robot.links):
        for kind, key in KEYS.items():
            value = getattr(link, key)
            if value is None:
                continue
            if kind not in link.free:
                what = "angle" if kind == "q" else "extension"
                article = "a" if link.joint == "P" else "an"
                raise DescriptionError(f"link {i + 1}: {key} on {article} {link.joint} joint, whose {what} "
                                       "is fixed: no stops there")
            _check_pair(kind, *value, link.L, f"link {i + 1}: {key}")
    lo, hi = stops_or_default(robot, lower, upper)
    N = robot.ndof
    for name, values in (("lower", lo), ("upper", hi)):
        if values.shape != (N,):
            raise DescriptionError(f"stops: {name} needs {N} values (one per coordinate), "
                                   f"got shape {values.shape}")
    for c in robot.coords:
        if lower is None and upper is None:
            break  # the links' own, checked above
        key = f"stops of {c.name} (lower[{c.index}], upper[{c.index}])"
        _check_pair(c.kind, float(lo[c.index]), float(hi[c.index]), robot.links[c.link].L, key)
    return lo, hi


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
    that stops the held rates with the least change in the kinetic metric, in place.
    x = [theta, dtheta] (2N,), lock (N,)."""
    N = len(lock)
    theta, v = x[:N], x[N:]
    theta[k] = bound
    lock[k] = side
    free = lock == 0
    v[free] += np.linalg.solve(I[np.ix_(free, free)], I[np.ix_(free, ~free)] @ v[~free])
    v[~free] = 0.0


def pulls(side, lam):
    """The stop at `side` (-1 lower, +1 upper) would have to pull with force lam."""
    return side * lam > 0


def settle(x, lock, lower, upper, accel, mark=None):
    """Which coordinates at a stop are held (the contact LCP by Murty's least-index rule):
    a held one whose stop pulls is let go, a free one at rest on a stop that the motion
    pushes through is held; mark[k] == HELD_FOR_STEP is left as it is.  accel(x, lock) ->
    (acc, lam).  x = [theta, dtheta], lock and mark in place; returns (contacts, releases)."""
    N = len(lock)
    mark = np.zeros(N, int) if mark is None else mark
    theta, v = x[:N], x[N:]
    at_rest = v == 0
    if not (lock.any() or (at_rest & ((theta <= lower) | (theta >= upper))).any()):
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
                if theta[k] <= lower[k] and acc[k] < -band:
                    flip, side = k, -1
                    break
                if theta[k] >= upper[k] and acc[k] > band:
                    flip, side = k, 1
                    break
        if flip < 0:
            return contacts, releases
        if side:
            theta[flip] = lower[flip] if side < 0 else upper[flip]
            contacts += 1
        else:
            mark[flip] = RELEASED
            releases += 1
        lock[flip] = side
    raise SimError(11, None, "the stops did not settle (contact problem not solved)")
