"""The C backend: from a robot description and its derivation to the text of P.h and P.c.

The pipeline (docs/model.md): description -> derivation -> CSE and lowering (ir.py)
-> this backend (C spellings: accessors, lvalues, the solver, defaults) -> templates.
"""
from __future__ import annotations

import keyword
import math
import os
import re
import tempfile
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Callable, Optional

import jinja2
import sympy as sp

from . import __version__
from .description import Robot
from .aba import derive_forward
from .cse import OpCount
from .gibbs_appell import Derivation, derive, derive_inverse
from .ir import Function, Slot, Source, inertia_slots, lower, vector_slots
from .printer import LDLT_UNROLL_MAX, RpPrinter, ldlt_lines, ldlt_loop_lines

C_KEYWORDS = set("""auto break case char const continue default do double else enum extern
float for goto if inline int long register restrict return short signed sizeof static
struct switch typedef union unsigned void volatile while _Bool _Complex _Imaginary
bool true false asm class delete new operator private protected public template this
throw try catch virtual namespace using friend typename mutable explicit""".split())
_IDENT = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,30}\Z")
# Stems of the C (C99..C23), POSIX and common system headers: `<prefix>.h` in a folder on
# the include path would shadow them (`-I<out>` and `#include <math.h>` reads ours).
# Compared without case, as macOS and Windows file systems do.
C_HEADERS = set("""assert complex ctype errno fenv float inttypes iso646 limits locale math setjmp
signal stdalign stdarg stdatomic stdbit stdbool stdckdint stddef stdint stdio stdlib stdnoreturn
string tgmath threads time uchar wchar wctype
aio cpio dirent dlfcn fcntl fmtmsg fnmatch ftw glob grp iconv langinfo libgen libintl monetary
mqueue ndbm netdb nl_types poll pthread pwd regex sched search semaphore spawn strings stropts
syslog tar termios trace ulimit unistd utime utmp utmpx wordexp
alloca byteswap endian err error execinfo features getopt malloc memory sgtty shadow sysexits
termio values xlocale""".split())

# forward_dynamics is the O(n) articulated-body recursion (aba.py); forward_dynamics_ldlt
# the LDL^T of I from P_dynamics.  bench (make bench), gcc -O2, rough ns per call (best of
# runs on a busy 2-core machine): a tie at n = 1, the recursion ahead from n = 2 on planar
# and twisted seed chains, 4-14x at n = 20; so P_forward_dynamics is the recursion at every n.
FUNCTIONS = ("mass_matrix", "rhs", "dynamics", "forward_dynamics", "forward_dynamics_ldlt",
             "inverse_dynamics")
METHODS = ("gibbs-appell",)


def check_prefix(prefix: str) -> str:
    """A prefix becomes C identifiers: letters, digits, '_', starting with a letter."""
    if not _IDENT.match(prefix or ""):
        raise ValueError(f"prefix {prefix!r} is not a C identifier (letter first, then letters, "
                         "digits or '_', at most 31 characters)")
    if prefix in C_KEYWORDS or keyword.iskeyword(prefix):
        raise ValueError(f"prefix {prefix!r} is a reserved word")
    if prefix.lower() in C_HEADERS:
        raise ValueError(f"prefix {prefix!r} would write {prefix}.h, which shadows the standard "
                         f"header <{prefix.lower()}.h>")
    return prefix


@dataclass(frozen=True)
class Options:
    """How to generate, in one place.

    prefix:    C prefix of every public name (default: the robot's name, rp<n> for --links)
    real:      "double" or "float": the C type of every number
    functions: which public functions to emit (forward_dynamics_ldlt brings dynamics along,
               sim brings forward_dynamics and dynamics)
    bake:      fold the description's numbers into the code; P_params is then not read
    sim:       also emit P_sim.h/.c, the RK4 loop with joint stops
    command:   the command line recorded in the files' preamble
    """

    prefix: Optional[str] = None
    real: str = "double"
    functions: tuple = FUNCTIONS
    bake: bool = False
    sim: bool = False
    command: Optional[str] = None

    def __post_init__(self):
        if self.prefix is not None:
            check_prefix(self.prefix)
        RpPrinter(self.real)  # validates the real type
        unknown = set(self.functions) - set(FUNCTIONS)
        if unknown:
            raise ValueError(f"unknown function(s): {', '.join(sorted(unknown))}")

    def prefix_for(self, robot: Robot) -> str:
        return check_prefix(self.prefix or robot.name)

    def wanted(self) -> tuple:
        want = set(self.functions)
        if self.sim:  # the RK4 loop calls both
            want |= {"forward_dynamics", "dynamics"}
        if "forward_dynamics_ldlt" in want:
            want.add("dynamics")
        return tuple(f for f in FUNCTIONS if f in want)


