"""Where the arm is: tip pose, frame origins, tip Jacobian and bias acceleration, energy
and gravity, from the same Robot and with every intermediate named (docs/model.md).

Frames and points as in the dynamics: ^0R_i = A_1 .. A_i with A_i = Rx(alpha_i) Rz(q_i),
O_1 the base origin, O_{i+1} = O_i + l_i x_i (seed eq. 32); link i is the rod over
eta in [l_i - L_i, l_i] of frame i with its tip mass at eta = l_i.  The tip is O_{n+1}.
Base-frame quantities (pose, origins, Jacobian) come from the chain ^0R_i; the velocity
recursions (bias, kinetic energy) run in frame i as the seed's step 2 does and rotate
the tip's at the end; gravity is seen in frame i as g_i = ^iR_0 g.
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from ..description import Robot
from .gibbs_appell import Recursion, _moments
from .symbolic import X, Z, ZERO, Namer, cross

FUNCTIONS = ("tip_pose", "frame_origins", "tip_jacobian", "tip_pose_jacobian", "tip_bias", "energy", "gravity")


@dataclass
class Kinematics(Recursion):
    """A Recursion whose outputs are several arrays laid end to end: parts holds
    (argument name, size) in order, e.g. (("position", 3), ("rotation", 9))."""

    parts: tuple = ()

    def substitute(self, values: dict) -> "Kinematics":
        defs = [(s, e.xreplace(values)) for s, e in self.definitions]
        return Kinematics(self.robot, defs, self.outputs.xreplace(values), self.inputs, self.method,
                          parts=self.parts)

    def split(self) -> dict:
        """argument name -> list of its output expressions."""
        out, k = {}, 0
        for arg, size in self.parts:
            out[arg] = list(self.outputs[k:k + size])
            k += size
        return out


def _factors(robot: Robot, i: int):
    """A_i = Rx(alpha_i) Rz(q_i): the factor Rz in c_i, s_i and the numeric twist Rx."""
    c, s = robot.cos[i], robot.sin[i]
    Rz = sp.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    return Rz, robot.joint_rotation(i, c=sp.Integer(1), s=sp.Integer(0))


def _name_mat(name: Namer, M: sp.Matrix, tag: str) -> sp.Matrix:
    return sp.Matrix(3, 3, lambda a, b: name(M[a, b], f"{tag}_{a}{b}"))


def _back(robot: Robot, name: Namer, i: int, v: sp.Matrix, tag: str) -> sp.Matrix:
    """A_i^T v (frame i-1 -> frame i) one factor at a time: Rx^T, then Rz^T."""
    Rz, Rx = _factors(robot, i)
    if Rx != sp.eye(3):
        v = name.vec(Rx.T * v, f"{tag}t")
    return name.vec(Rz.T * v, tag)


def _chain(robot: Robot, name: Namer):
    """^0R_i (i = 1..n) and O_1 .. O_{n+1} in the base frame: R_i = (R_{i-1} Rx) Rz."""
    R, O = [], [ZERO]
    prev = sp.eye(3)
    for i in range(robot.n):
        Rz, Rx = _factors(robot, i)
        if Rx != sp.eye(3):
            prev = prev * Rx if i == 0 else _name_mat(name, prev * Rx, f"Rt{i + 1}")
        R.append(_name_mat(name, prev * Rz, f"R{i + 1}"))
        O.append(name.vec(O[i] + robot.l[i] * R[i][:, 0], f"O{i + 2}"))
        prev = R[i]
    return R, O


def _inputs(robot: Robot) -> list:
    syms = robot.sin + robot.cos + robot.l + robot.dtheta + robot.parameters
    return [s for s in syms if isinstance(s, sp.Symbol)]


def _result(robot, name, parts, method) -> Kinematics:
    outputs = sp.Matrix([e for _, values in parts for e in values])
    return Kinematics(robot, name.definitions, outputs, _inputs(robot), method,
                      parts=tuple((arg, len(values)) for arg, values in parts))


def tip_pose(robot: Robot) -> Kinematics:
    """position (3): O_{n+1}, base frame; rotation (9): ^0R_n row-major."""
    name = Namer()
    R, O = _chain(robot, name)
    return _result(robot, name, [("position", list(O[-1])), ("rotation", list(R[-1]))], "tip pose")


def frame_origins(robot: Robot) -> Kinematics:
    """origins (3 (n + 1)): O_1 (the base origin, zero) .. O_{n+1}, base frame."""
    name = Namer()
    _, O = _chain(robot, name)
    return _result(robot, name, [("origins", [e for o in O for e in o])], "frame origins")


def _jacobian(robot: Robot, name: Namer, R: list, O: list) -> list:
    """The 6 x N entries, row-major, of the tip Jacobian from the chain R, O."""
    cols = []
    for c in robot.coords:
        i = c.link
        if c.kind == "q":
            z = R[i][:, 2]
            d = name.vec(O[-1] - O[i], f"d{i + 1}")  # O_{n+1} - O_i
            cols.append(list(cross(z, d)) + list(z))
        else:
            cols.append(list(R[i][:, 0]) + [0, 0, 0])
    return [cols[k][r] for r in range(6) for k in range(robot.ndof)]


def tip_jacobian(robot: Robot) -> Kinematics:
    """jacobian (6 x N row-major): [v_tip; w_n] = J Theta', base-frame axes.  Column of
    q_i: (z_i x (O_{n+1} - O_i), z_i); column of l_i: (x_i, 0): O_{n+1} slides with l_i."""
    name = Namer()
    R, O = _chain(robot, name)
    return _result(robot, name, [("jacobian", _jacobian(robot, name, R, O))], "tip jacobian")


def tip_pose_jacobian(robot: Robot) -> Kinematics:
    """position (3), rotation (9), jacobian (6 x N): tip_pose and tip_jacobian from one
    chain, so that each angle's sine and cosine (most of their cost) are paid once."""
    name = Namer()
    R, O = _chain(robot, name)
    jacobian = _jacobian(robot, name, R, O)
    return _result(robot, name, [("position", list(O[-1])), ("rotation", list(R[-1])), ("jacobian", jacobian)],
                   "tip pose and jacobian")


