"""The language-neutral step after CSE: functions as straight-line code over logical inputs
and outputs.  A backend (backends/c/backend.py for C) decides every spelling: how an input is read,
how an output slot is stored, how a pivot check fails.

    Source("theta", (k,))             theta[k]
    Source("theta", (k,), "sin")      the sine of theta[k] (s_i), computed once per function
    Source("p", ("J", i, a, b))       parameter J of link i, entry (a, b)
    Slot("inertia", (a, b))           I[a, b] and, by symmetry, I[b, a]
    Slot("Re", (k,))                  Re[k]
    Slot("du_dtheta", (i * N + j,))   a matrix output, row-major (matrix_slots)
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import sympy as sp

from .cse import OpCount, optimize
from .description import Robot


@dataclass(frozen=True)
class Source:
    arg: str
    index: tuple
    trig: Optional[str] = None


@dataclass(frozen=True)
class Slot:
    arg: str
    index: tuple


@dataclass
class Function:
    """One generated function: reads, temporaries, outputs; ops counts sin and cos as calls."""

    name: str
    args: tuple                     # argument names in order, inputs then outputs
    reads: list                     # (symbol, Source) actually read, in a fixed order
    temporaries: list               # (symbol, expr) in dependency order
    outputs: list                   # (Slot, expr)
    ops: OpCount = field(default_factory=OpCount)
    checks: list = field(default_factory=list)  # temporaries that must be > 0 (pivots)
    blocks: Optional["Blocks"] = None  # independent parts a backend may emit apart

    @property
    def unused_args(self) -> list:
        read = {src.arg for _, src in self.reads}
        outs = {slot.arg for slot, _ in self.outputs}
        return [a for a in self.args if a not in read | outs]


def sources(robot: Robot, bake: bool = False) -> dict:
    """Every input symbol of the equations and where its value comes from, in a fixed order."""
    src = {}
    for (c, s, co) in robot.trig:
        src[s] = Source("theta", (c.index,), "sin")
        src[co] = Source("theta", (c.index,), "cos")
    for c, sym in zip(robot.coords, robot.theta):
        if c.kind == "l":
            src[sym] = Source("theta", (c.index,))
    for arg, syms in (("dtheta", robot.dtheta), ("ddtheta", robot.ddtheta), ("u", robot.u)):
        for k, sym in enumerate(syms):
            src[sym] = Source(arg, (k,))
    if not bake:
        for e in robot.entries():
            src[e.symbol] = Source("p", (e.param.name, e.link, *e.index))
    return src


def lower(robot: Robot, name: str, args: tuple, definitions, outputs, bake: bool = False,
          checks=()) -> Function:
    """CSE of one function's outputs [(Slot, expr)] and the map of its inputs.

    checks: expressions (pivots) that must be positive; they become temporaries too."""
    src = sources(robot, bake)
    exprs = [e for _, e in outputs] + list(checks)
    block = optimize(definitions, exprs, list(src))
    used = set()
    for _, e in block.assignments:
        used |= e.free_symbols
    for e in block.outputs:
        used |= sp.sympify(e).free_symbols
    reads = [(s, where) for s, where in src.items() if s in used]
    n_out = len(outputs)
    trig = OpCount(calls=sum(1 for _, where in reads if where.trig))  # each sin, cos once
    return Function(name, tuple(args), reads, block.assignments,
                    [(slot, e) for (slot, _), e in zip(outputs, block.outputs[:n_out])],
                    block.ops + trig, list(block.outputs[n_out:]))


def inertia_slots(inertia: sp.Matrix):
    """The upper triangle of I as output slots (the backend mirrors it)."""
    N = inertia.rows
    return [(Slot("inertia", (a, b)), inertia[a, b]) for a in range(N) for b in range(a, N)]


def vector_slots(arg: str, values):
    return [(Slot(arg, (k,)), v) for k, v in enumerate(values)]


def matrix_slots(arg: str, M: sp.Matrix):
    """Every entry of M as a slot of a row-major array: [i][j] at i * cols + j."""
    return [(Slot(arg, (i * M.cols + j,)), M[i, j]) for i in range(M.rows) for j in range(M.cols)]


@dataclass
class Blocks:
    """A Function's temporaries and outputs as a shared part and independent blocks (the
    directions of forward-mode derivatives): a block reads the inputs, the shared part
    and itself only, so a backend may emit each apart (small functions compile fast).
    blocks: [(keys, temporaries, [(k, expr)])], k the position in Function.outputs;
    rest: the outputs of no block (numbers)."""

    shared: list
    blocks: list
    rest: list


def independent_blocks(fn: Function, keys: dict) -> Optional[Blocks]:
    """Split fn by `keys` (symbol -> key, e.g. the direction of a derivative symbol): a
    temporary belongs to the keys it depends on; keys met together are merged.  None if
    that leaves fewer than two blocks."""
    tags, parent = {}, {}

    def root(k):
        while parent.setdefault(k, k) != k:
            k = parent[k]
        return k

    def tag(expr, own=None):
        t = {root(keys[own])} if own in keys else set()
        for a in sp.sympify(expr).free_symbols:
            t |= {root(k) for k in tags.get(a, ())}
        if len(t) > 1:  # met together: one block, named by its first key (sets have no order)
            first = min(t, key=repr)
            for k in t:
                parent[k] = first
            t = {first}
        return t

    for sym, expr in fn.temporaries:
        tags[sym] = tag(expr, sym)
    out_tags = [tag(e) for _, e in fn.outputs]
    shared = [(s, e) for s, e in fn.temporaries if not tags[s]]
    groups = {}
    for sym, expr in fn.temporaries:
        if tags[sym]:
            groups.setdefault(root(next(iter(tags[sym]))), ([], []))[0].append((sym, expr))
    rest = []
    for k, ((_, e), t) in enumerate(zip(fn.outputs, out_tags)):
        if t:
            groups.setdefault(root(next(iter(t))), ([], []))[1].append((k, e))
        else:
            rest.append((k, e))
    if len(groups) < 2:
        return None
    members = {}
    for k in parent:
        members.setdefault(root(k), []).append(k)
    blocks = [(tuple(sorted(members.get(r, [r]), key=repr)), temps, outs) for r, (temps, outs) in groups.items()]
    return Blocks(shared, blocks, rest)
