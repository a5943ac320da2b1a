"""The C of the batch functions (issue 19): P_forward_dynamics_batch, P_inverse_dynamics_batch
and P_dynamics_batch, from the same ir.Function as the single call.

Layout: the caller's arrays, state-major (theta[count][NDOF] as one block of count * NDOF
numbers, state k at theta + k * NDOF), one int status per state.  Inside, the states go in
blocks of P_BATCH_LANES: the angles of a block are gathered and passed to the vector hook
P_SINCOS_V in one call, then one loop over the lanes runs the single call's straight-line
code, reading lane j's inputs and writing its results to per-block arrays [result][lane]:
a loop without calls or branches, which compilers vectorise across states.  A last loop
gives each state its status and copies out the results of the states that succeeded.

The status of a state is the single call's (propagation.py: the tests of the results
catch every input they cover; the rest are tested on their own, the parameters once per
call), and a state that fails leaves its outputs untouched, as the single call does.
P_dynamics_batch writes every state's I and Re, as P_dynamics does; its status says
whether an input, a parameter or a result of the state is not finite.
"""
from __future__ import annotations

import textwrap
from dataclasses import replace

import sympy as sp

from ...ir import Function
from ...propagation import unchecked_by_results

# Up to this many coordinates the batch functions are vectorised across states by default
# (Options.batch_route "auto"); beyond, a loop of single calls.  The vector route repeats
# the single call's straight lines inside a loop gcc vectorises, which costs compile time
# and memory that grow faster than the single call's: rp40 (80 coordinates) with the three
# batch functions 155.8 s and 1.57 GB under gcc -O2, 58.2 s and 801 MB without them
# (docs/benchmarks.md); the goals of issue 19 are at n = 3 and 10 (6 and 20 coordinates).
BATCH_VECTOR_MAX = 20


def batch_route(options, N: int) -> str:
    """"vector" or "loop": how the batch functions of a robot with N coordinates run."""
    if options.batch_route != "auto":
        return options.batch_route
    return "vector" if N <= BATCH_VECTOR_MAX else "loop"


BATCHED = {"forward_dynamics": "forward_dynamics_batch", "inverse_dynamics": "inverse_dynamics_batch",
           "dynamics": "dynamics_batch"}
STATE_ARGS = ("theta", "dtheta", "ddtheta", "u")


def batch_values(c, fns: dict) -> dict:
    """Template values (g.batch) of the wanted batch functions; c: the CBackend."""
    want = c.options.wanted()
    one = _one if batch_route(c.options, c.N) == "vector" else _looped
    out = []
    for single, name in BATCHED.items():
        if name in want and single in fns:
            out.append(one(c, single, fns[single]))
    return dict(batch=out)


def _size(P: str, arg: str) -> str:
    """The numbers per state of a batch argument (inertia: NDOF * NDOF; the others NDOF)."""
    return f"{P}_NDOF * {P}_NDOF" if arg == "inertia" else f"{P}_NDOF"


def _state_reads(P: str, fn: Function) -> list:
    """State k's inputs that fn reads, as C lvalues of the caller's arrays, once each."""
    return list(dict.fromkeys(f"{src.arg}[k * {P}_NDOF + {src.index[0]}]" for _, src in fn.reads if src.arg != "p"))


def _looped(c, single: str, fn: Function) -> dict:
    """The loop route: one single call per state.  P_dynamics returns no status, so the
    batch tests what the vector route's status covers: the inputs the function reads, the
    parameters (once per call) and the results of the state."""
    P = c.P
    bits = f"{P}_batch_expbits"
    params = [c.read(src) for _, src in fn.reads if src.arg == "p"]
    outs = [a for a in fn.args if a in {s.arg for s, _ in fn.outputs}]
    call = f"{P}_{single}(p, " + ", ".join(f"{a} + k * ({_size(P, a)})" for a in fn.args if a != "p") + ")"
    return dict(name=f"{single}_batch", single=single, looped=True, call=call, plain=single == "dynamics",
                param_check=_any(bits, params), inputs_bad=_any(bits, _state_reads(P, fn)),
                results=[(a, _size(P, a)) for a in outs], spd=False, vector=[], angles=[], tables=[])