@dataclass
class Generated:
    files: dict          # file name -> text
    ops: dict            # function name -> OpCount (sin/cos counted as calls)
    functions: dict = field(default_factory=dict)  # name -> ir.Function


def _environment(printer: Optional[RpPrinter] = None) -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(resources.files("gen_rp.templates"))),
        undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True,
        keep_trailing_newline=True, autoescape=False)
    env.filters["real"] = (printer or RpPrinter()).literal  # 0.5 -> 0.5 or 0.5F
    return env


# --- C spellings -------------------------------------------------------------------------
class CBackend:
    """Every C spelling of a Function: input reads, output lvalues, checks, the solver."""

    def __init__(self, robot: Robot, P: str, printer: RpPrinter):
        self.robot, self.P, self.printer = robot, P, printer
        self.ctype = f"{P}_real"
        self.N = robot.ndof

    def read(self, src) -> str:
        if src.arg == "p":
            name, link, *idx = src.index
            return f"p->{name}" + ("" if link is None else f"[{link}]") + "".join(f"[{k}]" for k in idx)
        return f"{src.arg}[{src.index[0]}]"

    def lvalues(self, slot: Slot) -> list:
        if slot.arg == "inertia":
            a, b = slot.index
            return [f"inertia[{a * self.N + b}]"] + ([f"inertia[{b * self.N + a}]"] if a != b else [])
        return [f"{slot.arg}[{slot.index[0]}]"]

    def nonfinite(self, values) -> str:
        """One branch-free test of many values (integer ORs reassociate freely)."""
        top = _exponent_bits(self.printer.real)["exp_top"]
        return f"({' | '.join(f'{self.P}_expbits({v})' for v in values)}) >> {top}"

    def input_lines(self, fn: Function) -> list:
        t, lines, trig = self.ctype, [], {}
        for sym, src in fn.reads:
            if src.trig:
                trig.setdefault(src.index[0], {})[src.trig] = sym.name
        for k in sorted(trig):  # one hook call per angle: sin and cos together
            s, c = trig[k].get("sin"), trig[k].get("cos")
            s_name, c_name = s or f"s_unused{k}", c or f"c_unused{k}"
            lines.append(f"{t} {s_name}, {c_name};")
            lines.append(f"{self.P}_SINCOS(theta[{k}], {s_name}, {c_name});")
            lines += [f"(void){v};" for v, used in ((s_name, s), (c_name, c)) if not used]
        for sym, src in fn.reads:
            if not src.trig:
                lines.append(f"const {t} {sym.name} = {self.read(src)};")
        return lines

    def body(self, fn: Function, store: bool = True) -> list:
        """Reads, temporaries and (if store) the stores of the outputs."""
        pr, t = self.printer, self.ctype
        lines = [f"(void){a};" for a in fn.unused_args]
        lines += self.input_lines(fn)
        lines += [f"const {t} {sym.name} = {pr.doprint(expr)};" for sym, expr in fn.temporaries]
        if store:
            lines += [f"{' = '.join(self.lvalues(slot))} = {pr.doprint(sp.sympify(e))};"
                      for slot, e in fn.outputs]
        return lines

    def checked_body(self, fn: Function, fail: str) -> list:
        """body(fn, store=False) with each check `if (!(check > 0)) fail` right after the
        last line it reads, so that a failure returns before anything is stored."""
        lines = self.body(fn, store=False)
        first = len(lines) - len(fn.temporaries)  # temporaries come last, in order
        where = {sym: first + k for k, (sym, _) in enumerate(fn.temporaries)}
        after = {}
        for check in fn.checks:
            at = max((where[s] for s in sp.sympify(check).free_symbols if s in where), default=first - 1)
            text = f"if (!({self.printer.doprint(check)} > {self.printer.literal(0)})) {fail}"
            after.setdefault(at, []).append(text)
        out = list(after.get(-1, []))
        for k, line in enumerate(lines):
            out += [line] + after.get(k, [])
        return out

    def guarded(self, fn: Function, fail: Optional[str] = None) -> dict:
        """Template values of a function that returns P_OK or an error and stores its
        outputs only on success: the input test, the body (with its pivot checks), the
        test of the result and the stores."""
        values = [self.printer.doprint(sp.sympify(e)) for _, e in fn.outputs]
        return dict(check_inputs=self.nonfinite(self.checked_inputs(fn)),
                    body=self.checked_body(fn, fail) if fn.checks else self.body(fn, store=False),
                    check_result=self.nonfinite(values),
                    store=[f"{' = '.join(self.lvalues(slot))} = {v};" for (slot, _), v in zip(fn.outputs, values)])

    def checked_inputs(self, fn: Function) -> list:
        """The distinct input values a function reads, as C expressions."""
        seen = []
        for _, src in fn.reads:
            where = self.read(replace(src, trig=None))
            if where not in seen:
                seen.append(where)
        return seen

    def defaults(self) -> list:
        """P_default_params: the description's numbers, both triangles of each matrix."""
        lit, out = self.printer.literal, []
        for e in self.robot.entries():
            where = [e.index] + ([e.index[::-1]] if len(e.index) == 2 and e.index[0] != e.index[1] else [])
            for idx in where:
                out.append(f"{self.read(Source('p', (e.param.name, e.link, *idx)))} = {lit(e.value)};")
        return out


