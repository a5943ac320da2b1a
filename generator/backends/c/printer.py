"""C printing: how expressions, literals and the unrolled solver look in the output.

Templates only place the lines made here; no SymPy reaches them.
"""
from __future__ import annotations

import sympy as sp
from sympy.printing.c import C99CodePrinter

REALS = ("double", "float")


class RpPrinter(C99CodePrinter):
    """C99 with powers as products, exact rational literals and float-safe suffixes."""

    def __init__(self, real: str = "double"):
        if real not in REALS:
            raise ValueError(f"real type must be one of {', '.join(REALS)}, got {real!r}")
        super().__init__()
        self.real = real
        self.lit = "F" if real == "float" else ""
        self.fn = "f" if real == "float" else ""

    def literal(self, value) -> str:
        """A real literal of the right type: 2 -> 2.0 (or 2.0F)."""
        v = sp.sympify(value)
        if v.is_Integer:
            return f"{int(v)}.0{self.lit}"
        if v.is_Rational:
            return f"({v.p}.0{self.lit}/{v.q}.0{self.lit})"
        text = repr(float(v))
        if "e" not in text and "." not in text:
            text += ".0"
        return text + self.lit

    def _print_Integer(self, expr):
        return self.literal(expr)

    def _print_Rational(self, expr):
        return self.literal(expr)

    def _print_Float(self, expr):
        return self.literal(expr)

    def _print_Pow(self, expr):
        base, e = expr.args
        if e.is_Integer and 0 < abs(e) <= 8:
            b = self.parenthesize(base, 100)  # atoms stay bare, sums get brackets
            prod = "*".join([b] * int(abs(e)))
            prod = f"({prod})" if abs(e) > 1 else prod
            return prod if e > 0 else f"({self.literal(1)}/{prod})"
        if e == sp.S.Half:
            return f"sqrt{self.fn}({self._print(base)})"
        raise ValueError(f"refusing to print the power {expr}")

    def _print_Function(self, expr):
        name = type(expr).__name__
        if name in ("sin", "cos", "sqrt"):
            return f"{name}{self.fn}({', '.join(self._print(a) for a in expr.args)})"
        raise ValueError(f"refusing to print the function {name}")

    _print_sin = _print_cos = _print_Function
