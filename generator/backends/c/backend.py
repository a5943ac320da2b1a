"""The C backend: every C spelling of an ir.Function (reads, lvalues, checks, defaults,
the LDL^T solver), the Jinja environment of templates/c/, and the rendering of P.h, P.c."""
from __future__ import annotations

from dataclasses import replace
from importlib import resources
from typing import Optional

import jinja2
import sympy as sp

from ... import __version__
from ...description import Robot
from ...ir import Function, Slot, Source
from ...options import Options
from ...status import STATUS
from .derivatives import blocked, fd_route
from ...propagation import results_to_test, unchecked_by_results
from .batch import batch_values
from .ldlt import Solver, ldlt
from .printer import RpPrinter

PLAIN = ("mass_matrix", "rhs", "dynamics")  # void functions; the others return a status

# Beyond this many coordinates P_dynamics calls P_mass_matrix and P_rhs (static if not asked
# for) instead of holding its own fused copy of their code: at rp40 that copy is a third of
# the file (9237 of 28204 lines) and gcc -O2's register allocation over it most of its
# cost (67.7 s in all), while fusing saves about 12% per call at n = 20 (benchmarks.md).
DYNAMICS_FUSED_MAX = 40


def dynamics_route(N: int) -> str:
    """"fused" (P_dynamics's own CSE over I and Re) or "calls" (P_mass_matrix, then P_rhs)."""
    return "fused" if N <= DYNAMICS_FUSED_MAX else "calls"


def _environment(printer: Optional[RpPrinter] = None) -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(resources.files("gen_rp.backends.c.templates"))),
        undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True,
        keep_trailing_newline=True, autoescape=False)
    env.filters["real"] = (printer or RpPrinter()).literal  # 0.5 -> 0.5 or 0.5F
    return env


class CBackend:
    """Every C spelling of a Function: input reads, output lvalues, checks, the solver."""

    def __init__(self, robot: Robot, options: Options):
        self.robot, self.options = robot, options
        self.P = P = options.prefix_for(robot)
        self.printer = RpPrinter(options.real)
        self.ctype = f"{P}_real"
        self.N = robot.ndof
        self.fail = f"return {P}_ERR_NOT_SPD;"

    def solver(self) -> Solver:
        """The LDL^T of P_forward_dynamics_ldlt, with the operations it prints."""
        return ldlt(self.N, self.printer, self.ctype, fail=self.fail)

    def render(self, fns: dict, solver: Optional[Solver], *, method: str, command: str,
               op_lines: list) -> dict:
        """P.h and P.c (name -> text) of the lowered functions `fns` (name -> Function);
        solver: the LDL^T of P_forward_dynamics_ldlt, or None if it is not wanted."""
        P, printer, robot = self.P, self.printer, self.robot
        calls = "dynamics" in fns and dynamics_route(robot.ndof) == "calls"
        bodies = {name: self.body(fn) for name, fn in fns.items()
                  if name in PLAIN and not (calls and name == "dynamics")}  # by calls: no body
        guarded = {name: self.guarded(fn, self.fail) for name, fn in fns.items()
                   if name not in PLAIN and not fn.blocks}
        in_blocks = {name: blocked(self, fn) for name, fn in fns.items() if fn.blocks}  # derivatives.py
        fd = None
        if solver is not None:
            fd = dict(check_inputs=self.nonfinite(self.checked_inputs(fns["dynamics"])),
                      solve=solver.lines, check_result=self.nonfinite(solver.solution),
                      store=[f"ddtheta[{k}] = {v};" for k, v in enumerate(solver.solution)])
        g = dict(n=robot.n, N=robot.ndof, real=self.options.real, version=__version__,
                 describe=_describe(robot), method=method, command=command, op_lines=op_lines,
                 default_lines=self.defaults(), bodies=bodies, want=self.options.wanted(), fd=fd,
                 guarded=guarded, blocked=in_blocks, fd_route=fd_route(robot.ndof, self.options.fd_route), bake=self.options.bake,
                 dynamics_calls=calls,
                 fn=printer.fn,
                 status_lines=[c.define(P) for c in STATUS], coords=_coordinate_lines(robot),
                 fields=_struct_fields(robot, f"{P}_NLINKS"), **_exponent_bits(self.options.real),
                 **batch_values(self, fns))
        env = _environment(printer)
        dim = dict(n=f"{P}_NLINKS", N=f"{P}_NDOF", NN=f"{P}_NDOF * {P}_NDOF")
        return {name: env.get_template(template).render(g=dict(g, file_name=name), P=P, dim=dim)
                for name, template in ((f"{P}.h", "header.h.jinja"), (f"{P}.c", "source.c.jinja"))}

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
        test of the result and the stores.

        The input test covers only the inputs whose NaN or inf might not reach a result
        (propagation.py); the test of the results catches the others.  A refused pivot asks
        {P}_<name>_refused (the `refused` text) whether an input is not finite, so that the
        code is P_ERR_NONFINITE for a bad input, P_ERR_NOT_SPD for a bad matrix, as before."""
        values = [self.printer.doprint(sp.sympify(e)) for _, e in fn.outputs]
        inputs = [self.read(src) for src in unchecked_by_results(fn)]
        # numbers (O_1 = 0, a baked constant) and bounded results (propagation.py) need no
        # test; a sign changes no exponent bit, and a value tested once is tested; None:
        # nothing to test
        results = []
        for k in results_to_test(fn):
            e = sp.sympify(fn.outputs[k][1])
            v = e.args[1].name if e.is_Mul and len(e.args) == 2 and e.args[0] == -1 and e.args[1].is_Symbol \
                else values[k]
            results += [v] if v not in results else []
        refused = self.refused(fn) if fn.checks else None
        if refused:
            ins = [a for a in fn.args if a not in {slot.arg for slot, _ in fn.outputs}]
            fail = f"return {self.P}_{fn.name}_refused({', '.join(ins)});"
        return dict(check_inputs=self.nonfinite(inputs) if inputs else None, refused=refused,
                    body=self.checked_body(fn, fail) if fn.checks else self.body(fn, store=False),
                    check_result=self.nonfinite(results) if results else None,
                    store=[f"{' = '.join(self.lvalues(slot))} = {v};" for (slot, _), v in zip(fn.outputs, values)])

    def refused(self, fn: Function) -> str:
        """The static function that gives a refused pivot its code."""
        P, t = self.P, self.ctype
        ins = [a for a in fn.args if a not in {slot.arg for slot, _ in fn.outputs}]
        decl = ", ".join(f"const {P}_params *p" if a == "p" else f"const {t} {a}[{P}_NDOF]" for a in ins)
        inputs = self.checked_inputs(fn)
        lines = [f"/* {P}_{fn.name}: a pivot is not positive.  NaN or inf in an input may be why. */",
                 f"static int {P}_{fn.name}_refused({decl})", "{"]
        lines += [f"    (void){a};" for a in ins if a not in {src.arg for _, src in fn.reads}]
        test = f"({self.nonfinite(inputs)}) ? " if inputs else ""
        lines += [f"    return {test}{P}_ERR_NONFINITE : {P}_ERR_NOT_SPD;" if inputs
                  else f"    return {P}_ERR_NOT_SPD;", "}"]
        return "\n".join(lines) + "\n"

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
