"""The derivation methods by name, and how any of them reaches the generator's inputs.

The generator (pipeline.generate) reads s_i, c_i for sin(q_i), cos(q_i), the extensions,
rates, forces and parameters, all real SymPy symbols (description.Robot).  Gibbs-Appell
derives in exactly those; Lagrange (SymEngine) and Kane (sympy.physics.mechanics) write
sin(q_i), cos(q_i) and, for SymEngine, symbols without assumptions.  `for_generator`
brings any of them to the inputs, so one CSE, printer and C contract serves all three.
"""
from __future__ import annotations

import math
import time
from typing import Callable, Optional

import symengine as se
import sympy as sp

from ..description import Robot
from .gibbs_appell import Derivation, derive

METHODS = ("gibbs-appell", "lagrange", "kane")


def deriver(method: str) -> Callable[[Robot], Derivation]:
    """The derivation function of a method name (imports Kane's libraries only when asked)."""
    if method == "gibbs-appell":
        return derive
    if method == "lagrange":
        from .lagrange import derive_lagrange
        return derive_lagrange
    if method == "kane":
        from .kane import derive_kane
        return derive_kane
    raise ValueError(f"method must be one of {', '.join(METHODS)}, got {method!r}")


def derive_with(robot: Robot, method: str, progress: Optional[Callable[[str], None]] = None) -> Derivation:
    """I and Re of `robot` by `method`, in the generator's inputs."""
    if method == "gibbs-appell":
        return derive(robot, progress=progress)
    say = progress or (lambda _m: None)
    t0 = time.perf_counter()
    d = deriver(method)(robot)
    say(f"{method}: derived in {time.perf_counter() - t0:.2f} s; to the generator's inputs")
    return for_generator(d)


def for_generator(d: Derivation) -> Derivation:
    """The same equations in the generator's inputs: sin(q_i) -> s_i, cos(q_i) -> c_i,
    SymEngine -> SymPy with the robot's real symbols, sin/cos of numbers (twists, fixed
    angles) -> 17-digit floats as description.joint_rotation writes them.

    Raises ValueError for a trigonometric argument that is not a free angle, a sum of
    them or a number (no method here makes one)."""
    robot = d.robot
    trig = {}
    for i, q in enumerate(robot.q):
        if isinstance(q, sp.Symbol):
            trig[sp.sin(q)], trig[sp.cos(q)] = robot.sin[i], robot.cos[i]
    N = robot.ndof
    if isinstance(d.inertia, se.DenseMatrix) or isinstance(d.rhs, se.DenseMatrix):
        # substitute in SymEngine, then convert its DAG once per shared node
        se_trig = {se.sympify(k): se.Symbol(v.name) for k, v in trig.items()}
        own = robot.theta + robot.dtheta + robot.u + robot.parameters + robot.sin + robot.cos
        convert = _FromSymEngine({s.name: s for s in own if isinstance(s, sp.Symbol)})
        inertia = [convert(v) for v in se.DenseMatrix(d.inertia).subs(se_trig)]
        rhs = [convert(v) for v in se.DenseMatrix(d.rhs).subs(se_trig)]
        defs = [(sp.Symbol(s.name, real=True), convert(se.sympify(e).subs(se_trig)))
                for s, e in d.definitions]
        if not convert.trig:  # nothing left for the (tree-walking) SymPy pass below
            return Derivation(robot, defs, sp.Matrix(N, N, inertia), sp.Matrix(rhs), method=d.method)
    else:
        inertia, rhs, defs = list(d.inertia), list(d.rhs), list(d.definitions)
    inertia = [_trig_to_inputs(sp.sympify(v), trig, robot) for v in inertia]
    rhs = [_trig_to_inputs(sp.sympify(v), trig, robot) for v in rhs]
    defs = [(s, _trig_to_inputs(sp.sympify(e), trig, robot)) for s, e in defs]
    return Derivation(robot, defs, sp.Matrix(N, N, inertia), sp.Matrix(rhs), method=d.method)


