"""From a derivation to the text of P.h and P.c: CSE per function, printing, templates."""
from __future__ import annotations

import keyword
import os
import re
import tempfile
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Callable, Optional

import jinja2
import sympy as sp

from . import __version__
from .cse import OpCount, optimize
from .description import SEED_GRAVITY, SEED_J, SEED_L, SEED_MU, Robot
from .gibbs_appell import Derivation, derive
from .printer import RpPrinter, function_lines, ldlt_lines

C_KEYWORDS = set("""auto break case char const continue default do double else enum extern
float for goto if inline int long register restrict return short signed sizeof static
struct switch typedef union unsigned void volatile while _Bool _Complex _Imaginary
bool true false asm class delete new operator private protected public template this
throw try catch virtual namespace using friend typename mutable explicit""".split())
_IDENT = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,30}\Z")


def check_prefix(prefix: str) -> str:
    """A prefix becomes C identifiers: letters, digits, '_', starting with a letter."""
    if not _IDENT.match(prefix or ""):
        raise ValueError(f"prefix {prefix!r} is not a C identifier (letter first, then letters, "
                         "digits or '_', at most 31 characters)")
    if prefix in C_KEYWORDS or keyword.iskeyword(prefix):
        raise ValueError(f"prefix {prefix!r} is a reserved word")
    return prefix


@dataclass
class Generated:
    files: dict          # file name -> text
    ops: dict            # function name -> OpCount (sin/cos counted as calls)


def _environment(printer: Optional[RpPrinter] = None) -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(resources.files("gen_rp.templates"))),
        undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True,
        keep_trailing_newline=True, autoescape=False)
    env.filters["real"] = (printer or RpPrinter()).literal  # 0.5 -> 0.5 or 0.5F
    return env


def _function(robot, d, outputs, reads, targets, args, printer, ctype):
    """CSE and print one C function: (body lines, arguments it never reads, OpCount)."""
    block = optimize(d.definitions, outputs, reads)
    lines, arrays = function_lines(robot, block, targets, printer, ctype)
    used = set().union(*(e.free_symbols for _, e in block.assignments),
                       *(sp.sympify(e).free_symbols for e in block.outputs))
    trig = OpCount(calls=len(used & set(robot.sin + robot.cos)))  # each sin, cos once
    return lines, [a for a in args if a not in arrays], block.ops + trig


