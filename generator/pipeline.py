"""The pipeline: robot + options -> derivations -> CSE and IR (ir.py) -> the C backend
(backends/c/) -> the text of P.h, P.c (and P_sim.h, P_sim.c; P_casadi.c by backends/casadi/).
Orchestration only: the derivations live in derive/, every C spelling in backends/."""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Callable, Optional

from .backends.c.backend import CBackend, dynamics_route
from .backends.c.derivatives import composed_ops, fd_route
from .backends.c.batch import batch_ops, batch_route
from .backends.c.printer import spd_tolerance
from .backends.c.sim import generate_sim
from .backends.casadi.wrapper import generate_casadi
from .derive.aba import derive_forward
from .derive import kinematics
from .derive.derivatives import forward_dynamics_derivatives, inverse_dynamics_derivatives
from .derive.gibbs_appell import Derivation, derive, derive_inverse
from .description import Robot
from .ir import Function, independent_blocks, inertia_slots, lower, matrix_slots, vector_slots
from .options import Options
from .params import check_numbers

METHOD_TEXT = {"gibbs-appell": "the recursive Gibbs-Appell formulation (Korayem & Shafei)",
               "lagrange": "a Lagrange derivation (the O(n) recursions by Gibbs-Appell)",
               "kane": "Kane's method, sympy.physics.mechanics (the O(n) recursions by Gibbs-Appell)"}


@dataclass
class Generated:
    files: dict          # file name -> text
    ops: dict            # "<prefix>_<function>" -> OpCount of one call (sin/cos counted as calls)
    functions: dict = field(default_factory=dict)  # name -> ir.Function


def _check(robot, options) -> Options:
    if not isinstance(robot, Robot):
        raise TypeError(f"robot must be a description.Robot, got {type(robot).__name__}")
    return Options.given(options)


def lower_all(robot: Robot, d: Derivation, options: Options, say=lambda _m: None) -> dict:
    """The language-neutral functions of the options, from one derivation."""
    options = _check(robot, options)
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
    # P_dynamics by calls (backends/c/backend.py) needs the two it calls, asked for or not;
    # its own fused code only a vectorised P_dynamics_batch reads
    by_calls = "dynamics" in want and dynamics_route(robot.ndof) == "calls"
    fused = not by_calls or ("dynamics_batch" in want and batch_route(options, robot.ndof) == "vector")
    for name, (args, outputs) in specs.items():
        if name in want or (by_calls and name != "dynamics"):
            if name == "dynamics" and not fused:
                fns[name] = _dynamics_by_calls(fns["mass_matrix"], fns["rhs"], args)
                continue
            say(f"common subexpressions: {name}")
            fns[name] = lower(robot, name, args, d.definitions, outputs, bake)
    fns.update(_lower_recursions(robot, options, say))
    fns.update(_lower_kinematics(robot, options, say))
    fns.update(_lower_derivatives(robot, options, say))
    return fns


def _dynamics_by_calls(mm: Function, rhs: Function, args: tuple) -> Function:
    """P_dynamics as P_mass_matrix then P_rhs: what it reads and writes, their operations;
    no code of its own (the C backend prints the two calls)."""
    reads = list(dict.fromkeys(mm.reads + rhs.reads))
    return Function("dynamics", args, reads, [], mm.outputs + rhs.outputs, mm.ops + rhs.ops)


def _lower_recursions(robot: Robot, options: Options, say) -> dict:
    """The O(n) functions: forward dynamics by the articulated-body recursion, whose
    pivots become checks (pivot - tol * scale > 0), and inverse dynamics."""
    want, fns = options.wanted(), {}
    values = robot.parameter_values() if options.bake else None
    if "forward_dynamics" in want:
        say("articulated-body recursion")
        rec = derive_forward(robot, progress=say)
        rec = rec.substitute(values) if values else rec
        # a nonzero scale belongs to det D of a 2x2 joint block: the tolerance of N = 2
        tol = spd_tolerance(options.real, 2)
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


# The kinematic functions (issue 16): their inputs; the outputs are the parts of the
# derive/kinematics.py result, in order (position, rotation; kinetic, potential; ...).
KINEMATIC_INPUTS = dict(tip_pose=("p", "theta"), frame_origins=("p", "theta"), tip_jacobian=("p", "theta"),
                        tip_pose_jacobian=("p", "theta"),
                        tip_bias=("p", "theta", "dtheta"), energy=("p", "theta", "dtheta"),
                        gravity=("p", "theta"))


def _lower_kinematics(robot: Robot, options: Options, say) -> dict:
    want, fns = options.wanted(), {}
    for name in kinematics.FUNCTIONS:
        if name in want:
            say(f"kinematics: {name}")
            rec = kinematics.DERIVE[name](robot)
            rec = rec.substitute(robot.parameter_values()) if options.bake else rec
            parts = rec.split()
            outputs = [slot for arg, values in parts.items() for slot in vector_slots(arg, values)]
            fns[name] = lower(robot, name, KINEMATIC_INPUTS[name] + tuple(parts), rec.definitions, outputs,
                              options.bake)
    return fns