def _exponent_bits(real: str) -> dict:
    """The integer type and constants of the finiteness test (util.jinja's expbits)."""
    if real == "double":
        return dict(uint="uint64_t", exp_mask="UINT64_C(0x7ff0000000000000)",
                    exp_one="UINT64_C(0x0010000000000000)", exp_top=63)
    return dict(uint="uint32_t", exp_mask="UINT32_C(0x7f800000)", exp_one="UINT32_C(0x00800000)", exp_top=31)


def _struct_fields(robot: Robot, n_dim) -> list:
    """(C declarator, comment) of each P_params field, from the parameter table."""
    out = []
    for prm in robot.param_table:
        dims = ([f"[{n_dim}]"] if prm.per_link else []) + [f"[{d}]" for d in prm.shape]
        note = " (upper triangle read)" if prm.shape == (3, 3) else ""
        out.append((f"{prm.name}{''.join(dims)}", f"{prm.meaning}, {prm.unit}{note}"))
    return out


def _coordinate_lines(robot: Robot) -> list:
    out = []
    for c in robot.coords:
        out.append(f"theta[{c.index}] = {c.name} ({c.unit}), u[{c.index}] = {c.force_name} ({c.force_unit})")
    return out


def _describe(robot: Robot) -> str:
    joints = ", ".join(robot.joints)
    return (f"{robot.n} links ({joints}), twists alpha = ({robot.alpha_text()}), "
            f"Theta = [{', '.join(c.name for c in robot.coords)}]")


def lower_all(robot: Robot, d: Derivation, options: Options, say=lambda _m: None) -> dict:
    """The language-neutral functions of the options, from one derivation."""
    want = options.wanted()
    bake = options.bake
    if bake:
        d = d.substitute(robot.parameter_values())
    I_out, Re_out = inertia_slots(d.inertia), vector_slots("Re", list(d.rhs))
    specs = {
        "mass_matrix": (("p", "theta", "inertia"), I_out),
        "rhs": (("p", "theta", "dtheta", "u", "Re"), Re_out),
        "dynamics": (("p", "theta", "dtheta", "u", "inertia", "Re"), I_out + Re_out),
    }
    fns = {}
    for name, (args, outputs) in specs.items():
        if name in want:
            say(f"common subexpressions: {name}")
            fns[name] = lower(robot, name, args, d.definitions, outputs, bake)
    fns.update(_lower_recursions(robot, options, say))
    return fns


def pivot_tolerance(real: str) -> sp.Float:
    """det D_i > tol D_qq D_ll: a 2x2 whose columns are parallel to rounding is singular."""
    return sp.Float(16 * (2.0**-52 if real == "double" else 2.0**-23), 3)


def _lower_recursions(robot: Robot, options: Options, say) -> dict:
    """The O(n) functions: forward dynamics by the articulated-body recursion, whose
    pivots become checks (pivot - tol * scale > 0), and inverse dynamics."""
    want, fns = options.wanted(), {}
    values = robot.parameter_values() if options.bake else None
    if "forward_dynamics" in want:
        say("articulated-body recursion")
        rec = derive_forward(robot, progress=say)
        rec = rec.substitute(values) if values else rec
        tol = pivot_tolerance(options.real)
        checks = [p - tol * s for p, s in zip(rec.pivots, rec.pivot_scales)]
        fns["forward_dynamics"] = lower(robot, "forward_dynamics", ("p", "theta", "dtheta", "u", "ddtheta"),
                                        rec.definitions, vector_slots("ddtheta", list(rec.outputs)),
                                        options.bake, checks)
    if "inverse_dynamics" in want:
        say("inverse dynamics recursion")
        rec = derive_inverse(robot, progress=say)
        rec = rec.substitute(values) if values else rec
        fns["inverse_dynamics"] = lower(robot, "inverse_dynamics", ("p", "theta", "dtheta", "ddtheta", "u"),
                                        rec.definitions, vector_slots("u", list(rec.outputs)), options.bake)
    return fns