def generate(robot: Robot, prefix: Optional[str] = None, real: str = "double",
             derivation: Optional[Derivation] = None, command: Optional[str] = None,
             progress: Optional[Callable[[str], None]] = None) -> Generated:
    say = progress or (lambda _m: None)
    P = check_prefix(prefix or f"rp{robot.n}")
    printer = RpPrinter(real)
    d = derivation or derive(robot, progress=say)
    n, N = robot.n, robot.ndof

    ctype = f"{P}_real"
    upper = [(a, b) for a in range(N) for b in range(a, N)]
    I_out = [d.inertia[a, b] for a, b in upper]
    I_to = [[f"inertia[{a * N + b}]"] + ([f"inertia[{b * N + a}]"] if a != b else []) for a, b in upper]
    Re_to = [[f"Re[{k}]"] for k in range(N)]
    reads_I = robot.sin + robot.cos + robot.l + robot.parameters
    reads_Re = reads_I + robot.dtheta + robot.u
    all_args = ["p", "theta", "dtheta", "u"]
    say("common subexpressions and printing: I")
    mass = _function(robot, d, I_out, reads_I, I_to, ["p", "theta"], printer, ctype)
    say("common subexpressions and printing: Re")
    rhs = _function(robot, d, list(d.rhs), reads_Re, Re_to, all_args, printer, ctype)
    say("common subexpressions and printing: both")
    both = _function(robot, d, I_out + list(d.rhs), reads_Re, I_to + Re_to, all_args, printer, ctype)
    solve = ldlt_lines(N, printer, ctype, fail=f"return {P}_ERR_NOT_SPD;")

    ops = {f"{P}_mass_matrix": mass[2], f"{P}_rhs": rhs[2], f"{P}_dynamics": both[2]}
    op_lines = [f"{name}: {c} (sin/cos included in calls)" for name, c in ops.items()]
    total = mass[2] + rhs[2]
    op_lines.append(f"Arithmetic of {P}_mass_matrix + {P}_rhs: {total.arithmetic}; "
                    f"the seed's algorithm: {seed_ops(n)}")

    lit = printer.literal
    defaults = [f"p->gravity[{k}] = {lit(v)};" for k, v in enumerate(SEED_GRAVITY)]
    for i in range(n):
        defaults += [f"p->L[{i}] = {lit(SEED_L)};", f"p->mu[{i}] = {lit(SEED_MU)};"]
        defaults += [f"p->J[{i}][{a}][{b}] = {lit(SEED_J if a == b else 0)};" for a in range(3) for b in range(3)]

    g = dict(n=n, N=N, real=real, version=__version__, alpha=robot.alpha_text(),
             command=command or f"gen-rp --links {n} --prefix {P} --real {real}", op_lines=op_lines,
             default_lines=defaults, zero=lit(0), solve_lines=solve,
             mass=mass[:2], rhs=rhs[:2], both=both[:2])
    env = _environment()
    dim = dict(n=f"{P}_NLINKS", N=f"{P}_NDOF", NN=f"{P}_NDOF * {P}_NDOF")
    files = {}
    for name, template in ((f"{P}.h", "header.h.jinja"), (f"{P}.c", "source.c.jinja")):
        files[name] = env.get_template(template).render(g=dict(g, file_name=name), P=P, dim=dim)
    return Generated(files, ops)


def generate_sim(robot: Robot, prefix: Optional[str] = None, real: str = "double") -> dict:
    """P_sim.h and P_sim.c: the RK4 loop with joint stops (templates/sim.*.jinja)."""
    P = check_prefix(prefix or f"rp{robot.n}")
    printer = RpPrinter(real)
    g = dict(n=robot.n, version=__version__, alpha=robot.alpha_text(),
             command=f"gen-rp simulate --links {robot.n}", op_lines=[], fn=printer.fn)
    env = _environment(printer)
    dim = dict(n=f"{P}_NLINKS", N=f"{P}_NDOF", NX=f"2 * {P}_NDOF")
    return {f"{P}_sim.{ext}": env.get_template(f"sim.{ext}.jinja").render(
        g=dict(g, file_name=f"{P}_sim.{ext}"), P=P, dim=dim) for ext in ("h", "c")}


def cdef(n: int, prefix: str, real: str, sim: bool = False) -> str:
    """The declarations for cffi: same templates, array sizes as numbers."""
    P = check_prefix(prefix)
    dim = dict(n=n, N=2 * n, NN=4 * n * n, NX=4 * n)
    env = _environment()
    text = env.get_template("declarations.h.jinja").render(g=dict(real=real), P=P, dim=dim)
    if sim:
        text += env.get_template("sim_declarations.h.jinja").render(P=P, dim=dim)
    return text + f"#define {P}_NDOF {2 * n}\n"


def seed_ops(n: int) -> int:
    """The seed's own count: 157n^2 - 168n + 92 additions + 197n^2 - 265n + 109 multiplications."""
    return (157 * n * n - 168 * n + 92) + (197 * n * n - 265 * n + 109)


def write_files(files: dict, out_dir: Path) -> list:
    """Write every file or none: each goes to a temporary name first, then is renamed."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    staged = []
    try:
        for name, text in files.items():
            fd, tmp = tempfile.mkstemp(prefix=f".{name}.", dir=out_dir)
            with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as fh:
                fh.write(text)
            staged.append((tmp, out_dir / name))
    except BaseException:
        for tmp, _ in staged:
            os.unlink(tmp)
        raise
    for tmp, final in staged:
        os.chmod(tmp, 0o644)
        os.replace(tmp, final)
    return [final for _, final in staged]
