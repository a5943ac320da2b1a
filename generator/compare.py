"""gen-rp compare: Gibbs-Appell against Lagrange and Kane, through the same CSE, printer and C.

    gen-rp compare --links 1..8 [--methods gibbs-appell,lagrange,kane] [--budget 120]
                   [--out out/compare] [--twist 0] [--states 100] [--repeat 3]
                   [--exact-up-to 3]

--links takes a range 1..8, a list 2,4,6, or both (1..3,6).  Per n and method, one worker
process (forked from a server that has imported the package once) derives the seed's
chain of n links (twist --twist on every joint), brings the result to the generator's
inputs (methods.for_generator), generates the C exactly as `gen-rp --links n --method M
--functions mass_matrix,rhs,dynamics,forward_dynamics_ldlt` does (the functions made from
I and Re) into OUT/M/rp<n>/, and compiles it with a small C harness (gcc, ffi.CFLAGS) that
times P_mass_matrix + P_rhs in a C loop at one fixed state (CPU time) and evaluates both
at the random states the parent sends; for n <= --exact-up-to it also checks that the
difference from Gibbs-Appell reduces to zero symbolically.  A worker that runs past
--budget seconds is stopped; that method's remaining n show "over budget".
Gibbs-Appell always runs: it is the reference of the agreement columns.
Written to OUT, each file atomically: compare.csv, compare.txt (the terminal table),
compare.md (the same as Markdown) and compare.png (log scale: operations and derivation
time against n per method, with the seed's count).
"""
from __future__ import annotations

import argparse
import csv
import io
import math
import os
import platform
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from .description import MAX_LINKS, DescriptionError, Robot, angle_text, angle_value
from .derive.methods import METHODS

DEFAULT_OUT = Path("out") / "compare"
DEFAULT_BUDGET = 120.0
GOAL_FRACTION = 0.1  # issue 9: Gibbs-Appell under 0.1 of the seed's count
OVER = "over budget"
# The functions made from a derivation's I and Re; P_forward_dynamics (the articulated-body
# recursion) and P_inverse_dynamics are the same whatever the method, so they are left out.
FROM_I_AND_RE = ("mass_matrix", "rhs", "dynamics", "forward_dynamics_ldlt")
TIMING_RUNS = 3  # default runs of the timing harness per (method, n); the least is kept

COLUMNS = ("n", "method", "status", "derive_s", "to_inputs_s", "cse_s", "compile_s",
           "I_adds", "I_muls", "I_divs", "I_calls", "Re_adds", "Re_muls", "Re_divs", "Re_calls",
           "ops", "seed_ops", "ops_per_seed", "ns_per_eval", "max_rel_diff", "exact")
COLUMN_MEANING = {
    "derive_s": "the method's own derivation, s",
    "to_inputs_s": "methods.for_generator (sin/cos -> s/c, SymEngine -> SymPy), s",
    "cse_s": "pipeline.generate: CSE, lowering and printing of the C, s",
    "compile_s": "gcc of the generated C with the timing harness, s",
    "ops": "adds + muls + divs of P_mass_matrix + P_rhs after CSE",
    "seed_ops": "the seed's formula 157n^2-168n+92 + 197n^2-265n+109",
    "ns_per_eval": "one P_mass_matrix + P_rhs call in a C loop, CPU ns (best of --repeat x 21 runs of >= 10 ms)",
    "max_rel_diff": "max over random states of |X - X_GA| / max |X_GA| for X = I, Re (compiled C)",
    "exact": "whether the difference from Gibbs-Appell reduces to 0 mod s^2 + c^2 = 1 "
             "(n <= --exact-up-to; '-': not checked)",
}