class _FromSymEngine:
    """SymEngine -> SymPy, node by node with a memo (SymEngine shares subexpressions; a
    tree walk such as sympify + xreplace visits each use, ~20x slower at n = 4), and
    symbols by name to the robot's real ones (SymEngine keeps no assumptions)."""

    _ops = {"Add": sp.Add, "Mul": sp.Mul, "Pow": sp.Pow, "sin": sp.sin, "cos": sp.cos}

    def __init__(self, symbols: dict):
        self.symbols, self.memo = symbols, {}
        self.trig = False  # met a sin or cos

    def __call__(self, e):
        try:
            return self.memo[e]
        except KeyError:
            pass
        if isinstance(e, se.Symbol):
            out = self.symbols.get(e.name) or sp.Symbol(e.name)
        elif e.is_Number:
            out = e._sympy_()
        else:
            op = self._ops.get(type(e).__name__)
            if op is None:
                out = e._sympy_()  # anything else (pi, ...): the library's own conversion
            else:
                out = op(*[self(a) for a in e.args])
                self.trig = self.trig or op in (sp.sin, sp.cos)
        self.memo[e] = out
        return out


def _trig_to_inputs(expr, trig, robot):
    calls = expr.atoms(sp.sin, sp.cos)
    if not calls:
        return expr
    angles = {q for q in robot.q if isinstance(q, sp.Symbol)}
    sub = {}
    for f in calls:
        if f in trig:
            sub[f] = trig[f]
        elif not f.args[0].free_symbols:
            sub[f] = sp.Float(f.evalf(20), 17)
        elif f.args[0].free_symbols <= angles and f.args[0].is_Add:
            sub[f] = _trig_to_inputs(sp.expand_trig(f), trig, robot)
        else:
            raise ValueError(f"{f} is not a function of the free angles the generator reads")
    return expr.xreplace(sub)


def trig_difference(robot: Robot, a, b) -> dict:
    """a - b, both in the generator's inputs, as a polynomial in every symbol with each
    c_i^2 replaced by 1 - s_i^2 (the reduction modulo s_i^2 + c_i^2 = 1): {monomial:
    coefficient} with the zero terms left out; empty iff a and b are the same function.
    Expanded in SymEngine and reduced term by term (small n only: the polynomial is big)."""
    pairs = [(se.Symbol(s.name), se.Symbol(c.name)) for s, c in zip(robot.sin, robot.cos)
             if isinstance(s, sp.Symbol)]
    diff = se.expand(_doubles(a) - _doubles(b))
    if diff == 0:
        return {}
    terms = {se.Integer(1): diff} if diff.is_Number else diff.as_coefficients_dict()
    out = {}
    for monomial, coeff in terms.items():
        powers = dict(monomial.as_powers_dict()) if monomial != 1 else {}
        expansion = [(powers, coeff)]
        for s, c in pairs:
            e = int(powers.get(c, 0))
            if e < 2:
                continue
            # c^e = c^(e mod 2) (1 - s^2)^(e div 2), binomially
            k = e // 2
            grown = []
            for p, v in expansion:
                for j in range(k + 1):
                    q = dict(p)
                    q[c] = e % 2
                    q[s] = int(q.get(s, 0)) + 2 * j
                    grown.append((q, v * se.Integer((-1) ** j * math.comb(k, j))))
            expansion = grown
        for p, v in expansion:
            key = frozenset((base, int(x)) for base, x in p.items() if int(x) != 0)
            out[key] = out.get(key, 0) + v
    return {k: v for k, v in out.items() if v != 0}


def _doubles(expr):
    """SymEngine form with floats as doubles (MPFR arithmetic is ~10x slower; the
    tolerance of same_function is far above double round-off)."""
    expr = sp.sympify(expr)
    return se.sympify(expr.xreplace({f: sp.Float(float(f), 15) for f in expr.atoms(sp.Float)}))


def same_function(robot: Robot, a, b, tol: float = 1e-12) -> str:
    """Whether a and b (lists of expressions in the generator's inputs) are the same
    functions: 'yes' if every difference reduces to 0, 'yes (floats)' if what is left is
    round-off of float twists (every coefficient a float below tol), 'no' otherwise."""
    worst = 0.0
    for x, y in zip(a, b):
        for coeff in trig_difference(robot, x, y).values():
            if not isinstance(coeff, se.RealDouble) and not isinstance(coeff, se.RealMPFR):
                return "no"  # an exact term is left: a real difference
            worst = max(worst, abs(float(coeff)))
            if worst > tol:
                return "no"
    return "yes" if worst == 0 else "yes (floats)"
