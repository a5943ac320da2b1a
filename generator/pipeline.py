"""The pipeline: robot + options -> derivations -> CSE and IR (ir.py) -> the C backend
(backends/c/) -> the text of P.h, P.c (and P_sim.h, P_sim.c)."""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Callable, Optional

import sympy as sp

from . import __version__
from .backends.c.backend import CBackend, _coordinate_lines, _describe, _environment, _exponent_bits, _struct_fields
from .backends.c.ldlt import LDLT_UNROLL_MAX, ldlt_lines, ldlt_loop_lines
from .backends.c.printer import RpPrinter
from .backends.c.sim import generate_sim
from .cse import OpCount
from .derive.aba import derive_forward
from .derive.gibbs_appell import Derivation, derive, derive_inverse
from .description import Robot
from .ir import inertia_slots, lower, vector_slots
from .options import Options


@dataclass
class Generated:
    files: dict          # file name -> text
    ops: dict            # function name -> OpCount (sin/cos counted as calls)
    functions: dict = field(default_factory=dict)  # name -> ir.Function


def lower_all(robot: Robot, d: Derivation, options: Options, say=lambda _m: None) -> dict:
    """The language-neutral functions of the options, from one derivation."""
    want = options.wanted()
    bake = options.bake
    if bake:
        d = d.substitute(robot.parameter_values())
    I_out, Re_out = inertia_slots(d.inertia), vector_slots("Re", list(d.rhs))
    specs = {
        "mass_matrix": (("p", "theta", "inertia"), I_out),
        "rhs": (("p", "theta", "dtheta", "u", "Re"), Re_out),
        "dynamics": (("p", "theta", "dtheta", "u", "inertia", "Re"), I_out + Re_out),
    }
    fns = {}
    for name, (args, outputs) in specs.items():
        if name in want:
            say(f"common subexpressions: {name}")
            fns[name] = lower(robot, name, args, d.definitions, outputs, bake)
    fns.update(_lower_recursions(robot, options, say))
    return fns


def pivot_tolerance(real: str) -> sp.Float:
    """det D_i > tol D_qq D_ll: a 2x2 whose columns are parallel to rounding is singular."""
    return sp.Float(16 * (2.0**-52 if real == "double" else 2.0**-23), 3)


def _lower_recursions(robot: Robot, options: Options, say) -> dict:
    """The O(n) functions: forward dynamics by the articulated-body recursion, whose
    pivots become checks (pivot - tol * scale > 0), and inverse dynamics."""
    want, fns = options.wanted(), {}
    values = robot.parameter_values() if options.bake else None
    if "forward_dynamics" in want:
        say("articulated-body recursion")
        rec = derive_forward(robot, progress=say)
        rec = rec.substitute(values) if values else rec
        tol = pivot_tolerance(options.real)
        checks = [p - tol * s for p, s in zip(rec.pivots, rec.pivot_scales)]
        fns["forward_dynamics"] = lower(robot, "forward_dynamics", ("p", "theta", "dtheta", "u", "ddtheta"),
                                        rec.definitions, vector_slots("ddtheta", list(rec.outputs)),
                                        options.bake, checks)
    if "inverse_dynamics" in want:
        say("inverse dynamics recursion")
        rec = derive_inverse(robot, progress=say)
        rec = rec.substitute(values) if values else rec
        fns["inverse_dynamics"] = lower(robot, "inverse_dynamics", ("p", "theta", "dtheta", "ddtheta", "u"),
                                        rec.definitions, vector_slots("u", list(rec.outputs)), options.bake)
    return fns


def ldlt_ops(N: int) -> OpCount:
    """Operations of printer.ldlt_lines(N), its pivot checks included (fabs as a call)."""
    c = OpCount()
    for j in range(N):
        c += OpCount(adds=j, muls=j + 1, divs=1, calls=1)  # d_j, tol*fabs(a_jj), 1/d_j
        c += OpCount(adds=j * (N - 1 - j), muls=(j + 1) * (N - 1 - j))  # W_ij, L_ij
    for i in range(N):
        c += OpCount(adds=N - 1, muls=N)  # L y = b; D L^T x = y
    return c