# Times P_mass_matrix + P_rhs, or evaluates them at the states on stdin.  Built with
# -DPREFIX=rp3 -DHEADER='"rp3.h"'; the same source for every method.
HARNESS = r"""/* gen-rp compare: time or evaluate PREFIX_mass_matrix + PREFIX_rhs. */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <string.h>
#include <time.h>
#include HEADER

#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#define FN(name) CAT(PREFIX, name)
#define N FN(_NDOF)
#define NL FN(_NLINKS)
typedef FN(_real) real;

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t); /* CPU time: being descheduled does not count */
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static volatile real sink;

static double run(const FN(_params) *p, real *theta, const real *dtheta, const real *u, long reps)
{
    real inertia[N * N], Re[N];
    long k;
    double t0 = now();
    for (k = 0; k < reps; ++k) {
        theta[0] += (real)1e-9; /* a new state per call: nothing is hoisted out of the loop */
        FN(_mass_matrix)(p, theta, inertia);
        FN(_rhs)(p, theta, dtheta, u, Re);
        sink += inertia[N * N - 1] + Re[N - 1];
    }
    return now() - t0;
}

int main(int argc, char **argv)
{
    FN(_params) p;
    real theta[N], dtheta[N], u[N], inertia[N * N], Re[N];
    double best = 1e300, v;
    long reps = 1;
    int k, r;
    FN(_default_params)(&p);
    if (argc > 1 && strcmp(argv[1], "eval") == 0) {
        /* each line of stdin: theta, dtheta, u; each line out: I row-major, then Re */
        for (;;) {
            for (k = 0; k < 3 * N; ++k) {
                if (scanf("%lf", &v) != 1) return 0;
                if (k < N) theta[k] = (real)v;
                else if (k < 2 * N) dtheta[k - N] = (real)v;
                else u[k - 2 * N] = (real)v;
            }
            FN(_mass_matrix)(&p, theta, inertia);
            FN(_rhs)(&p, theta, dtheta, u, Re);
            for (k = 0; k < N * N; ++k) printf("%.17g ", (double)inertia[k]);
            for (k = 0; k < N; ++k) printf("%.17g ", (double)Re[k]);
            printf("\n");
        }
    }
    /* the timing state: angles 0.1 + 0.3 k, extensions 0.25 + 0.5 k / n, rates, u = 1 */
    for (k = 0; k < N; ++k) {
        theta[k] = k < NL ? (real)(0.1 + 0.3 * k) : (real)(0.25 + 0.5 * (k - NL) / NL);
        dtheta[k] = (real)(0.5 - 0.1 * k);
        u[k] = 1;
    }
    while (run(&p, theta, dtheta, u, reps) < 0.01 && reps < (1L << 40)) reps *= 2;
    for (r = 0; r < 21; ++r) {
        double t = run(&p, theta, dtheta, u, reps);
        if (t < best) best = t;
    }
    printf("%.4f\n", 1e9 * best / (double)reps);
    return 0;
}
"""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit status 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def parse_links(text: str) -> list:
    """'1..8' -> [1..8]; '2,4,6' -> [2, 4, 6]; '1..3,6' -> [1, 2, 3, 6] (sorted, once each)."""
    out = set()
    for part in text.split(","):
        part = part.strip()
        lo, sep, hi = part.partition("..")
        try:
            a, b = int(lo), int(hi if sep else lo)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"--links wants whole numbers, a range 1..8 or a list 2,4,6; got {text!r}") from None
        if not (1 <= a <= b <= MAX_LINKS):
            raise argparse.ArgumentTypeError(f"--links must lie in 1..{MAX_LINKS} with ranges low..high, "
                                             f"got {part!r}")
        out.update(range(a, b + 1))
    return sorted(out)


def _methods(text: str) -> list:
    names = [m.strip() for m in text.split(",") if m.strip()]
    bad = [m for m in names if m not in METHODS]
    if bad or not names:
        raise argparse.ArgumentTypeError(f"--methods takes a list of {', '.join(METHODS)}; got {text!r}")
    # Gibbs-Appell first: the reference of the agreement columns
    return ["gibbs-appell"] + [m for m in METHODS[1:] if m in names]


def _positive(kind):
    def parse(text):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"wants a positive number, got {text!r}") from None
        if not (v > 0 and math.isfinite(v)):
            raise argparse.ArgumentTypeError(f"wants a positive number, got {text!r}")
        return v
    return parse


