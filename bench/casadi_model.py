"""CasADi SX models of a gen-rp robot, the symbolic peer of the benchmark.

The robot is the chain of generator/checks/pinocchio.py (each link: a revolute joint about z,
placed with the twist, then a prismatic joint along x carrying the rod; R and P links keep
one of the two), written with Featherstone's spatial algebra in CasADi SX:

    dynamics(theta, dtheta, p) -> (M, bias)   CRBA + RNEA with ddtheta = 0, one function
    aba(theta, dtheta, u, p)   -> ddtheta     articulated-body algorithm
    rnea(theta, dtheta, ddtheta, p) -> u      recursive Newton-Euler
    tip_pose(theta, p) -> (position, rotation)  forward kinematics to O_{n+1}, frame n's axes
    tip_jacobian(theta, p) -> jacobian        6 x N: casadi.jacobian of the position, then
                                              the z axes of the revolute joints (angular rows)
    gravity_rnea(theta, p) -> u               RNEA at zero velocity and acceleration
    gravity_dV(theta, p) -> u                 casadi.gradient of the potential V
    rnea_derivatives(theta, dtheta, ddtheta, p) -> (du_dtheta, du_ddtheta)   casadi.jacobian
    aba_derivatives(theta, dtheta, u, p) -> (ddtheta, dfd_dtheta, dfd_ddtheta, dfd_du)   of rnea, aba

in gen-rp's coordinate order (Theta = [free q.., free l..]).  The physical parameters are
inputs, as in the generated C: p holds the numbers of P_params in struct order
(Robot.entries(): gravity, L, mu, the upper triangle of J, tip_mass); the twists and fixed
coordinates are numbers, as in gen-rp.  Re = u - bias.  Motion vectors are [w; v] at the
frame's origin, force vectors [n; f]; a body's inertia is (m, h = m c, Ibar about the origin).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from gen_rp.description import Robot


def _rx(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _rz_num(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _clean(m: np.ndarray) -> ca.DM:
    """Numbers within 1e-15 of 0 or +-1 made exact, so that SX drops them (cos(pi/2))."""
    m = np.array(m, float)
    for v in (0.0, 1.0, -1.0):
        m[np.abs(m - v) < 1e-15] = v
    return ca.DM(m)


def _skew(x):
    return ca.vertcat(ca.horzcat(0, -x[2], x[1]), ca.horzcat(x[2], 0, -x[0]), ca.horzcat(-x[1], x[0], 0))


@dataclass
class Joint:
    kind: str          # "RZ" (turns about z) or "PX" (slides along x)
    rot: ca.DM         # placement in the parent joint's frame, at zero joint coordinate
    pos: ca.DM
    m: object          # body inertia carried by this joint: mass, first moment, Ibar
    h: object
    Ibar: object
    coord: int         # index in Theta


class Chain:
    """The 1-DOF joints of a robot in chain order, with symbolic parameters."""

    def __init__(self, robot: Robot):
        self.robot = robot
        self.entries = robot.entries()
        self.p = ca.SX.sym("p", len(self.entries))
        where = {(e.param.name, e.link, e.index): k for k, e in enumerate(self.entries)}

        def par(name, link=None, index=()):
            k = where.get((name, link, index))
            return ca.SX(0) if k is None else self.p[k]

        self.gravity = ca.vertcat(*[par("gravity", None, (a,)) for a in range(3)])
        self.joints = []
        offset = np.zeros(3)          # O_i in the parent joint's frame
        for i, link in enumerate(robot.links):
            rot = _rx(float(link.twist))
            if link.joint == "P":     # the angle is fixed: fold Rz(angle) into the placement
                rot = rot @ _rz_num(float(link.angle))
            L, mu, mt = par("L", i), par("mu", i), par("tip_mass", i)
            J = ca.vertcat(*[ca.horzcat(*[par("J", i, (min(a, b), max(a, b))) for b in range(3)])
                             for a in range(3)])
            body = np.zeros(3) if link.joint != "R" else np.array([float(link.extension), 0, 0])
            # rod on [-L, 0] behind the body origin, tip mass at the origin
            m_rod = mu * L
            # products with constants, not divisions: CasADi prints x / 12 as a division
            c_rod = ca.vertcat(body[0] - 0.5 * L, body[1], body[2])
            Ic_rod = (m_rod * L * L * (1.0 / 12)) * ca.diag(ca.vertcat(0, 1, 1)) + J * L
            c_tip = ca.DM(body)
            m = m_rod + mt
            h = m_rod * c_rod + mt * c_tip
            Ibar = Ic_rod - m_rod * ca.mtimes(_skew(c_rod), _skew(c_rod)) \
                - mt * ca.mtimes(_skew(c_tip), _skew(c_tip))
            zero = (ca.SX(0), ca.SX.zeros(3), ca.SX.zeros(3, 3))
            if link.joint != "P":
                carries = (m, h, Ibar) if link.joint == "R" else zero
                self.joints.append(Joint("RZ", _clean(rot), ca.DM(offset), *carries,
                                         robot.coord("q", i).index))
                rot, offset = np.eye(3), np.zeros(3)
            if link.joint != "R":
                self.joints.append(Joint("PX", _clean(rot), ca.DM(offset), m, h, Ibar,
                                         robot.coord("l", i).index))
                offset = np.zeros(3)
            else:
                offset = body
        self.tip = ca.DM(offset)      # O_{n+1} in the last joint's frame

    # --- spatial algebra on [w; v] / [n; f] with 3-vectors -------------------------------
    @staticmethod
    def transform(j: Joint, x):
        """(R, p) of the joint frame in its parent's: x_parent = R x_joint + p."""
        if j.kind == "RZ":
            c, s = ca.cos(x), ca.sin(x)
            rz = ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))
            return ca.mtimes(j.rot, rz), ca.SX(j.pos)
        return ca.SX(j.rot), j.pos + ca.mtimes(j.rot, ca.vertcat(x, 0, 0))

    @staticmethod
    def motion_in(R, p, w, v):
        """A motion vector of the parent expressed in the child frame."""
        Rt = R.T
        return ca.mtimes(Rt, w), ca.mtimes(Rt, v + ca.cross(w, p))

    @staticmethod
    def force_out(R, p, n, f):
        """A force of the child expressed in the parent frame."""
        f2 = ca.mtimes(R, f)
        return ca.mtimes(R, n) + ca.cross(p, f2), f2

    @staticmethod
    def axis(j: Joint, qd):
        """S qd as (w, v)."""
        z = ca.SX.zeros(3)
        return (ca.vertcat(0, 0, qd), z) if j.kind == "RZ" else (z, ca.vertcat(qd, 0, 0))

    @staticmethod
    def project(j: Joint, n, f):
        """S^T [n; f]."""
        return n[2] if j.kind == "RZ" else f[0]

    @staticmethod
    def inertia_times(j: Joint, w, v):
        """I [w; v] = [Ibar w + h x v; m v - h x w]."""
        return ca.mtimes(j.Ibar, w) + ca.cross(j.h, v), j.m * v - ca.cross(j.h, w)

    def rnea(self, q, qd, qdd):
        """Joint forces (chain order) for the coordinates in chain order."""
        w, v = ca.SX.zeros(3), ca.SX.zeros(3)
        dw, dv = ca.SX.zeros(3), -self.gravity          # gravity as the base accelerating up
        frames, forces = [], []
        for k, j in enumerate(self.joints):
            R, p = self.transform(j, q[k])
            w, v = self.motion_in(R, p, w, v)
            dw, dv = self.motion_in(R, p, dw, dv)
            sw, sv = self.axis(j, qd[k])
            aw, av = self.axis(j, qdd[k])
            dw = dw + aw + ca.cross(w, sw)
            dv = dv + av + ca.cross(w, sv) + ca.cross(v, sw)
            w, v = w + sw, v + sv
            hn, hf = self.inertia_times(j, w, v)
            n_, f_ = self.inertia_times(j, dw, dv)
            forces.append([n_ + ca.cross(w, hn) + ca.cross(v, hf), f_ + ca.cross(w, hf)])
            frames.append((R, p))
        tau = [None] * len(self.joints)
        for k in reversed(range(len(self.joints))):
            n_, f_ = forces[k]
            tau[k] = self.project(self.joints[k], n_, f_)
            if k > 0:
                pn, pf = self.force_out(*frames[k], n_, f_)
                forces[k - 1][0] += pn
                forces[k - 1][1] += pf
        return tau, frames

    def crba(self, frames):
        """The joint-space inertia (chain order) from composite inertias (m, h, Ibar)."""
        K = len(self.joints)
        comp = [[j.m, j.h, j.Ibar] for j in self.joints]
        for k in reversed(range(1, K)):
            m, h, Ib = comp[k]
            R, p = frames[k]
            Rh = ca.mtimes(R, h)
            sp_, sRh = _skew(p), _skew(Rh)
            comp[k - 1][0] += m
            comp[k - 1][1] += Rh + m * p
            comp[k - 1][2] += ca.mtimes(ca.mtimes(R, Ib), R.T) - ca.mtimes(sp_, sRh) \
                - ca.mtimes(sRh, sp_) - m * ca.mtimes(sp_, sp_)
        M = ca.SX.zeros(K, K)
        for k in range(K):
            m, h, Ib = comp[k]
            sw, sv = self.axis(self.joints[k], 1)
            n_, f_ = ca.mtimes(Ib, sw) + ca.cross(h, sv), m * sv - ca.cross(h, sw)
            M[k, k] = self.project(self.joints[k], n_, f_)
            for i in reversed(range(k)):
                n_, f_ = self.force_out(*frames[i + 1], n_, f_)
                M[i, k] = M[k, i] = self.project(self.joints[i], n_, f_)
        return M

    def aba(self, q, qd, tau):
        """Articulated-body algorithm with 6x6 articulated inertias (Featherstone, Table 7.1)."""
        K = len(self.joints)
        X, c, IA, pA, w_v = [], [], [], [], []
        w, v = ca.SX.zeros(3), ca.SX.zeros(3)
        for k, j in enumerate(self.joints):
            R, p = self.transform(j, q[k])
            Rt = R.T
            X.append(ca.vertcat(ca.horzcat(Rt, ca.SX.zeros(3, 3)), ca.horzcat(-ca.mtimes(Rt, _skew(p)), Rt)))
            w, v = self.motion_in(R, p, w, v)
            sw, sv = self.axis(j, qd[k])
            c.append(ca.vertcat(ca.cross(w, sw), ca.cross(w, sv) + ca.cross(v, sw)))
            w, v = w + sw, v + sv
            hx = _skew(j.h)
            I6 = ca.vertcat(ca.horzcat(j.Ibar, hx), ca.horzcat(-hx, j.m * ca.SX.eye(3)))
            IA.append(I6)
            hn, hf = self.inertia_times(j, w, v)
            pA.append(ca.vertcat(ca.cross(w, hn) + ca.cross(v, hf), ca.cross(w, hf)))
        s = [2 if j.kind == "RZ" else 3 for j in self.joints]
        U, Dinv, u = [None] * K, [None] * K, [None] * K
        for k in reversed(range(K)):
            U[k] = IA[k][:, s[k]]
            Dinv[k] = 1 / U[k][s[k]]   # one division per joint, as Pinocchio
            u[k] = tau[k] - pA[k][s[k]]
            if k > 0:
                UD = U[k] * Dinv[k]
                Ia = IA[k] - ca.mtimes(UD, U[k].T)
                pa = pA[k] + ca.mtimes(Ia, c[k]) + UD * u[k]
                IA[k - 1] = IA[k - 1] + ca.mtimes(ca.mtimes(X[k].T, Ia), X[k])
                pA[k - 1] = pA[k - 1] + ca.mtimes(X[k].T, pa)
        a = ca.vertcat(ca.SX.zeros(3), -self.gravity)
        qdd = [None] * K
        for k in range(K):
            a = ca.mtimes(X[k], a) + c[k]
            qdd[k] = (u[k] - ca.dot(U[k], a)) * Dinv[k]
            a[s[k]] += qdd[k]
        return qdd

    # --- kinematics and gravity ---------------------------------------------------------
    def forward(self, q):
        """World (R, p) of every joint frame, chain order: R_k = R_{k-1} R_j, p_k = p_{k-1} + R_{k-1} p_j."""
        R, p, out = ca.SX.eye(3), ca.SX.zeros(3), []
        for k, j in enumerate(self.joints):
            Rj, pj = self.transform(j, q[k])
            p = p + ca.mtimes(R, pj)
            R = ca.mtimes(R, Rj)
            out.append((R, p))
        return out

    def tip_pose(self, q):
        R, p = self.forward(q)[-1]
        return p + ca.mtimes(R, self.tip), R

    def potential(self, q):
        """V = -g . sum of m c over the bodies (c from O_1, world frame): zero where gravity is."""
        first = ca.SX.zeros(3)
        for (R, p), j in zip(self.forward(q), self.joints):
            first = first + j.m * p + ca.mtimes(R, j.h)
        return -ca.dot(self.gravity, first)

    # --- the functions, in Theta order --------------------------------------------
    def _chain_order(self, x):
        return [x[j.coord] for j in self.joints]

    def _theta_order(self, values):
        out = [None] * len(values)
        for j, val in zip(self.joints, values):
            out[j.coord] = val
        return ca.vertcat(*out)

    def functions(self, prefix: str = "cas", cse: bool = True) -> dict:
        N = len(self.joints)
        th, dth, ddth, u = (ca.SX.sym(name, N) for name in ("theta", "dtheta", "ddtheta", "u"))
        q, qd = self._chain_order(th), self._chain_order(dth)
        zero = [ca.SX(0)] * N
        bias, frames = self.rnea(q, qd, zero)
        Mc = self.crba(frames)
        perm = [j.coord for j in self.joints]
        M = ca.SX.zeros(N, N)
        for a in range(N):
            for b in range(N):
                M[perm[a], perm[b]] = Mc[a, b]
        opts = {"cse": cse}
        tau, _ = self.rnea(q, qd, self._chain_order(ddth))
        qdd = self.aba(q, qd, self._chain_order(u))
        position, rotation = self.tip_pose(q)
        angular = ca.SX.zeros(3, N)
        for (R, _), j in zip(self.forward(q), self.joints):
            if j.kind == "RZ":
                angular[:, j.coord] = R[:, 2]
        jac = ca.vertcat(ca.jacobian(position, th), angular)
        g_rnea, _ = self.rnea(q, zero, zero)
        g_dV = ca.gradient(self.potential(q), th)
        u_th, dd_th = self._theta_order(tau), self._theta_order(qdd)
        jac_rm = lambda y, x: row_major(ca.densify(ca.jacobian(y, x)))  # noqa: E731
        # dense, row-major outputs: CasADi's C writes only the structural nonzeros, column-major
        row_major = lambda m: ca.reshape(m.T, m.numel(), 1)  # noqa: E731
        two = lambda name, out, names: ca.Function(  # noqa: E731
            f"{prefix}_{name}", [th, self.p], [ca.densify(o) for o in out], ["theta", "p"], names, opts)
        return {
            "dynamics": ca.Function(f"{prefix}_dynamics", [th, dth, self.p], [M, self._theta_order(bias)],
                                    ["theta", "dtheta", "p"], ["M", "bias"], opts),
            "aba": ca.Function(f"{prefix}_aba", [th, dth, u, self.p], [self._theta_order(qdd)],
                               ["theta", "dtheta", "u", "p"], ["ddtheta"], opts),
            "rnea": ca.Function(f"{prefix}_rnea", [th, dth, ddth, self.p], [self._theta_order(tau)],
                                ["theta", "dtheta", "ddtheta", "p"], ["u"], opts),
            "tip_pose": two("tip_pose", [position, row_major(rotation)], ["position", "rotation"]),
            "tip_jacobian": two("tip_jacobian", [row_major(jac)], ["jacobian"]),
            "gravity_rnea": two("gravity_rnea", [self._theta_order(g_rnea)], ["u"]),
            "gravity_dV": two("gravity_dV", [g_dV], ["u"]),
            # issue 17: the peers of P_inverse_dynamics_derivatives, P_forward_dynamics_derivatives
            "rnea_derivatives": ca.Function(
                f"{prefix}_rnea_derivatives", [th, dth, ddth, self.p], [jac_rm(u_th, th), jac_rm(u_th, dth)],
                ["theta", "dtheta", "ddtheta", "p"], ["du_dtheta", "du_ddtheta"], opts),
            "aba_derivatives": ca.Function(
                f"{prefix}_aba_derivatives", [th, dth, u, self.p],
                [dd_th, jac_rm(dd_th, th), jac_rm(dd_th, dth), jac_rm(dd_th, u)],
                ["theta", "dtheta", "u", "p"], ["ddtheta", "dfd_dtheta", "dfd_ddtheta", "dfd_du"], opts),
        }

    def parameter_values(self) -> np.ndarray:
        return np.array([e.value for e in self.entries])


