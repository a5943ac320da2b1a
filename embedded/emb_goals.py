"""The goals and checks of embedded/run.py: what a result must meet to pass."""
from __future__ import annotations

from emb_host import TS_CHUNK, TS_CHUNKS

# Goals of issue 10 for rp3 float on the M4F at -Os.
GOAL_TEXT_BYTES = 4096
# What a controller links (with -ffunction-sections -Wl,--gc-sections the rest is dropped):
# the .text goal counts these functions of rp3.o, and their static helpers.
CONTROLLER = ("default_params", "forward_dynamics", "inverse_dynamics", "nonfinite")
GOAL_FRAME_BYTES = 512
# The derivatives (issue 17) keep O(NDOF^2) arrays on the stack by design (P_rk4_step:
# 18 N^2 + 6 N reals of its own, outputs untouched on error): built and sized, outside the
# frame goal, which is issue 10's for what a controller calls.
DERIVATIVES = ("inverse_dynamics_derivatives", "forward_dynamics_derivatives", "rk4_step", "rk4_values",
               "deriv_ldlt", "deriv_solve")
GOAL_FLOAT_REL = 1e-4
# task_space.c: after TS_CHUNKS x TS_CHUNK steps the tip error is below this share of the first.
GOAL_TS_SHRINK = 0.1


def controller_text(r) -> int:
    """.text of the functions a fixed-rate controller links (CONTROLLER), from nm."""
    P = r["prefix"]
    funcs = r["files"][f"{P}.o"][1]
    return sum(size for name, size in funcs.items() if name[len(P) + 1:] in CONTROLLER)


def worst_frame(r) -> int:
    """The largest own stack frame of P.o's functions, the derivatives' left out."""
    P = r["prefix"]
    return max(v[0] for f, v in r["stack"].items() if not f[len(P) + 1:].startswith(DERIVATIVES))


def check(results):
    """The failures: tolerances, the symbol rule, the goals."""
    bad = []
    for name, r in results.items():
        if name == "float cost":
            if r["worst"] > GOAL_FLOAT_REL:
                bad.append(f"float forward_dynamics worst relative error {r['worst']:.2e} > {GOAL_FLOAT_REL}")
            continue
        for f, e in r["errors"].items():
            if not e <= r["tol"]:
                bad.append(f"{name}: {f} relative error {e:.2e} > {r['tol']}")
        if r["forbidden"] or r["elf_double_helpers"]:
            bad.append(f"{name}: double precision pulled in: {r['forbidden'] + r['elf_double_helpers']}")
        if r["hook"] and {"sinf", "cosf"} & set(r["undefined"]):
            bad.append(f"{name}: the P_SINCOS hook left calls to sinf/cosf")
        if r["tip_errors"] is not None:
            first, last = r["tip_errors"][0], r["tip_errors"][-1]
            if not last < GOAL_TS_SHRINK * first:
                bad.append(f"{name}: task space: tip error {last:.3g} m after "
                           f"{TS_CHUNK * TS_CHUNKS} steps, not below {GOAL_TS_SHRINK:g} x {first:.3g} m")
        if r["robot"] == "rp3" and r["target"].name == "m4f" and r["opt"] == "-Os" and not r["hook"]:
            text = controller_text(r)
            frame = worst_frame(r)
            if text > GOAL_TEXT_BYTES:
                bad.append(f"{name}: .text of {', '.join(CONTROLLER)} {text} B > {GOAL_TEXT_BYTES} B")
            if frame > GOAL_FRAME_BYTES:
                bad.append(f"{name}: worst stack frame {frame} B > {GOAL_FRAME_BYTES} B")
    return bad