def ldlt_ops(N: int) -> OpCount:
    """Operations of printer.ldlt_lines(N), its pivot checks included (fabs as a call)."""
    c = OpCount()
    for j in range(N):
        c += OpCount(adds=j, muls=j + 1, divs=1, calls=1)  # d_j, tol*fabs(a_jj), 1/d_j
        c += OpCount(adds=j * (N - 1 - j), muls=(j + 1) * (N - 1 - j))  # W_ij, L_ij
    for i in range(N):
        c += OpCount(adds=N - 1, muls=N)  # L y = b; D L^T x = y
    return c


def generate(robot: Robot, options: Optional[Options] = None, *, derivation: Optional[Derivation] = None,
             progress: Optional[Callable[[str], None]] = None, **legacy) -> Generated:
    """P.h and P.c for `robot`.  Keyword shortcuts prefix=, real=, command= fill Options."""
    say = progress or (lambda _m: None)
    if legacy:
        options = replace(options or Options(), **legacy)
    options = options or Options()
    P = options.prefix_for(robot)
    printer = RpPrinter(options.real)
    d = derivation or derive(robot, progress=say)
    fns = lower_all(robot, d, options, say)
    c = CBackend(robot, P, printer)
    ops = {f"{P}_{name}": fn.ops for name, fn in fns.items()}
    if "forward_dynamics_ldlt" in options.wanted():
        ops[f"{P}_forward_dynamics_ldlt"] = fns["dynamics"].ops + ldlt_ops(robot.ndof)
    op_lines = [f"{name}: {count} (sin/cos included in calls)" for name, count in ops.items()]
    if "mass_matrix" in fns and "rhs" in fns:
        total = fns["mass_matrix"].ops + fns["rhs"].ops
        op_lines.append(f"Arithmetic of {P}_mass_matrix + {P}_rhs: {total.arithmetic}; "
                        f"the seed's algorithm: {seed_ops(robot.n)}")
    plain = ("mass_matrix", "rhs", "dynamics")
    bodies = {name: c.body(fn) for name, fn in fns.items() if name in plain}
    guarded = {name: c.guarded(fn, f"return {P}_ERR_NOT_SPD;") for name, fn in fns.items() if name not in plain}
    fd = None
    if "forward_dynamics_ldlt" in options.wanted():
        dyn = fns["dynamics"]
        solver = ldlt_lines if robot.ndof <= LDLT_UNROLL_MAX else ldlt_loop_lines
        solve, solution = solver(robot.ndof, printer, c.ctype, fail=f"return {P}_ERR_NOT_SPD;")
        fd = dict(check_inputs=c.nonfinite(c.checked_inputs(dyn)), solve=solve,
                  check_result=c.nonfinite(solution),
                  store=[f"ddtheta[{k}] = {v};" for k, v in enumerate(solution)])
    command = options.command or f"gen-rp --links {robot.n} --prefix {P} --real {options.real}"
    how = {"gibbs-appell": "the recursive Gibbs-Appell formulation (Korayem & Shafei)",
           "lagrange": "a Lagrange derivation (the O(n) recursions by Gibbs-Appell)",
           "kane": "Kane's method, sympy.physics.mechanics (the O(n) recursions by Gibbs-Appell)"}
    g = dict(n=robot.n, N=robot.ndof, real=options.real, version=__version__, describe=_describe(robot),
             method=how.get(d.method, d.method),
             command=command, op_lines=op_lines, default_lines=c.defaults(), bodies=bodies,
             want=options.wanted(), fd=fd, guarded=guarded, bake=options.bake, fn=printer.fn,
             coords=_coordinate_lines(robot), fields=_struct_fields(robot, f"{P}_NLINKS"),
             **_exponent_bits(options.real))
    env = _environment(printer)
    dim = dict(n=f"{P}_NLINKS", N=f"{P}_NDOF", NN=f"{P}_NDOF * {P}_NDOF")
    files = {}
    for name, template in ((f"{P}.h", "header.h.jinja"), (f"{P}.c", "source.c.jinja")):
        files[name] = env.get_template(template).render(g=dict(g, file_name=name), P=P, dim=dim)
    if options.sim:
        files.update(generate_sim(robot, P, options.real, command=command))
    return Generated(files, ops, fns)