# The derivatives (issue 17), row-major [i][j] = d out_i / d in_j.  Lowered: the inverse
# dynamics' (forward mode through its recursion) and, for N <= FD_RECURSION_MAX (fd_route,
# backends/c/derivatives.py), the forward dynamics' (forward mode through the
# articulated-body recursion, its pivots as checks).
# Composed in C (the template of the derivatives in backends/c): forward_dynamics_derivatives
# for larger N (FD, inverse_dynamics_derivatives at FD, mass_matrix, an LDL^T solve of 3N
# right-hand sides) and rk4_step (four forward_dynamics and forward_dynamics_derivatives).
DERIVATIVE_SPECS = {
    "inverse_dynamics_derivatives": ("p", "theta", "dtheta", "ddtheta", "du_dtheta", "du_ddtheta"),
    "forward_dynamics_derivatives": ("p", "theta", "dtheta", "u", "ddtheta", "dfd_dtheta", "dfd_ddtheta",
                                     "dfd_du"),
    "rk4_step": ("p", "x", "u", "dt", "x_next", "A", "B"),
}


def _lower_derivatives(robot: Robot, options: Options, say) -> dict:
    if "inverse_dynamics_derivatives" not in options.wanted():
        return {}
    say("forward-mode derivatives of inverse dynamics")
    rec = derive_inverse(robot, progress=say)
    rec = rec.substitute(robot.parameter_values()) if options.bake else rec
    jac = inverse_dynamics_derivatives(robot, rec, progress=say)
    outputs = [slot for arg, M in jac.matrices.items() for slot in matrix_slots(arg, M)]
    name = "inverse_dynamics_derivatives"
    fn = lower(robot, name, DERIVATIVE_SPECS[name], jac.definitions, outputs, options.bake)
    fn.blocks = independent_blocks(fn, jac.directions)  # one per direction: fast to compile
    fns = {name: fn}
    if "forward_dynamics_derivatives" in options.wanted() and fd_route(robot.ndof, options.fd_route) == "recursion":
        name = "forward_dynamics_derivatives"
        rec = derive_forward(robot, progress=say)
        rec = rec.substitute(robot.parameter_values()) if options.bake else rec
        jac = forward_dynamics_derivatives(robot, rec, progress=say)
        outputs = [slot for arg, M in jac.matrices.items() for slot in matrix_slots(arg, M)]
        tol = spd_tolerance(options.real, 2)   # the pivots of P_forward_dynamics, its checks
        checks = [p - tol * s for p, s in zip(rec.pivots, rec.pivot_scales)]
        fn = lower(robot, name, DERIVATIVE_SPECS[name], jac.definitions, outputs, options.bake, checks)
        fn.blocks = independent_blocks(fn, jac.directions)
        fns[name] = fn
    return fns


def generate(robot: Robot, options: Optional[Options] = None, *, derivation: Optional[Derivation] = None,
             progress: Optional[Callable[[str], None]] = None) -> Generated:
    """P.h and P.c for `robot` (P_sim.h, P_sim.c with options.sim; P_casadi.c with casadi).

    options: an options.Options (default Options()); derivation: I and Re derived already
    (derive/methods.py), else by Gibbs-Appell; progress: called with the name of each stage.
    Deterministic: the same robot and options give byte-identical files."""
    options = _check(robot, options)
    say = progress or (lambda _m: None)
    check_numbers(robot, options.real)  # every number fits options.real (DescriptionError)
    d = derivation or derive(robot, progress=say)
    fns = lower_all(robot, d, options, say)
    c = CBackend(robot, options)
    P = c.P
    ops = {f"{P}_{name}": fn.ops for name, fn in fns.items() if name in options.wanted()}
    if "dynamics" in fns and dynamics_route(robot.ndof) == "calls":
        ops[f"{P}_dynamics"] = fns["mass_matrix"].ops + fns["rhs"].ops
    solver = None
    if "forward_dynamics_ldlt" in options.wanted():
        solver = c.solver()  # P_dynamics, then the LDL^T lines
        ops[f"{P}_forward_dynamics_ldlt"] = ops[f"{P}_dynamics"] + solver.ops
    ops.update(composed_ops(P, robot.ndof, ops, options.wanted()))
    ops.update(batch_ops(fns, options, P, robot.ndof, ops))  # per state
    op_lines = [f"{name}: {count} (sin/cos included in calls)" for name, count in ops.items()]
    if "mass_matrix" in options.wanted() and "rhs" in options.wanted():
        total = fns["mass_matrix"].ops + fns["rhs"].ops
        op_lines.append(f"Arithmetic of {P}_mass_matrix + {P}_rhs: {total.arithmetic}; "
                        f"the seed's algorithm: {seed_ops(robot.n)}")
    command = options.command or f"gen-rp --links {robot.n} --prefix {P} --real {options.real}"
    files = c.render(fns, solver, method=METHOD_TEXT.get(d.method, d.method), command=command,
                     op_lines=op_lines)
    if options.sim:
        files.update(generate_sim(robot, replace(options, command=command)))
    if options.casadi:
        files.update(generate_casadi(robot, options, command))
    return Generated(files, ops, fns)


def seed_ops(n: int) -> int:
    """The seed's own count: 157n^2 - 168n + 92 additions + 197n^2 - 265n + 109 multiplications."""
    return (157 * n * n - 168 * n + 92) + (197 * n * n - 265 * n + 109)
