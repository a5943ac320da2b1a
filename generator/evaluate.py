"""Evaluate a symbolic result with numpy, batched over states (for checks and benches)."""
from __future__ import annotations

import numpy as np
import symengine as se
import sympy as sp
from sympy.printing.numpy import NumPyPrinter

from .description import Robot
from .reference import Params


def _inputs(robot: Robot, p: Params, theta, dtheta, u) -> dict:
    """Values for every input symbol, as arrays of shape (B,) or scalars."""
    n = robot.n
    theta, dtheta, u = (np.atleast_2d(np.asarray(a, float)) for a in (theta, dtheta, u))
    vals = {}
    for i in range(n):
        vals[robot.q[i]] = theta[:, i]
        vals[robot.sin[i]] = np.sin(theta[:, i])
        vals[robot.cos[i]] = np.cos(theta[:, i])
        vals[robot.l[i]] = theta[:, n + i]
        vals[robot.dq[i]] = dtheta[:, i]
        vals[robot.dl[i]] = dtheta[:, n + i]
        vals[robot.tau[i]] = u[:, i]
        vals[robot.force[i]] = u[:, n + i]
    J = [[[float(p.J[i][a][b]) for b in range(3)] for a in range(3)] for i in range(n)]
    vals.update(robot.parameter_values(list(map(float, p.L)), list(map(float, p.mu)), J,
                                       list(map(float, p.gravity))))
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
    probe = _inputs(robot, Params.seed(robot.n), np.zeros(N), np.zeros(N), np.zeros(N))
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
