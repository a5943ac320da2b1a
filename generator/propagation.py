"""Which inputs of a function need an explicit finiteness test (issue 19, fixed cost per call).

A function that returns P_ERR_NONFINITE when an input, a parameter or a result is not
finite tests its results anyway.  An input whose NaN and whose +-inf each provably make a
result non-finite needs no test of its own: the test of the results catches it.  This
module proves that per input, by the operations the IR prints (+, -, *, integer powers,
division, sqrt, sin, cos), whatever the values of the other inputs are:

    x + y, x * y, x^k (k > 0)   a NaN in x gives NaN; an inf in x gives inf or NaN
                                (inf * 0 = NaN, inf - inf = NaN: never a finite number)
    1 / x, x^-k                 a NaN in x gives NaN; an inf gives 0: only NaN goes through
    sqrt(x)                     NaN -> NaN, +inf -> inf, -inf -> NaN
    sin(x), cos(x)              NaN -> NaN, +-inf -> NaN

A comparison (a pivot test) carries nothing: under -ffinite-math-only a compiler may
decide it as if no NaN existed.  tests/test_batch_checks.py plants a NaN and an inf in
every input slot of every function, one at a time, and builds with -O2 and
-O2 -ffast-math, so that the proof is checked against what compilers do.
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .ir import Function, Source

_EMPTY = frozenset()


@dataclass(frozen=True)
class Reach:
    """The inputs (Sources, trig dropped) whose NaN makes a value NaN (nan), whose +-inf
    makes it non-finite (inf), and whose +-inf makes it NaN for certain (inf_nan)."""

    nan: frozenset = _EMPTY
    inf: frozenset = _EMPTY
    inf_nan: frozenset = _EMPTY

    def __or__(self, other: "Reach") -> "Reach":
        return Reach(self.nan | other.nan, self.inf | other.inf, self.inf_nan | other.inf_nan)


NOTHING = Reach()


def _reach(expr, known: dict, memo: dict) -> Reach:
    if expr in memo:
        return memo[expr]
    if expr.is_Symbol:
        out = known.get(expr, NOTHING)
    elif expr.is_Number or not expr.free_symbols:
        out = NOTHING
    elif expr.is_Add or expr.is_Mul:
        out = NOTHING
        for a in expr.args:
            out = out | _reach(a, known, memo)
    elif expr.is_Pow:
        base, e = expr.args
        b = _reach(base, known, memo)
        if e == sp.S.Half:
            out = b
        elif e.is_Integer and e > 0:
            out = b
        else:  # 1/x, 1/x^k, 1/sqrt(x): an infinite x gives 0; only a NaN goes through
            out = Reach(b.nan, b.inf_nan, b.inf_nan)
    elif isinstance(expr, (sp.sin, sp.cos)):
        a = _reach(expr.args[0], known, memo)
        out = Reach(a.nan, a.inf, a.inf)
    else:
        raise ValueError(f"propagation: no rule for {type(expr).__name__} in {expr}")
    memo[expr] = out
    return out


def _where(src: Source) -> Source:
    return Source(src.arg, src.index)


def covered(fn: Function) -> set:
    """The inputs (Sources without trig) whose NaN and +-inf both reach a result of fn."""
    known = {}
    for sym, src in fn.reads:
        one = frozenset([_where(src)])
        # sin and cos of an infinite angle are NaN; a plain read passes an inf on as inf
        known[sym] = Reach(one, one, one) if src.trig else Reach(one, one, _EMPTY)
    memo = {}
    for sym, expr in fn.temporaries:
        known[sym] = _reach(sp.sympify(expr), known, memo)
    total = NOTHING
    for _, expr in fn.outputs:
        total = total | _reach(sp.sympify(expr), known, memo)
    return set(total.nan & total.inf)


def unchecked_by_results(fn: Function) -> list:
    """The inputs fn reads (Sources without trig, in reading order, once each) that the
    test of its results does not catch: these keep an explicit test."""
    reach, out = covered(fn), []
    for _, src in fn.reads:
        where = _where(src)
        if where not in reach and where not in out:
            out.append(where)
    return out
