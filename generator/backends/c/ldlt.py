"""The LDL^T solve of I Theta'' = Re as C lines: unrolled up to LDLT_UNROLL_MAX, loops beyond."""
from __future__ import annotations

import sympy as sp

from .printer import RpPrinter


def ldlt_lines(N: int, printer: RpPrinter, ctype: str, fail: str = "return 2;"):
    """Unrolled LDL^T of the lower triangle of a[N*N], then the solve for b; runs `fail`
    if a pivot is not clearly positive.  Returns (lines, names of the solution), and
    writes nothing: the caller checks the solution and stores it."""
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
    return out, [f"sx{i}" for i in range(N)]


LDLT_UNROLL_MAX = 12  # larger N: loops (the unrolled O(N^3) lines cost minutes of compile time)


def ldlt_loop_lines(N: int, printer: RpPrinter, ctype: str, fail: str = "return 2;"):
    """The same LDL^T and solve as ldlt_lines, as loops over a[N*N] (L overwrites the
    strict lower triangle); for large N.  Returns (lines, names of the solution)."""
    lit = printer.literal
    tol = lit(sp.Float(8 * N * (2.0**-52 if printer.real == "double" else 2.0**-23), 3))
    fabs = f"fabs{printer.fn}"
    return [
        f"{ctype} dg[{N}], sy[{N}], sx[{N}];",
        "int i, j, k;",
        f"for (j = 0; j < {N}; ++j) {{",
        f"    {ctype} dj = a[j * {N} + j];",
        f"    for (k = 0; k < j; ++k) dj -= a[j * {N} + k] * a[j * {N} + k] * dg[k];",
        f"    if (!(dj > {tol}*{fabs}(a[j * {N} + j]))) {fail}",
        "    dg[j] = dj;",
        f"    for (i = j + 1; i < {N}; ++i) {{",
        f"        {ctype} w = a[i * {N} + j];",
        f"        for (k = 0; k < j; ++k) w -= a[i * {N} + k] * a[j * {N} + k] * dg[k];",
        f"        a[i * {N} + j] = w / dj;",
        "    }",
        "}",
        f"for (i = 0; i < {N}; ++i) {{  /* L y = b */",
        f"    {ctype} s = b[i];",
        f"    for (k = 0; k < i; ++k) s -= a[i * {N} + k] * sy[k];",
        "    sy[i] = s;",
        "}",
        f"for (i = {N} - 1; i >= 0; --i) {{  /* D L^T x = y */",
        f"    {ctype} s = sy[i] / dg[i];",
        f"    for (k = i + 1; k < {N}; ++k) s -= a[k * {N} + i] * sx[k];",
        "    sx[i] = s;",
        "}",
    ], [f"sx[{i}]" for i in range(N)]
