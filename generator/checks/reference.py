"""Numeric reference: Newton-Euler in the base frame with numpy, batched over states.

It shares no formula with the symbolic recursion: positions, velocities and
accelerations are built in the base frame, each rod acts through its centre of mass,
and the mass matrix is assembled column by column from unit accelerations.
Arrays: theta, dtheta, ddtheta, u are (B, 2n) or (2n,); parameters as in Params.
"""
from __future__ import annotations

import numpy as np

from ..params import Params  # noqa: F401  (the checks take the description's numbers)


def _cross(a, b):
    """a x b over the last axis of (..., 3) arrays: np.cross's products without its axis
    handling, which was most of the simulator twin's time."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _rot(alpha, q):
    """Rx(alpha) Rz(q) for arrays q of shape (B,)."""
    c, s = np.cos(q), np.sin(q)
    ca, sa = np.cos(alpha), np.sin(alpha)
    R = np.zeros(q.shape + (3, 3))
    R[:, 0, 0], R[:, 0, 1] = c, -s
    R[:, 1, 0], R[:, 1, 1], R[:, 1, 2] = ca * s, ca * c, -sa
    R[:, 2, 0], R[:, 2, 1], R[:, 2, 2] = sa * s, sa * c, ca
    return R


def inverse_dynamics(p: Params, theta, dtheta, ddtheta, gravity=True):
    """Generalised forces [tau, F] that produce ddtheta, shape (B, 2n)."""
    theta, dtheta, ddtheta = p.full(theta), p.full(dtheta, True), p.full(ddtheta, True)
    n, B = p.n, theta.shape[0]
    q, l = theta[:, :n], theta[:, n:]
    dq, dl = dtheta[:, :n], dtheta[:, n:]
    ddq, ddl = ddtheta[:, :n], ddtheta[:, n:]
    g = p.gravity if gravity else np.zeros(3)
    R = np.tile(np.eye(3), (B, 1, 1))
    P = np.zeros((B, 3))              # joint point O_i, base frame
    Acc = np.zeros((B, 3))            # its acceleration
    om = np.zeros((B, 3))
    al = np.zeros((B, 3))
    joints, forces, moments = [], [], []
    for i in range(n):
        R = R @ _rot(p.alpha[i], q[:, i])
        z, x = R[:, :, 2], R[:, :, 0]
        al = al + _cross(om, z) * dq[:, i, None] + z * ddq[:, i, None]
        om = om + z * dq[:, i, None]
        joints.append((P, z, x))
        ox = _cross(om, x)
        tip = P + l[:, i, None] * x
        a_tip = (Acc + ddl[:, i, None] * x + 2 * dl[:, i, None] * ox
                 + l[:, i, None] * (_cross(al, x) + _cross(om, ox)))
        # the rod's centre lies L/2 behind the tip and moves with the link
        h = -p.L[i] / 2
        com = tip + h * x
        a_com = a_tip + h * (_cross(al, x) + _cross(om, ox))
        m = p.mu[i] * p.L[i]
        Ic = m * p.L[i] ** 2 / 12 * (np.eye(3) - np.outer([1, 0, 0], [1, 0, 0])) + p.J[i] * p.L[i]
        Iw = R @ Ic @ np.swapaxes(R, 1, 2)
        F = m * (a_com - g)
        N = np.einsum("bij,bj->bi", Iw, al) + _cross(om, np.einsum("bij,bj->bi", Iw, om))
        Ft = p.tip_mass[i] * (a_tip - g)  # the payload at O_{i+1}
        forces.append(F + Ft)
        moments.append(_cross(com, F) + N + _cross(tip, Ft))  # about the base origin
        P, Acc = tip, a_tip
    out = np.zeros((B, 2 * n))
    f_sum = np.zeros((B, 3))
    m_sum = np.zeros((B, 3))
    for i in range(n - 1, -1, -1):
        f_sum = f_sum + forces[i]
        m_sum = m_sum + moments[i]
        Pi, z, x = joints[i]
        out[:, i] = np.einsum("bi,bi->b", z, m_sum - _cross(Pi, f_sum))
        out[:, n + i] = np.einsum("bi,bi->b", x, f_sum)
    return out[:, p.free]


def mass_matrix(p: Params, theta):
    """I(Theta), shape (B, 2n, 2n): column k is the force needed for Theta''=e_k at rest."""
    theta = np.atleast_2d(np.asarray(theta, float))
    B, N = theta.shape
    many = np.repeat(theta, N, axis=0)               # every column in one batch
    unit = np.tile(np.eye(N), (B, 1))
    cols = inverse_dynamics(p, many, np.zeros_like(many), unit, gravity=False)
    return np.swapaxes(cols.reshape(B, N, N), 1, 2)


def rhs(p: Params, theta, dtheta, u):
    """Re = u - (Coriolis + centrifugal + gravity), shape (B, 2n)."""
    theta = np.atleast_2d(np.asarray(theta, float))
    return np.atleast_2d(np.asarray(u, float)) - inverse_dynamics(p, theta, dtheta, np.zeros_like(theta))


def forward_dynamics(p: Params, theta, dtheta, u):
    return np.linalg.solve(mass_matrix(p, theta), rhs(p, theta, dtheta, u)[..., None])[..., 0]


def energy(p: Params, theta, dtheta):
    """Kinetic and potential energy (T, V), each (B,), integrated over the rods."""
    theta, dtheta = p.full(theta), p.full(dtheta, True)
    n, B = p.n, theta.shape[0]
    R = np.tile(np.eye(3), (B, 1, 1))
    P, V, om = np.zeros((B, 3)), np.zeros((B, 3)), np.zeros((B, 3))
    T = np.zeros(B)
    U = np.zeros(B)
    for i in range(n):
        R = R @ _rot(p.alpha[i], theta[:, i])
        z, x = R[:, :, 2], R[:, :, 0]
        om = om + z * dtheta[:, i, None]
        l, dl = theta[:, n + i, None], dtheta[:, n + i, None]
        tip = P + l * x
        v_tip = V + dl * x + l * _cross(om, x)
        m, h = p.mu[i] * p.L[i], -p.L[i] / 2
        v_com = v_tip + h * _cross(om, x)
        Ic = m * p.L[i] ** 2 / 12 * np.diag([0.0, 1.0, 1.0]) + p.J[i] * p.L[i]
        wb = np.einsum("bji,bj->bi", R, om)  # body-frame angular velocity
        T += 0.5 * m * np.einsum("bi,bi->b", v_com, v_com) + 0.5 * np.einsum("bi,ij,bj->b", wb, Ic, wb)
        U -= m * (tip + h * x) @ p.gravity
        T += 0.5 * p.tip_mass[i] * np.einsum("bi,bi->b", v_tip, v_tip)
        U -= p.tip_mass[i] * tip @ p.gravity
        P, V = tip, v_tip
    return T, U