def generate_sim(robot: Robot, prefix: Optional[str] = None, real: str = "double",
                 command: Optional[str] = None, lower=None, upper=None) -> dict:
    """P_sim.h and P_sim.c: the RK4 loop with joint stops (templates/sim.*.jinja).

    lower, upper: the stops of P_sim_default_stops, one per coordinate of Theta (m or rad),
    None (or +-inf) for no stop on that side; default: the robot's (Robot.stops(): none
    on the angles, [0, L_i] on the extensions unless its links say otherwise)."""
    P = check_prefix(prefix or robot.name)
    printer = RpPrinter(real)
    N = robot.ndof
    if lower is None or upper is None:
        lo_default, hi_default = robot.stops()
        lower = lo_default if lower is None else lower
        upper = hi_default if upper is None else upper
    lower, upper = list(lower), list(upper)
    if len(lower) != N or len(upper) != N:
        raise ValueError(f"stops: need {N} lower and {N} upper values, got {len(lower)} and {len(upper)}")
    huge = "HUGE_VAL" + printer.fn.upper()
    stop_lines = []
    for k, (lo, hi) in enumerate(zip(lower, upper)):
        lo = None if lo is None or lo == -math.inf else lo
        hi = None if hi is None or hi == math.inf else hi
        for name, v in (("lower", lo), ("upper", hi)):
            if v is not None and not math.isfinite(v):
                raise ValueError(f"stop {name}[{k}] = {v!r}: use None for no stop")
        if lo is not None and hi is not None and not lo < hi:
            raise ValueError(f"stops of coordinate {k}: need lower < upper, got {lo!r} and {hi!r}")
        stop_lines += [f"s->lower[{k}] = {'-' + huge if lo is None else printer.literal(float(lo))};",
                       f"s->upper[{k}] = {huge if hi is None else printer.literal(float(hi))};"]
    g = dict(n=robot.n, version=__version__, describe=_describe(robot),
             command=command or f"gen-rp --links {robot.n} --prefix {P} --real {real} --sim",
             op_lines=[], fn=printer.fn, stop_lines=stop_lines, **_exponent_bits(real),
             tol=1e-10 if real == "double" else 1e-4,           # round-off band of a reaction
             dip=1e-6 if real == "double" else 1e-4,            # Hermite extremum beyond a stop
             release_g=1e-6 if real == "double" else 1e-3,      # release root: reaction / swing
             release_dt=1e-8 if real == "double" else 1e-5)     # release root: bracket / sub-step
    env = _environment(printer)
    dim = dict(n=f"{P}_NLINKS", N=f"{P}_NDOF", NX=f"2 * {P}_NDOF")
    return {f"{P}_sim.{ext}": env.get_template(f"sim.{ext}.jinja").render(
        g=dict(g, file_name=f"{P}_sim.{ext}"), P=P, dim=dim) for ext in ("h", "c")}


def cdef(robot: Robot, prefix: str, real: str, sim: bool = False,
         functions: tuple = FUNCTIONS) -> str:
    """The declarations for cffi: same templates, array sizes as numbers."""
    P = check_prefix(prefix)
    n, N = robot.n, robot.ndof
    dim = dict(n=n, N=N, NN=N * N, NX=2 * N)
    env = _environment()
    g = dict(real=real, fields=_struct_fields(robot, n), want=Options(functions=functions).wanted())
    text = env.get_template("declarations.h.jinja").render(g=g, P=P, dim=dim)
    if sim:
        text += env.get_template("sim_declarations.h.jinja").render(P=P, dim=dim)
    return text + f"#define {P}_NDOF {N}\n"


def seed_ops(n: int) -> int:
    """The seed's own count: 157n^2 - 168n + 92 additions + 197n^2 - 265n + 109 multiplications."""
    return (157 * n * n - 168 * n + 92) + (197 * n * n - 265 * n + 109)


def write_files(files: dict, out_dir: Path) -> list:
    """Write every file or none: each goes to a temporary name first, then is renamed."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    staged = []
    try:
        for name, data in files.items():  # text (written with \n line ends) or bytes
            fd, tmp = tempfile.mkstemp(prefix=f".{name}.", dir=out_dir)
            with os.fdopen(fd, "wb") as fh:
                fh.write(data if isinstance(data, bytes) else data.encode("utf-8"))
            staged.append((tmp, out_dir / name))
    except BaseException:
        for tmp, _ in staged:
            os.unlink(tmp)
        raise
    for tmp, final in staged:
        os.chmod(tmp, 0o644)
        os.replace(tmp, final)
    return [final for _, final in staged]
