"""Figures for the README and issue 8 (`make bench`, `make bench-quick`): not a test, it
prints what it measures.  Every ratio is measured in the same run, on the same robot and
the same states (bench/harness.py); the CPU and the flags head the output.

    python bench/bench.py                 everything, n = 1, 2, 3, 4, 6, 8, 10, 15, 20
    python bench/bench.py --quick         n <= 6, fewer runs, no derivation/simulation figures
    python bench/bench.py --big           also the compile cost of rp30 and rp40 (minutes, GBs)

Tables: C speed against Pinocchio (C++) and CasADi (SX, generated C); the trigonometry
floor; compile cost; operation counts.  A PNG goes to out/bench/speed.png and the numbers
to out/bench/results.json.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from harness import (CFLAGS, PIN_FLAGS, ROOT, Harness, build_pinocchio, compile_cost,  # noqa: E402
                     machine, sleef_available)

from gen_rp.description import Robot  # noqa: E402
from gen_rp.options import Options
from gen_rp.pipeline import generate, seed_ops

SIZES = (1, 2, 3, 4, 6, 8, 10, 15, 20)
QUICK_SIZES = (1, 2, 3, 4, 6)
COMPILE_SIZES = (10, 20)
BIG_COMPILE_SIZES = (30, 40)
OUT = ROOT / "out" / "bench"

# issue 8: Pinocchio's counterpart / ours, per n (I+Re is P_dynamics against crba+nle)
PIN_GOALS = {3: dict(dynamics=20, forward_dynamics=20, inverse_dynamics=20),
             10: dict(dynamics=10, forward_dynamics=10, inverse_dynamics=10),
             20: dict(dynamics=8, forward_dynamics=10, inverse_dynamics=8)}
CASADI_GOAL = 1.5
# ours -> (Pinocchio's, CasADi's) counterpart
PAIRS = {"mass_matrix+rhs": ("crba+nonLinearEffects", "crba+rnea"),
         "dynamics": ("crba+nonLinearEffects", "crba+rnea"),
         "forward_dynamics": ("aba", "aba"),
         "forward_dynamics_ldlt": ("aba", "aba"),
         "inverse_dynamics": ("rnea", "rnea")}


def table(header: list, rows: list) -> str:
    """A markdown table (pastes into the README and the issues)."""
    widths = [max(len(str(h)), *(len(str(r[k])) for r in rows)) for k, h in enumerate(header)]
    line = lambda cells: "| " + " | ".join(str(c).rjust(w) for c, w in zip(cells, widths)) + " |"  # noqa: E731
    return "\n".join([line(header), "|" + "|".join("-" * (w + 2) for w in widths) + "|"] +
                     [line(r) for r in rows])


def ns(x) -> str:
    return "-" if x is None else (f"{x:.0f}" if x >= 100 else f"{x:.1f}")


def ratio(theirs, ours, goal=None) -> str:
    if theirs is None or ours is None:
        return "-"
    r = theirs / ours
    return f"{r:.2f}x" + ("" if goal is None or r >= goal else " (<goal)")


# --- sections -----------------------------------------------------------------------------
def print_machine(info: dict, args):
    print("# gen-rp benchmark")
    print(f"CPU: {info['cpu']} ({info['cores']} logical cores); load average "
          f"{' '.join(f'{x:.1f}' for x in os.getloadavg())} at the start")
    print(f"C: {info['cc']}, {info['cflags']} (gen-rp's C, CasADi's C and the drivers)")
    print(f"C++: {info['cxx']}, {info['pin_flags']} (Pinocchio, its algorithms inlined from headers)")
    print(f"Each figure: ns per call, the best of {args.rounds} rounds x {args.runs} runs of about "
          f"{args.target_ms:g} ms, the state changing every call (16 random states); a loaded machine "
          "makes them noisy.\n")


def derivation_times():
    from gen_rp.derive.gibbs_appell import derive
    from gen_rp.derive.lagrange import derive_lagrange

    print("## Derivation time (s)")
    rows = []
    for n in (1, 2, 3, 4, 5, 6, 10, 20):
        t0 = time.perf_counter()
        derive(Robot(n))
        t_ga = time.perf_counter() - t0
        t_la = "-"
        if n <= 6:
            t0 = time.perf_counter()
            derive_lagrange(Robot(n))
            t_la = f"{time.perf_counter() - t0:.3f}"
        rows.append([n, f"{t_ga:.3f}", t_la])
    print(table(["n", "Gibbs-Appell", "Lagrange"], rows) + "\n")


def seed_op_counts():
    from gen_rp.robot_file import load_robot

    print("## Arithmetic of P_mass_matrix + P_rhs (sin/cos apart), runtime and --bake, against the seed's count")
    robots = [Robot(n) for n in range(1, 11)] + [load_robot(f) for f in sorted((ROOT / "examples").glob("*.toml"))]
    rows = []
    for robot in robots:
        P = robot.name
        ops, baked = generate(robot).ops, generate(robot, Options(bake=True)).ops
        both = ops[f"{P}_mass_matrix"] + ops[f"{P}_rhs"]
        bb = baked[f"{P}_mass_matrix"] + baked[f"{P}_rhs"]
        rows.append([P, both.arithmetic, bb.arithmetic, seed_ops(robot.n),
                     f"{seed_ops(robot.n) / both.arithmetic:.1f}", both.calls])
    print(table(["robot", "gen-rp", "baked", "seed", "seed/ours", "sin/cos"], rows) + "\n")


def end_to_end():
    out = ROOT / "build" / "bench" / "e2e-rp10"
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "gen_rp.cli", "--links", "10", "--out", str(out), "-q"], check=True)
    print(f"## gen-rp --links 10 end to end (derive, CSE, print, write; new process): "
          f"{time.perf_counter() - t0:.2f} s\n")


def simulation():
    from gen_rp.description import Robot
    from gen_rp.simulate import SEED_MATLAB_SECONDS, run

    x0 = np.r_[0.0, 0.0, np.pi / 2, 0.4, 0.25, 0.25, np.zeros(6)]
    best = min(run(Robot(3), x0, np.ones(6), 1e-3, 1.5)[3] for _ in range(7))
    print(f"## The seed's example, 1.5 s at dt = 1 ms (RK4 with stops in C, one cffi call, best of 7): "
          f"{best * 1e3:.2f} ms; the seed's MATLAB: {SEED_MATLAB_SECONDS} s, "
          f"{SEED_MATLAB_SECONDS / best:.0f}x\n")


def agreement(h: Harness, pin_exe) -> dict:
    """Max relative difference at state 0 of CasADi's and Pinocchio's outputs from ours:
    the check that the three time the same thing."""
    ours = h.check_ours()
    u, dd = h.st["u"][0], h.st["ddtheta"][0]
    rel = lambda a, b: float(np.abs(a - b).max() / max(1.0, np.abs(b).max()))  # noqa: E731
    out = {}
    for name, ref in (("casadi", h.check_casadi()), ("pinocchio", h.check_pinocchio(pin_exe) if pin_exe else None)):
        if ref is None:
            continue
        d = {"M": rel(ref["M"], ours["dynamics_M"]), "Re": rel(u - ref["bias"], ours["dynamics_Re"]),
             "forward_dynamics": rel(ref["aba"], ours["forward_dynamics"])}
        if "forward_dynamics_ldlt" in ours:
            d["forward_dynamics_ldlt"] = rel(ref["aba"], ours["forward_dynamics_ldlt"])
        if "inverse_dynamics" in ours:
            d["inverse_dynamics"] = rel(ref["rnea"], ours["inverse_dynamics"])
        out[name] = d
    d = {"mass_matrix": rel(ours["mass_matrix"], ours["dynamics_M"]), "rhs": rel(ours["rhs"], ours["dynamics_Re"])}
    out["ours (mass_matrix, rhs vs dynamics)"] = d
    return out


def speed(sizes, args, generated: dict, results: dict):
    pin_exe = None
    if not args.no_pin:
        print("(building the Pinocchio driver if needed: about 2 minutes the first time)", flush=True)
        try:
            pin_exe = build_pinocchio()
        except Exception as exc:  # noqa: BLE001 - say why and go on without it
            print(f"Pinocchio's C++ could not be built, no Pinocchio columns: {exc}")
    floors = ["table"] + (["sleef"] if sleef_available() else [])
    if "sleef" not in floors:
        print("(no sleef.h: `make bench` installs libsleef-dev; the SLEEF column is left out)")
    harnesses = {}
    for n in sizes:
        print(f"(n = {n}: building, checking)", flush=True)
        h = harnesses[n] = Harness(Robot(n), generated.get(n), runs=args.runs, target_ms=args.target_ms)
        results[n] = dict(agreement=agreement(h, pin_exe), functions=dict(ldlt=h.has_ldlt, inverse_dynamics=h.has_id))
        for trig in floors:
            h.check_ours(trig)   # builds the floor variants before any timing starts
    # Rounds over every n and every implementation, keeping each figure's best: a burst of
    # load from elsewhere then spoils one sample, not one implementation's column.
    for rnd in range(args.rounds):
        print(f"(timing, round {rnd + 1} of {args.rounds})", flush=True)
        for n, h in harnesses.items():
            figures = dict(ours=h.ours, casadi=h.casadi, **{f"ours_{t}": (lambda t=t, h=h: h.ours(t)) for t in floors})
            if pin_exe:
                figures["pinocchio"] = lambda h=h: h.pinocchio(pin_exe)
            for who, measure in figures.items():
                got = measure()
                best = results[n].setdefault(who, {})
                for label, value in got.items():
                    best[label] = min(value, best.get(label, value))
    worst = max((v for r in results.values() for d in r["agreement"].values() for v in d.values()), default=0)
    print(f"\nAgreement at state 0 of every n (M, Re, forward and inverse dynamics; CasADi and Pinocchio "
          f"against ours, relative to max(1, |value|)): worst {worst:.1e}")
    if worst > 1e-9:
        print("WARNING: the implementations disagree; the figures below do not compare like with like")
    print()
    print_speed_tables(results, pin_exe is not None)
    print_floor(results, floors)


def _fns(results):
    """Our functions present in every run, in table order."""
    names = ["mass_matrix+rhs", "dynamics", "forward_dynamics", "forward_dynamics_ldlt", "inverse_dynamics"]
    return [f for f in names if all(f in r["ours"] for r in results.values())]


def print_speed_tables(results: dict, with_pin: bool):
    fns = _fns(results)
    print("## C speed, ns per call (same robot, same states, same run)")
    print("Ratios are their ns / ours: above 1 gen-rp is faster.  Goals (issue 8): CasADi "
          f">= {CASADI_GOAL}x for every function at every n; Pinocchio >= 20x at n = 3, "
          ">= 10x at n = 10, at n = 20 forward dynamics >= 10x and I+Re, inverse dynamics >= 8x.\n")
    groups = [("I and Re at one state", ["mass_matrix+rhs", "dynamics"], "crba+nonLinearEffects", "crba+rnea"),
              ("Forward dynamics", ["forward_dynamics", "forward_dynamics_ldlt"], "aba", "aba"),
              ("Inverse dynamics", ["inverse_dynamics"], "rnea", "rnea")]
    for title, ours_fns, pin_fn, cas_fn in groups:
        mine = [f for f in ours_fns if f in fns]
        header = ["n"] + [f"ours {f}" for f in mine] + ([f"Pinocchio {pin_fn}"] if with_pin else []) + \
            [f"CasADi {cas_fn}"]
        for f in mine:
            header += ([f"Pin/{f}"] if with_pin else []) + [f"CasADi/{f}"]
        rows = []
        for n, r in results.items():
            pin = r.get("pinocchio", {}).get(pin_fn)
            cas = r["casadi"][cas_fn]
            row = [n] + [ns(r["ours"][f]) for f in mine] + ([ns(pin)] if with_pin else []) + [ns(cas)]
            for f in mine:
                goal = PIN_GOALS.get(n, {}).get(f.replace("_ldlt", "")) if f != "mass_matrix+rhs" else None
                row += ([ratio(pin, r["ours"][f], goal)] if with_pin else []) + \
                    [ratio(cas, r["ours"][f], CASADI_GOAL)]
            rows.append(row)
        print(f"### {title}")
        if not mine:
            print("(not in this generator's header yet: no figure for gen-rp)")
        print(table(header, rows) + "\n")


def print_floor(results: dict, floors: list):
    fns = _fns(results)
    print("## The trigonometry floor: the P_SINCOS hook bound to other sine/cosine pairs")
    print("libm: the default (gcc fuses sin+cos into one glibc sincos call); SLEEF: Sleef_sincos_u10, "
          "one scalar call per angle; lookup: values computed before timing, looked up per angle "
          "(about a hash and a load), so 'lookup' is the figure with trigonometry nearly free.  "
          "'sincos' is one pair timed alone.\n")
    has_sleef = "sleef" in floors
    cols = "libm / SLEEF / lookup" if has_sleef else "libm / lookup"
    print(f"Each cell: {cols} ns (trig share = 1 - lookup / libm).\n")
    header = ["n", "sincos"] + [f"{f}" for f in fns]
    rows = []
    for n, r in results.items():
        def cell(f, share=True):
            vals = [r["ours"][f]] + ([r["ours_sleef"][f]] if has_sleef else []) + [r["ours_table"][f]]
            text = " / ".join(ns(v) for v in vals)
            return text + (f" ({max(0.0, 1 - vals[-1] / vals[0]):.0%})" if share else "")
        rows.append([n, cell("sincos", share=False)] + [cell(f) for f in fns])
    print(table(header, rows) + "\n")


def compile_costs(sizes, generated: dict, results: dict):
    print("## Compile cost of rp<n>.c: gcc " + " ".join(CFLAGS) + " -c (the whole file, every function)")
    print("Goal (issue 8): rp40 in under 60 s and 1 GB.  Measured when the object was built; an "
          "object already in build/bench keeps its first measurement (rm -r build/bench/obj to redo).\n")
    rows = []
    for n in sizes:
        print(f"(compiling rp{n})", flush=True)
        c = compile_cost(n, generated.get(n))
        results[n] = dict(seconds=c.seconds, peak_mb=c.peak_mb, object_bytes=c.size)
        rows.append([n, f"{c.seconds:.1f}", f"{c.peak_mb:.0f}", f"{c.size / 1024:.0f}", "yes" if c.cached else "no"])
    print(table(["n", "seconds", "peak MB", "object KiB", "cached"], rows) + "\n")


def op_counts(sizes, generated: dict, results: dict):
    from casadi_model import Chain, op_count

    print("## Operations per function: adds + muls + divs (sin/cos calls apart), gen-rp's count "
          "(pipeline.generate(...).ops) and CasADi's SX instructions")
    names = None
    rows = []
    for n in sizes:
        g = generated.get(n) or generate(Robot(n))
        P = f"rp{n}"
        ops = {k[len(P) + 1:]: v for k, v in g.ops.items()}
        names = names or list(ops)
        cas = {k: op_count(f) for k, f in Chain(Robot(n)).functions().items()}
        results[n] = dict(ours={k: dict(arithmetic=v.arithmetic, calls=v.calls) for k, v in ops.items()},
                          casadi=cas)
        cell = lambda a, c: f"{a} + {c}" if c else f"{a}"  # noqa: E731
        row = [n] + [cell(ops[k].arithmetic, ops[k].calls) if k in ops else "-" for k in names]
        row += [cell(v["adds"] + v["muls"] + v["divs"], v["calls"]) for v in cas.values()]
        rows.append(row)
    header = ["n"] + [f"ours {k}" for k in names] + ["CasADi crba+rnea", "CasADi aba", "CasADi rnea"]
    print("Each cell: arithmetic + sin/cos calls.  gen-rp counts each sine-cosine pair as 2 calls.")
    print(table(header, rows) + "\n")


def plot(results: dict, path: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ns_ = sorted(results)
    panels = [("I and Re at one state", [("ours", "dynamics", "gen-rp P_dynamics"),
                                          ("ours", "mass_matrix+rhs", "gen-rp mass_matrix + rhs"),
                                          ("pinocchio", "crba+nonLinearEffects", "Pinocchio crba + nle"),
                                          ("casadi", "crba+rnea", "CasADi CRBA + RNEA")]),
              ("Forward dynamics", [("ours", "forward_dynamics", "gen-rp forward_dynamics"),
                                    ("ours", "forward_dynamics_ldlt", "gen-rp forward_dynamics_ldlt"),
                                    ("pinocchio", "aba", "Pinocchio aba"), ("casadi", "aba", "CasADi ABA")]),
              ("Inverse dynamics", [("ours", "inverse_dynamics", "gen-rp inverse_dynamics"),
                                    ("pinocchio", "rnea", "Pinocchio rnea"), ("casadi", "rnea", "CasADi RNEA")])]
    style = {"ours": "-o", "pinocchio": "--s", "casadi": ":^"}
    # one colour per implementation in every panel; gen-rp's second route lighter
    colour = {"ours": ["tab:blue", "tab:cyan"], "pinocchio": ["tab:orange"], "casadi": ["tab:green"]}
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.8), sharey=True)
    for ax, (title, lines) in zip(axes, panels):
        used = {}
        for who, fn, label in lines:
            ys = [results[n].get(who, {}).get(fn) for n in ns_]
            if any(y is None for y in ys):
                continue
            c = colour[who][min(used.get(who, 0), len(colour[who]) - 1)]
            used[who] = used.get(who, 0) + 1
            ax.loglog(ns_, ys, style[who], color=c, label=label, markersize=4)
        ax.set_title(title)
        ax.set_xticks(ns_)
        ax.set_xticklabels([str(n) for n in ns_])
        ax.set_xlabel("links n (2n coordinates)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    axes[0].set_ylabel("ns per call")
    fig.suptitle(f"gen-rp against Pinocchio and CasADi: {machine()['cpu']}, gcc -O2", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    print(f"Plot: {path}")


def goals_summary(results: dict):
    print("## Goals of issue 8 on this run")
    lines = []
    for n, goals in PIN_GOALS.items():
        r = results.get(n)
        if not r or "pinocchio" not in r:
            continue
        for fn, goal in goals.items():
            pfn = PAIRS[fn][0]
            if fn not in r["ours"]:
                lines.append(f"n = {n}: {fn} against Pinocchio {pfn} >= {goal}x: not measured (no such function yet)")
                continue
            got = r["pinocchio"][pfn] / r["ours"][fn]
            lines.append(f"n = {n}: {fn} against Pinocchio {pfn} >= {goal}x: {got:.1f}x, "
                         f"{'met' if got >= goal else 'NOT met'}")
    misses = [(n, fn, r["casadi"][PAIRS[fn][1]] / r["ours"][fn]) for n, r in results.items() for fn in _fns(results)
              if r["casadi"][PAIRS[fn][1]] / r["ours"][fn] < CASADI_GOAL]
    lines.append(f"CasADi >= {CASADI_GOAL}x for every function at every n: " +
                 ("met" if not misses else "NOT met at " + ", ".join(f"n = {n} {fn} ({x:.2f}x)" for n, fn, x in misses)))
    print("\n".join(lines) + "\n")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="n <= 6, 2 rounds of 9 runs, speed and op counts only")
    ap.add_argument("--big", action="store_true", help="also compile rp30 and rp40 (minutes, several GB)")
    ap.add_argument("--sizes", help="comma-separated n for the speed tables")
    ap.add_argument("--rounds", type=int, help="rounds over all n and implementations, default 3")
    ap.add_argument("--runs", type=int, help="runs per figure and round (best of), default 15")
    ap.add_argument("--target-ms", type=float, help="length of one run, default 2 ms")
    ap.add_argument("--no-pin", action="store_true", help="leave Pinocchio out (its build takes minutes)")
    ap.add_argument("--only", help="comma-separated sections: derivation, ops, speed, compile")
    args = ap.parse_args(argv)
    sizes = tuple(int(x) for x in args.sizes.split(",")) if args.sizes else (QUICK_SIZES if args.quick else SIZES)
    # many short runs: on a shared machine a 2 ms run often fits between two preemptions
    args.rounds = args.rounds or (2 if args.quick else 3)
    args.runs = args.runs or (9 if args.quick else 15)
    args.target_ms = args.target_ms or 2.0
    sections = set(args.only.split(",")) if args.only else {"derivation", "ops", "speed", "compile"}
    unknown = sections - {"derivation", "ops", "speed", "compile"}
    if unknown:
        ap.error(f"unknown section(s): {', '.join(sorted(unknown))}")
    if args.quick:
        sections -= {"derivation", "compile"}
    os.chdir(ROOT)
    info = machine()
    print_machine(info, args)
    if "derivation" in sections:
        derivation_times()
        seed_op_counts()
        end_to_end()
        simulation()
    results = dict(machine=info, speed={}, compile={}, ops={})
    generated = {}
    if sections & {"ops", "speed"}:
        print("(generating rp1..rp%d)" % max(sizes), flush=True)
        generated = {n: generate(Robot(n)) for n in sorted(set(sizes) | set(range(1, max(sizes) + 1)))}
    if "ops" in sections:
        op_counts(sorted(generated), generated, results["ops"])
    if "speed" in sections:
        speed(sizes, args, generated, results["speed"])
    if "compile" in sections:
        compile_costs(COMPILE_SIZES + (BIG_COMPILE_SIZES if args.big else ()), generated, results["compile"])
        if not args.big:
            print("(rp30 and rp40: `make bench-big` or bench.py --big; today they take minutes and GBs)\n")
    OUT.mkdir(parents=True, exist_ok=True)
    if "speed" in sections:
        goals_summary(results["speed"])
        plot(results["speed"], OUT / "speed.png")
    (OUT / "results.json").write_text(json.dumps(results, indent=1, default=str))
    print(f"Numbers: {(OUT / 'results.json').relative_to(ROOT)}")


if __name__ == "__main__":
    main()
