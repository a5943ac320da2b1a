"""Common-subexpression elimination over the named intermediates, and operation counts.

The derivation hands over a DAG (named intermediates) and the outputs of one C function.
We keep what the outputs need, let sympy.cse find what is still shared, and order the
result so that every symbol is assigned before it is read.  Deterministic: the order
follows the derivation's, and cse runs with order='canonical'.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp


@dataclass
class OpCount:
    adds: int = 0
    muls: int = 0
    divs: int = 0
    calls: int = 0

    @property
    def arithmetic(self) -> int:
        """Additions, multiplications and divisions (function calls counted apart)."""
        return self.adds + self.muls + self.divs

    def __add__(self, other: "OpCount") -> "OpCount":
        return OpCount(self.adds + other.adds, self.muls + other.muls,
                       self.divs + other.divs, self.calls + other.calls)

    def __mul__(self, times: int) -> "OpCount":
        """The operations of a statement run `times` times (a loop body)."""
        return OpCount(self.adds * times, self.muls * times, self.divs * times, self.calls * times)

    __rmul__ = __mul__

    def __str__(self) -> str:
        return f"{self.adds} adds, {self.muls} muls, {self.divs} divs, {self.calls} calls"


@dataclass
class Block:
    """Straight-line code: assignments (symbol, expr) in order, then the outputs."""

    assignments: list
    outputs: list
    ops: OpCount = field(default_factory=OpCount)


def count_ops(expr, in_add: bool = False) -> OpCount:
    """Operations as printed: a - b is one add; x**3 two muls; -x inside a sum is free."""
    expr = sp.sympify(expr)
    if expr.is_Atom:
        return OpCount()
    if expr.is_Add:
        total = OpCount(adds=len(expr.args) - 1)
        for a in expr.args:
            total += count_ops(a, in_add=True)
        return total
    if expr.is_Mul:
        coeff, factors = expr.as_coeff_mul()
        if coeff == -1 and any(f.is_Number for f in factors):
            # an unevaluated Mul(-1, 0.4, x) prints as -0.4*x: the sign is the literal's
            k = next(k for k, f in enumerate(factors) if f.is_Number)
            coeff, factors = sp.S.One, factors[:k] + (-factors[k],) + factors[k + 1:]
        num = [f for f in factors if not (f.is_Pow and f.exp.is_negative)]
        den = [1 / f for f in factors if f.is_Pow and f.exp.is_negative]
        total = OpCount()
        if coeff == -1:
            total.adds += 0 if in_add else 1  # negation, folded into a subtraction
        elif coeff != 1:
            num.append(coeff)  # one literal, even p/q
        total.muls += max(len(num) - 1, 0)
        if den:  # a*b/(c*d): one division
            total.divs += 1
            total.muls += len(den) - 1
        for f in num + den:
            total += count_ops(f)
        return total
    if expr.is_Pow:
        base, e = expr.args
        inner = count_ops(base)
        if e.is_Integer and e > 0:
            return inner + OpCount(muls=int(e) - 1)
        if e.is_Integer and e < 0:
            return inner + OpCount(divs=1, muls=int(-e) - 1)
        if e == sp.S.Half:
            return inner + OpCount(calls=1)
        return inner + OpCount(calls=1)
    if expr.is_Function:
        total = OpCount(calls=1)
        for a in expr.args:
            total += count_ops(a)
        return total
    raise TypeError(f"cannot count operations of {type(expr).__name__}")


def _needed(definitions, outputs):
    """The definitions that the outputs depend on, in their original order."""
    by_sym = dict(definitions)
    need, stack = set(), [s for e in outputs for s in sp.sympify(e).free_symbols]
    while stack:
        s = stack.pop()
        if s in by_sym and s not in need:
            need.add(s)
            stack.extend(by_sym[s].free_symbols)
    return [(s, e) for s, e in definitions if s in need]


def optimize(definitions, outputs, inputs, prefix: str = "x") -> Block:
    """CSE of one function: `inputs` are the symbols the function reads.

    Raises ValueError if an output needs a symbol that is neither an input nor defined
    (pydy's argument contract: never print an unbound name).
    """
    defs = _needed(definitions, outputs)
    known = set(inputs) | {s for s, _ in defs}
    for s, e in defs:
        _check_bound(e, known, s)
    for e in outputs:
        _check_bound(e, known, "an output")
    n_defs = len(defs)
    exprs = [e for _, e in defs] + [sp.sympify(e) for e in outputs]
    taken = {s.name for s in known}
    names = (sp.Symbol(f"{prefix}{k}", real=True) for k in range(10**9)
             if f"{prefix}{k}" not in taken)
    replacements, reduced = sp.cse(exprs, symbols=names, order="canonical", optimizations=None)
    sub = dict(replacements)
    assignments, done = [], set(inputs)

    def emit_needs(expr):  # cse symbols first, in a fixed order
        for dep in sorted(expr.free_symbols - done, key=lambda s: s.name):
            if dep in sub:
                emit(dep, sub.pop(dep))

    def emit(sym, expr):
        emit_needs(expr)
        assignments.append((sym, expr))
        done.add(sym)

    for (sym, _), expr in zip(defs, reduced[:n_defs]):
        emit(sym, expr)
    for expr in reduced[n_defs:]:
        emit_needs(expr)
    assignments, outs = _drop_unused(*_inline_trivial(assignments, reduced[n_defs:]))
    ops = OpCount()
    for _, e in assignments:
        ops += count_ops(e)
    for e in outs:
        ops += count_ops(e)
    return Block(assignments, outs, ops)


def _inline_trivial(assignments, outputs):
    """Replace a symbol defined as a number, a symbol or -symbol by its value: a negation
    folds into the sums that use it."""
    sub, kept = {}, []
    for s, e in assignments:
        e = e.xreplace(sub)
        if e.is_Atom or (e.is_Mul and e.args[0] == -1 and len(e.args) == 2 and e.args[1].is_Symbol):
            sub[s] = e
        else:
            kept.append((s, e))
    return kept, [sp.sympify(o).xreplace(sub) for o in outputs]


def _drop_unused(assignments, outputs):
    """Leave out assignments nothing reads: inlining can cancel terms (x*t + x*u with
    u = -t is 0), and C compilers warn about the unused temporaries."""
    live = set().union(*(sp.sympify(o).free_symbols for o in outputs))
    kept = []
    for s, e in reversed(assignments):
        if s in live:
            kept.append((s, e))
            live |= e.free_symbols
    return kept[::-1], outputs


def _check_bound(expr, known, where):
    unbound = sp.sympify(expr).free_symbols - known
    if unbound:
        names = ", ".join(sorted(s.name for s in unbound))
        raise ValueError(f"{where} uses symbols bound to no input: {names}")
