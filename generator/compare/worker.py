"""gen-rp compare's workers: one forked process per (n, method), stopped past its budget.

Per (n, method) a worker (forked from a server that has imported the package once)
derives the seed's chain, brings the result to the generator's inputs
(methods.for_generator), generates the C exactly as `gen-rp --links n --method M
--functions mass_matrix,rhs,dynamics,forward_dynamics_ldlt` does into OUT/M/rp<n>/,
compiles it with the timing harness (templates/c/compare_harness.c.jinja, gcc, ffi.CFLAGS),
times P_mass_matrix + P_rhs, evaluates both at the parent's random states, and for
n <= --exact-up-to checks symbolically that the difference from Gibbs-Appell is zero.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from ..description import Robot

OVER = "over budget"
# The functions made from a derivation's I and Re; P_forward_dynamics (the articulated-body
# recursion) and P_inverse_dynamics are the same whatever the method, so they are left out.
FROM_I_AND_RE = ("mass_matrix", "rhs", "dynamics", "forward_dynamics_ldlt")
TIMING_RUNS = 3  # default runs of the timing harness per (method, n); the least is kept


def seed_robot(n: int, twist: str) -> Robot:
    """The seed's chain of n links, twist `twist` on every joint."""
    return Robot(n, (twist,) * n)


def timing_state(robot: Robot) -> tuple:
    """The harness's fixed state (theta, dtheta), one value per coordinate of Theta:
    angles 0.1 + 0.3 i, extensions L_i (0.25 + 0.5 i / n) for link i, rates 0.5 - 0.1 k."""
    theta = [0.1 + 0.3 * c.link if c.kind == "q"
             else robot.links[c.link].L * (0.25 + 0.5 * c.link / robot.n) for c in robot.coords]
    dtheta = [0.5 - 0.1 * c.index for c in robot.coords]
    return theta, dtheta


def harness_source(robot: Robot, prefix: str) -> str:
    """The C timing and evaluation program for <prefix>.h, through the backend's templates."""
    from ..backends.c.backend import _environment

    theta, dtheta = timing_state(robot)
    return _environment().get_template("compare_harness.c.jinja").render(
        P=prefix, header=f"{prefix}.h", theta0=[repr(float(v)) for v in theta],
        dtheta0=[repr(float(v)) for v in dtheta])


def random_states(robot: Robot, count: int, seed: int = 2026) -> list:
    """[theta, dtheta, u] rows over the robot's coordinates: angles in [-pi, pi],
    extensions in [0, L_i], rates and forces standard normal."""
    rng = np.random.default_rng(seed + robot.n)
    angles = [c for c in robot.coords if c.kind == "q"]
    extensions = [c for c in robot.coords if c.kind == "l"]
    theta = np.empty((count, robot.ndof))
    theta[:, [c.index for c in angles]] = rng.uniform(-np.pi, np.pi, (count, len(angles)))
    theta[:, [c.index for c in extensions]] = (rng.uniform(0, 1, (count, len(extensions)))
                                               * [robot.links[c.link].L for c in extensions])
    return np.concatenate([theta, rng.normal(size=(count, robot.ndof)),
                           rng.normal(size=(count, robot.ndof))], axis=1).tolist()


def max_rel_diff(values, reference, ndof: int) -> float:
    """Worst state of max |x - x_ref| / max |x_ref|, for I (ndof x ndof) and Re (ndof) apart."""
    a, b = np.asarray(values, float), np.asarray(reference, float)
    worst = 0.0
    for part in (slice(0, ndof * ndof), slice(ndof * ndof, ndof * ndof + ndof)):
        den = np.max(np.abs(b[:, part]), axis=1)
        worst = max(worst, float(np.max(np.max(np.abs(a[:, part] - b[:, part]), axis=1) / den)))
    return worst


# --- one (method, n), in its own process -------------------------------------------------
def _say(job, text):
    print(f"  n={job['n']} {job['method']}: {text}", file=sys.stderr, flush=True)


