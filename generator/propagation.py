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
decide it as if no NaN existed.

A result needs no test of its own either when it is bounded, a polynomial in sines and
cosines with numeric coefficients (a rotation entry: |R_ij| <= 1): it is finite whenever
its inputs are, and its inputs are caught by the other tests, provided leaving it out
loses no input from the tested results (results_to_test keeps such a result otherwise).  tests/test_batch_checks.py plants a NaN and an inf in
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
    return set(_covers(_reaches(fn)))


BOUND = 2.0 ** 20  # far below the largest float: a bounded result cannot overflow


def _bound(expr, known: dict, memo: dict):
    """An upper bound of |expr| if every input of it is a sine or cosine, else None."""
    if expr in memo:
        return memo[expr]
    out = None
    if expr.is_Symbol:
        out = known.get(expr)
    elif expr.is_Number:
        out = abs(float(expr))
    elif expr.is_Add or expr.is_Mul:
        parts = [_bound(a, known, memo) for a in expr.args]
        if None not in parts:
            out = 0.0 if expr.is_Add else 1.0
            for b in parts:
                out = out + b if expr.is_Add else out * b
    elif expr.is_Pow and expr.args[1].is_Integer and expr.args[1] > 0:
        b = _bound(expr.args[0], known, memo)
        out = None if b is None else b ** int(expr.args[1])
    memo[expr] = out
    return out


def _reaches(fn: Function) -> list:
    """The Reach of each output of fn."""
    known = {}
    for sym, src in fn.reads:
        one = frozenset([_where(src)])
        # sin and cos of an infinite angle are NaN; a plain read passes an inf on as inf
        known[sym] = Reach(one, one, one) if src.trig else Reach(one, one, _EMPTY)
    memo = {}
    for sym, expr in fn.temporaries:
        known[sym] = _reach(sp.sympify(expr), known, memo)
    return [_reach(sp.sympify(expr), known, memo) for _, expr in fn.outputs]


def _covers(reaches) -> frozenset:
    """The inputs whose NaN and +-inf both reach one of these results (not necessarily
    the same one)."""
    total = NOTHING
    for r in reaches:
        total = total | r
    return total.nan & total.inf


def results_to_test(fn: Function) -> list:
    """The positions in fn.outputs of the results the finiteness test must read: every one
    that is not a number, except bounded ones (see above) whose inputs the kept results
    catch as well.  The inputs covered, so unchecked_by_results, stay the same."""
    reach = _reaches(fn)
    known = {sym: 1.0 for sym, src in fn.reads if src.trig}
    memo = {}
    for sym, expr in fn.temporaries:
        known[sym] = _bound(sp.sympify(expr), known, memo)
    keep = [k for k, (_, e) in enumerate(fn.outputs) if not sp.sympify(e).is_Number]
    every = _covers(reach[k] for k in keep)
    for k in list(keep):
        b = _bound(sp.sympify(fn.outputs[k][1]), known, memo)
        if b is not None and b <= BOUND and _covers(reach[j] for j in keep if j != k) == every:
            keep.remove(k)
    return keep


def unchecked_by_results(fn: Function) -> list:
    """The inputs fn reads (Sources without trig, in reading order, once each) that the
    test of its results does not catch: these keep an explicit test."""
    reach, out = covered(fn), []
    for _, src in fn.reads:
        where = _where(src)
        if where not in reach and where not in out:
            out.append(where)
    return out