def _twist(text: str) -> str:
    try:
        return angle_text(angle_value(text))
    except DescriptionError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="gen-rp compare", description="Derive the seed's chain by Gibbs-Appell, "
                "Lagrange and Kane; generate, compile and time the C of each; compare.")
    p.add_argument("--links", "-n", type=parse_links, required=True,
                   help="numbers of links: a range 1..8, a list 2,4,6, or both 1..3,6")
    p.add_argument("--methods", type=_methods, default=list(METHODS),
                   help=f"comma-separated, of {', '.join(METHODS)} (default all; "
                   "gibbs-appell always runs, as the reference)")
    p.add_argument("--budget", type=_positive(float), default=DEFAULT_BUDGET,
                   help=f"seconds per method and n, derivation to timing (default {DEFAULT_BUDGET:g})")
    p.add_argument("--out", "-o", type=Path, default=DEFAULT_OUT, help=f"output directory (default {DEFAULT_OUT})")
    p.add_argument("--twist", type=_twist, default="0",
                   help="twist alpha_i of every joint, e.g. pi/2 or 0.4 (default 0, the planar chain)")
    p.add_argument("--states", type=_positive(int), default=100, help="random states for the agreement")
    p.add_argument("--repeat", type=_positive(int), default=TIMING_RUNS,
                   help=f"runs of the timing harness, the least kept (default {TIMING_RUNS})")
    p.add_argument("--exact-up-to", type=int, default=3, metavar="N",
                   help="check the difference symbolically for n <= N (default 3)")
    return p


# --- one (method, n), in its own process -------------------------------------------------
def _say(job, text):
    print(f"  n={job['n']} {job['method']}: {text}", file=sys.stderr, flush=True)


def run_one(job: dict, states: list) -> dict:
    """Derive, generate, write, compile, time and evaluate one method at one n."""
    from .derive.gibbs_appell import derive
    from .derive.methods import deriver, for_generator, same_function
    from .options import Options
    from .pipeline import generate
    from .files import write_files
    from .ffi import CFLAGS

    n, method = job["n"], job["method"]
    robot = Robot(n, (job["twist"],) * n)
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
        harness.write_text(HARNESS)
        t0 = time.perf_counter()
        subprocess.run(["gcc", *CFLAGS, f"-DPREFIX={prefix}", f'-DHEADER="{prefix}.h"', f"-I{c_dir}",
                        str(harness), str(c_dir / f"{prefix}.c"), "-lm", "-o", str(exe)],
                       check=True, capture_output=True, text=True)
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


_PRELOAD = ["gen_rp.compare", "gen_rp.derive.methods", "gen_rp.pipeline", "gen_rp.derive.lagrange", "gen_rp.derive.kane"]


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
def random_states(n: int, count: int, seed: int = 2026) -> list:
    """[theta, dtheta, u] rows for the seed's chain: angles in [-pi, pi], extensions in [0, L]."""
    rng = np.random.default_rng(seed + n)
    theta = np.concatenate([rng.uniform(-np.pi, np.pi, (count, n)), rng.uniform(0, 1, (count, n))], axis=1)
    return np.concatenate([theta, rng.normal(size=(count, 2 * n)), rng.normal(size=(count, 2 * n))],
                          axis=1).tolist()


def max_rel_diff(values, reference, N: int) -> float:
    """Worst state of max |x - x_ref| / max |x_ref|, for I and Re apart."""
    a, b = np.asarray(values, float), np.asarray(reference, float)
    worst = 0.0
    for part in (slice(0, N * N), slice(N * N, N * N + N)):
        den = np.max(np.abs(b[:, part]), axis=1)
        worst = max(worst, float(np.max(np.max(np.abs(a[:, part] - b[:, part]), axis=1) / den)))
    return worst


def compare(ns, methods, budget, out: Path, twist: str = "0", states: int = 100,
            exact_up_to: int = 3, repeat: int = TIMING_RUNS, say=lambda _m: None) -> list:
    """Rows of the comparison (dicts with COLUMNS), running one worker per (method, n)."""
    from .pipeline import seed_ops

    rows, over = [], set()
    ctx = _context()
    for n in ns:
        st = random_states(n, states)
        N = 2 * n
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
                row["max_rel_diff"] = max_rel_diff(values, reference, N)
            rows.append(row)
            say(f"n={n} {method}: {row['ops']} ops ({row['ops_per_seed']:.3f} of the seed's), "
                f"{row['ns_per_eval']:.1f} ns, {time.perf_counter() - t0:.1f} s in all")
    return rows