def _velocities(robot: Robot, name: Namer):
    """w_i and v_{O_i} in frame i (base at rest): seed step 2 without accelerations."""
    n, l, dq, dl = robot.n, robot.l, robot.dq, robot.dl
    w, wp, vO = [None] * n, [None] * n, [None] * n
    w[0], wp[0], vO[0] = Z * dq[0], ZERO, ZERO
    for i in range(1, n):
        wp[i] = _back(robot, name, i, w[i - 1], f"wp{i + 1}")  # w_{i-1} seen in frame i
        w[i] = name.vec(wp[i] + Z * dq[i], f"w{i + 1}")
        tip = vO[i - 1] + dl[i - 1] * X + l[i - 1] * cross(w[i - 1], X)  # O_i, frame i-1
        vO[i] = _back(robot, name, i, name.vec(tip, f"vt{i}"), f"vO{i + 1}")
    return w, wp, vO


def tip_bias(robot: Robot) -> Kinematics:
    """bias (6): dJ/dt Theta', the tip's classical acceleration and frame n's angular one
    at Theta'' = 0 without gravity, base frame.  In frame i (seed step 2, Theta'' = 0):
        w'_i = A_i^T w'_{i-1} + (A_i^T w_{i-1}) x z q_i',
        a_{O_{i+1}} = a_{O_i} + w'_i x r + w_i x (2 r' + w_i x r),  r = l_i x, r' = l_i' x."""
    n, l, dl = robot.n, robot.l, robot.dl
    name = Namer()
    w, wp, _ = _velocities(robot, name)
    dw, a = ZERO, ZERO
    for i in range(n):
        if i:
            dw = name.vec(_back(robot, name, i, dw, f"dwr{i + 1}") + cross(wp[i], Z * robot.dq[i]),
                          f"dw{i + 1}")
            a = _back(robot, name, i, a, f"aO{i + 1}")
        wx = name.vec(cross(w[i], X), f"wx{i + 1}")
        a = name.vec(a + l[i] * (cross(dw, X) + cross(w[i], wx)) + 2 * dl[i] * wx, f"at{i + 1}")
    R, _ = _chain(robot, name)
    return _result(robot, name, [("bias", list(R[-1] * a) + list(R[-1] * dw))], "tip bias")


