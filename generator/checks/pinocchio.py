"""The same robot in Pinocchio (pip `pin`), an established library, as a third check.

Each revolute-prismatic joint i is a revolute joint about z (placed with the twist
Rx(alpha_i)) followed by a prismatic joint along x that carries rod i: the rod spans
[-L_i, 0] behind the prismatic frame, which sits at O_{i+1}.  Pinocchio orders its
coordinates q_1, l_1, q_2, l_2, ...; `order` maps them to Theta = [q..., l...].
Frames "O2" .. "O{n+1}" (and "tip", at O_{n+1}) mark the end of each link, oriented as
frame i: they carry no mass and change no dynamics.
"""
from __future__ import annotations

import numpy as np

from ..params import Params


def build_model(p: Params):
    import pinocchio as pin

    model = pin.Model()
    parent, offset = 0, np.zeros(3)  # offset: O_i in the parent joint's frame
    for i in range(p.n):
        ca, sa = np.cos(p.alpha[i]), np.sin(p.alpha[i])
        twist = np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
        if p.joints[i] == "P":  # the angle is fixed: fold Rz(angle) into the placement
            c, s = np.cos(p.angle[i]), np.sin(p.angle[i])
            twist = twist @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        placement = pin.SE3(twist, offset)
        if p.joints[i] != "P":
            parent = model.addJoint(parent, pin.JointModelRZ(), placement, f"R{i + 1}")
            model.appendBodyToJoint(parent, pin.Inertia.Zero(), pin.SE3.Identity())
            placement = pin.SE3.Identity()
        if p.joints[i] != "R":
            parent = model.addJoint(parent, pin.JointModelPX(), placement, f"P{i + 1}")
            body, offset = pin.SE3.Identity(), np.zeros(3)
        else:  # the extension is fixed: the rod hangs at O_{i+1} = l_i x_i of the revolute frame
            offset = np.array([p.extension[i], 0.0, 0.0])
            body = pin.SE3(np.eye(3), offset)
        m, L = p.mu[i] * p.L[i], p.L[i]
        Ic = m * L**2 / 12 * np.diag([0.0, 1.0, 1.0]) + p.J[i] * L
        rod = pin.Inertia(m, np.array([-L / 2, 0, 0]), Ic)
        tip = pin.Inertia(p.tip_mass[i], np.zeros(3), np.zeros((3, 3)))
        model.appendBodyToJoint(parent, rod + tip, body)
        end = pin.SE3(np.eye(3), offset)  # O_{i+1} in the last joint's frame of link i
        model.addFrame(pin.Frame(f"O{i + 2}", parent, end, pin.FrameType.OP_FRAME))
    model.addFrame(pin.Frame("tip", parent, pin.SE3(np.eye(3), offset), pin.FrameType.OP_FRAME))
    model.gravity.linear = np.asarray(p.gravity, float)
    return model


def order(p: Params) -> np.ndarray:
    """Pinocchio index of each entry of Theta (Pinocchio goes link by link: q_i, l_i)."""
    chain = [(kind, i) for i in range(p.n) for kind in ("q", "l")
             if (kind, p.joints[i]) not in (("l", "R"), ("q", "P"))]
    theta = [("q", i) for i in range(p.n) if p.joints[i] != "P"] + \
        [("l", i) for i in range(p.n) if p.joints[i] != "R"]
    return np.array([chain.index(c) for c in theta])


def dynamics(p: Params, theta, dtheta, u):
    """(I, Re) from Pinocchio's crba and nonLinearEffects, in gen-rp's ordering."""
    import pinocchio as pin

    model = build_model(p)
    data = model.createData()
    k = order(p)
    N = len(k)
    q = np.zeros(N)
    v = np.zeros(N)
    q[k], v[k] = theta, dtheta
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    nle = pin.nonLinearEffects(model, data, q, v)
    return M[np.ix_(k, k)], np.asarray(u) - nle[k]


def _state(p: Params, *vectors):
    """Pinocchio's model, data, the index map and the vectors in Pinocchio's order."""
    model = build_model(p)
    k = order(p)
    out = []
    for x in vectors:
        y = np.zeros(len(k))
        y[k] = x
        out.append(y)
    return model, model.createData(), k, out


def rnea_derivatives(p: Params, theta, dtheta, ddtheta):
    """(u, du/dtheta, du/ddtheta, I) from computeRNEADerivatives, in gen-rp's ordering
    (row-major [i][j] = d u_i / d x_j)."""
    import pinocchio as pin

    model, data, k, (q, v, a) = _state(p, theta, dtheta, ddtheta)
    u = pin.rnea(model, data, q, v, a)
    dq, dv, M = (np.array(m) for m in pin.computeRNEADerivatives(model, data, q, v, a))
    M = np.triu(M) + np.triu(M, 1).T
    ix = np.ix_(k, k)
    return u[k], dq[ix], dv[ix], M[ix]


def aba_derivatives(p: Params, theta, dtheta, u):
    """(ddtheta, dFD/dtheta, dFD/ddtheta, I^-1) from computeABADerivatives, gen-rp's ordering."""
    import pinocchio as pin

    model, data, k, (q, v, tau) = _state(p, theta, dtheta, u)
    dd = pin.aba(model, data, q, v, tau)
    dq, dv, Minv = (np.array(m) for m in pin.computeABADerivatives(model, data, q, v, tau))
    Minv = np.triu(Minv) + np.triu(Minv, 1).T  # Pinocchio fills the upper triangle
    ix = np.ix_(k, k)
    return dd[k], dq[ix], dv[ix], Minv[ix]


def kinematics(p: Params, theta, dtheta) -> dict:
    """One state (theta, dtheta of shape (N,)) in Pinocchio, in gen-rp's ordering:
    position (3), rotation (3, 3) of the tip frame; origins (n + 1, 3): O_1 .. O_{n+1};
    jacobian (6, N) LOCAL_WORLD_ALIGNED (linear, angular); bias (6): the tip's classical
    acceleration at ddq = 0 (gravity never enters forwardKinematics); kinetic, potential;
    gravity (N): computeGeneralizedGravity."""
    import pinocchio as pin

    model = build_model(p)
    data = model.createData()
    k = order(p)
    q, v = np.zeros(len(k)), np.zeros(len(k))
    q[k], v[k] = theta, dtheta
    pin.forwardKinematics(model, data, q, v, np.zeros(len(k)))
    pin.updateFramePlacements(model, data)
    tip = model.getFrameId("tip")
    world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    out = dict(position=data.oMf[tip].translation.copy(), rotation=data.oMf[tip].rotation.copy())
    out["origins"] = np.array([np.zeros(3)] + [data.oMf[model.getFrameId(f"O{i + 2}")].translation.copy()
                                               for i in range(p.n)])
    out["bias"] = pin.getFrameClassicalAcceleration(model, data, tip, world).vector.copy()
    # (6, nv), which pybind squeezes to (6,) when nv = 1
    out["jacobian"] = np.reshape(pin.computeFrameJacobian(model, data, q, tip, world), (6, -1))[:, k]
    out["kinetic"] = pin.computeKineticEnergy(model, data, q, v)
    out["potential"] = pin.computePotentialEnergy(model, data, q)
    out["gravity"] = pin.computeGeneralizedGravity(model, data, q)[k]
    return out
