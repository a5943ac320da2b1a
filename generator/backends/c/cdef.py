"""The declarations cffi reads: the same templates as P.h, array sizes as numbers."""
from __future__ import annotations

from ...description import Robot
from ...options import Options
from .backend import _environment, _struct_fields
from .derivatives import fd_route


def cdef(robot: Robot, options: Options) -> str:
    """The declarations of P.h (and P_sim.h with options.sim) for cffi: the same
    templates, array sizes as numbers, only the functions options.wanted() emits."""
    options = Options.given(options)
    P = options.prefix_for(robot)
    n, N = robot.n, robot.ndof
    dim = dict(n=n, N=N, NN=N * N, NX=2 * N)
    env = _environment()
    g = dict(real=options.real, fields=_struct_fields(robot, n), want=options.wanted(),
             fd_route=fd_route(N, options.fd_route))
    text = env.get_template("declarations.h.jinja").render(g=g, P=P, dim=dim)
    if options.sim:
        text += env.get_template("sim_declarations.h.jinja").render(P=P, dim=dim)
    return text + f"#define {P}_NDOF {N}\n"
