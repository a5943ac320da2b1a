"""The generated C on Cortex-M under QEMU, compared with the host's double build.

    python embedded/run.py [--out build/embedded]        (make embedded)

For each robot (the seed's rp3 and a twisted chain) and each target (Cortex-M4F in float,
hard float fpv4-sp-d16, on mps2-an386; Cortex-M3 in double, soft float, on mps2-an385), at
-Os and -O2: the gen-rp CLI writes the C, arm-none-eabi-gcc compiles it with the project's
strict flags, it is linked with the firmware of this folder and run under qemu-system-arm;
every value the firmware prints (as the bits of the number) is compared with the host's
double build of the same robot (gen_rp.ffi).  Prints sizes, stack, undefined symbols, errors,
instructions per call, and what float costs over many random states.  Exit status 1 if a
tolerance, the symbol rule or a goal fails; 2 if the toolchain is missing.
"""
from __future__ import annotations

import argparse
import math
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Wshadow", "-Wconversion",
          "-Wdouble-promotion", "-Werror"]
OPTS = ("-Os", "-O2")
TOOLS = ("arm-none-eabi-gcc", "arm-none-eabi-nm", "arm-none-eabi-size", "qemu-system-arm")
QEMU_SECONDS = 60


@dataclass(frozen=True)
class Target:
    name: str
    real: str
    cpu: tuple
    machine: str
    tol: float  # relative to the largest magnitude of each result


TARGETS = (
    Target("m4f", "float", ("-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16"),
           "mps2-an386", 1e-4),
    Target("m3", "double", ("-mcpu=cortex-m3", "-mthumb", "-mfloat-abi=soft"), "mps2-an385", 1e-12),
)
# name -> gen-rp arguments (--links N [--alpha ..] or --robot FILE, and --prefix)
ROBOTS = {"rp3": ("--links", "3", "--prefix", "rp3"),
          "tw3": ("--links", "3", "--alpha", "0,pi/2,-pi/2", "--prefix", "tw3"),
          "spatial4": ("--robot", str(HERE.parent / "examples" / "spatial.toml"), "--prefix", "spatial4")}

# Goals of issue 10 for rp3 float on the M4F at -Os.
GOAL_TEXT_BYTES = 4096
# What a controller links (with -ffunction-sections -Wl,--gc-sections the rest is dropped):
# the .text goal counts these functions of rp3.o, and their static helpers.
CONTROLLER = ("default_params", "forward_dynamics", "inverse_dynamics", "nonfinite")
GOAL_FRAME_BYTES = 512
GOAL_FLOAT_REL = 1e-4

# Double-precision libm: a float build must call none of these (nor any __aeabi_d* helper).
DOUBLE_LIBM = set("sin cos tan asin acos atan atan2 sinh cosh tanh exp exp2 expm1 log log2 log10 "
                  "log1p pow sqrt cbrt hypot fabs floor ceil round trunc fmod fmin fmax fma "
                  "copysign ldexp frexp modf sincos".split())

SEED_THETA = (0.0, 0.0, math.pi / 2, 0.4, 0.25, 0.25)   # seed section 7
SEED_DTHETA = (0.5, -0.3, 0.8, 0.1, -0.2, 0.3)          # MODEL.md's check of Re
NCASES = 12           # the seed's state and 11 random ones (random only for other robots)
SIM_DT = 2.0 ** -10   # s; exact in float and double, so both sides step the same time
SIM_CHUNK, SIM_CHUNKS = 20, 10   # at most 0.195 s, cut before the first contact (seed: 0.245 s)
SPIN_ROUNDS = 200000  # calibration loop, 2 instructions a round
TICK_REPS = 200       # calls per instruction count
FLOAT_STATES = 20000  # random states for the float-cost statistic


class Missing(Exception):
    """The cross toolchain or QEMU is not installed."""


class Failed(Exception):
    """A build, a run or a parse went wrong."""


def check_tools():
    missing = [t for t in TOOLS if shutil.which(t) is None]
    if missing:
        raise Missing("not installed: " + " ".join(missing) + " (make embedded installs them)")


def _run(cmd, cwd=None, timeout=120):
    res = subprocess.run([str(c) for c in cmd], cwd=cwd, capture_output=True, text=True, timeout=timeout)
    if res.returncode:
        raise Failed(f"{' '.join(map(str, cmd))}\n{res.stdout}{res.stderr}")
    return res.stdout


