"""C printing: how expressions, literals and the unrolled solver look in the output.

Templates only place the lines made here; no SymPy reaches them.
"""
from __future__ import annotations

import sympy as sp
from sympy.printing.c import C99CodePrinter

from .cse import Block
from .description import Robot, _J_INDEX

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


def input_sources(robot: Robot) -> dict:
    """Each input symbol and the C expression that reads it (0-based arrays)."""
    n = robot.n
    src = {}
    for i in range(n):
        src[robot.sin[i]] = ("sin", f"theta[{i}]")
        src[robot.cos[i]] = ("cos", f"theta[{i}]")
        src[robot.l[i]] = (None, f"theta[{n + i}]")
        src[robot.dq[i]] = (None, f"dtheta[{i}]")
        src[robot.dl[i]] = (None, f"dtheta[{n + i}]")
        src[robot.tau[i]] = (None, f"u[{i}]")
        src[robot.force[i]] = (None, f"u[{n + i}]")
        src[robot.L[i]] = (None, f"p->L[{i}]")
        src[robot.mu[i]] = (None, f"p->mu[{i}]")
        J = robot.J(i)
        for (a, b) in _J_INDEX:
            src[J[a, b]] = (None, f"p->J[{i}][{a}][{b}]")
    for k, g in enumerate(robot.gravity):
        src[g] = (None, f"p->gravity[{k}]")
    return src


def function_lines(robot: Robot, block: Block, targets, printer: RpPrinter, ctype: str):
    """C statements of one function body: read inputs, intermediates, outputs.

    targets[k] is the list of C lvalues that output k is stored into.
    Returns (lines, used_arrays) where used_arrays names the arguments read.
    """
    used = set()
    for _, e in block.assignments:
        used |= e.free_symbols
    for e in block.outputs:
        used |= sp.sympify(e).free_symbols
    lines, arrays = [], set()
    for sym, (fn, where) in input_sources(robot).items():  # fixed order
        if sym in used:
            arrays.add(where.split("[")[0].split("->")[0])
            value = f"{fn}{printer.fn}({where})" if fn else where
            lines.append(f"const {ctype} {sym.name} = {value};")
    for sym, expr in block.assignments:
        lines.append(f"const {ctype} {sym.name} = {printer.doprint(expr)};")
    for lvalues, expr in zip(targets, block.outputs):
        lines.append(f"{' = '.join(lvalues)} = {printer.doprint(sp.sympify(expr))};")
    return lines, arrays


def ldlt_lines(N: int, printer: RpPrinter, ctype: str, fail: str = "return 2;"):
    """Unrolled LDL^T of the lower triangle of a[N*N], then the solve for b; runs `fail`
    (before writing anything) if a pivot is not clearly positive."""
    lit = printer.literal
    tol = lit(sp.Float(8 * N * (2.0**-52 if printer.real == "double" else 2.0**-23), 3))
    out = []

    def L(i, j):
        return f"L{i}_{j}"

    def W(i, j):
        return f"W{i}_{j}"  # W = L D, saves multiplications

    for j in range(N):
        d = f"a[{j * N + j}]" + "".join(f" - {W(j, k)}*{L(j, k)}" for k in range(j))
        out.append(f"const {ctype} d{j} = {d};")
        out.append(f"if (!(d{j} > {tol}*fabs{printer.fn}(a[{j * N + j}]))) {fail}")
        out.append(f"const {ctype} r{j} = {lit(1)}/d{j};")
        for i in range(j + 1, N):
            w = f"a[{i * N + j}]" + "".join(f" - {W(i, k)}*{L(j, k)}" for k in range(j))
            out.append(f"const {ctype} {W(i, j)} = {w};")
            out.append(f"const {ctype} {L(i, j)} = {W(i, j)}*r{j};")
    for i in range(N):  # L y = b
        y = f"b[{i}]" + "".join(f" - {L(i, k)}*sy{k}" for k in range(i))
        out.append(f"const {ctype} sy{i} = {y};")
    for i in range(N - 1, -1, -1):  # D L^T x = y
        x = f"sy{i}*r{i}" + "".join(f" - {L(k, i)}*sx{k}" for k in range(i + 1, N))
        out.append(f"const {ctype} sx{i} = {x};")
    for i in range(N):
        out.append(f"ddtheta[{i}] = sx{i};")
    return out
