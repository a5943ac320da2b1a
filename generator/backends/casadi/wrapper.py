"""P_casadi.c: the dynamics of P.c in CasADi's external-function C API.

Each function f of BRIDGES becomes the symbols that casadi.external(name, library) looks up
(CasADi 3.x, casadi/core/external.cpp): f, f_n_in, f_n_out, f_name_in, f_name_out,
f_sparsity_in, f_sparsity_out, f_work; and its companion jac_f, whose inputs are f's inputs
then f's outputs (passed, not read: no nonzeros) and whose outputs are d out_o / d in_i for
each output o and input i, output-major (FunctionInternal::jacobian), dense, column-major.
With jac_f found, CasADi builds every forward and reverse derivative of f from it (and has
no finite differences to fall back on unless asked for them).  The values come from P.h's
own derivatives (issue 17), never from differences.
"""
from __future__ import annotations

from dataclasses import dataclass
from importlib import resources

import jinja2

from ... import __version__
from ...description import Robot
from ...options import CASADI_NEEDS, Options
from ..c.backend import _describe, _exponent_bits
from ..c.printer import RpPrinter


@dataclass(frozen=True)
class Port:
    """An input or output of a CasADi function: a rows x cols matrix, column-major."""
    name: str
    rows: int
    cols: int = 1
    read: bool = True      # False: a jac_ input CasADi passes and the C does not read
    diff: bool = True      # False: not differentiable (p): its Jacobian blocks have no nonzeros

    @property
    def sparsity(self) -> str:
        return f"sp_{self.rows}x{self.cols}" + ("" if self.read else "_none")

    def pattern(self) -> list:
        """CasADi's compressed column storage: dense as [rows, cols, 1] (CasADi's own short
        form, Sparsity::compressed), no nonzeros as [rows, cols, 0 * (cols + 1)]."""
        return [self.rows, self.cols, 1] if self.read else [self.rows, self.cols] + [0] * (self.cols + 1)


@dataclass(frozen=True)
class Bridge:
    """One CasADi function over P.c: `kind` names its body in templates/casadi/casadi.c.jinja."""
    name: str
    kind: str
    inputs: tuple
    outputs: tuple

    @property
    def params(self):
        """The index of the input p (--casadi-params), or None."""
        names = [i.name for i in self.inputs]
        return names.index("p") if "p" in names else None

    def jacobian(self) -> "Bridge":
        """jac_<name> in CasADi's convention: (inputs, out_<outputs>) -> jac_<o>_<i>."""
        unread = tuple(Port(f"out_{o.name}", o.rows, o.cols, read=False) for o in self.outputs)
        blocks = tuple(Port(f"jac_{o.name}_{i.name}", o.rows * o.cols, i.rows * i.cols, read=i.diff)
                       for o in self.outputs for i in self.inputs)
        return Bridge(f"jac_{self.name}", f"jac_{self.kind}", self.inputs + unread, blocks)


def bridges(robot: Robot, P: str, params: bool = False) -> tuple:
    """The four functions of issue 17's bridge, in Theta's coordinate order; with params a
    last input p: the numbers of P_params in Robot.entries() order, not differentiable."""
    N = robot.ndof
    theta, dtheta = Port("theta", N), Port("dtheta", N)
    p = (Port("p", len(robot.entries()), diff=False),) if params else ()
    return (
        Bridge(f"{P}_casadi_forward_dynamics", "forward_dynamics", (theta, dtheta, Port("u", N)) + p,
               (Port("ddtheta", N),)),
        Bridge(f"{P}_casadi_inverse_dynamics", "inverse_dynamics", (theta, dtheta, Port("ddtheta", N)) + p,
               (Port("u", N),)),
        Bridge(f"{P}_casadi_rk4_step", "rk4_step", (Port("x", 2 * N), Port("u", N), Port("dt", 1)) + p,
               (Port("x_next", 2 * N),)),
        Bridge(f"{P}_casadi_tip_pose", "tip_pose", (theta,) + p, (Port("position", 3),)),
    )


def params_lines(robot: Robot, P: str) -> list:
    """p->field = v[k] for each entry k of Robot.entries() (both triangles of J)."""
    out = []
    for k, e in enumerate(robot.entries()):
        where = [e.index] + ([e.index[::-1]] if len(e.index) == 2 and e.index[0] != e.index[1] else [])
        for idx in where:
            field = e.param.name + ("" if e.link is None else f"[{e.link}]") + "".join(f"[{i}]" for i in idx)
            out.append(f"p->{field} = ({P}_real) v[{k}];")
    return out


def params_layout(robot: Robot) -> list:
    """Which entries of p hold which field: ["p[0..2]: gravity", ...]."""
    spans = {}
    for k, e in enumerate(robot.entries()):
        spans.setdefault(e.param.name, []).append(k)
    if any(ks != list(range(ks[0], ks[-1] + 1)) for ks in spans.values()):  # not by parameter
        return [f"p[{k}]: {e.param.name} of link {e.link} {e.index}" for k, e in enumerate(robot.entries())]
    return [f"p[{ks[0]}..{ks[-1]}]: {name}" if len(ks) > 1 else f"p[{ks[0]}]: {name}" for name, ks in spans.items()]


def _environment(printer: RpPrinter) -> jinja2.Environment:
    """templates/casadi/, then templates/c/ for the shared pieces (util.jinja)."""
    folders = [str(resources.files(f"gen_rp.backends.{b}.templates")) for b in ("casadi", "c")]
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(folders), undefined=jinja2.StrictUndefined,
                             trim_blocks=True, lstrip_blocks=True, keep_trailing_newline=True,
                             autoescape=False)
    env.filters["real"] = printer.literal
    return env


def generate_casadi(robot: Robot, options: Options, command: str) -> dict:
    """{P_casadi.c: text}.  options.wanted() must hold CASADI_NEEDS (Options brings them
    along when options.casadi is set)."""
    P = options.prefix_for(robot)
    missing = [f for f in CASADI_NEEDS if f not in options.wanted()]
    if missing:
        raise ValueError(f"the CasADi bridge calls {P}_{missing[0]}, which the options leave out")
    functions = []
    for b in bridges(robot, P, options.casadi_params):
        functions += [b, b.jacobian()]
    ports = {p.sparsity: p for f in functions for p in f.inputs + f.outputs}
    sparsities = [(name, ports[name].pattern()) for name in sorted(ports, key=_sparsity_order)]
    printer = RpPrinter(options.real)
    name = f"{P}_casadi.c"
    g = dict(file_name=name, version=__version__, describe=_describe(robot), command=command, op_lines=[],
             N=robot.ndof, bake=options.bake, fn=printer.fn, **_exponent_bits(options.real),
             params=params_lines(robot, P) if options.casadi_params else None,
             layout=params_layout(robot))
    text = _environment(printer).get_template("casadi.c.jinja").render(
        g=g, P=P, functions=functions, sparsities=sparsities,
        R=f"{P}_real", N=f"{P}_NDOF", NX=f"(2 * {P}_NDOF)")
    return {name: text}


def _sparsity_order(name: str):
    rows, cols = name[3:].split("_")[0].split("x")
    return int(rows), int(cols), name
