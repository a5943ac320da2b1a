"""The cross side of embedded/run.py: arm-none-eabi-gcc, nm, size, the stack files, QEMU."""
from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

HERE = Path(__file__).resolve().parent
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Wshadow", "-Wconversion",
          "-Wdouble-promotion", "-Werror"]
TOOLS = ("arm-none-eabi-gcc", "arm-none-eabi-nm", "arm-none-eabi-size", "qemu-system-arm")
QEMU_SECONDS = 60
# The example linked into the firmware of the seed's robot (prefix rp3 only: it names rp3_*).
TASK_SPACE_PREFIX = "rp3"

# Double-precision libm: a float build must call none of these (nor any __aeabi_d* helper).
DOUBLE_LIBM = set("sin cos tan asin acos atan atan2 sinh cosh tanh exp exp2 expm1 log log2 log10 "
                  "log1p pow sqrt cbrt hypot fabs floor ceil round trunc fmod fmin fmax fma "
                  "copysign ldexp frexp modf sincos".split())


class Missing(Exception):
    """The cross toolchain or QEMU is not installed."""


class Failed(Exception):
    """A build, a run or a parse went wrong."""


def check_tools():
    missing = [t for t in TOOLS if shutil.which(t) is None]
    if missing:
        raise Missing("not installed: " + " ".join(missing) + " (make embedded installs them)")


def run(cmd, cwd=None, timeout=120):
    res = subprocess.run([str(c) for c in cmd], cwd=cwd, capture_output=True, text=True, timeout=timeout)
    if res.returncode:
        raise Failed(f"{' '.join(map(str, cmd))}\n{res.stdout}{res.stderr}")
    return res.stdout


def versions() -> str:
    """'gcc 12.2.1 arm-none-eabi, QEMU 7.2.x': what measured the figures."""
    gcc = run(["arm-none-eabi-gcc", "-dumpversion"]).strip()
    qemu = re.search(r"version ([0-9][^ \n]*)", run(["qemu-system-arm", "--version"]))
    return f"gcc {gcc} arm-none-eabi, newlib, QEMU {qemu.group(1) if qemu else '?'}"


def compile_c(src, obj, flags, extra=()):
    run(["arm-none-eabi-gcc", *flags, *extra, "-c", src, "-o", obj])


def build(src_dir, prefix, target, opt, bdir, hook=False):
    """Compile and link one firmware.  Returns the generated objects, the objects of the
    stack analysis (those and the task-space example where it is linked) and the ELF."""
    bdir.mkdir(parents=True, exist_ok=True)
    header = (src_dir / f"{prefix}.h").read_text()
    flags = [*target.cpu, opt, *STRICT]
    defs = [f"-DPREFIX={prefix}", f'-DROBOT_H="{prefix}.h"', f'-DROBOT_SIM_H="{prefix}_sim.h"']
    if f"{prefix}_inverse_dynamics(" in header:
        defs.append("-DHAVE_INVERSE_DYNAMICS")
    if f"{prefix}_tip_pose(" in header:
        defs.append("-DHAVE_KINEMATICS")
    task_space = prefix == TASK_SPACE_PREFIX
    if task_space:
        defs.append("-DTASK_SPACE")
    stack_flags = ["-fstack-usage", "-fcallgraph-info=su"]
    gen_extra = [*stack_flags, f"-I{src_dir}"]
    if hook:
        gen_extra += [f"-D{prefix}_SINCOS(x,s,c)=fw_sincosf((x),&(s),&(c))",
                      "-include", str(HERE / "fw_sincos.h")]
    objs = []
    for stem in (prefix, f"{prefix}_sim"):
        objs.append(bdir / f"{stem}.o")
        compile_c(src_dir / f"{stem}.c", objs[-1], flags, gen_extra)
    stacked = list(objs)
    if task_space:
        stacked.append(bdir / "task_space.o")
        compile_c(HERE / "task_space.c", stacked[-1], flags, [*stack_flags, f"-I{src_dir}", f"-I{HERE}"])
    firmware = ["main.c", "startup.c", "semihost.c"] + (["fw_sincos.c"] if hook else [])
    linked = list(stacked)
    for name in firmware:
        linked.append(bdir / name.replace(".c", ".o"))
        compile_c(HERE / name, linked[-1], flags, [*defs, f"-I{src_dir}", f"-I{bdir}", f"-I{HERE}"])
    elf = bdir / "firmware.elf"
    run(["arm-none-eabi-gcc", *target.cpu, opt, "-nostartfiles", "-T", HERE / "mps2.ld",
         "-Wl,--gc-sections", *linked, "-lm", "-lc", "-lgcc", "-o", elf])
    return objs, stacked, elf


def sizes(obj):
    """(.text, .data, .bss) of an object and {function: bytes} from nm --size-sort."""
    out = run(["arm-none-eabi-size", obj]).splitlines()[1].split()
    funcs = {}
    for line in run(["arm-none-eabi-nm", "--size-sort", "-S", obj]).splitlines():
        _, size, kind, name = line.split()
        if kind in "Tt":
            funcs[name] = int(size, 16)
    return tuple(int(v) for v in out[:3]), funcs


def undefined(objs):
    return sorted({line.split()[-1] for o in objs
                   for line in run(["arm-none-eabi-nm", "-u", o]).splitlines() if line.strip()})


def symbols(elf):
    return {line.split()[-1] for line in run(["arm-none-eabi-nm", elf]).splitlines()}


def forbidden(syms):
    return sorted(s for s in syms if s.startswith("__aeabi_d") or s in DOUBLE_LIBM)


def stack_usage(objs):
    """Own frames (-fstack-usage) and the worst path down the call graph (-fcallgraph-info);
    functions outside these objects (libm, memset) count 0 and are listed."""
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
