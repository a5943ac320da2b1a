"""The LDL^T solve of I Theta'' = Re as C lines: unrolled up to LDLT_UNROLL_MAX, loops beyond.

Each line is emitted with the operations one run of it performs (times its loop trips),
so the operation count of the solver is the sum over what was printed, not a formula
kept beside it (tests/test_opcounts.py counts the printed C independently)."""
from __future__ import annotations

from dataclasses import dataclass, field

from ...cse import OpCount
from .printer import RpPrinter, spd_tolerance

LDLT_UNROLL_MAX = 12  # larger N: loops (the unrolled O(N^3) lines cost minutes of compile time)


@dataclass
class Solver:
    """C lines that factor a[N*N] (lower triangle read) and solve for b[N]; `fail` runs if
    a pivot is not clearly positive.  Nothing is written to the caller's outputs: the
    caller checks `solution` (C expressions) and stores it.  ops: one run of the lines,
    fabs counted as a call."""

    lines: list = field(default_factory=list)
    solution: list = field(default_factory=list)
    ops: OpCount = field(default_factory=OpCount)

    def emit(self, line: str, ops: OpCount = OpCount(), times: int = 1) -> None:
        """One line that performs `ops` each time it runs, `times` times per call."""
        self.lines.append(line)
        self.ops += ops * times


def ldlt(N: int, printer: RpPrinter, ctype: str, fail: str = "return 2;") -> Solver:
    """The solver for N coordinates: unrolled up to LDLT_UNROLL_MAX, loops beyond."""
    return (ldlt_lines if N <= LDLT_UNROLL_MAX else ldlt_loop_lines)(N, printer, ctype, fail)


def _less_products(first: str, pairs) -> tuple:
    """`first - a*b - c*d ...` and its operations: one subtraction and one product a pair."""
    return first + "".join(f" - {a}*{b}" for a, b in pairs), OpCount(adds=len(pairs), muls=len(pairs))


def ldlt_lines(N: int, printer: RpPrinter, ctype: str, fail: str = "return 2;") -> Solver:
    """Unrolled LDL^T of the lower triangle of a[N*N] (W = L D saves multiplications),
    then L y = b and D L^T x = y."""
    lit, out = printer.literal, Solver()
    tol = lit(spd_tolerance(printer.real, N))

    def L(i, j):
        return f"L{i}_{j}"

    def W(i, j):
        return f"W{i}_{j}"

    for j in range(N):
        d, ops = _less_products(f"a[{j * N + j}]", [(W(j, k), L(j, k)) for k in range(j)])
        out.emit(f"const {ctype} d{j} = {d};", ops)
        out.emit(f"if (!(d{j} > {tol}*fabs{printer.fn}(a[{j * N + j}]))) {fail}", OpCount(muls=1, calls=1))
        out.emit(f"const {ctype} r{j} = {lit(1)}/d{j};", OpCount(divs=1))
        for i in range(j + 1, N):
            w, ops = _less_products(f"a[{i * N + j}]", [(W(i, k), L(j, k)) for k in range(j)])
            out.emit(f"const {ctype} {W(i, j)} = {w};", ops)
            out.emit(f"const {ctype} {L(i, j)} = {W(i, j)}*r{j};", OpCount(muls=1))
    for i in range(N):  # L y = b
        y, ops = _less_products(f"b[{i}]", [(L(i, k), f"sy{k}") for k in range(i)])
        out.emit(f"const {ctype} sy{i} = {y};", ops)
    for i in range(N - 1, -1, -1):  # D L^T x = y
        x, ops = _less_products(f"sy{i}*r{i}", [(L(k, i), f"sx{k}") for k in range(i + 1, N)])
        out.emit(f"const {ctype} sx{i} = {x};", ops + OpCount(muls=1))
    out.solution = [f"sx{i}" for i in range(N)]
    return out


def ldlt_loop_lines(N: int, printer: RpPrinter, ctype: str, fail: str = "return 2;") -> Solver:
    """The same LDL^T and solve as ldlt_lines, as loops over a[N*N] (L overwrites the
    strict lower triangle); for large N.  `times` is each line's trip count per call."""
    tol = printer.literal(spd_tolerance(printer.real, N))
    fabs, out = f"fabs{printer.fn}", Solver()
    below = N * (N - 1) // 2                                 # (j, k < j) pairs
    below_right = sum(j * (N - 1 - j) for j in range(N))     # (j, i > j, k < j) triples
    mac = OpCount(adds=1, muls=1)                            # s -= x * y
    out.emit(f"{ctype} dg[{N}], sy[{N}], sx[{N}];")
    out.emit("int i, j, k;")
    out.emit(f"for (j = 0; j < {N}; ++j) {{")
    out.emit(f"    {ctype} dj = a[j * {N} + j];")
    out.emit(f"    for (k = 0; k < j; ++k) dj -= a[j * {N} + k] * a[j * {N} + k] * dg[k];",
             OpCount(adds=1, muls=2), below)
    out.emit(f"    if (!(dj > {tol}*{fabs}(a[j * {N} + j]))) {fail}", OpCount(muls=1, calls=1), N)
    out.emit("    dg[j] = dj;")
    out.emit(f"    for (i = j + 1; i < {N}; ++i) {{")
    out.emit(f"        {ctype} w = a[i * {N} + j];")
    out.emit(f"        for (k = 0; k < j; ++k) w -= a[i * {N} + k] * a[j * {N} + k] * dg[k];",
             OpCount(adds=1, muls=2), below_right)
    out.emit(f"        a[i * {N} + j] = w / dj;", OpCount(divs=1), below)
    out.emit("    }")
    out.emit("}")
    out.emit(f"for (i = 0; i < {N}; ++i) {{  /* L y = b */")
    out.emit(f"    {ctype} s = b[i];")
    out.emit(f"    for (k = 0; k < i; ++k) s -= a[i * {N} + k] * sy[k];", mac, below)
    out.emit("    sy[i] = s;")
    out.emit("}")
    out.emit(f"for (i = {N} - 1; i >= 0; --i) {{  /* D L^T x = y */")
    out.emit(f"    {ctype} s = sy[i] / dg[i];", OpCount(divs=1), N)
    out.emit(f"    for (k = i + 1; k < {N}; ++k) s -= a[k * {N} + i] * sx[k];", mac, below)
    out.emit("    sx[i] = s;")
    out.emit("}")
    out.solution = [f"sx[{i}]" for i in range(N)]
    return out
