"""C printing: how expressions and literals look in the output, and the one
positive-definiteness tolerance of the generated checks.

Templates only place the lines made here; no SymPy reaches them.
"""
from __future__ import annotations

import math
import struct

import sympy as sp
from sympy.core.function import Application
from sympy.printing.c import C99CodePrinter

REALS = ("double", "float")
FUNCTIONS = ("sin", "cos", "sqrt")  # the only calls the generated C makes (with f for float)
EPS = {"double": 2.0**-52, "float": 2.0**-23}  # unit roundoff times 2: DBL_EPSILON, FLT_EPSILON
_EXACT_INT = {"double": 2**53, "float": 2**24}  # integers up to this are exact in the type


class PrintError(ValueError):
    """An expression with no faithful C spelling (a power or function C is not given)."""


class NumberError(PrintError):
    """A number with no faithful C spelling in the real type: not finite, beyond its
    range, or zero in it though not zero (bad input: the description's numbers)."""


def spd_tolerance(real: str, N: int) -> sp.Float:
    """The positive-definiteness tolerance of an N x N symmetric matrix in `real`: 8 N eps.

    A pivot d of a factorisation of A (the LDL^T's d_j, the articulated-body recursion's
    det D of a 2x2 joint block, the simulator's Cholesky) is taken as positive only if
    d > tol * scale, scale the size of the terms d is made of (|a_jj|, D_qq D_ll).  The
    rounding error of d is of order N eps * scale (a sum of at most N products each no
    larger than scale); 8 is the margin, so that a matrix singular to rounding is refused
    and not solved into numbers of size 1/eps.  8 N eps is exact in binary, and so is its
    literal in the C (N = 2: 3.552713678800501e-15 in double, 1.9073486328125e-06F in float)."""
    if real not in EPS:
        raise ValueError(f"real type must be one of {', '.join(REALS)}, got {real!r}")
    if not (isinstance(N, int) and N >= 1):
        raise ValueError(f"spd_tolerance: N must be a whole number >= 1, got {N!r}")
    return sp.Float(8 * N * EPS[real], 3)


class RpPrinter(C99CodePrinter):
    """C99 with powers as products, exact rational literals and float-safe suffixes.

    Refuses what has no faithful C spelling in the real type: non-finite numbers, numbers
    that overflow or flush to zero in it (NumberError), unknown functions and powers
    (PrintError); both are ValueErrors naming what was refused."""

    def __init__(self, real: str = "double"):
        if real not in REALS:
            raise ValueError(f"real type must be one of {', '.join(REALS)}, got {real!r}")
        super().__init__()
        self.real = real
        self.lit = "F" if real == "float" else ""
        self.fn = "f" if real == "float" else ""

    def _fits(self, v) -> float:
        """float(v), after checking that it is a finite real that survives as the real type."""
        shown = str(sp.Float(v, 6)) if v.is_Float else str(v)
        try:
            x = float(v)
        except OverflowError:
            x = math.inf
        except (TypeError, ValueError):
            raise NumberError(f"refusing to print {shown}: not a real number") from None
        if not math.isfinite(x):
            raise NumberError(f"refusing to print the number {shown}: not finite as a {self.real}")
        y = struct.unpack("f", struct.pack("f", x))[0] if self.real == "float" else x
        if not math.isfinite(y):
            raise NumberError(f"refusing to print the number {shown}: beyond the range of a {self.real}")
        if y == 0 and not v.is_zero:
            raise NumberError(f"refusing to print the number {shown}: it is 0 as a {self.real}")
        return x

    def literal(self, value) -> str:
        """A real literal of the right type: 2 -> 2.0 (or 2.0F), 1/3 -> (1.0/3.0).
        ValueError (naming the value) for one not finite, or not representable in the type."""
        v = sp.sympify(value)
        if not v.is_number:
            raise NumberError(f"refusing to print {value!r} as a real literal: not a number")
        x = self._fits(v)
        exact = _EXACT_INT[self.real]
        if v.is_Integer:
            return f"{int(v)}.0{self.lit}"
        if v.is_Rational and abs(v.p) <= exact and v.q <= exact:
            # both exact in the type: the compiler's one division rounds p/q correctly
            return f"({v.p}.0{self.lit}/{v.q}.0{self.lit})"
        text = repr(x)  # the nearest double, shortest form
        if "e" not in text and "." not in text:
            text += ".0"
        return text + self.lit

    def _print_Integer(self, expr):
        return self.literal(expr)

    def _print_Rational(self, expr):
        return self.literal(expr)

    def _print_Float(self, expr):
        return self.literal(expr)

    def _print_not_finite(self, expr):
        raise NumberError(f"refusing to print the number {expr}: not finite")

    _print_Infinity = _print_NegativeInfinity = _print_NaN = _print_ComplexInfinity = _print_not_finite

    def _print_Pow(self, expr):
        base, e = expr.args
        if e.is_Integer and 0 < abs(e) <= 8:
            b = self.parenthesize(base, 100)  # atoms stay bare, sums get brackets
            prod = "*".join([b] * int(abs(e)))
            prod = f"({prod})" if abs(e) > 1 else prod
            return prod if e > 0 else f"({self.literal(1)}/{prod})"
        if e == sp.S.Half:
            return f"sqrt{self.fn}({self._print(base)})"
        raise PrintError(f"refusing to print the power {expr}")

    def _print(self, expr, **kwargs):
        """Every function but sin, cos and sqrt is refused, whatever C99 could spell."""
        if isinstance(expr, (Application, sp.Piecewise, sp.Max, sp.Min)) \
                and type(expr).__name__ not in FUNCTIONS:
            raise PrintError(f"refusing to print the function {type(expr).__name__}")
        return super()._print(expr, **kwargs)

    def _print_Function(self, expr):
        name = type(expr).__name__
        if name in FUNCTIONS:
            return f"{name}{self.fn}({', '.join(self._print(a) for a in expr.args)})"
        raise PrintError(f"refusing to print the function {name}")

    _print_sin = _print_cos = _print_Function