# --- output ------------------------------------------------------------------------------
def _fmt(row, key):
    v = row.get(key)
    if v is None:
        return "-"
    if key.endswith("_s"):
        return f"{v:.2f}"
    if key == "ops_per_seed":
        return f"{v:.3f}"
    if key == "ns_per_eval":
        return f"{v:.1f}"
    if key == "max_rel_diff":
        return f"{v:.1e}"
    return str(v)


TABLE = (("n", "n"), ("method", "method"), ("derive s", "derive_s"), ("to inputs s", "to_inputs_s"),
         ("CSE s", "cse_s"), ("I ops a/m/d/c", "I"), ("Re ops a/m/d/c", "Re"), ("ops I+Re", "ops"),
         ("seed", "seed_ops"), ("/seed", "ops_per_seed"), ("ns/eval", "ns_per_eval"),
         ("max rel diff", "max_rel_diff"), ("exact", "exact"))


def _cells(row) -> list:
    out = []
    for _, key in TABLE:
        if key in ("I", "Re"):
            out.append("-" if row.get(f"{key}_adds") is None else
                       "/".join(str(row[f"{key}_{k}"]) for k in ("adds", "muls", "divs", "calls")))
        elif row["status"] != "ok" and key not in ("n", "method", "seed_ops"):
            out.append(row["status"] if key == "derive_s" else "")
        else:
            out.append(_fmt(row, key))
    return out


def table_text(rows) -> str:
    head = [h for h, _ in TABLE]
    body = [_cells(r) for r in rows]
    width = [max(len(x) for x in col) for col in zip(head, *body)]
    line = lambda cells: "  ".join(c.rjust(w) if k != 1 else c.ljust(w)  # noqa: E731
                                   for k, (c, w) in enumerate(zip(cells, width))).rstrip()
    return "\n".join([line(head), line(["-" * w for w in width])] + [line(c) for c in body]) + "\n"


def table_markdown(rows) -> str:
    head = [h for h, _ in TABLE]
    out = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    out += ["| " + " | ".join(_cells(r)) + " |" for r in rows]
    return "\n".join(out) + "\n"


def csv_text(rows) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=COLUMNS, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else repr(r[k]) if isinstance(r[k], float) else r[k])
                    for k in COLUMNS})
    return buf.getvalue()


def goal_lines(rows) -> list:
    """Issue 9's performance goal, for the n that were compared."""
    ok = {(r["n"], r["method"]): r for r in rows if r["status"] == "ok"}
    out = []
    ga = sorted((n, r) for (n, m), r in ok.items() if m == "gibbs-appell")
    if ga:
        bad = [n for n, r in ga if r["ops_per_seed"] >= GOAL_FRACTION]
        out.append(f"Gibbs-Appell under {GOAL_FRACTION} of the seed's count: "
                   + ("every n" if not bad else f"not for n = {', '.join(map(str, bad))}")
                   + " (ratios " + ", ".join(f"{r['ops_per_seed']:.3f}" for _, r in ga) + ")")
    for m in ("lagrange", "kane"):
        pairs = [(n, r["ops"], ok[n, m]["ops"]) for n, r in ga if n >= 2 and (n, m) in ok]
        if pairs:
            bad = [n for n, a, b in pairs if a >= b]
            out.append(f"Gibbs-Appell under {m} for n >= 2: "
                       + ("every n compared" if not bad else f"not for n = {', '.join(map(str, bad))}"))
    return out