def run_one(job: dict, states: list) -> dict:
    """Derive, generate, write, compile, time and evaluate one method at one n."""
    from ..derive.gibbs_appell import derive
    from ..derive.methods import deriver, for_generator, same_function
    from ..ffi import CFLAGS
    from ..files import write_files
    from ..options import Options
    from ..pipeline import generate

    n, method = job["n"], job["method"]
    robot = seed_robot(n, job["twist"])
    res = dict(n=n, method=method)
    t0 = time.perf_counter()
    d = deriver(method)(robot)
    res["derive_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    if method != "gibbs-appell":
        d = for_generator(d)
    res["to_inputs_s"] = time.perf_counter() - t0
    _say(job, f"derived in {res['derive_s']:.2f} s (+{res['to_inputs_s']:.2f} s to the inputs)")
    prefix = f"rp{n}"
    command = " ".join(["gen-rp", "--links", str(n)]
                       + (["--alpha", robot.alpha_text(",")] if job["twist"] != "0" else [])
                       + (["--method", method] if method != "gibbs-appell" else [])
                       + ["--functions", ",".join(FROM_I_AND_RE)])
    t0 = time.perf_counter()
    gen = generate(robot, Options(prefix=prefix, command=command, functions=FROM_I_AND_RE), derivation=d)
    res["cse_s"] = time.perf_counter() - t0
    for tag, fn in (("I", "mass_matrix"), ("Re", "rhs")):
        c = gen.ops[f"{prefix}_{fn}"]
        res.update({f"{tag}_adds": c.adds, f"{tag}_muls": c.muls, f"{tag}_divs": c.divs,
                    f"{tag}_calls": c.calls})
    c_dir = Path(job["c_dir"])
    write_files(gen.files, c_dir)
    _say(job, f"C written to {c_dir} ({res['cse_s']:.2f} s of CSE and printing)")

    with tempfile.TemporaryDirectory(prefix="gen-rp-compare-") as tmp:
        harness, exe = Path(tmp) / "harness.c", Path(tmp) / "harness"
        harness.write_text(harness_source(robot, prefix))
        t0 = time.perf_counter()
        subprocess.run(["gcc", *CFLAGS, f"-I{c_dir}", str(harness), str(c_dir / f"{prefix}.c"), "-lm",
                        "-o", str(exe)], check=True, capture_output=True, text=True)
        res["compile_s"] = time.perf_counter() - t0
        text = "\n".join(" ".join(repr(float(v)) for v in s) for s in states) + "\n"
        out = subprocess.run([str(exe), "eval"], input=text, check=True, capture_output=True, text=True)
        res["values"] = [[float(v) for v in line.split()] for line in out.stdout.splitlines()]
        res["ns_per_eval"] = min(float(subprocess.run([str(exe)], check=True, capture_output=True,
                                                      text=True).stdout) for _ in range(job["repeat"]))
    _say(job, f"compiled in {res['compile_s']:.2f} s; {res['ns_per_eval']:.1f} ns per evaluation")
    if job["exact"] and method != "gibbs-appell":
        t0 = time.perf_counter()
        I_ga, Re_ga = derive(robot).expanded()
        res["exact"] = same_function(robot, list(I_ga) + list(Re_ga), list(d.inertia) + list(d.rhs))
        _say(job, f"difference from Gibbs-Appell reduces to zero: {res['exact']} "
                  f"({time.perf_counter() - t0:.2f} s)")
    return res


def _child(job: dict, states: list, conn) -> None:
    """The body of one worker process: its own process group (so that a stop takes gcc
    along), the result or the reason it failed sent back through conn."""
    os.setpgrp()
    try:
        res = run_one(job, states)
    except subprocess.CalledProcessError as exc:
        res = dict(status=f"failed: {Path(exc.cmd[0]).name}: {(exc.stderr or '').strip()[:200]}")
    except Exception as exc:  # reported as the row's status; the other rows go on
        res = dict(status=f"failed: {type(exc).__name__}: {exc}"[:300])
    conn.send(res)
    conn.close()


_PRELOAD = ["gen_rp.compare.worker", "gen_rp.derive.methods", "gen_rp.pipeline", "gen_rp.derive.lagrange",
            "gen_rp.derive.kane"]


def _context():
    """Workers fork from a server that has imported SymPy and the package once: each
    (method, n) starts from the same clean state without paying ~1 s of imports."""
    import multiprocessing

    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(_PRELOAD)
    warm = ctx.Process(target=os.getpid)  # the server is up and has imported: not on a budget
    warm.start()
    warm.join()
    return ctx


def _run_worker(ctx, job: dict, states: list, budget: float):
    """The worker's result, or None if it ran past the budget (it and its children are killed)."""
    receive, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(job, states, send), daemon=True)
    proc.start()
    send.close()
    try:
        if not receive.poll(budget):
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:  # not yet in its own group
                proc.kill()
            proc.join()
            return None
        try:
            return receive.recv()
        except EOFError:
            proc.join()
            return dict(status=f"failed: worker exit status {proc.exitcode}")
    finally:
        receive.close()
        proc.join()


# --- the comparison ----------------------------------------------------------------------
def compare(ns, methods, budget, out: Path, twist: str = "0", states: int = 100,
            exact_up_to: int = 3, repeat: int = TIMING_RUNS, say=lambda _m: None) -> list:
    """Rows of the comparison (dicts with report.COLUMNS), one worker per (method, n)."""
    from ..pipeline import seed_ops

    rows, over = [], set()
    ctx = _context()
    for n in ns:
        robot = seed_robot(n, twist)
        st = random_states(robot, states)
        reference = None
        for method in methods:
            row = dict(n=n, method=method, seed_ops=seed_ops(n))
            c_dir = out / method / f"rp{n}"
            c_files = (c_dir / f"rp{n}.c", c_dir / f"rp{n}.h")
            for stale in c_files:  # of an earlier run
                stale.unlink(missing_ok=True)
            if method in over:
                rows.append(dict(row, status=OVER))
                say(f"n={n} {method}: {OVER} (skipped)")
                continue
            job = dict(n=n, method=method, twist=twist, c_dir=str(c_dir), exact=n <= exact_up_to,
                       repeat=repeat)
            t0 = time.perf_counter()
            res = _run_worker(ctx, job, st, budget)
            if res is None:
                over.add(method)
                for untimed in c_files:  # written before the stop: not what the row reports
                    untimed.unlink(missing_ok=True)
                rows.append(dict(row, status=OVER))
                say(f"n={n} {method}: {OVER} ({budget:g} s); its larger n are skipped")
                continue
            if "status" in res:
                rows.append(dict(row, status=res["status"]))
                say(f"n={n} {method}: {res['status']}")
                continue
            values = res.pop("values")
            row.update(res, status="ok")
            row["ops"] = sum(row[f"{t}_{k}"] for t in ("I", "Re") for k in ("adds", "muls", "divs"))
            row["ops_per_seed"] = row["ops"] / row["seed_ops"]
            if method == "gibbs-appell":
                reference = values
            elif reference is not None:
                row["max_rel_diff"] = max_rel_diff(values, reference, robot.ndof)
            rows.append(row)
            say(f"n={n} {method}: {row['ops']} ops ({row['ops_per_seed']:.3f} of the seed's), "
                f"{row['ns_per_eval']:.1f} ns, {time.perf_counter() - t0:.1f} s in all")
    return rows
