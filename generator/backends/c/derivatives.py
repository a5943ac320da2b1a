"""The C of the derivatives (templates/c/derivatives.c.jinja): a Function with independent
blocks (ir.Blocks, one per forward-mode direction) printed as a driver and one small
static function per block, and the operation counts of the template's loops (the LDL^T
solve of the composed P_forward_dynamics_derivatives, P_rk4_step).

Why blocks: straight-line code of all 2N directions in one function makes gcc's register
allocation superlinear (rp20: about 170 s at -O2 for P_inverse_dynamics_derivatives
alone); apart, each direction is a small function (rp20: about 12 s)."""
from __future__ import annotations

import sympy as sp

from ...cse import OpCount
from ...ir import Function


# The forward-dynamics derivatives' route by N (Options.fd_route "auto").  The recursion is
# O(N^2) and takes fewer instructions (callgrind, gcc -O2: N = 6 5470 against 10621, N = 8
# 9756 against 20882, N = 20 (rp10) 62k against 116k), but its straight-line C is 3 to 4 times
# larger (object: rp3 38 KB against 15 KB, rp10 445 KB against 121 KB) and 3 to 4 times
# slower to generate, and beyond the instruction cache that eats the gain: by the clock, the
# same run, rp3 1.2-1.4x faster, rp10 only 1.1x (9.1-9.5 against 10.4 us), and in make bench
# n = 8 (N = 16) it was slower; at rp20 gcc -O2 needs 42 s for it alone (issue 17: 30 s
# for rp20 with every function).  So the recursion up to the seed's 3-link arm, the compact
# solve beyond; --fd-route chooses either for any robot.
FD_RECURSION_MAX = 6


def fd_route(N: int, route: str = "auto") -> str:
    """"recursion" (forward mode through the ABA, lowered) or "solve" (composed in C): route
    as asked (Options.fd_route), or for "auto" by N against FD_RECURSION_MAX."""
    if route != "auto":
        return route
    return "recursion" if N <= FD_RECURSION_MAX else "solve"


def blocked(c, fn: Function) -> dict:
    """Template values of a guarded function with blocks: the driver computes the inputs
    and the shared part, passes what the blocks read in an array, and each block writes
    its outputs into res[]; then the finiteness test and the stores (loops over res)."""
    pr, t, P = c.printer, c.ctype, c.P
    blocks = fn.blocks
    reads = [s for s, _ in fn.reads]
    shared = reads + [s for s, _ in blocks.shared]
    # pivot checks (forward dynamics) read the shared part only; every input is tested
    # first, so a refused pivot is P_ERR_NOT_SPD
    for check in fn.checks:
        if not sp.sympify(check).free_symbols <= set(shared):
            raise ValueError(f"{fn.name}: a pivot check reads a block's temporaries")
    needed = set()
    for _, temps, outs in blocks.blocks:
        for e in [e for _, e in temps] + [e for _, e in outs]:
            needed |= sp.sympify(e).free_symbols
    passed = [s for s in shared if s in needed]
    slot = {s: k for k, s in enumerate(passed)}
    helpers, calls = [], []
    for b, (keys, temps, outs) in enumerate(blocks.blocks):
        uses = set()
        for e in [e for _, e in temps] + [e for _, e in outs]:
            uses |= sp.sympify(e).free_symbols
        lines = [f"const {t} {s.name} = v[{slot[s]}];" for s in passed if s in uses]
        lines += [f"const {t} {s.name} = {pr.doprint(e)};" for s, e in temps]
        lines += [f"res[{k}] = {pr.doprint(sp.sympify(e))};" for k, e in outs]
        name = f"{P}_{fn.name}_{b}"
        about = ", ".join(f"d/d {kind}[{k}]" for kind, k in keys)
        helpers.append(dict(name=name, about=about, lines=lines))
        calls.append(f"{name}(v, res);")
    body = [f"(void){a};" for a in fn.unused_args] + c.input_lines(fn)
    body += [f"const {t} {s.name} = {pr.doprint(e)};" for s, e in blocks.shared]
    body += [f"if (!({pr.doprint(e)} > {pr.literal(0)})) return {P}_ERR_NOT_SPD;" for e in fn.checks]
    body += [f"v[{slot[s]}] = {s.name};" for s in passed]
    body += calls + [f"res[{k}] = {pr.doprint(sp.sympify(e))};" for k, e in blocks.rest]
    stores, start = [], 0
    for arg in dict.fromkeys(s.arg for s, _ in fn.outputs):
        slots = [s for s in [s for s, _ in fn.outputs] if s.arg == arg]
        if [s.index for s in slots] != [(k,) for k in range(len(slots))] or \
                [s for s, _ in fn.outputs[start:start + len(slots)]] != slots:
            raise ValueError(f"{fn.name}: the outputs of {arg} are not one row-major run")
        stores.append((arg, start, len(slots)))
        start += len(slots)
    return dict(helpers=helpers, check_inputs=c.nonfinite(c.checked_inputs(fn)), body=body,
                shared=max(len(passed), 1), count=len(fn.outputs), stores=stores)