def _gen_rp():
    exe = Path(sys.executable).with_name("gen-rp")
    return [exe] if exe.exists() else [sys.executable, "-m", "gen_rp.cli"]


# ---- the states -------------------------------------------------------------------------

f32 = lambda a: np.asarray(a, np.float32).astype(np.float64)


def random_states(rng, count, robot, margin=0.0):
    """Free angles in [-pi, pi], free extensions in [margin, 1 - margin] L_i, rates in
    [-1, 1], u in [-2, 2]; all rounded to float so that the float and double sides start
    from the same numbers."""
    N = robot.ndof
    theta = np.array([rng.uniform(-np.pi, np.pi, count) if c.kind == "q" else
                      rng.uniform(margin, 1 - margin, count) * robot.links[c.link].L
                      for c in robot.coords]).T
    return (f32(theta), f32(rng.uniform(-1, 1, (count, N))), f32(rng.uniform(-2, 2, (count, N))),
            f32(rng.uniform(-1, 1, (count, N))))


def fixed_cases(robot):
    """The seed's state (section 7; MODEL.md's rates) for the seed's chain, then random ones;
    the RK4 stretch starts at the seed's state, or at q = 0, l = L/4 (gen-rp simulate's)."""
    N = robot.ndof
    th, dth, u, ddth = random_states(np.random.default_rng(10), NCASES, robot, margin=0.05)
    if robot.n == 3 and N == 6 and robot.seed_chain:
        th[0], dth[0], u[0], ddth[0] = f32(SEED_THETA), f32(SEED_DTHETA), np.ones(N), np.zeros(N)
        x0 = th[0]
    else:
        x0 = f32([0.0 if c.kind == "q" else robot.links[c.link].L / 4 for c in robot.coords])
    return dict(theta=th, dtheta=dth, u=u, ddtheta=ddth, x0=np.concatenate([x0, np.zeros(N)]),
                sim_u=np.ones(N))


def cases_h(cases, real):
    """The states as C, exact: hex literals of float-representable numbers."""
    suffix = "F" if real == "float" else ""
    lit = lambda v: float(v).hex() + suffix
    row = lambda r: "{" + ", ".join(lit(v) for v in r) + "}"
    table = lambda name, m: (f"static const real {name}[NCASES][NDOF] = {{\n    "
                             + ",\n    ".join(row(r) for r in m) + "\n};\n")
    return ("/* Written by embedded/run.py: the states the firmware evaluates. */\n"
            f"#define NCASES {len(cases['theta'])}\n"
            f"#define SIM_DT {lit(SIM_DT)}\n#define SIM_CHUNK {SIM_CHUNK}\n"
            f"#define SIM_CHUNKS {cases['chunks']}\n"
            f"#define SPIN_ROUNDS {SPIN_ROUNDS}u\n#define TICK_REPS {TICK_REPS}u\n"
            + "".join(table(f"case_{k}", cases[k]) for k in ("theta", "dtheta", "u", "ddtheta"))
            + f"static const real sim_x0[2 * NDOF] = {row(cases['x0'])};\n"
            + f"static const real sim_u[NDOF] = {row(cases['sim_u'])};\n")


# ---- the host's reference ---------------------------------------------------------------

def _inverse(model, theta, dtheta, ddtheta):
    fn = getattr(model.lib, f"{model.prefix}_inverse_dynamics", None)
    if fn is None:
        return None
    out = np.zeros(model.N)
    arr = lambda a: np.ascontiguousarray(a, np.float64)
    t, d, dd = arr(theta), arr(dtheta), arr(ddtheta)
    status = fn(model.c_params, model._ptr(t), model._ptr(d), model._ptr(dd), model._ptr(out))
    return int(status), out


def host_reference(model, cases):
    ref = dict(mm=[], rhs=[], fd=[], id=[])
    for k in range(len(cases["theta"])):
        th, dth, u = cases["theta"][k], cases["dtheta"][k], cases["u"][k]
        ref["mm"].append(model.mass_matrix(th).ravel())
        ref["rhs"].append(model.rhs(th, dth, u))
        ref["fd"].append(model.forward_dynamics(th, dth, u))
        ref["id"].append(_inverse(model, th, dth, cases["ddtheta"][k]))
    # chunks of SIM_CHUNK steps, as the firmware runs them, up to the first contact
    x, ref["sim"] = cases["x0"].copy(), []
    for _ in range(SIM_CHUNKS):
        status, _, x_next, _, stats = model.simulate(x.copy(), cases["sim_u"], SIM_DT, SIM_CHUNK, trace=False)
        if status or stats["contacts"] or stats["releases"]:
            break
        x = x_next
        ref["sim"].append(x.copy())
    if not ref["sim"]:
        raise Failed(f"host RK4 stretch: a contact within the first {SIM_CHUNK} steps")
    cases["chunks"] = len(ref["sim"])
    return ref


