"""Kane's method from sympy.physics.mechanics, for the same robot and the same I Theta'' = Re.

The library does the work: frames, points, bodies and loads are described and
KanesMethod forms Fr + Fr* = 0.  No formula is shared with gibbs_appell or lagrange:
    frame i is frame i-1 turned by Rx(alpha_i), then by Rz(q_i) (^{i-1}R_i = A_i);
    O_{i+1} = O_i + l_i x_i, each point's velocity is the time derivative of its position;
    rod i is a RigidBody of mass mu_i L_i centred L_i/2 behind its tip O_{i+1}, with the
        central inertia mu_i L_i^3/12 (0, 1, 1) + L_i J_i in frame i;
    the tip mass is a Particle at O_{i+1};
    gravity acts on every mass centre; joint i applies tau_i z_i to link i and -tau_i z_i
        to link i-1, and F_i x_i to rod i (at its centre, where the lever is along x_i)
        and -F_i x_i to link i-1 at O_i.
Generalised speeds are the rates, u_k = Theta_k', so KanesMethod's mass matrix and
forcing are I and Re directly.  Fixed coordinates (R and P joints) are numbers.
The result is in sin(q_i), cos(q_i) and real SymPy symbols, like lagrange's.
"""
from __future__ import annotations

import sympy as sp
from sympy.physics import mechanics as me

from ..description import Robot
from .gibbs_appell import Derivation


def derive_kane(robot: Robot) -> Derivation:
    """I (N x N) and Re (N x 1) of the free coordinates, Theta as in robot.coords."""
    n = robot.n
    t = me.dynamicsymbols._t
    # time-dependent twins of the free coordinates and their speeds, Theta's order
    coord = {(c.kind, c.link): me.dynamicsymbols(c.name) for c in robot.coords}
    speed = {(c.kind, c.link): me.dynamicsymbols(f"d{c.name}") for c in robot.coords}
    keys = [(c.kind, c.link) for c in robot.coords]
    q_t = [coord.get(("q", i), robot.q[i]) for i in range(n)]
    l_t = [coord.get(("l", i), robot.l[i]) for i in range(n)]
    g = robot.gravity

    base = me.ReferenceFrame("N")
    origin = me.Point("O1")
    origin.set_vel(base, 0)
    gravity = g[0] * base.x + g[1] * base.y + g[2] * base.z
    bodies, loads = [], []
    parent, O = base, origin
    for i in range(n):
        twisted = me.ReferenceFrame(f"T{i + 1}")
        twisted.orient_axis(parent, parent.x, robot.alpha[i])
        frame = me.ReferenceFrame(f"F{i + 1}")
        frame.orient_axis(twisted, twisted.z, q_t[i])
        L, mu = robot.L[i], robot.mu[i]
        tip = O.locatenew(f"O{i + 2}", l_t[i] * frame.x)
        tip.set_vel(base, tip.pos_from(origin).dt(base))
        centre = tip.locatenew(f"C{i + 1}", -L / 2 * frame.x)
        centre.set_vel(base, centre.pos_from(origin).dt(base))
        J = L * robot.J(i)
        rod_inertia = me.inertia(frame, J[0, 0], J[1, 1] + mu * L**3 / 12, J[2, 2] + mu * L**3 / 12,
                                 J[0, 1], J[1, 2], J[0, 2])
        rod = me.RigidBody(f"rod{i + 1}", centre, frame, mu * L, (rod_inertia, centre))
        bodies.append(rod)
        loads.append((centre, mu * L * gravity))
        if robot.payload:
            mt = robot.tip_mass[i]
            bodies.append(me.Particle(f"tip{i + 1}", tip, mt))
            loads.append((tip, mt * gravity))
        # the joint's torque and force, with their reactions on the link before it
        loads.append((frame, robot.tau[i] * frame.z))
        loads.append((parent, -robot.tau[i] * frame.z))
        loads.append((centre, robot.force[i] * frame.x))
        loads.append((O, -robot.force[i] * frame.x))
        parent, O = frame, tip

    q_ind = [coord[k] for k in keys]
    u_ind = [speed[k] for k in keys]
    kane = me.KanesMethod(base, q_ind=q_ind, u_ind=u_ind,
                          kd_eqs=[qk.diff(t) - uk for qk, uk in zip(q_ind, u_ind)])
    kane.kanes_equations(bodies, loads)
    inertia, rhs = kane.mass_matrix, kane.forcing

    # back to the robot's real symbols: q_k(t) -> q_k, dq_k(t) -> dq_k
    plain = {coord[k]: sym for k, sym in zip(keys, robot.theta)}
    plain.update({speed[k]: sym for k, sym in zip(keys, robot.dtheta)})
    inertia = me.msubs(inertia, plain)
    rhs = me.msubs(rhs, plain)
    return Derivation(robot, [], sp.Matrix(inertia), sp.Matrix(rhs), method="kane")
