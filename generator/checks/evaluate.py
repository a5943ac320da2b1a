"""Evaluate a symbolic result with numpy, batched over states (for checks and benches)."""
from __future__ import annotations

import numpy as np
import symengine as se
import sympy as sp
from sympy.printing.numpy import NumPyPrinter

from ..description import Robot
from ..params import Params


def _inputs(robot: Robot, p: Params, theta, dtheta, u, ddtheta=None) -> dict:
    """Values for every input symbol, as arrays of shape (B,) or scalars."""
    theta, dtheta, u = (np.atleast_2d(np.asarray(a, float)) for a in (theta, dtheta, u))
    vals = {}
    if ddtheta is not None:
        ddtheta = np.atleast_2d(np.asarray(ddtheta, float))
        vals.update({sym: ddtheta[:, k] for k, sym in enumerate(robot.ddtheta)})
    for k, sym in enumerate(robot.theta):
        vals[sym] = theta[:, k]
    for k, (sym, dsym, usym) in enumerate(zip(robot.theta, robot.dtheta, robot.u)):
        vals[dsym], vals[usym] = dtheta[:, k], u[:, k]
    for c, s, co in robot.trig:
        vals[s], vals[co] = np.sin(theta[:, c.index]), np.cos(theta[:, c.index])
    vals.update({e.symbol: p.value(e) for e in robot.entries()})
    return vals


def compile_numpy(definitions, outputs, symbols):
    """A Python function f(*symbol_values) -> list of outputs, built from assignments."""
    printer = NumPyPrinter({"fully_qualified_modules": True})
    args = [f"a{k}" for k in range(len(symbols))]
    rename = {s: sp.Symbol(a) for s, a in zip(symbols, args)}
    lines = [f"def f({', '.join(args)}):"]
    for k, (sym, expr) in enumerate(definitions):
        rename[sym] = sp.Symbol(f"v{k}")
    for k, (sym, expr) in enumerate(definitions):
        lines.append(f"    v{k} = {printer.doprint(expr.xreplace(rename))}")
    outs = [printer.doprint(sp.sympify(e).xreplace(rename)) for e in outputs]
    lines.append(f"    return [{', '.join(outs)}]")
    env = {"numpy": np}
    exec("\n".join(lines), env)
    return env["f"]


def evaluator(robot: Robot, definitions, inertia: sp.Matrix, rhs: sp.Matrix):
    """f(params, theta, dtheta, u) -> (I (B, N, N), Re (B, N))."""
    N = robot.ndof
    probe = _inputs(robot, robot.params(), np.zeros(N), np.zeros(N), np.zeros(N))
    symbols = list(probe)
    if isinstance(inertia, sp.MatrixBase):
        fn = compile_numpy(definitions, list(inertia) + list(rhs), symbols)
    else:  # SymEngine (the Lagrange derivation): its own compiled evaluator
        assert not definitions
        lam = se.Lambdify([se.sympify(s) for s in symbols], list(inertia) + list(rhs), cse=True)

        def fn(*values):
            B = max(np.size(v) for v in values)
            cols = np.stack([np.broadcast_to(np.asarray(v, float), (B,)) for v in values], axis=1)
            return list(np.asarray(lam(cols)).reshape(B, -1).T)

    def run(p: Params, theta, dtheta, u):
        vals = _inputs(robot, p, theta, dtheta, u)
        B = np.atleast_2d(np.asarray(theta)).shape[0]
        out = [np.broadcast_to(np.asarray(o, float), (B,)) for o in fn(*[vals[s] for s in symbols])]
        out = np.stack(out, axis=1)
        return out[:, : N * N].reshape(B, N, N), out[:, N * N:]

    return run


def recursion_evaluator(rec):
    """f(params, theta, dtheta, x) -> (outputs (B, N), pivots (B, P)) for a
    gibbs_appell.Recursion; x is u (forward dynamics) or ddtheta (inverse dynamics),
    whichever the recursion reads."""
    robot = rec.robot
    N = robot.ndof
    zero = np.zeros(N)
    symbols = list(_inputs(robot, robot.params(), zero, zero, zero, zero))
    fn = compile_numpy(rec.definitions, list(rec.outputs) + list(rec.pivots), symbols)

    def run(p: Params, theta, dtheta, x):
        vals = _inputs(robot, p, theta, dtheta, x, x)  # x binds to u and to ddtheta
        B = np.atleast_2d(np.asarray(theta)).shape[0]
        out = np.stack([np.broadcast_to(np.asarray(o, float), (B,)) for o in fn(*[vals[s] for s in symbols])],
                       axis=1)
        return out[:, :N], out[:, N:]

    return run


def jacobians_evaluator(jac):
    """f(params, theta, dtheta, x) -> {name: (B, rows, cols)} for a derivatives.Jacobians;
    x binds to u and to ddtheta, as in recursion_evaluator."""
    robot = jac.robot
    N = robot.ndof
    zero = np.zeros(N)
    symbols = list(_inputs(robot, robot.params(), zero, zero, zero, zero))
    names = list(jac.matrices)
    flat = [e for k in names for e in jac.matrices[k]]
    fn = compile_numpy(jac.definitions, flat, symbols)

    def run(p: Params, theta, dtheta, x):
        vals = _inputs(robot, p, theta, dtheta, x, x)
        B = np.atleast_2d(np.asarray(theta)).shape[0]
        out = [np.broadcast_to(np.asarray(o, float), (B,)) for o in fn(*[vals[s] for s in symbols])]
        result, at = {}, 0
        for k in names:
            rows, cols = jac.matrices[k].shape
            result[k] = np.stack(out[at: at + rows * cols], axis=1).reshape(B, rows, cols)
            at += rows * cols
        return result

    return run


def outputs_evaluator(rec):
    """f(params, theta, dtheta=None) -> outputs (B, K) of any recursion that reads no u
    or ddtheta (the kinematic ones: derive/kinematics.py)."""
    robot = rec.robot
    zero = np.zeros(robot.ndof)
    symbols = list(_inputs(robot, robot.params(), zero, zero, zero, zero))
    fn = compile_numpy(rec.definitions, list(rec.outputs), symbols)

    def run(p: Params, theta, dtheta=None):
        theta = np.atleast_2d(np.asarray(theta, float))
        dtheta = np.zeros_like(theta) if dtheta is None else dtheta
        vals = _inputs(robot, p, theta, dtheta, np.zeros_like(theta), np.zeros_like(theta))
        B = theta.shape[0]
        return np.stack([np.broadcast_to(np.asarray(o, float), (B,)) for o in fn(*[vals[s] for s in symbols])],
                        axis=1)

    return run