def rel(a, ref):
    """Largest difference over the largest magnitude of the reference."""
    a, ref = np.asarray(a, float), np.asarray(ref, float)
    return float(np.max(np.abs(a - ref)) / max(np.max(np.abs(ref)), 1e-300))


# ---- the build ---------------------------------------------------------------------------

def compile_c(src, obj, flags, extra=()):
    _run(["arm-none-eabi-gcc", *flags, *extra, "-c", src, "-o", obj])


def build(src_dir, prefix, target, opt, bdir, hook=False):
    """Compile and link one firmware; returns the paths and the C flags used."""
    bdir.mkdir(parents=True, exist_ok=True)
    header = (src_dir / f"{prefix}.h").read_text()
    flags = [*target.cpu, opt, *STRICT]
    defs = [f"-DPREFIX={prefix}", f'-DROBOT_H="{prefix}.h"', f'-DROBOT_SIM_H="{prefix}_sim.h"']
    if f"{prefix}_inverse_dynamics(" in header:
        defs.append("-DHAVE_INVERSE_DYNAMICS")
    gen_extra = ["-fstack-usage", "-fcallgraph-info=su", f"-I{src_dir}"]
    if hook:
        gen_extra += [f"-D{prefix}_SINCOS(x,s,c)=fw_sincosf((x),&(s),&(c))",
                      "-include", str(HERE / "fw_sincos.h")]
    objs = []
    for stem in (prefix, f"{prefix}_sim"):
        objs.append(bdir / f"{stem}.o")
        compile_c(src_dir / f"{stem}.c", objs[-1], flags, gen_extra)
    firmware = ["main.c", "startup.c", "semihost.c"] + (["fw_sincos.c"] if hook else [])
    for name in firmware:
        objs.append(bdir / name.replace(".c", ".o"))
        compile_c(HERE / name, objs[-1], flags, [*defs, f"-I{src_dir}", f"-I{bdir}", f"-I{HERE}"])
    elf = bdir / "firmware.elf"
    _run(["arm-none-eabi-gcc", *target.cpu, opt, "-nostartfiles", "-T", HERE / "mps2.ld",
          "-Wl,--gc-sections", *objs, "-lm", "-lc", "-lgcc", "-o", elf])
    return objs[:2], elf


def sizes(obj):
    """(.text, .data, .bss) of an object and {function: bytes} from nm --size-sort."""
    out = _run(["arm-none-eabi-size", obj]).splitlines()[1].split()
    funcs = {}
    for line in _run(["arm-none-eabi-nm", "--size-sort", "-S", obj]).splitlines():
        _, size, kind, name = line.split()
        if kind in "Tt":
            funcs[name] = int(size, 16)
    return tuple(int(v) for v in out[:3]), funcs


def undefined(objs):
    return sorted({line.split()[-1] for o in objs
                   for line in _run(["arm-none-eabi-nm", "-u", o]).splitlines() if line.strip()})


def forbidden(symbols):
    return sorted(s for s in symbols if s.startswith("__aeabi_d") or s in DOUBLE_LIBM)


