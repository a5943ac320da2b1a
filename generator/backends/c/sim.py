"""P_sim.h and P_sim.c: the simulator's files (templates/c/sim.*.jinja)."""
from __future__ import annotations

import math
from typing import Optional

from ... import __version__
from ...description import Robot
from ...options import check_prefix
from .backend import _describe, _environment, _exponent_bits
from .printer import RpPrinter


def generate_sim(robot: Robot, prefix: Optional[str] = None, real: str = "double",
                 command: Optional[str] = None, lower=None, upper=None) -> dict:
    """P_sim.h and P_sim.c: the RK4 loop with joint stops (templates/c/sim.*.jinja).

    lower, upper: the stops of P_sim_default_stops, one per coordinate of Theta (m or rad),
    None (or +-inf) for no stop on that side; default: the robot's (Robot.stops(): none
    on the angles, [0, L_i] on the extensions unless its links say otherwise)."""
    P = check_prefix(prefix or robot.name)
    printer = RpPrinter(real)
    N = robot.ndof
    if lower is None or upper is None:
        lo_default, hi_default = robot.stops()
        lower = lo_default if lower is None else lower
        upper = hi_default if upper is None else upper
    lower, upper = list(lower), list(upper)
    if len(lower) != N or len(upper) != N:
        raise ValueError(f"stops: need {N} lower and {N} upper values, got {len(lower)} and {len(upper)}")
    huge = "HUGE_VAL" + printer.fn.upper()
    stop_lines = []
    for k, (lo, hi) in enumerate(zip(lower, upper)):
        lo = None if lo is None or lo == -math.inf else lo
        hi = None if hi is None or hi == math.inf else hi
        for name, v in (("lower", lo), ("upper", hi)):
            if v is not None and not math.isfinite(v):
                raise ValueError(f"stop {name}[{k}] = {v!r}: use None for no stop")
        if lo is not None and hi is not None and not lo < hi:
            raise ValueError(f"stops of coordinate {k}: need lower < upper, got {lo!r} and {hi!r}")
        stop_lines += [f"s->lower[{k}] = {'-' + huge if lo is None else printer.literal(float(lo))};",
                       f"s->upper[{k}] = {huge if hi is None else printer.literal(float(hi))};"]
    g = dict(n=robot.n, version=__version__, describe=_describe(robot),
             command=command or f"gen-rp --links {robot.n} --prefix {P} --real {real} --sim",
             op_lines=[], fn=printer.fn, stop_lines=stop_lines, **_exponent_bits(real),
             tol=1e-10 if real == "double" else 1e-4,           # round-off band of a reaction
             dip=1e-6 if real == "double" else 1e-4,            # Hermite extremum beyond a stop
             release_g=1e-6 if real == "double" else 1e-3,      # release root: reaction / swing
             release_dt=1e-8 if real == "double" else 1e-5)     # release root: bracket / sub-step
    env = _environment(printer)
    dim = dict(n=f"{P}_NLINKS", N=f"{P}_NDOF", NX=f"2 * {P}_NDOF")
    return {f"{P}_sim.{ext}": env.get_template(f"sim.{ext}.jinja").render(
        g=dict(g, file_name=f"{P}_sim.{ext}"), P=P, dim=dim) for ext in ("h", "c")}