# the batch functions' own names; the IR's (s1, l1, x0, B0_1, ...) never take these
LOCALS = {"W", "ang", "sn", "cs", "xin", "res", "bad", "pivots", "k0", "k", "j", "i", "w", "at", "s", "v",
          "failed", "params_bad", "count", "status", "p"}


def _one(c, single: str, fn: Function) -> dict:
    P, t, pr = c.P, c.ctype, c.printer
    clash = LOCALS & {sym.name for sym, _ in fn.reads + fn.temporaries}
    assert not clash, f"{single}: names {sorted(clash)} of the IR are locals of the batch function"
    ins = [a for a in fn.args if a != "p" and a not in {s.arg for s, _ in fn.outputs}]
    outs = [a for a in fn.args if a in {s.arg for s, _ in fn.outputs}]
    read_args = {src.arg for _, src in fn.reads}
    state_in = [a for a in ins if a in STATE_ARGS]
    bits = f"{P}_batch_expbits"

    # the parameters: read once per call, tested once per call
    params = [(sym, src) for sym, src in fn.reads if src.arg == "p"]
    param_lines = [f"const {t} {sym.name} = {c.read(src)};" for sym, src in params]
    param_check = _any(bits, [c.read(src) for _, src in params])

    # the angles of a block, in one call of the vector hook
    angles = sorted({src.index[0] for _, src in fn.reads if src.trig})
    slot_of = {k: a for a, k in enumerate(angles)}

    # the other inputs of a block, lane-major: xin[slot * W + j]; gathered once per block
    gather = [f"ang[{a} * W + j] = theta[at + {k}];" for a, k in enumerate(angles)]
    slot_in, lane = {}, []
    for sym, src in fn.reads:
        if src.arg == "p":
            continue
        if src.trig:
            arr = "sn" if src.trig == "sin" else "cs"
            lane.append(f"const {t} {sym.name} = {arr}[{slot_of[src.index[0]]} * W + j];")
            continue
        where = (src.arg, src.index[0])
        if where not in slot_in:
            slot_in[where] = len(slot_in)
            gather.append(f"xin[{slot_in[where]} * W + j] = {src.arg}[at + {src.index[0]}];")
        lane.append(f"const {t} {sym.name} = xin[{slot_in[where]} * W + j];")
    lane += [f"const {t} {sym.name} = {pr.doprint(e)};" for sym, e in fn.temporaries]
    tested = []
    for m, (slot, e) in enumerate(fn.outputs):
        e = sp.sympify(e)
        lane.append(f"const {t} o{m} = {pr.doprint(e)};")
        lane.append(f"res[{m} * W + j] = o{m};")
        if not e.is_Number:
            tested.append(f"o{m}")
    # inputs of the state that no result covers: tested with the results, lane by lane
    tested += [f"xin[{slot_in[(s.arg, s.index[0])]} * W + j]" for s in unchecked_by_results(fn)
               if s.arg != "p" and (s.arg, s.index[0]) in slot_in]
    tested += [f"ang[{slot_of[s.index[0]]} * W + j]" for s in unchecked_by_results(fn)
               if s.arg == "theta" and (s.arg, s.index[0]) not in slot_in and s.index[0] in slot_of]
    lane.append(f"bad[j] = {' | '.join(f'{bits}({v})' for v in tested) or '0'};")
    if fn.checks:  # the pivots, > 0 by their bits (no comparison: vectorises at any width)
        lane.append(f"pivots[j] = {' | '.join(f'{P}_batch_notpos({pr.doprint(ch)})' for ch in fn.checks)};")

    # a failed state: is an input of it not finite?  (the parameters are known finite here)
    inputs_bad = _any(bits, _state_reads(P, fn))

    store, tables = _stores(c, fn)
    # the copy through the index table by 4 x 4 transposes (P_dynamics_batch from N = 11 on):
    # straight lines of stores are as fast (gcc pairs them), measured at n = 3
    vector = _vector_stores(c, fn) if c.options.real == "double" and tables else []
    assert not vector or single == "dynamics", single  # a state that fails is written too
    return dict(name=f"{single}_batch", single=single, looped=False, ins=ins, outs=outs, state_in=state_in, vector=vector,
                unused=[a for a in ins if a not in read_args] + (["p"] if not params else []),
                params=param_lines, param_check=param_check, angles=angles, gather=gather, nin=len(slot_in), lane=lane,
                spd=bool(fn.checks), inputs_bad=inputs_bad, store=store, tables=tables, nres=len(fn.outputs),
                plain=single == "dynamics")