def stack_usage(objs):
    """Own frames (-fstack-usage) and the worst path down the call graph (-fcallgraph-info);
    functions outside the generated files (libm, memset) count 0 and are listed."""
    frame, calls = {}, {}
    for o in objs:
        for line in o.with_suffix(".su").read_text().splitlines():
            where, size, _ = line.split("\t")
            frame[where.rsplit(":", 1)[-1]] = int(size)
        text = o.with_suffix(".ci").read_text()
        for src, dst in re.findall(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"', text):
            # static functions are named "file:function"
            calls.setdefault(src.rsplit(":", 1)[-1], set()).add(dst.rsplit(":", 1)[-1])

    def path(f, seen=()):
        if f not in frame:
            return 0, {f}
        if f in seen:
            raise Failed(f"recursion through {f}")
        best, ext = 0, set()
        for g in calls.get(f, ()):
            depth, e = path(g, seen + (f,))
            best, ext = max(best, depth), ext | e
        return frame[f] + best, ext

    return {f: (frame[f],) + path(f) for f in frame}


def run_qemu(target, elf, timeout=QEMU_SECONDS):
    """Run under QEMU; -icount shift=0 makes virtual time 1 ns per instruction."""
    cmd = ["qemu-system-arm", "-machine", target.machine, "-display", "none", "-monitor", "none",
           "-serial", "none", "-chardev", "stdio,id=sh0",
           "-semihosting-config", "enable=on,target=native,chardev=sh0",
           "-icount", "shift=0,align=off,sleep=off", "-kernel", elf]
    try:
        res = subprocess.run([str(c) for c in cmd], stdin=subprocess.DEVNULL, capture_output=True, text=True,
                             timeout=timeout)
    except subprocess.TimeoutExpired:
        raise Failed(f"{elf}: QEMU did not finish within {timeout} s") from None
    if res.returncode or "done" not in res.stdout.split("\n"):
        raise Failed(f"{elf}: QEMU exit {res.returncode}\n{res.stdout[-2000:]}{res.stderr}")
    return res.stdout


def parse(text, real):
    dtype, width = (np.float32, 8) if real == "float" else (np.float64, 16)
    ints = lambda ws: [int(w, 16) for w in ws]
    reals = lambda ws: [float(np.frombuffer(int(w, 16).to_bytes(width // 2, "little"), dtype)[0]) for w in ws]
    got = dict(mm={}, rhs={}, fd={}, id={}, sim={}, stack={}, ticks={})
    for line in text.splitlines():
        tag, *w = line.split()
        if tag in ("mm", "rhs"):
            got[tag][int(w[0], 16)] = reals(w[1:])
        elif tag in ("fd", "id"):
            got[tag][int(w[0], 16)] = (int(w[1], 16), reals(w[2:]))
        elif tag == "sim":
            got["sim"][int(w[0], 16)] = (int(w[1], 16), int(w[2], 16), reals(w[3:]))
        elif tag == "stack":
            got["stack"][w[0]] = int(w[1], 16)
        elif tag == "ticks":
            got["ticks"][w[0]] = tuple(ints(w[1:]))
    return got


def compare(got, ref):
    """Worst relative error per function over the cases; statuses must agree."""
    err = {}
    k_all = range(len(ref["mm"]))
    err["mass_matrix"] = max(rel(got["mm"][k], ref["mm"][k]) for k in k_all)
    err["rhs"] = max(rel(got["rhs"][k], ref["rhs"][k]) for k in k_all)
    for k in k_all:
        if got["fd"][k][0] != ref["fd"][k][0]:
            raise Failed(f"forward_dynamics case {k}: status {got['fd'][k][0]} vs host {ref['fd'][k][0]}")
    err["forward_dynamics"] = max(rel(got["fd"][k][1], ref["fd"][k][1]) for k in k_all)
    if got["id"]:
        if ref["id"][0] is None:
            raise Failed("the target has inverse_dynamics, the host's cffi build does not")
        err["inverse_dynamics"] = max(rel(got["id"][k][1], ref["id"][k][1]) for k in k_all)
    for c, (status, contacts, x) in got["sim"].items():
        if status or contacts:
            raise Failed(f"RK4 chunk {c}: status {status}, {contacts} contacts on the target")
    if len(got["sim"]) != len(ref["sim"]):
        raise Failed(f"RK4: {len(got['sim'])} chunks on the target, {len(ref['sim'])} on the host")
    if ref["sim"]:
        err["simulate"] = max(rel(got["sim"][c][2], ref["sim"][c]) for c in range(len(ref["sim"])))
    return err


def instructions(got):
    """Instructions per call: virtual ns per SysTick tick from the 2-instruction spin loop."""
    rounds, ticks = got["ticks"]["spin"]
    per_tick = 2 * rounds / ticks
    return {f: t * per_tick / reps for f, (reps, t) in got["ticks"].items() if f != "spin"}, per_tick


# ---- what float costs -------------------------------------------------------------------

def float_cost(model_d, model_f, count=FLOAT_STATES, seed=7):
    """Relative error of forward_dynamics in float vs double at random states (host build)."""
    th, dth, u, _ = random_states(np.random.default_rng(seed), count, model_d.robot)
    sd, dd = model_d.forward_dynamics(th, dth, u)
    sf, df = model_f.forward_dynamics(th, dth, u)
    ok = (sd == 0) & (sf == 0)
    e = np.max(np.abs(df.astype(float) - dd), axis=1) / np.max(np.abs(dd), axis=1)
    e, cond = e[ok], np.linalg.cond(model_d.mass_matrix(th[ok]))
    worst = int(np.argmax(e))
    return dict(states=count, failed=int(np.sum(~ok)), median=float(np.median(e)),
                p99=float(np.quantile(e, 0.99)), worst=float(e[worst]), worst_cond=float(cond[worst]),
                max_cond=float(cond.max()), max_over_cond=float(np.max(e / (cond * 2.0 ** -24))))


# ---- all of it --------------------------------------------------------------------------

def generate(out, name, real):
    d = out / "src" / f"{name}-{real}"
    _run([*_gen_rp(), *ROBOTS[name], "--real", real, "--sim", "--out", d, "--quiet"])
    return d


def robot_of(args):
    """The description that gen-rp builds from these arguments, and the prefix."""
    from gen_rp.description import Robot
    from gen_rp.robot_file import load_robot

    opt = dict(zip(args[::2], args[1::2]))
    if "--robot" in opt:
        robot = load_robot(Path(opt["--robot"]))
    else:
        alpha = tuple(a.strip() for a in opt["--alpha"].split(",")) if "--alpha" in opt else None
        robot = Robot(int(opt["--links"]), alpha)
    return robot, opt.get("--prefix", robot.name)


def run_all(out, robots=tuple(ROBOTS), log=print):
    from gen_rp.ffi import load
    from gen_rp.options import Options

    check_tools()
    out = Path(out)
    results = {}
    hosts = {}
    for robot in robots:
        desc, prefix = robot_of(ROBOTS[robot])
        src = {t.real: generate(out, robot, t.real) for t in TARGETS}
        host = load(desc, Options(prefix=prefix, sim=True), out_dir=src["double"])
        hosts[robot] = (host, src, prefix, desc)
        cases = fixed_cases(desc)
        ref = host_reference(host, cases)
        hook = f"{prefix}_SINCOS" in (src["float"] / f"{prefix}.c").read_text()
        variants = [(t, opt, False) for t in TARGETS for opt in OPTS]
        if hook and robot == "rp3":
            variants.append((TARGETS[0], "-Os", True))
        for target, opt, with_hook in variants:
            name = f"{robot} {target.name} {target.real} {opt}" + (" +sincos hook" if with_hook else "")
            bdir = out / "build" / name.replace(" ", "_").replace("+", "")
            bdir.mkdir(parents=True, exist_ok=True)
            (bdir / "cases.h").write_text(cases_h(cases, target.real))
            objs, elf = build(src[target.real], prefix, target, opt, bdir, hook=with_hook)
            got = parse(run_qemu(target, elf), target.real)
            per_call, per_tick = instructions(got)
            und = undefined(objs)
            elf_syms = {line.split()[-1] for line in _run(["arm-none-eabi-nm", elf]).splitlines()}
            results[name] = dict(
                robot=robot, target=target, opt=opt, hook=with_hook, prefix=prefix,
                all_rp=desc.ndof == 2 * desc.n, sim_steps=cases["chunks"] * SIM_CHUNK,
                files={o.name: sizes(o) for o in objs}, undefined=und,
                forbidden=forbidden(und) if target.real == "float" else [],
                elf_double_helpers=sorted(s for s in elf_syms if s.startswith("__aeabi_d"))
                if target.real == "float" else [],
                stack=stack_usage(objs), measured_stack=got["stack"], instructions=per_call,
                instr_per_tick=per_tick, errors=compare(got, ref), tol=target.tol)
            log(f"  ran {name}")
    host, src, prefix, desc = hosts["rp3"]
    results["float cost"] = float_cost(host, load(desc, Options(prefix=prefix, real="float"), out_dir=src["float"]))
    return results


def controller_text(r) -> int:
    """.text of the functions a fixed-rate controller links (CONTROLLER), from nm."""
    P = r["prefix"]
    funcs = r["files"][f"{P}.o"][1]
    return sum(size for name, size in funcs.items() if name[len(P) + 1:] in CONTROLLER)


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
        if r["robot"] == "rp3" and r["target"].name == "m4f" and r["opt"] == "-Os" and not r["hook"]:
            text = controller_text(r)
            frame = max(v[0] for v in r["stack"].values())
            if text > GOAL_TEXT_BYTES:
                bad.append(f"{name}: .text of {', '.join(CONTROLLER)} {text} B > {GOAL_TEXT_BYTES} B")
            if frame > GOAL_FRAME_BYTES:
                bad.append(f"{name}: worst stack frame {frame} B > {GOAL_FRAME_BYTES} B")
    return bad


def table(results):
    lines = []
    add = lines.append
    for name, r in results.items():
        if name == "float cost":
            continue
        P = r["prefix"]
        add(f"\n{name}  ({r['target'].machine}; relative tolerance {r['tol']:g}; "
            f"{r['sim_steps']} RK4 steps compared)")
        for fname, ((text, data, bss), _) in r["files"].items():
            add(f"  {fname:<16} .text {text:6d}  .data {data:3d}  .bss {bss:3d}")
        add(f"  undefined: {' '.join(r['undefined'])}"
            + (f"   double precision: {r['forbidden'] + r['elf_double_helpers'] or 'none'}"
               if r["target"].real == "float" else ""))
        add(f"  {'function':<22}{'.text':>6}{'frame':>7}{'path':>7}{'painted':>9}{'instr/call':>12}"
            f"{'rel.err':>10}")
        funcs = {}
        for _, f in r["files"].values():
            funcs.update(f)
        for f in sorted(r["stack"], key=lambda s: (not s.startswith(P + "_") or "_sim_" in s, s)):
            short = f[len(P) + 1:] if f.startswith(P + "_") else f
            frame, path, ext = r["stack"][f]
            ext = ext - {f}
            painted = r["measured_stack"].get(short)
            instr = r["instructions"].get(short)
            e = r["errors"].get(short)
            add(f"  {short:<22}{funcs.get(f, 0):6d}{frame:7d}{path:6d}{'+' if ext else ' '}"
                + (f"{painted:9d}" if painted is not None else " " * 9)
                + (f"{instr:12.0f}" if instr is not None else " " * 12)
                + (f"{e:10.1e}" if e is not None else ""))
    fc = results.get("float cost")
    add("\n  frame: own stack frame (-fstack-usage); path: worst down the call graph "
        "(-fcallgraph-info), '+' = plus libm/libc; painted: measured under QEMU, libm included")
    add("  instr/call: guest instructions counted by QEMU -icount (SysTick calibrated by a "
        "2-instruction loop), loop and call overhead included; not cycles")
    if fc:
        add(f"\nfloat vs double forward_dynamics, host builds, {fc['states']} random states of the "
            f"seed's robot: median {fc['median']:.1e}, 99% {fc['p99']:.1e}, worst {fc['worst']:.1e} "
            f"(cond(I) {fc['worst_cond']:.0f} there); {fc['failed']} not solved;\n  cond(I) up to "
            f"{fc['max_cond']:.0f}, error / (cond(I) 2^-24) up to {fc['max_over_cond']:.2f}")
    r = next((v for k, v in results.items() if k.startswith("rp3 m4f float -Os") and not v["hook"]), None)
    if r:
        text = controller_text(r)
        frame = max(v[0] for v in r["stack"].values())
        add(f"goals, rp3 float M4F -Os: .text {text} B of what a controller links ({', '.join(CONTROLLER)}; "
            f"<= {GOAL_TEXT_BYTES}; the whole rp3.o: {r['files']['rp3.o'][0][0]} B), worst frame {frame} B "
            f"(<= {GOAL_FRAME_BYTES}), forward_dynamics {r['instructions']['forward_dynamics']:.0f} "
            "instructions per call")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="embedded/run.py", description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("build/embedded"))
    args = ap.parse_args(argv)
    try:
        results = run_all(args.out)
    except Missing as exc:
        print(f"embedded: {exc}", file=sys.stderr)
        return 2
    except Failed as exc:
        print(f"embedded: failed: {exc}", file=sys.stderr)
        return 1
    print(table(results))
    bad = check(results)
    for b in bad:
        print(f"FAIL {b}")
    print("embedded: all checks passed" if not bad else f"embedded: {len(bad)} checks failed")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
