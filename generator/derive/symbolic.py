"""Small symbolic helpers shared by the derivations: 3-vectors, skew matrices, naming."""
from __future__ import annotations

import sympy as sp

X = sp.Matrix([1, 0, 0])  # x_i in frame i: along link i
Z = sp.Matrix([0, 0, 1])  # z_i in frame i: axis of joint i
ZERO = sp.zeros(3, 1)
_AXES = "xyz"


def cross(a: sp.Matrix, b: sp.Matrix) -> sp.Matrix:
    return sp.Matrix([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def skew(a: sp.Matrix) -> sp.Matrix:
    """The matrix a~ with a~ b = a x b."""
    return sp.Matrix([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])


def _trivial(expr: sp.Expr) -> bool:
    """Numbers, symbols and -symbol are cheaper to keep than to name."""
    if expr.is_Atom:
        return True
    return expr.is_Mul and len(expr.args) == 2 and expr.args[0].is_Number and expr.args[1].is_Symbol


class Namer:
    """Names each intermediate result as a new symbol while a recursion runs.

    As SymPyBotics does, so that expressions never swell with n; ``definitions`` keeps
    the map, in the order the symbols were made (a topological order).
    """

    def __init__(self):
        self.definitions: list[tuple[sp.Symbol, sp.Expr]] = []
        self._taken: set[str] = set()

    def __call__(self, expr, name: str):
        expr = sp.sympify(expr)
        if _trivial(expr):
            return expr
        if name in self._taken:
            raise ValueError(f"intermediate name {name!r} used twice")
        self._taken.add(name)
        sym = sp.Symbol(name, real=True)
        self.definitions.append((sym, expr))
        return sym

    def vec(self, v: sp.Matrix, name: str) -> sp.Matrix:
        return sp.Matrix([self(v[a], f"{name}_{_AXES[a]}") for a in range(3)])

    def sym_mat(self, m: sp.Matrix, name: str) -> sp.Matrix:
        """Name the upper triangle of a symmetric 3x3 matrix and mirror it."""
        out = sp.zeros(3, 3)
        for a in range(3):
            for b in range(a, 3):
                out[a, b] = out[b, a] = self(m[a, b], f"{name}_{_AXES[a]}{_AXES[b]}")
        return out


def substitute_all(definitions, exprs):
    """Inline every intermediate into exprs (small n only: the result can be large)."""
    values = {}
    for sym, expr in definitions:
        values[sym] = expr.xreplace(values)
    return [sp.sympify(e).xreplace(values) for e in exprs]