STRAIGHT_MAX = 128  # stores per state copied line by line; more go through an index table


def _stores(c, fn: Function):
    """The copy of state k's results (lane j of res[m * W + j]) to the caller's arrays, and
    the index tables it reads.  Line by line up to STRAIGHT_MAX stores; beyond, one loop per
    output argument through a table (entry -> slot): 420 stores in one loop (I and Re at
    n = 10) cost gcc's induction-variable pass seconds, and are no faster."""
    P, lines, tables = c.P, [], []
    targets = [(m, slot.arg, v[len(slot.arg) + 1:-1]) for m, (slot, _) in enumerate(fn.outputs)
               for v in c.lvalues(slot)]
    size = {a: _size(P, a) for _, a, _ in targets}
    if len(targets) <= STRAIGHT_MAX:
        return [f"{a}[k * ({size[a]}) + {e}] = res[{m} * W + j];" for m, a, e in targets], []
    for arg in dict.fromkeys(a for _, a, _ in targets):
        source = {int(e): m for m, a, e in targets if a == arg}
        assert sorted(source) == list(range(len(source))), arg  # every entry written once
        name = f"{P}_{fn.name}_batch_{arg}"
        rows = textwrap.wrap(", ".join(str(source[e]) for e in range(len(source))), 88)
        tables.append("\n".join([f"static const int {name}[{len(source)}] = {{  /* entry -> result */"]
                                 + [f"    {row}" for row in rows] + ["};"]))
        lines.append(f"for (i = 0; i < {len(source)}; ++i) {arg}[k * ({size[arg]}) + i] = res[{name}[i] * W + j];")
    return lines, tables


def _vector_stores(c, fn: Function) -> list:
    """The copy of four states' results at once (lanes j..j+3, states k..k+3) through
    P_batch_t4, the 4 x 4 transpose of doubles in SSE2 or AVX registers (batch.c.jinja):
    a loop over _stores' table, four entries of each state per call; the last E % 4
    entries of an output lane by lane."""
    P, lines = c.P, []
    targets = [(m, slot.arg, int(v[len(slot.arg) + 1:-1])) for m, (slot, _) in enumerate(fn.outputs)
               for v in c.lvalues(slot)]
    for arg in dict.fromkeys(a for _, a, _ in targets):
        source = {e: m for m, a, e in targets if a == arg}
        assert sorted(source) == list(range(len(source))), arg  # every entry written once
        size = _size(P, arg)
        whole = len(source) - len(source) % 4
        table = f"{P}_{fn.name}_batch_{arg}"
        rows = ", ".join(f"res + {table}[i{f' + {r}' if r else ''}] * W + j" for r in range(4))
        lines.append(f"for (i = 0; i < {whole}; i += 4) {P}_batch_t4({arg} + k * ({size}) + i, {size}, {rows});")
        for e in range(whole, len(source)):
            lines.append(f"for (i = 0; i < 4; ++i) {arg}[(k + i) * ({size}) + {e}] = res[{source[e]} * W + j + i];")
    return lines


def _any(bits: str, values: list):
    """The OR of the exponent bits of values (its top bit: one is not finite), or None."""
    return " | ".join(f"{bits}({v})" for v in values) if values else None


def batch_ops(fns: dict, options, P: str, N: int, ops: dict) -> dict:
    """"P_<name>_batch" -> OpCount per state: the single call's arithmetic, and a sine and a
    cosine per angle (the vector hook gives both); on the loop route the count reported for
    the single call it makes (ops: P_dynamics may be P_mass_matrix + P_rhs)."""
    out, want, vector = {}, options.wanted(), batch_route(options, N) == "vector"
    for single, name in BATCHED.items():
        if name in want and single in fns:
            fn = fns[single]
            trig = [src for _, src in fn.reads if src.trig]
            angles = {src.index[0] for src in trig}
            out[f"{P}_{name}"] = (replace(fn.ops, calls=fn.ops.calls - len(trig) + 2 * len(angles)) if vector
                                  else ops[f"{P}_{single}"])
    return out