def plot_png(rows) -> bytes:
    """Operations and derivation time against n, log scale, per method, with the seed's count."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .pipeline import seed_ops

    fig, (ax_ops, ax_t) = plt.subplots(1, 2, figsize=(11, 4.2), dpi=100)
    colors = {"gibbs-appell": "tab:blue", "lagrange": "tab:red", "kane": "tab:green"}
    ns = sorted({r["n"] for r in rows})
    for m in [m for m in METHODS if any(r["method"] == m for r in rows)]:
        ok = [r for r in rows if r["method"] == m and r["status"] == "ok"]
        x = [r["n"] for r in ok]
        ax_ops.plot(x, [r["ops"] for r in ok], "o-", color=colors[m], label=m)
        ax_t.plot(x, [r["derive_s"] + r["to_inputs_s"] for r in ok], "o-", color=colors[m],
                  label=f"{m}: derivation")
        ax_t.plot(x, [r["cse_s"] for r in ok], "s--", color=colors[m], alpha=0.6, label=f"{m}: CSE + C")
    ax_ops.plot(ns, [seed_ops(n) for n in ns], "k--", label="the seed's formula")
    ax_ops.plot(ns, [GOAL_FRACTION * seed_ops(n) for n in ns], ":", color="grey",
                label=f"{GOAL_FRACTION} x the seed's (goal)")
    ax_ops.set(yscale="log", xlabel="links n", ylabel="adds + muls + divs of I and Re after CSE",
               title="Operations")
    ax_t.set(yscale="log", xlabel="links n", ylabel="seconds", title="Derivation and CSE time")
    for ax in (ax_ops, ax_t):
        ax.set_xticks(ns)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", metadata={"Software": None})
    plt.close(fig)
    return buf.getvalue()


def write_outputs(files: dict, out_dir: Path) -> list:
    """Write every file (text or bytes) or none (files.write_files)."""
    from .files import write_files

    return write_files(files, out_dir)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = _parser()
    args = parser.parse_args(argv)
    if args.exact_up_to < 0:
        parser.error("--exact-up-to must not be negative")
    out = args.out
    try:
        out.mkdir(parents=True, exist_ok=True)
        if not os.access(out, os.W_OK):
            raise PermissionError(13, "Permission denied")
    except OSError as exc:
        parser.exit(1, f"gen-rp compare: error: cannot write to {out}: {exc.strerror}\n")
    t0 = time.perf_counter()

    def say(text):
        print(f"[{time.perf_counter() - t0:7.1f} s] {text}", file=sys.stderr, flush=True)

    say(f"comparing {', '.join(args.methods)} for n = {', '.join(map(str, args.links))}; "
        f"budget {args.budget:g} s per method and n; twist {args.twist}")
    rows = compare(args.links, args.methods, args.budget, out, args.twist, args.states,
                   args.exact_up_to, args.repeat, say)
    goals = goal_lines(rows)
    notes = [f"The seed's chain (Table 1 numbers), twist alpha_i = {args.twist} on every joint.",
             f"Machine: {machine()}."]
    notes += [f"{key}: {text}" for key, text in COLUMN_MEANING.items()]
    summary = table_text(rows) + "\n" + "".join(f"{x}\n" for x in notes + goals)
    markdown = (table_markdown(rows) + "\n" + "".join(f"- {x}\n" for x in notes[:2])
                + "".join(f"- `{k}`: {v}\n" for k, v in COLUMN_MEANING.items())
                + "".join(f"- {g}\n" for g in goals))
    files = {"compare.csv": csv_text(rows), "compare.txt": summary, "compare.md": markdown,
             "compare.png": plot_png(rows)}
    try:
        paths = write_outputs(files, out)
    except OSError as exc:
        parser.exit(1, f"gen-rp compare: error: cannot write to {out}: {exc.strerror}\n")
    print(summary, end="")
    for p in paths:
        print(f"wrote {p}")
    return 0


def machine() -> str:
    """CPU model, cores, compiler and flags: what the times depend on."""
    from .ffi import CFLAGS

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        gcc = subprocess.run(["gcc", "-dumpfullversion"], capture_output=True, text=True).stdout.strip()
    except OSError:
        gcc = "?"
    import sympy
    return (f"{cpu}, {os.cpu_count()} cores; gcc {gcc} {' '.join(CFLAGS)}; Python "
            f"{platform.python_version()}, SymPy {sympy.__version__}")


if __name__ == "__main__":
    sys.exit(main())