def rk4_loop_ops(N: int) -> OpCount:
    """P_rk4_step with A and B, besides its four P_forward_dynamics_derivatives: the stage
    states, the sums of k, the products F P and F Q (skipped at the first stage, where
    P = 1 and Q = 0), their sums and the next P, Q."""
    X = 2 * N
    total = OpCount(muls=1, divs=1)                                          # half, sixth
    for s in range(4):
        w = 2 if s in (1, 2) else 1
        if s:
            total += OpCount(adds=X, muls=X)                                 # x_s
            total += OpCount(adds=X, muls=X if w == 2 else 0)                # acc += w k
            total += OpCount(adds=2 * N * X * N, muls=2 * N * X * N)         # kx
            total += OpCount(adds=2 * N * N * N, muls=2 * N * N * N)         # ku
        scale = 1 if w == 2 else 0
        total += OpCount(adds=2 * N * X, muls=2 * N * X * scale)             # ax
        total += OpCount(adds=2 * N * N, muls=2 * N * N * scale)             # bu
        if s < 3:
            total += OpCount(adds=X, muls=2 * N * X + 2 * N * N)             # next P, Q
    return total + OpCount(adds=2 * X, muls=X + X * X + X * N)               # x_next, A, B


def solve_ops(N: int) -> OpCount:
    """The LDL^T of I (pivot checks with fabs as a call) and three N x N solves."""
    c = OpCount()
    for j in range(N):
        c += OpCount(adds=j, muls=2 * j + 1, calls=1)                   # d_j and its check
        c += OpCount(adds=j * (N - 1 - j), muls=2 * j * (N - 1 - j), divs=N - 1 - j)
    per_solve = OpCount(adds=N * N * (N - 1), muls=N * N * (N - 1) + N * N, divs=N)
    return c + per_solve + per_solve + per_solve


def composed_ops(P: str, N: int, ops: dict, want) -> dict:
    """Counts of the functions composed in the template from those they call (ops:
    "<P>_<name>" -> OpCount): P_forward_dynamics_derivatives unless it was lowered (the
    route of fd_route), and P_rk4_step (with A and B: P_forward_dynamics_derivatives at each
    of its four stages, and on the recursion route P_forward_dynamics for the values)."""
    out, fdd = {}, f"{P}_forward_dynamics_derivatives"
    if "forward_dynamics_derivatives" in want and fdd not in ops:
        out[fdd] = (ops[f"{P}_forward_dynamics"] + ops[f"{P}_inverse_dynamics_derivatives"]
                    + ops[f"{P}_mass_matrix"] + solve_ops(N))
    if "rk4_step" in want:
        stage = out[fdd] if fdd in out else ops[f"{P}_forward_dynamics"] + ops[fdd]
        out[f"{P}_rk4_step"] = stage + stage + stage + stage + rk4_loop_ops(N)
    return out
