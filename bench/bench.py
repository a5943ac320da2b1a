"""Figures for the README (`make bench`): derivation time, operation counts, C speed.

Not a test: it prints what it measures.  Ratios are measured in the same run.
"""
from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
import time
from pathlib import Path

from gen_rp.description import Robot
from gen_rp.gibbs_appell import derive
from gen_rp.lagrange import derive_lagrange
from gen_rp.render import Options, generate, seed_ops, write_files
from gen_rp.robot_file import load_robot

ROOT = Path(__file__).resolve().parents[1]
BUILD = ROOT / "build" / "bench"
PIN_DEFS = ["-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
            "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", "-DBOOST_FUSION_INVOKE_MAX_ARITY=12", "-DNDEBUG"]


def timed(fn, *args, **kw):
    t0 = time.perf_counter()
    out = fn(*args, **kw)
    return out, time.perf_counter() - t0


def derivation_times():
    print("## Derivation time (s)")
    print(f"{'n':>3} {'Gibbs-Appell':>13} {'Lagrange':>10}")
    for n in (1, 2, 3, 4, 5, 6, 10, 20):
        _, t_ga = timed(derive, Robot(n))
        t_la = f"{timed(derive_lagrange, Robot(n))[1]:10.3f}" if n <= 6 else f"{'-':>10}"
        print(f"{n:>3} {t_ga:13.3f} {t_la}")
    print()


def op_counts():
    print("## Arithmetic operations of P_mass_matrix + P_rhs (sin/cos apart), runtime and --bake")
    print(f"{'robot':>14} {'gen-rp':>8} {'baked':>8} {'seed':>8} {'seed/ours':>10} {'sin/cos':>8}")
    robots = [Robot(n) for n in range(1, 11)] + [load_robot(f) for f in sorted((ROOT / "examples").glob("*.toml"))]
    for robot in robots:
        P = robot.name
        ops, baked = generate(robot).ops, generate(robot, Options(bake=True)).ops
        both = ops[f"{P}_mass_matrix"] + ops[f"{P}_rhs"]
        bb = baked[f"{P}_mass_matrix"] + baked[f"{P}_rhs"]
        n = robot.n
        print(f"{P:>14} {both.arithmetic:>8} {bb.arithmetic:>8} {seed_ops(n):>8} "
              f"{seed_ops(n) / both.arithmetic:>10.1f} {both.calls:>8}")
    print()


def end_to_end():
    out = BUILD / "rp10"
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "gen_rp.cli", "--links", "10", "--out", str(out), "-q"], check=True)
    print(f"## gen-rp --links 10 end to end (derive, CSE, print, write; new process): "
          f"{time.perf_counter() - t0:.2f} s\n")


def _run(cmd):
    return subprocess.run(cmd, check=True, capture_output=True, text=True).stdout


def c_speed():
    BUILD.mkdir(parents=True, exist_ok=True)
    src = BUILD / "rp3"
    write_files(generate(Robot(3)).files, src)
    ours = BUILD / "bench_rp"
    subprocess.run(["gcc", "-std=c99", "-O2", f"-I{src}", str(ROOT / "bench/c/bench_rp.c"),
                    str(src / "rp3.c"), "-lm", "-o", str(ours)], check=True)
    prefix = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix"
    pin = BUILD / "bench_pin"
    pin_src = ROOT / "bench/c/bench_pin.cpp"
    if not pin.exists() or pin.stat().st_mtime < pin_src.stat().st_mtime:
        print("(building the Pinocchio benchmark: about 2 minutes)", flush=True)
        try:
            subprocess.run(["g++", "-O2", "-std=c++17", *PIN_DEFS, f"-I{prefix / 'include'}",
                            f"-I{prefix / 'include' / 'eigen3'}", str(pin_src), f"-L{prefix / 'lib'}",
                            f"-Wl,-rpath,{prefix / 'lib'}", "-lpinocchio_default", "-o", str(pin)],
                           check=True, capture_output=True, text=True)
        except (subprocess.CalledProcessError, FileNotFoundError) as exc:
            print(f"Pinocchio's C++ could not be built ({exc}); timing its Python API instead")
            pin = None
    a = dict(line.rsplit(" ", 2)[:2] for line in _run([str(ours)]).splitlines())
    print("## One call at n = 3, -O2, same robot and state, ns (best of 7 runs, same run)")
    print(f"gen-rp P_dynamics (I and Re fused) {float(a['dynamics']):8.1f}")
    if pin is not None:
        b = dict(line.rsplit(" ", 2)[:2] for line in _run([str(pin)]).splitlines())
        mr, fd = float(a["mass_matrix+rhs"]), float(a["forward_dynamics"])
        pmr, pfd = float(b["crba+nonLinearEffects"]), float(b["aba"])
        print(f"gen-rp P_mass_matrix + P_rhs   {mr:8.1f}   Pinocchio crba + nonLinearEffects {pmr:8.1f}"
              f"   ratio {pmr / mr:5.1f}x")
        print(f"gen-rp P_forward_dynamics      {fd:8.1f}   Pinocchio aba                     {pfd:8.1f}"
              f"   ratio {pfd / fd:5.1f}x")
    else:
        _pin_python(a)
    print()


def _pin_python(a):
    import numpy as np
    import pinocchio as pinmod

    from gen_rp.pin_reference import build_model
    from gen_rp.reference import Params

    model = build_model(Params.seed(3))
    data = model.createData()
    q, v = np.full(6, 0.3), np.full(6, 0.1)
    reps = 20000
    t0 = time.perf_counter()
    for _ in range(reps):
        pinmod.crba(model, data, q)
        pinmod.nonLinearEffects(model, data, q, v)
    t = (time.perf_counter() - t0) / reps * 1e9
    print(f"gen-rp P_mass_matrix + P_rhs {a['mass_matrix+rhs']} ns; Pinocchio via Python {t:.0f} ns "
          "(includes Python call overhead)")


def simulation():
    import numpy as np

    from gen_rp.reference import Params
    from gen_rp.simulate import SEED_MATLAB_SECONDS, run

    p = Params.seed(3)
    x0 = np.r_[0.0, 0.0, np.pi / 2, 0.4, 0.25, 0.25, np.zeros(6)]
    best = min(run(p, x0, np.ones(6), 1e-3, 1.5)[3] for _ in range(7))
    print(f"## The seed's example, 1.5 s at dt = 1 ms (RK4 with stops in C, one cffi call, best of 7): "
          f"{best * 1e3:.2f} ms; the seed's MATLAB: {SEED_MATLAB_SECONDS} s, "
          f"{SEED_MATLAB_SECONDS / best:.0f}x\n")


if __name__ == "__main__":
    os.chdir(ROOT)
    derivation_times()
    op_counts()
    end_to_end()
    simulation()
    c_speed()
