"""Independent Lagrange derivation of the same robot, in the same I Theta'' = Re form.

Kinetic and potential energy are written from the base-frame position of each mass
element, p(s) = O_{i+1} + s x_i with s in [-L_i, 0] (the rod's material coordinate from
its tip), differentiated by SymPy; the rotational energy of the cross-section uses the
body angular velocity read off R^T R'.  Then
    I = d2T/dTheta'2,   Re = u - (dI/dt Theta' - dT/dTheta + dV/dTheta).
No formula is shared with gibbs_appell; the angles appear as sin(q_i), cos(q_i).
SymEngine does the differentiation (SymPy's is ~10x slower here);
methods.for_generator brings the result to the generator's inputs.
"""
from __future__ import annotations

import symengine as se
import sympy as sp

from ..description import Robot
from .gibbs_appell import Derivation


def _rate(expr, coords, rates):
    """Time derivative of expr(coords) along the rates (chain rule)."""
    out = se.zeros(*expr.shape)
    for c, r in zip(coords, rates):
        out += expr.diff(c) * r
    return out


def _se(m):
    return se.DenseMatrix(m.rows, m.cols, [se.sympify(v) for v in m])


def derive_lagrange(robot: Robot) -> Derivation:
    n, N = robot.n, robot.ndof
    q, l = [se.sympify(v) for v in robot.q], [se.sympify(v) for v in robot.l]
    theta, dtheta = [se.sympify(v) for v in robot.theta], [se.sympify(v) for v in robot.dtheta]
    g = _se(robot.gravity)
    T = se.Integer(0)
    V = se.Integer(0)
    R = se.eye(3)
    O = se.zeros(3, 1)  # O_i in the base frame
    for i in range(n):
        R = R * _se(robot.joint_rotation(i, sp.cos(robot.q[i]), sp.sin(robot.q[i])))
        e = R[:, 0]
        O = O + l[i] * e                  # the tip O_{i+1}
        vO = _rate(O, theta, dtheta)
        de = _rate(e, theta, dtheta)
        W = R.T * _rate(R, theta, dtheta)  # body angular velocity, as a skew matrix
        wb = se.DenseMatrix([W[2, 1], W[0, 2], W[1, 0]])
        L, mu = se.sympify(robot.L[i]), se.sympify(robot.mu[i])
        s1, s2 = -L**2 / 2, L**3 / 3      # int s ds, int s^2 ds over [-L, 0]
        # T_i = int 1/2 mu |vO + s de|^2 ds + 1/2 wb^T (L J) wb
        T += mu / 2 * (L * vO.dot(vO) + 2 * s1 * vO.dot(de) + s2 * de.dot(de))
        T += (wb.T * (L * _se(robot.J(i))) * wb)[0] / 2
        V -= mu * g.dot(L * O + s1 * e)   # V_i = -int mu g . p(s) ds
        if robot.payload:                 # the point mass at the tip O_{i+1}
            mt = se.sympify(robot.tip_mass[i])
            T += mt / 2 * vO.dot(vO)
            V -= mt * g.dot(O)
    momentum = [T.diff(v) for v in dtheta]
    inertia = se.DenseMatrix(N, N, [momentum[a].diff(dtheta[b]) for a in range(N) for b in range(N)])
    rhs = se.DenseMatrix([
        se.sympify(robot.u[a])
        - sum(momentum[a].diff(c) * r for c, r in zip(theta, dtheta))
        + T.diff(theta[a]) - V.diff(theta[a])
        for a in range(N)
    ])
    return Derivation(robot, [], inertia, rhs, method="lagrange")

