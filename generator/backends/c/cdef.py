"""The declarations cffi reads: the same templates as P.h, array sizes as numbers."""
from __future__ import annotations

from ...description import Robot
from ...options import FUNCTIONS, Options, check_prefix
from .backend import _environment, _struct_fields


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