def _gravity_in_frames(robot: Robot, name: Namer) -> list:
    g, out = robot.gravity, []
    for i in range(robot.n):
        g = _back(robot, name, i, g, f"g{i + 1}")
        out.append(g)
    return out


def energy(robot: Robot) -> Kinematics:
    """kinetic (1), potential (1).  Kinetic from the link velocities: a point of rod i
    moves with u_i + eta (w_i x x), u_i = v_{O_i} + l_i' x, so with the rod's moments
    (tip mass included) T_i = 1/2 (B0 |u|^2 + 2 B3 u.(w x x) + B7 |w x x|^2 + w^T B8 w).
    Potential -sum m g.r from O_1: with h_i = g.O_i, V_i = -(B0 h_i + B3 g_i.x)."""
    n, l, dl = robot.n, robot.l, robot.dl
    name = Namer()
    B0, B3, B7, B8 = _moments(robot, name)
    w, _, vO = _velocities(robot, name)
    kinetic = 0
    for i in range(n):
        u = name.vec(vO[i] + dl[i] * X, f"u{i + 1}")
        c = cross(w[i], X)  # (0, w_z, -w_y)
        Ti = (B0[i] * (u.T * u)[0] + 2 * B3[i] * (u.T * c)[0] + B7[i] * (c.T * c)[0]
              + (w[i].T * B8[i] * w[i])[0]) / 2
        kinetic += name(Ti, f"Tk{i + 1}")
    g = _gravity_in_frames(robot, name)
    potential, h = 0, 0
    for i in range(n):
        potential -= name(B0[i] * h + B3[i] * g[i][0], f"Vg{i + 1}")
        h = name(h + l[i] * g[i][0], f"h{i + 2}")  # g . O_{i+2}
    return _result(robot, name, [("kinetic", [kinetic]), ("potential", [potential])], "energy")


def gravity(robot: Robot) -> Kinematics:
    """u (N): dV/dTheta, the generalised force that holds the arm still.  With the links
    beyond j seen from O_j in frame j, mass mb_j and first moment hb_j (tip masses in),
        dV/dq_j = -z . (hb_j x g_j),   dV/dl_j = -mb_j g_j . x
    (gravity's moment about z_j and its force along x_j); from the tip inwards,
        mb_j = B0_j + mb_{j+1},  hb_j = (B3_j + l_j mb_{j+1}) x + A_{j+1} hb_{j+1}."""
    n, l = robot.n, robot.l
    name = Namer()
    B0, B3, _, _ = _moments(robot, name)
    g = _gravity_in_frames(robot, name)
    mb, hb = [None] * n, [None] * n
    mb[n - 1], hb[n - 1] = B0[n - 1], B3[n - 1] * X
    for j in range(n - 2, -1, -1):
        mb[j] = name(B0[j] + mb[j + 1], f"mb{j + 1}")
        Rz, Rx = _factors(robot, j + 1)
        hp = name.vec(Rx * name.vec(Rz * hb[j + 1], f"hpt{j + 2}"), f"hp{j + 2}")
        hb[j] = name.vec((B3[j] + l[j] * mb[j + 1]) * X + hp, f"hb{j + 1}")
    u = {}
    for j in range(n):
        u["q", j] = -(hb[j][0] * g[j][1] - hb[j][1] * g[j][0])
        u["l", j] = -mb[j] * g[j][0]
    return _result(robot, name, [("u", [u[c.kind, c.link] for c in robot.coords])], "gravity")


DERIVE = dict(tip_pose=tip_pose, frame_origins=frame_origins, tip_jacobian=tip_jacobian,
              tip_pose_jacobian=tip_pose_jacobian,
              tip_bias=tip_bias, energy=energy, gravity=gravity)