def generate(robot: Robot, options: Optional[Options] = None, *, derivation: Optional[Derivation] = None,
             progress: Optional[Callable[[str], None]] = None, **legacy) -> Generated:
    """P.h and P.c for `robot`.  Keyword shortcuts prefix=, real=, command= fill Options."""
    say = progress or (lambda _m: None)
    if legacy:
        options = replace(options or Options(), **legacy)
    options = options or Options()
    P = options.prefix_for(robot)
    printer = RpPrinter(options.real)
    d = derivation or derive(robot, progress=say)
    fns = lower_all(robot, d, options, say)
    c = CBackend(robot, P, printer)
    ops = {f"{P}_{name}": fn.ops for name, fn in fns.items()}
    if "forward_dynamics_ldlt" in options.wanted():
        ops[f"{P}_forward_dynamics_ldlt"] = fns["dynamics"].ops + ldlt_ops(robot.ndof)
    op_lines = [f"{name}: {count} (sin/cos included in calls)" for name, count in ops.items()]
    if "mass_matrix" in fns and "rhs" in fns:
        total = fns["mass_matrix"].ops + fns["rhs"].ops
        op_lines.append(f"Arithmetic of {P}_mass_matrix + {P}_rhs: {total.arithmetic}; "
                        f"the seed's algorithm: {seed_ops(robot.n)}")
    plain = ("mass_matrix", "rhs", "dynamics")
    bodies = {name: c.body(fn) for name, fn in fns.items() if name in plain}
    guarded = {name: c.guarded(fn, f"return {P}_ERR_NOT_SPD;") for name, fn in fns.items() if name not in plain}
    fd = None
    if "forward_dynamics_ldlt" in options.wanted():
        dyn = fns["dynamics"]
        solver = ldlt_lines if robot.ndof <= LDLT_UNROLL_MAX else ldlt_loop_lines
        solve, solution = solver(robot.ndof, printer, c.ctype, fail=f"return {P}_ERR_NOT_SPD;")
        fd = dict(check_inputs=c.nonfinite(c.checked_inputs(dyn)), solve=solve,
                  check_result=c.nonfinite(solution),
                  store=[f"ddtheta[{k}] = {v};" for k, v in enumerate(solution)])
    command = options.command or f"gen-rp --links {robot.n} --prefix {P} --real {options.real}"
    how = {"gibbs-appell": "the recursive Gibbs-Appell formulation (Korayem & Shafei)",
           "lagrange": "a Lagrange derivation (the O(n) recursions by Gibbs-Appell)",
           "kane": "Kane's method, sympy.physics.mechanics (the O(n) recursions by Gibbs-Appell)"}
    g = dict(n=robot.n, N=robot.ndof, real=options.real, version=__version__, describe=_describe(robot),
             method=how.get(d.method, d.method),
             command=command, op_lines=op_lines, default_lines=c.defaults(), bodies=bodies,
             want=options.wanted(), fd=fd, guarded=guarded, bake=options.bake, fn=printer.fn,
             coords=_coordinate_lines(robot), fields=_struct_fields(robot, f"{P}_NLINKS"),
             **_exponent_bits(options.real))
    env = _environment(printer)
    dim = dict(n=f"{P}_NLINKS", N=f"{P}_NDOF", NN=f"{P}_NDOF * {P}_NDOF")
    files = {}
    for name, template in ((f"{P}.h", "header.h.jinja"), (f"{P}.c", "source.c.jinja")):
        files[name] = env.get_template(template).render(g=dict(g, file_name=name), P=P, dim=dim)
    if options.sim:
        files.update(generate_sim(robot, options))
    return Generated(files, ops, fns)


def seed_ops(n: int) -> int:
    """The seed's own count: 157n^2 - 168n + 92 additions + 197n^2 - 265n + 109 multiplications."""
    return (157 * n * n - 168 * n + 92) + (197 * n * n - 265 * n + 109)
