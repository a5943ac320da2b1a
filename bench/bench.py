"""The benchmark (`make bench`, `make bench-quick`, `make bench-big`): gen-rp's generated C
against Pinocchio (C++) and CasADi (SX, generated C) on the same robots, the same states and
in the same run (bench/harness.py); derivation, operation and compile costs beside.

    python bench/bench.py                 everything, n = 1, 2, 3, 4, 6, 8, 10, 15, 20
    python bench/bench.py --quick         n <= 6, fewer runs, no derivation/simulation figures
    python bench/bench.py --big           also the compile cost of rp30 and rp40 (minutes, GBs)

It prints markdown, and writes the same tables between the bench:begin and bench:end markers
of docs/benchmarks.md with the plot as docs/bench.png (not with --only or --sizes unless
--docs says where; --no-docs never).  The numbers go to out/bench/results.json.
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import shlex
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import report  # noqa: E402
from harness import EVERY, N_STATES, ROOT, TIMED, compile_cost, machine  # noqa: E402

from gen_rp.description import Robot  # noqa: E402
from gen_rp.options import Options  # noqa: E402
from gen_rp.pipeline import generate, seed_ops  # noqa: E402

SIZES = (1, 2, 3, 4, 6, 8, 10, 15, 20)
QUICK_SIZES = (1, 2, 3, 4, 6)
COUNT_SIZES = (3, 20)          # instructions per call under callgrind: the goals' n
COMPILE_SIZES = (10, 20)
BIG_COMPILE_SIZES = (30, 40)
EVERY_COMPILE_SIZES = (20,)    # issue 17: rp20 with every function in under 30 s
SECTIONS = ("derivation", "ops", "speed", "compile")
MAKE = {(): "make bench", ("--quick",): "make bench-quick", ("--big",): "make bench-big"}


def log(text: str):
    print(text, flush=True)


# --- sections: each returns markdown ------------------------------------------------------
def command_of(raw: list) -> str:
    """How this run was started, as markdown: the make target where it was one."""
    line = " ".join(["python bench/bench.py"] + [shlex.quote(a) for a in raw])
    return f"`{MAKE[tuple(raw)]}` (`{line}`)" if tuple(raw) in MAKE else f"`{line}`"


def heading(info: dict, args, command: str) -> str:
    load = " ".join(f"{x:.1f}" for x in os.getloadavg())
    return (f"Written by {command} on {datetime.date.today().isoformat()}: {info['cpu']} "
            f"({info['cores']} logical cores; load average {load} at the start; a shared VM, so "
            f"figures vary between runs).  C: {info['cc']}, `{info['cflags']}` for gen-rp's C, "
            f"CasADi's C and the drivers; C++: {info['cxx']}, `{info['pin_flags']}` for Pinocchio "
            f"(its algorithms inlined from its headers).  Each figure: ns per call, the best of "
            f"{args.rounds} rounds x {args.runs} runs of about {args.target_ms:g} ms, the state "
            f"changing every call ({N_STATES} random states).\n")


def derivation_times() -> str:
    from gen_rp.derive.gibbs_appell import derive
    from gen_rp.derive.lagrange import derive_lagrange

    rows = []
    for n in (1, 2, 3, 4, 5, 6, 10, 20):
        t0 = time.perf_counter()
        derive(Robot(n))
        t_ga, t_la = time.perf_counter() - t0, "-"
        if n <= 6:
            t0 = time.perf_counter()
            derive_lagrange(Robot(n))
            t_la = f"{time.perf_counter() - t0:.3f}"
        rows.append([n, f"{t_ga:.3f}", t_la])
    return "### Derivation time (s)\n\n" + report.table(["n", "Gibbs-Appell", "Lagrange"], rows) + "\n"


def seed_op_counts() -> str:
    from gen_rp.robot_file import load_robot

    robots = [Robot(n) for n in range(1, 11)] + [load_robot(f) for f in sorted((ROOT / "examples").glob("*.toml"))]
    rows = []
    for robot in robots:
        P = robot.name
        only = ("mass_matrix", "rhs")   # each function is lowered apart: the same counts, fast
        ops, baked = generate(robot, Options(functions=only)).ops, generate(robot, Options(functions=only, bake=True)).ops
        both = ops[f"{P}_mass_matrix"] + ops[f"{P}_rhs"]
        bb = baked[f"{P}_mass_matrix"] + baked[f"{P}_rhs"]
        rows.append([P, both.arithmetic, bb.arithmetic, seed_ops(robot.n),
                     f"{seed_ops(robot.n) / both.arithmetic:.1f}", both.calls])
    return ("### Arithmetic of P_mass_matrix + P_rhs (sin/cos apart), runtime and --bake, against the seed's count\n\n"
            + report.table(["robot", "gen-rp", "baked", "seed", "seed/ours", "sin/cos"], rows) + "\n")


def end_to_end() -> str:
    out = ROOT / "build" / "bench" / "e2e-rp10"
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "gen_rp.cli", "--links", "10", "--out", str(out), "-q"], check=True)
    return (f"- `gen-rp --links 10` end to end (derive, CSE, print, write; new process): "
            f"{time.perf_counter() - t0:.2f} s\n")


def simulation() -> str:
    from gen_rp.description import Robot
    from gen_rp.simulate import SEED_MATLAB_SECONDS, run

    x0 = np.r_[0.0, 0.0, np.pi / 2, 0.4, 0.25, 0.25, np.zeros(6)]
    best = min(run(Robot(3), x0, np.ones(6), 1e-3, 1.5)[3] for _ in range(7))
    return (f"- The seed's example, 1.5 s at dt = 1 ms (RK4 with stops in C, one cffi call, best of 7): "
            f"{best * 1e3:.2f} ms; the seed's MATLAB: {SEED_MATLAB_SECONDS} s on a Core 2 Duo "
            f"(different machines)\n")


def op_counts(sizes, generated: dict, results: dict) -> str:
    from casadi_model import Chain, op_count

    cell = lambda a, c: f"{a} + {c}" if c else f"{a}"  # noqa: E731
    rows = {"dynamics": [], "kinematics": [], "derivatives": []}
    derivs = ("inverse_dynamics_derivatives", "forward_dynamics_derivatives")
    names = None
    for n in sizes:
        g = generated.get(n) or generate(Robot(n), TIMED)
        P = f"rp{n}"
        ops = {k[len(P) + 1:]: v for k, v in g.ops.items()}
        names = names or list(ops)
        cas = {k: op_count(f) for k, f in Chain(Robot(n)).functions().items()}
        results[n] = dict(ours={k: dict(arithmetic=v.arithmetic, calls=v.calls) for k, v in ops.items()}, casadi=cas)
        ours_kin = [k for k in names if k in ("tip_pose", "tip_jacobian", "gravity", "frame_origins", "tip_bias", "energy")]
        for part, mine, theirs in (("dynamics", [k for k in names if k not in ours_kin + list(derivs)],
                                    ["dynamics", "aba", "rnea"]),
                                   ("kinematics", ours_kin, ["tip_pose", "tip_jacobian", "gravity_rnea", "gravity_dV"]),
                                   ("derivatives", [k for k in derivs if k in names],
                                    ["rnea_derivatives", "aba_derivatives"])):
            row = [n] + [cell(ops[k].arithmetic, ops[k].calls) if k in ops else "-" for k in mine]
            row += [cell(cas[k]["adds"] + cas[k]["muls"] + cas[k]["divs"], cas[k]["calls"]) for k in theirs if k in cas]
            rows[part].append((row, [f"ours {k}" for k in mine] + [f"CasADi {k}" for k in theirs if k in cas]))
    out = ["### Operations per function: adds + muls + divs + sin/cos calls",
           "gen-rp's count (pipeline.generate(...).ops; each sine-cosine pair counts as 2 calls) and "
           "CasADi's SX instructions (`dynamics` is its CRBA + RNEA).  Ours of "
           "forward_dynamics_derivatives include the functions it calls (P_forward_dynamics, "
           "P_inverse_dynamics_derivatives, P_mass_matrix).\n"]
    for part in ("dynamics", "kinematics", "derivatives"):
        header = ["n"] + rows[part][0][1]
        out.append(report.table(header, [r for r, _ in rows[part]]) + "\n")
    return "\n".join(out)


def compile_costs(sizes, generated: dict, results: dict) -> str:
    rows = []
    for n, every in [(n, False) for n in sizes] + [(n, True) for n in EVERY_COMPILE_SIZES]:
        log(f"(compiling rp{n}{' with every function' if every else ''})")
        c = compile_cost(n, None if every else generated.get(n), EVERY if every else TIMED)
        results[f"{n}-every" if every else n] = dict(seconds=c.seconds, cpu_seconds=c.cpu, peak_mb=c.peak_mb,
                                                     object_bytes=c.size)
        goal = "" if not every else ("met" if c.seconds < 30 else "NOT met") + (
            "" if c.cpu is None else f" (CPU: {'met' if c.cpu < 30 else 'NOT met'})")
        rows.append([n, "every function (batches, rk4_step)" if every else "the timed ones", f"{c.seconds:.1f}",
                     "-" if c.cpu is None else f"{c.cpu:.1f}", f"{c.peak_mb:.0f}", f"{c.size / 1024:.0f}",
                     "yes" if c.cached else "no", goal])
    return ("### Compile cost of rp<n>.c: gcc -std=c99 -O2 -c (the whole file)\n"
            "Goals: rp40 in under 60 s and 1 GB (issue 8, the timed functions); rp20 with every function "
            "in under 30 s (issue 17).  'the timed ones': every function but the batches and P_rk4_step.  "
            "Measured when the object was built; an object already in build/bench keeps its first "
            "measurement (`cached`).  CPU: gcc's user + system seconds (on a loaded machine the wall "
            "time is several times it).\n\n"
            + report.table(["n", "functions", "seconds", "CPU s", "peak MB", "object KiB", "cached", "30 s goal"], rows)
            + "\n")


# --- main -------------------------------------------------------------------------------------
def parse(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="n <= 6, 2 rounds of 9 runs, speed and op counts only")
    ap.add_argument("--big", action="store_true", help="also compile rp30 and rp40 (minutes, several GB)")
    ap.add_argument("--sizes", help="comma-separated n for the speed tables")
    ap.add_argument("--rounds", type=int, help="rounds over all n and implementations, default 3")
    ap.add_argument("--runs", type=int, help="runs per figure and round (best of), default 15")
    ap.add_argument("--target-ms", type=float, help="length of one run, default 2 ms")
    ap.add_argument("--no-pin", action="store_true", help="leave Pinocchio out (its build takes minutes)")
    ap.add_argument("--only", help="comma-separated sections: " + ", ".join(SECTIONS))
    ap.add_argument("--count-sizes", help="n whose instructions per call callgrind counts, default 3,20")
    ap.add_argument("--docs", type=Path, help="the markdown file whose bench block to rewrite "
                    "(default docs/benchmarks.md, unless --only or --sizes)")
    ap.add_argument("--no-docs", action="store_true", help="write no docs")
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "bench", help="results.json and speed.png")
    args = ap.parse_args(argv)
    args.sizes = tuple(int(x) for x in args.sizes.split(",")) if args.sizes else (QUICK_SIZES if args.quick else SIZES)
    args.count_sizes = tuple(int(x) for x in args.count_sizes.split(",")) if args.count_sizes else COUNT_SIZES
    # many short runs: on a shared machine a 2 ms run often fits between two preemptions
    args.rounds = args.rounds or (2 if args.quick else 3)
    args.runs = args.runs or (9 if args.quick else 15)
    args.target_ms = args.target_ms or 2.0
    args.sections = set(args.only.split(",")) if args.only else set(SECTIONS)
    if args.sections - set(SECTIONS):
        ap.error(f"unknown section(s): {', '.join(sorted(args.sections - set(SECTIONS)))}")
    if args.quick:
        args.sections -= {"derivation", "compile"}
    if args.docs is None and not (args.only or any(a.startswith("--sizes") for a in argv)):
        args.docs = ROOT / "docs" / "benchmarks.md"
    if args.no_docs:
        args.docs = None
    if args.docs is not None and not Path(args.docs).exists():
        ap.error(f"--docs {args.docs}: no such file")
    return args


def main(argv=None):
    import plot
    import speed

    raw = list(sys.argv[1:] if argv is None else argv)
    args = parse(raw)
    command = command_of(raw)
    os.chdir(ROOT)
    info = machine()
    md = [heading(info, args, command)]
    log(md[0])

    def emit(text: str):
        if text:
            md.append(text)
            log(text)

    if "derivation" in args.sections:
        emit(derivation_times())
        emit(seed_op_counts())
        emit("### End to end\n\n" + end_to_end() + simulation())
    results = dict(machine=info, command=command, speed={}, compile={}, ops={}, generate_seconds={})
    generated = {}
    if args.sections & {"ops", "speed"}:
        # the timed n only (rp20 with every function: about 19 s of CPU to generate)
        log(f"(generating rp{', rp'.join(map(str, sorted(args.sizes)))})")
        generated = {}
        for n in sorted(args.sizes):
            t0 = time.perf_counter()
            generated[n] = generate(Robot(n), TIMED)
            results["generate_seconds"][n] = time.perf_counter() - t0
        emit("- `generate(Robot(n), TIMED)` (derive, CSE, print; the timed functions with their derivatives), s: "
             + ", ".join(f"rp{n} {t:.1f}" for n, t in results["generate_seconds"].items()) + "\n")
    if "speed" in args.sections:
        res, with_pin, floors = speed.measure(args.sizes, args, generated, log)
        results["speed"] = res
        emit(speed.agreement_line(res))
        emit(report.speed_tables(res, with_pin))
        emit(report.goals(res))
        emit(report.instruction_table(res))
        emit(report.floor_tables(res, floors))
    if "ops" in args.sections:
        emit(op_counts(sorted(generated), generated, results["ops"]))
    if "compile" in args.sections:
        emit(compile_costs(COMPILE_SIZES + (BIG_COMPILE_SIZES if args.big else ()), generated, results["compile"]))
    args.out.mkdir(parents=True, exist_ok=True)
    image = None
    if results["speed"]:
        image = plot.png(results["speed"], f"gen-rp against Pinocchio and CasADi: {info['cpu']}; "
                                           f"{command.replace('`', '')}")
        (args.out / "speed.png").write_bytes(image)
    (args.out / "results.json").write_text(json.dumps(results, indent=1, default=str))
    log(f"Numbers: {args.out / 'results.json'}")
    if args.docs is not None:
        written = report.write_docs(args.docs, "\n".join(md), image)
        log("Wrote " + ", ".join(str(p) for p in written))


if __name__ == "__main__":
    main()
