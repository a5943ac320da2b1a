"""The pipeline: robot + options -> derivations -> CSE and IR (ir.py) -> the C backend
(backends/c/) -> the text of P.h, P.c (and P_sim.h, P_sim.c).  Orchestration only: the
derivations live in derive/, every C spelling in backends/c/."""
from __future__ import annotations

import inspect
from dataclasses import dataclass, field, replace
from typing import Callable, Optional

from .backends.c.backend import CBackend
from .backends.c.batch import batch_ops
from .backends.c.printer import spd_tolerance
from .backends.c.sim import generate_sim
from .derive.aba import derive_forward
from .derive import kinematics
from .derive.gibbs_appell import Derivation, derive, derive_inverse
from .description import Robot
from .ir import inertia_slots, lower, vector_slots
from .options import Options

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
    for name, (args, outputs) in specs.items():
        if name in want:
            say(f"common subexpressions: {name}")
            fns[name] = lower(robot, name, args, d.definitions, outputs, bake)
    fns.update(_lower_recursions(robot, options, say))
    fns.update(_lower_kinematics(robot, options, say))
    return fns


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


def generate(robot: Robot, options: Optional[Options] = None, *, derivation: Optional[Derivation] = None,
             progress: Optional[Callable[[str], None]] = None) -> Generated:
    """P.h and P.c (and P_sim.h, P_sim.c with options.sim) for `robot`.

    options: an options.Options (default Options()); derivation: I and Re derived already
    (derive/methods.py), else by Gibbs-Appell; progress: called with the name of each stage.
    Deterministic: the same robot and options give byte-identical files."""
    options = _check(robot, options)
    say = progress or (lambda _m: None)
    d = derivation or derive(robot, progress=say)
    fns = lower_all(robot, d, options, say)
    c = CBackend(robot, options)
    P = c.P
    ops = {f"{P}_{name}": fn.ops for name, fn in fns.items()}
    solver = None
    if "forward_dynamics_ldlt" in options.wanted():
        solver = c.solver()  # P_dynamics, then the LDL^T lines
        ops[f"{P}_forward_dynamics_ldlt"] = fns["dynamics"].ops + solver.ops
    ops.update(batch_ops(fns, options.wanted(), P))  # per state
    op_lines = [f"{name}: {count} (sin/cos included in calls)" for name, count in ops.items()]
    if "mass_matrix" in fns and "rhs" in fns:
        total = fns["mass_matrix"].ops + fns["rhs"].ops
        op_lines.append(f"Arithmetic of {P}_mass_matrix + {P}_rhs: {total.arithmetic}; "
                        f"the seed's algorithm: {seed_ops(robot.n)}")
    command = options.command or f"gen-rp --links {robot.n} --prefix {P} --real {options.real}"
    files = c.render(fns, solver, method=METHOD_TEXT.get(d.method, d.method), command=command,
                     op_lines=op_lines)
    if options.sim:
        files.update(_sim_files(robot, replace(options, command=command)))
    return Generated(files, ops, fns)


def _sim_files(robot: Robot, options: Options) -> dict:
    """P_sim.h and P_sim.c.  A shim while backends/c/sim.py still takes (robot, prefix, real,
    command=): remove the second branch once it takes (robot, options, lower=None, upper=None)."""
    if "options" in inspect.signature(generate_sim).parameters:
        return generate_sim(robot, options)
    return generate_sim(robot, options.prefix_for(robot), options.real, command=options.command)


def seed_ops(n: int) -> int:
    """The seed's own count: 157n^2 - 168n + 92 additions + 197n^2 - 265n + 109 multiplications."""
    return (157 * n * n - 168 * n + 92) + (197 * n * n - 265 * n + 109)
