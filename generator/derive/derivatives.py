"""Analytical derivatives of the O(n) recursions: forward mode over their named intermediates.

Each definition s = f(a_1, .., a_m) of a recursion (gibbs_appell.Recursion) gets, for every
direction x_j it depends on, a new named symbol
    D_j s = sum_k (df/da_k) D_j a_k,
the partials df/da_k named once and shared by all directions; a zero D_j s is dropped, so
a direction costs only the steps downstream of its input and the result keeps the
recursion's structure (O(n) per direction) with small pieces for CSE.  The closed form is
never expanded.  Angles enter through s_i = sin(q_i), c_i = cos(q_i) (ir.sources):
D s_i = c_i, D c_i = -s_i in the direction of q_i.

    du/dtheta, du/ddtheta    forward mode through derive_inverse: 2N directions, O(n^2)
    du/dddtheta = I          the mass matrix of gibbs_appell.derive (not repeated here)
    dFD/dtheta, dFD/ddtheta, dFD/du = I^-1
                             N <= FD_RECURSION_MAX (backends/c/derivatives.py): forward mode
                             through aba.derive_forward (the articulated-body recursion): 3N
                             directions, O(n) each, O(n^2) in all; its pivots stay the checks.
                             Larger N: dFD/dx = -I^-1 dID/dx at ddtheta = FD(x) (Carpentier &
                             Mansard, RSS 2018), composed by the backend from the functions
                             above and an LDL^T of I (O(N^3) for the 3N right-hand sides).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Optional

import sympy as sp

from ..description import Robot
from .gibbs_appell import Recursion, derive_inverse
from .symbolic import _trivial


@dataclass
class Jacobians:
    """Jacobians of a recursion's outputs, in terms of the inputs and named intermediates.

    matrices: name -> sympy Matrix (rows: the recursion's outputs, Theta order; columns:
    the inputs of that name, Theta order), row-major [i][j] = d out_i / d in_j.
    definitions: (symbol, expression) pairs in dependency order (the recursion's own and
    the derivatives'); inputs: the symbols they may read; directions: derivative symbol ->
    its direction, ("theta", k) or ("dtheta", k) (the partials, shared, have none)."""

    robot: Robot
    definitions: list
    matrices: dict
    inputs: list
    method: str
    directions: dict = field(default_factory=dict)

    def substitute(self, values: dict) -> "Jacobians":
        defs = [(s, e.xreplace(values)) for s, e in self.definitions]
        return Jacobians(self.robot, defs, {k: m.xreplace(values) for k, m in self.matrices.items()},
                         self.inputs, self.method, self.directions)


def coordinate_seeds(robot: Robot) -> dict:
    """symbol -> {direction: derivative} of the generator's inputs, directions
    ("theta", k) and ("dtheta", k) for each coordinate k of Theta."""
    seeds = {}
    for c in robot.coords:
        t = ("theta", c.index)
        if c.kind == "q":
            s, co = robot.sin[c.link], robot.cos[c.link]
            seeds[s], seeds[co] = {t: co}, {t: -s}
            seeds[robot.q[c.link]] = {t: sp.S.One}  # no recursion reads q_i itself; for safety
        else:
            seeds[robot.l[c.link]] = {t: sp.S.One}
    for k, sym in enumerate(robot.dtheta):
        seeds[sym] = {("dtheta", k): sp.S.One}
    return seeds


def _direction_name(direction) -> str:
    kind, k = direction
    return f"D{dict(theta='t', dtheta='v', u='u')[kind]}{k}"


def forward_mode(definitions, exprs, seeds: dict, directions):
    """Forward-mode derivatives of exprs through definitions.

    seeds: input symbol -> {direction: d symbol / d direction} (absent: 0).
    Returns (definitions, rows, keys): the definitions with the partials and the direction
    derivatives after each one (dependency order kept), rows[i][j] = d exprs[i] /
    d directions[j] as expressions in those symbols (0 where it does not depend), and
    keys: each named derivative symbol -> its direction."""
    taken = {s.name for s, _ in definitions} | {s.name for s in seeds if isinstance(s, sp.Symbol)}
    deriv = {s: dict(d) for s, d in seeds.items()}
    out, keys = [], {}

    def name(expr, label, direction=None):
        """expr as a new symbol in `out` (numbers, symbols and -symbol stay as they are)."""
        if _trivial(expr):
            return expr
        if label in taken:
            raise ValueError(f"derivative name {label!r} is already an intermediate")
        taken.add(label)
        sym = sp.Symbol(label, real=True)
        out.append((sym, expr))
        if direction is not None:
            keys[sym] = direction
        return sym

    def differentiate(f, label, named=True, own=None):
        """{direction: expr} of f, each named D<direction>_<label> if `named`; own: the
        symbol f defines (d(1/a)/da = -own^2: a product, not a division)."""
        args = [a for a in sorted(f.free_symbols, key=lambda s: s.name) if a in deriv]
        partial = {}

        def get(a):  # df/da, named once for all directions
            if a not in partial:
                reciprocal = own is not None and f.is_Pow and f.exp == -1 and f.base == a
                partial[a] = name(-own * own if reciprocal else sp.diff(f, a), f"Dp_{label}_{a.name}")
            return partial[a]
        result = {}
        for d in directions:
            terms = [get(a) * deriv[a][d] for a in args if d in deriv[a]]
            value = sp.Add(*terms)
            if value == 0:
                continue
            result[d] = name(value, f"{_direction_name(d)}_{label}", d) if named else value
        return result

    for s, f in definitions:
        out.append((s, f))
        d = differentiate(sp.sympify(f), s.name, own=s)
        if d:
            deriv[s] = d
    rows = []
    for i, e in enumerate(exprs):
        d = differentiate(sp.sympify(e), f"out{i}", named=False)
        rows.append([d.get(j, sp.S.Zero) for j in directions])
    return out, rows, keys


def inverse_dynamics_derivatives(robot: Robot, rec: Optional[Recursion] = None,
                                 progress: Optional[Callable[[str], None]] = None) -> Jacobians:
    """du/dtheta and du/ddtheta (N x N each) of u = ID(theta, dtheta, ddtheta) by forward
    mode through derive_inverse's recursion: O(n) per direction, O(n^2) in all."""
    say = progress or (lambda _m: None)
    rec = rec or derive_inverse(robot, progress=say)
    N = robot.ndof
    directions = [("theta", k) for k in range(N)] + [("dtheta", k) for k in range(N)]
    say("forward-mode derivatives of inverse dynamics")
    defs, rows, keys = forward_mode(rec.definitions, list(rec.outputs), coordinate_seeds(robot), directions)
    du_dtheta = sp.Matrix(N, N, lambda i, j: rows[i][j])
    du_ddtheta = sp.Matrix(N, N, lambda i, j: rows[i][N + j])
    return Jacobians(robot, defs, {"du_dtheta": du_dtheta, "du_ddtheta": du_ddtheta}, rec.inputs,
                     "forward-mode derivatives of the gibbs-appell inverse dynamics", keys)


def forward_dynamics_derivatives(robot: Robot, rec: Recursion,
                                 progress: Optional[Callable[[str], None]] = None) -> Jacobians:
    """ddtheta = FD(theta, dtheta, u) and dFD/dtheta, dFD/ddtheta, dFD/du (N x N each) by
    forward mode through the articulated-body recursion rec (aba.derive_forward): O(n) per
    direction, O(n^2) in all; matrices["ddtheta"] is FD itself (N x 1)."""
    say = progress or (lambda _m: None)
    N = robot.ndof
    seeds = coordinate_seeds(robot)
    for k, sym in enumerate(robot.u):
        seeds[sym] = {("u", k): sp.S.One}
    directions = [(kind, k) for kind in ("theta", "dtheta", "u") for k in range(N)]
    say("forward-mode derivatives of forward dynamics")
    defs, rows, keys = forward_mode(rec.definitions, list(rec.outputs), seeds, directions)
    block = lambda b: sp.Matrix(N, N, lambda i, j: rows[i][b * N + j])  # noqa: E731
    return Jacobians(robot, defs, {"ddtheta": sp.Matrix(list(rec.outputs)), "dfd_dtheta": block(0),
                                   "dfd_ddtheta": block(1), "dfd_du": block(2)}, rec.inputs,
                     "forward-mode derivatives of the articulated-body forward dynamics", keys)
