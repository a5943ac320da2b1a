"""P_sim.h and P_sim.c: the simulator's files.

P_sim.c is plain C (the body of templates/c/sim.c.jinja) after a short generated part
(templates/c/sim_config.h.jinja): the names of P, the literals and functions of its real
type, the tolerances of the loop and the default stops.  Those are the only lines that
differ between two robots' P_sim.c."""
from __future__ import annotations

import math

import numpy as np

from ... import __version__
from ...description import Robot
from ...options import Options
from ...stops import check_stops
from .backend import _describe, _environment, _exponent_bits
from .printer import RpPrinter

# The loop's tolerances per real type (their meaning: templates/c/sim_config.h.jinja).
TOLERANCES = {
    "double": dict(round_off=1e-10, dip=1e-6, release_g=1e-6, release_dt=1e-8, pivot=1e-13),
    "float": dict(round_off=1e-4, dip=1e-4, release_g=1e-3, release_dt=1e-5, pivot=1e-13),
}
SIGN_BIT = {"double": "UINT64_C(0x8000000000000000)", "float": "UINT32_C(0x80000000)"}


def sim_stops(robot: Robot, lower=None, upper=None):
    """The stops as float arrays (N,), +-inf for none: the robot's own where not given.
    None (or the infinity of its side) means no stop; ValueError for a wrong count or a
    NaN or wrong-side infinity, DescriptionError (stops.check_stops) for stops that
    disagree with the model."""
    N = robot.ndof
    given = {}
    for name, values, none in (("lower", lower, -math.inf), ("upper", upper, math.inf)):
        if values is None:
            continue
        values = list(values)
        if len(values) != N:
            raise ValueError(f"stops: need {N} lower and {N} upper values, got {len(values)} {name}")
        out = []
        for k, v in enumerate(values):
            v = none if v is None else float(v)
            if not (math.isfinite(v) or v == none):
                raise ValueError(f"stop {name}[{k}] = {v!r}: use None for no stop")
            out.append(v)
        given[name] = np.array(out)
    lo, hi = given.get("lower"), given.get("upper")
    if lo is not None and hi is not None:
        for k in range(N):
            if not lo[k] < hi[k]:
                raise ValueError(f"stops of coordinate {k}: need lower < upper, got {lo[k]!r} and {hi[k]!r}")
    return check_stops(robot, lo, hi)


def generate_sim(robot: Robot, options: Options, lower=None, upper=None) -> dict:
    """{P_sim.h: text, P_sim.c: text}: the RK4 loop with joint stops.

    lower, upper: the stops of P_sim_default_stops, one per coordinate of Theta (m or rad),
    None (or +-inf) for no stop on that side; default: the robot's (Robot.stops(): none
    on the angles, [0, L_i] on the extensions unless its links say otherwise)."""
    P = options.prefix_for(robot)
    real = options.real
    printer = RpPrinter(real)
    lower, upper = sim_stops(robot, lower, upper)
    inf = "R_INF"
    stop_lines = []
    for k, (lo, hi) in enumerate(zip(lower, upper)):
        stop_lines += [f"s->lower[{k}] = {'-' + inf if lo == -math.inf else printer.literal(float(lo))};",
                       f"s->upper[{k}] = {inf if hi == math.inf else printer.literal(float(hi))};"]
    lit = {name: printer.literal(v) for name, v in TOLERANCES[real].items()}
    g = dict(n=robot.n, version=__version__, describe=_describe(robot), real=real,
             command=options.command or f"gen-rp --links {robot.n} --prefix {P} --real {real} --sim",
             op_lines=[], fn=printer.fn, literal=f"x##{printer.lit}" if printer.lit else "x",
             stop_lines=stop_lines, lit=lit,
             exp_sign=SIGN_BIT[real], **_exponent_bits(real))
    env = _environment(printer)
    dim = dict(n=f"{P}_NLINKS", N=f"{P}_NDOF", NX=f"2 * {P}_NDOF")
    return {f"{P}_sim.{ext}": env.get_template(f"sim.{ext}.jinja").render(
        g=dict(g, file_name=f"{P}_sim.{ext}"), P=P, dim=dim) for ext in ("h", "c")}
