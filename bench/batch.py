"""Batch figures of issue 19: not a test, it prints what it measures (and writes them into
docs/benchmarks.md between <!-- batch:begin --> and <!-- batch:end -->).

    python bench/batch.py            n = 3 and 10, -O2/-O3, with and without -march=native
    python bench/batch.py --quick    n = 3, -O2 and -O2 -march=native, fewer runs, no doc
    python bench/batch.py --floors   n = 3 and 10: the batch without its stores and sine/cosine

ns per state at count = 1024 (bench/c/bench_batch.c): P_<f>_batch once against a loop of
1024 single calls over the same states, for forward dynamics, inverse dynamics and
dynamics, with the sine/cosine hooks at libm both ways (-DP_SINCOS_V_LIBM), bound to SLEEF
(libsleef-dev: Sleef_sincos_u10 for the single calls, Sleef_sincosd4_u10avx2 for the
batch) and as generated: libm for the single calls, the built-in vectorised kernel of
templates/c/sincos.jinja for the batch.
Then the cost of the finiteness tests: ns per call of P_inverse_dynamics at n = 3 as
generated (the inputs no result covers, then the results), with every input tested (the
code before issue 19) and with no test at all.  Ratios come from the same run.
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import re
import subprocess
import textwrap
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
C = ROOT / "bench" / "c"
OUT = ROOT / "out" / "bench_batch"
DOC = ROOT / "docs" / "benchmarks.md"
CC = os.environ.get("CC", "gcc")
FLAGS = (("-O2",), ("-O2", "-march=native"), ("-O3",), ("-O3", "-march=native"))
QUICK_FLAGS = (("-O2",), ("-O2", "-march=native"))
FUNCTIONS = ("forward_dynamics", "inverse_dynamics", "dynamics")
GOALS = {3: 3.0, 10: 2.0}  # issue 19: batch / loop of single calls at count = 1024

from gen_rp.backends.c import backend  # noqa: E402
from gen_rp.description import Robot  # noqa: E402
from gen_rp.files import write_files  # noqa: E402
from gen_rp.ir import Source  # noqa: E402
from gen_rp.options import Options  # noqa: E402
from gen_rp.pipeline import generate  # noqa: E402


def run(cmd, **kw):
    res = subprocess.run(cmd, capture_output=True, text=True, **kw)
    if res.returncode:
        sys.exit(f"bench/batch.py: {' '.join(map(str, cmd))[:200]} failed:\n{res.stderr[-2000:]}")
    return res.stdout


def machine() -> dict:
    info = Path("/proc/cpuinfo").read_text() if Path("/proc/cpuinfo").exists() else ""
    cpu = re.search(r"^model name\s*:\s*(.*)$", info, re.M)
    flags = re.search(r"^flags\s*:\s*(.*)$", info, re.M)
    have = set(flags.group(1).split()) if flags else set()
    cc = run([CC, "--version"]).splitlines()[0]
    return dict(cpu=cpu.group(1).strip() if cpu else "unknown CPU", cores=os.cpu_count(),
                avx2="avx2" in have, fma="fma" in have, avx512f="avx512f" in have, cc=cc,
                date=datetime.date.today().isoformat())


def sleef_available() -> bool:
    res = subprocess.run([CC, "-x", "c", "-E", "-"], input="#include <sleef.h>\n", capture_output=True, text=True)
    return res.returncode == 0


def hooks(P: str, real: str, kind: str) -> tuple:
    """(compile flags of P.c, link flags) binding the sine/cosine hooks."""
    f = "f" if real == "float" else ""
    if kind == "libm":
        return [f"-D{P}_SINCOS_V_LIBM"], []
    if kind == "builtin":
        return [], []
    if kind == "sleef":
        return ["-include", str(C / "sleef_sincos_v.h"), f"-D{P}_SINCOS(x,s,c)=bsleef_sincos{f}((x),&(s),&(c))",
                f"-D{P}_SINCOS_V(x,s,c,n)=bsleef_sincos{f}_v((x),(s),(c),(n))"], ["-lsleef"]
    raise ValueError(kind)


def build(src: Path, P: str, flags, kind: str, tag: str) -> Path:
    """bench_batch linked with P.c compiled under flags and the hooks of `kind`."""
    cflags, libs = hooks(P, "double", kind)
    obj, exe = src / f"{P}-{tag}.o", src / f"bench-{tag}"
    run([CC, "-std=c99", *flags, *cflags, f"-I{src}", "-c", str(src / f"{P}.c"), "-o", str(obj)])
    run([CC, "-std=c99", *flags, f"-DBP={P}", "-include", f"{P}.h", f"-I{src}", str(C / "bench_batch.c"),
         str(obj), *libs, "-lm", "-o", str(exe)])
    return exe


def timings(exe: Path, runs: int, *what) -> dict:
    out = {}
    for line in run([str(exe), str(runs), *what]).splitlines():
        name, way, ns = line.split()
        out[f"{name} {way}"] = float(ns)
    return out


def generated(n: int, variant: str = "as generated") -> Path:
    """rp<n> (every function) in OUT/<variant>/rp<n>; variants of the input tests for the check cost."""
    src = OUT / variant.replace(" ", "-") / f"rp{n}"
    files = generate(Robot(n), Options()).files
    if variant == "every input tested":  # the code before issue 19: every input read, tested
        keep = backend.unchecked_by_results
        backend.unchecked_by_results = lambda fn: list(dict.fromkeys(Source(s.arg, s.index) for _, s in fn.reads))
        try:
            files = generate(Robot(n), Options()).files
        finally:
            backend.unchecked_by_results = keep
    elif variant == "no test":
        text = files[f"rp{n}.c"]
        start = text.index(f"int rp{n}_inverse_dynamics(")
        end = text.index("\n}\n", start)
        body = "\n".join(l for l in text[start:end].splitlines() if "_expbits(" not in l)
        files[f"rp{n}.c"] = text[:start] + body + text[end:]
    write_files(files, src)
    return src


def speed(sizes, flag_sets, kinds, runs) -> list:
    rows = []
    for n in sizes:
        src, P = generated(n), f"rp{n}"
        for flags in flag_sets:
            for kind in kinds:
                tag = "_".join(f.strip("-").replace("=", "") for f in flags) + f"_{kind}"
                exe = build(src, P, flags, kind, tag)
                # with libm both ways the batch gives the single calls' numbers to the bit
                same = {line.split()[0]: line.endswith(" 0") for line in run([str(exe), "check"]).splitlines()}
                t = timings(exe, runs)
                for f in FUNCTIONS:
                    rows.append(dict(n=n, flags=" ".join(flags), hook=kind, function=f, bitwise=same[f],
                                     single=t[f"{f} single"], batch=t[f"{f} batch"]))
                print(f"n = {n:2d} {' '.join(flags):20s} {kind:5s} " + "  ".join(
                    f"{f} {t[f + ' single']:.1f}/{t[f + ' batch']:.1f}" for f in FUNCTIONS), flush=True)
    return rows


def check_cost(flag_sets, runs) -> list:
    rows = []
    for flags in flag_sets:
        for variant in ("as generated", "every input tested", "no test"):
            exe = build(generated(3, variant), "rp3", flags, "libm", "check_" + "_".join(f.strip("-") for f in flags))
            ns = min(timings(exe, runs, "inverse_dynamics", "single")["inverse_dynamics single"] for _ in range(3))
            rows.append(dict(flags=" ".join(flags), variant=variant, ns=ns))
            print(f"check cost {' '.join(flags):20s} {variant:20s} {ns:.1f} ns", flush=True)
    return rows


def _get(rows, **key):
    for r in rows:
        if all(r.get(k) == v for k, v in key.items()):
            return r
    return None


def table(header, rows) -> str:
    widths = [max(len(str(h)), *(len(str(r[k])) for r in rows)) for k, h in enumerate(header)]
    line = lambda cells: "| " + " | ".join(str(c).rjust(w) for c, w in zip(cells, widths)) + " |"  # noqa: E731
    return "\n".join([line(header), "|" + "|".join("-" * (w + 2) for w in widths) + "|"] + [line(r) for r in rows])


def loop_libm(rows, n, flags, fn) -> float:
    """The loop of single calls with libm: the libm and the builtin builds run the same code
    (the kernel serves only the vector hook); the best of the two measurements."""
    return min(r["single"] for r in rows if r["n"] == n and r["flags"] == flags and r["function"] == fn
               and r["hook"] in ("libm", "builtin"))


def report(m, rows, cost, kinds) -> str:
    f = lambda x: f"{x:.1f}" if x < 100 else f"{x:.0f}"  # noqa: E731
    text = [f"One run of `python bench/batch.py` on this project's machine, {m['date']}: {m['cpu']} "
            f"({m['cores']} logical cores, AVX2 {'yes' if m['avx2'] else 'no'}, FMA {'yes' if m['fma'] else 'no'}, "
            f"AVX-512 {'yes' if m['avx512f'] else 'no'}; a shared VM, so figures vary by +-20% between runs, "
            f"more when other jobs run), {m['cc']}, `-std=c99` and the flags of each row for the generated C "
            "and the driver.",
            "",
            "ns per state at count = 1024 (the seed's chain rp<n>, random states): `loop` is 1024 single calls, "
            "`batch` one call of the batch function over the same states.  Hooks: libm (both ways, "
            "`-DP_SINCOS_V_LIBM`), SLEEF (Sleef_sincos_u10 for the loop, Sleef_sincosd4_u10avx2 / d2_u10sse2 for the "
            "batch, both within 1 ulp) and builtin, the default: libm for the single calls, for the batch the "
            "vectorised fdlibm kernel of templates/c/sincos.jinja (within 1 ulp).  `x`: the loop with libm over "
            "the batch with that hook, measured in the same run (the loop with libm: the better of its two builds, "
            "libm's and builtin's, which run the same single calls).", ""]
    for n in sorted({r["n"] for r in rows}):
        header = ["flags", "function", "loop libm", "batch libm", "x"]
        for k in kinds[1:]:
            header += ([f"loop {k}"] if k == "sleef" else []) + [f"batch {k}", f"x {k}"]
        out = []
        for flags in dict.fromkeys(r["flags"] for r in rows if r["n"] == n):
            for fn in FUNCTIONS:
                base = loop_libm(rows, n, flags, fn)
                mine = _get(rows, n=n, flags=flags, function=fn, hook="libm")
                cells = [flags, fn, f(base), f(mine["batch"]), f"{base / mine['batch']:.2f}x"]
                for k in kinds[1:]:
                    r = _get(rows, n=n, flags=flags, function=fn, hook=k)
                    cells += ([f(r["single"])] if k == "sleef" else []) + [f(r["batch"]), f"{base / r['batch']:.2f}x"]
                out.append(cells)
        text += [f"n = {n} ({2 * n} coordinates):", "", table(header, out), ""]
    sizes = sorted({r["n"] for r in rows})
    text += ["P_dynamics writes I with both triangles: (N^2 + N) * 8 bytes per state, "
             + ", ".join(f"{(4 * n * n + 2 * n) * 8 * 1024 / 2**20:.2f} MB per 1024 states at n = {n}" for n in sizes)
             + "; past the L2 cache the stores bound the loop and the batch alike, and the batch has only the "
             "arithmetic and the trigonometry to win.", ""]
    exact = all(r["bitwise"] for r in rows if r["hook"] == "libm")
    text += [f"With libm both ways the batch results equal the single calls' to the bit in every row: "
             f"{'yes' if exact else 'NO'}.", ""]
    text.append(f"Goals of issue 19 (batch >= {GOALS[3]:.0f}x a loop of single calls at n = 3, >= {GOALS[10]:.0f}x "
                "at n = 10, on an AVX2 machine), the -march=native rows, by hook:")
    text.append("")
    for n, goal in GOALS.items():
        for fn in FUNCTIONS:
            cells = []
            for flags in ("-O2 -march=native", "-O3 -march=native"):
                xs = {k: loop_libm(rows, n, flags, fn) / _get(rows, n=n, flags=flags, function=fn, hook=k)["batch"]
                      for k in kinds if _get(rows, n=n, flags=flags, function=fn, hook=k)}
                if xs:
                    cells.append(f"{flags}: " + ", ".join(f"{k} {x:.2f}x" for k, x in xs.items()))
            met = sorted({k for c in cells for k in kinds if f"{k} " in c and
                          float(c.split(f"{k} ")[1].split("x")[0]) >= goal})
            if cells:
                text.append(f"- n = {n}, {fn}: {'; '.join(cells)}: "
                            + (f"met with {', '.join(met)}" if met else "NOT met"))
    text += ["", "The finiteness tests (issue 19, fixed cost per call): ns per call of P_inverse_dynamics at "
             "n = 3, a loop over the same 1024 states, libm, best of 3:", ""]
    out = []
    for flags in dict.fromkeys(r["flags"] for r in cost):
        now = _get(cost, flags=flags, variant="as generated")["ns"]
        old = _get(cost, flags=flags, variant="every input tested")["ns"]
        none = _get(cost, flags=flags, variant="no test")["ns"]
        out.append([flags, f(old), f(now), f(none), f"{old - none:.1f}", f"{now - none:.1f}"])
    text += [table(["flags", "every input tested (before)", "as generated (after)", "no test",
                    "tests before", "tests after"], out), ""]
    wrap = lambda t: t if t.startswith(("|", "- ")) or not t else "\n".join(textwrap.wrap(t, 92))  # noqa: E731
    return "\n".join(wrap(t) for t in text)


# The stores of a batch function's results into the caller's arrays (one line each, or the
# loops through an index table and the 4 x 4 transposes): what --floors takes out.
STORE_LINE = re.compile(r"^[ \t]+(?:(?:ddtheta|u|inertia|Re)\[k \* .*= res\[.*;"
                        r"|for \(i = 0; i < \d+; (?:\+\+i|i \+= 4)\) (?:(?:inertia|Re)\[|\w+_batch_t4\().*;)\n", re.M)


def floor_variant(src: Path, n: int, variant: str) -> Path:
    """A copy of rp<n>.c whose batch functions skip the stores of their results ("no stores")
    and also the sine/cosine ("no stores, no sin/cos": sn, cs filled by one copy and one
    subtraction, so the arithmetic still reads them): what the rest of the batch costs."""
    P = f"rp{n}"
    text = (src / f"{P}.c").read_text()
    out = OUT / variant.replace(" ", "-").replace(",", "").replace("/", "") / P
    parts, at = [], 0
    for m in re.finditer(rf"^long {P}_\w+_batch\(.*?^}}\n", text, flags=re.M | re.S):
        body, count = STORE_LINE.subn("", m.group(0))
        assert count, m.group(0)[:60]
        if "sin/cos" in variant:
            body, trig = re.subn(rf"{P}_SINCOS_V\(ang, sn, cs, ([^;]+)\);",
                                 r"for (j = 0; j < \1; ++j) { sn[j] = ang[j]; cs[j] = 1.0 - ang[j]; }", body)
            assert trig == 1, m.group(0)[:60]
        parts += [text[at:m.start()], body]
        at = m.end()
    write_files({f"{P}.c": "".join(parts) + text[at:], f"{P}.h": (src / f"{P}.h").read_text()}, out)
    return out


def floors(sizes, runs) -> list:
    """ns per state at count = 1024, -O2 -march=native, the built-in vector sine/cosine: the
    loop of single calls, the batch, and the batch without its stores and sine/cosine."""
    flags, rows = ("-O2", "-march=native"), []
    for n in sizes:
        src, P = generated(n), f"rp{n}"
        exes = {"as generated": build(src, P, flags, "builtin", "floor_full")}
        for variant in ("no stores", "no stores, no sin/cos"):
            exes[variant] = build(floor_variant(src, n, variant), P, flags, "builtin", "floor")
        t = {v: [] for v in exes}
        for _ in range(3):  # alternately, the best of each: the machine's phases hit all alike
            for v, exe in exes.items():
                t[v].append(timings(exe, runs))
        for f in FUNCTIONS:
            best = {v: min(r[f"{f} batch"] for r in t[v]) for v in exes}
            single = min(r[f"{f} single"] for r in t["as generated"])
            rows.append(dict(n=n, function=f, single=single, **best))
    return rows


def floors_table(m: dict, rows: list) -> str:
    lines = [f"`python bench/batch.py --floors`, {m['date']}: {m['cpu']} ({m['cores']} logical cores), {m['cc']}, "
             "`-std=c99 -O2 -march=native`, the built-in vector sine/cosine; ns per state at count = 1024, the best "
             "of three alternating rounds; `x`: the loop of single calls over that column.", "",
             "| n | function | loop of single calls | batch | x | batch without the stores | x | "
             "without the stores and the sine/cosine | x |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        cells = [r["as generated"], r["no stores"], r["no stores, no sin/cos"]]
        lines.append(f"| {r['n']} | `{r['function']}_batch` | {r['single']:.1f} | "
                     + " | ".join(f"{c:.1f} | {r['single'] / c:.2f}x" for c in cells) + " |")
    return "\n".join(lines)


def write_doc(block: str):
    doc = DOC.read_text()
    begin, end = "<!-- batch:begin -->", "<!-- batch:end -->"
    if begin in doc:
        doc = doc[:doc.index(begin) + len(begin)] + "\n" + block + "\n" + doc[doc.index(end):]
    else:
        doc = doc.rstrip("\n") + "\n\n## Batches and the cost of the checks (issue 19)\n\nWritten by " \
              "`python bench/batch.py`: rerun it rather than edit the figures.\n\n" \
              f"{begin}\n{block}\n{end}\n"
    DOC.write_text(doc)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="n = 3 only, -O2 with and without -march=native, no doc")
    ap.add_argument("--report", action="store_true", help="rewrite the doc from out/bench_batch/results.json")
    ap.add_argument("--floors", action="store_true", help="n = 3 and 10: the batch without its stores and its "
                    "sine/cosine, what bounds the ratio (printed, no doc)")
    args = ap.parse_args(argv)
    if args.floors:
        print(floors_table(machine(), floors((3, 10), 9)))
        return
    if args.report:
        saved = json.loads((OUT / "results.json").read_text())
        kinds = list(dict.fromkeys(r["hook"] for r in saved["speed"]))
        block = report(saved["machine"], saved["speed"], saved["check_cost"], kinds)
        print(block)
        write_doc(block)
        return
    m = machine()
    print(f"{m['cpu']}, {m['cores']} cores, AVX2 {m['avx2']}; {m['cc']}", flush=True)
    kinds = ["libm"] + (["sleef"] if sleef_available() else []) + ["builtin"]
    flag_sets = QUICK_FLAGS if args.quick else FLAGS
    runs = 5 if args.quick else 15
    rows = speed((3,) if args.quick else (3, 10), flag_sets, kinds, runs)
    cost = check_cost(QUICK_FLAGS, runs)
    block = report(m, rows, cost, kinds)
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "results.json").write_text(json.dumps(dict(machine=m, speed=rows, check_cost=cost), indent=1))
    print("\n" + block)
    if not args.quick:
        write_doc(block)
        print(f"\nwrote {DOC.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