def op_count(fn: ca.Function) -> dict:
    """Arithmetic of an SX function as CasADi will print it: adds (incl. sub, neg), muls,
    divs, sin/cos calls."""
    kinds = {ca.OP_ADD: "adds", ca.OP_SUB: "adds", ca.OP_NEG: "adds", ca.OP_MUL: "muls",
             ca.OP_SQ: "muls", ca.OP_DIV: "divs", ca.OP_SIN: "calls", ca.OP_COS: "calls"}
    out = dict(adds=0, muls=0, divs=0, calls=0, other=0)
    for k in range(fn.n_instructions()):
        op = fn.instruction_id(k)
        if op in (ca.OP_CONST, ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_PARAMETER):
            continue
        out[kinds.get(op, "other")] += 1
    return out


DERIVATIVES = ("rnea_derivatives", "aba_derivatives")


def generate_c(robot: Robot, out_dir, prefix: str = "cas") -> dict:
    """Write <prefix>.c / <prefix>.h with every function of Chain.functions but the
    derivatives, and those in <prefix>_deriv.c / .h (a file of their own: its compile is
    the longest, and cached apart); return them all."""
    from pathlib import Path

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    chain = Chain(robot)
    fns = chain.functions(prefix)
    for name, keep in ((prefix, lambda k: k not in DERIVATIVES), (f"{prefix}_deriv", lambda k: k in DERIVATIVES)):
        cg = ca.CodeGenerator(f"{name}.c", {"with_header": True})
        for k, f in fns.items():
            if keep(k):
                cg.add(f)
        cg.generate(str(out_dir) + "/")
    return fns
