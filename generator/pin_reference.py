"""The same robot in Pinocchio (pip `pin`), an established library, as a third check.

Each revolute-prismatic joint i is a revolute joint about z (placed with the twist
Rx(alpha_i)) followed by a prismatic joint along x that carries rod i: the rod spans
[-L_i, 0] behind the prismatic frame, which sits at O_{i+1}.  Pinocchio orders its
coordinates q_1, l_1, q_2, l_2, ...; `order` maps them to Theta = [q..., l...].
"""
from __future__ import annotations

import numpy as np

from .reference import Params


def build_model(p: Params):
    import pinocchio as pin

    model = pin.Model()
    parent = 0
    for i in range(p.n):
        ca, sa = np.cos(p.alpha[i]), np.sin(p.alpha[i])
        twist = pin.SE3(np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]]), np.zeros(3))
        parent = model.addJoint(parent, pin.JointModelRZ(), twist, f"R{i + 1}")
        model.appendBodyToJoint(parent, pin.Inertia.Zero(), pin.SE3.Identity())
        parent = model.addJoint(parent, pin.JointModelPX(), pin.SE3.Identity(), f"P{i + 1}")
        m, L = p.mu[i] * p.L[i], p.L[i]
        Ic = m * L**2 / 12 * np.diag([0.0, 1.0, 1.0]) + p.J[i] * L
        model.appendBodyToJoint(parent, pin.Inertia(m, np.array([-L / 2, 0, 0]), Ic), pin.SE3.Identity())
    model.gravity.linear = np.asarray(p.gravity, float)
    return model


def order(n: int) -> np.ndarray:
    """Pinocchio index of each entry of Theta."""
    return np.array([2 * i for i in range(n)] + [2 * i + 1 for i in range(n)])


def dynamics(p: Params, theta, dtheta, u):
    """(I, Re) from Pinocchio's crba and nonLinearEffects, in gen-rp's ordering."""
    import pinocchio as pin

    model = build_model(p)
    data = model.createData()
    k = order(p.n)
    q = np.zeros(2 * p.n)
    v = np.zeros(2 * p.n)
    q[k], v[k] = theta, dtheta
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    nle = pin.nonLinearEffects(model, data, q, v)
    return M[np.ix_(k, k)], np.asarray(u) - nle[k]
