"""O(n) forward dynamics: an articulated-body recursion (Featherstone's ABA) in the seed's frames.

Body i is rod i with its tip mass.  Its motion is described at the tip O_{i+1}, a material
point of the rod, in frame i: a = (w'_i, a_{O_{i+1}}), classical accelerations (not
spatial ones), and a force f = (moment about O_{i+1}, force).  In those terms the rod's
inertia is a constant: mass m_i, first moment h_i = -mu_i L_i^2/2 x_i, rotational inertia
about the tip mu_i L_i^3/3 (1 - x x^T) + L_i J_i, and Newton-Euler reads
    f_i = M_i a_i + b_i,   b_i = (w x (I_P w), w x (w x h))   (velocity terms only).
Joint i moves body i relative to body i-1 by q_i' about z_i through O_i and l_i' along
x_i; at the point O_i in frame i its motion subspace is the constant S0 = [(z, 0), (0, x)]
(columns for the free coordinates only).  With Y the shift from O_i to O_{i+1}
(a_tip = a + w' x l x) and R the rotation A_i, the recursion is ABA's, split so that the
joint is projected at O_i, where S0 just picks entries:
    backward: I~ = Y^T (M_i + R_{i+1} Ia_{i+1} R_{i+1}^T) Y,  p~ = Y^T (b_i + R_{i+1} pa_{i+1}),
              U = I~ S0, D = S0^T U (1x1 or 2x2, inverted in closed form),
              u = (tau, F) - S0^T p~,  Ia = I~ - U D^-1 U^T,  pa = p~ + Ia c + U D^-1 u;
    forward:  a' = R^T a_parent + c,  Theta''_i = D^-1 (u - U^T a'),  a = a' + S0 Theta''_i,
              and the child's parent acceleration is Y a (at O_{i+1}).
c is the velocity part of the acceleration at O_i: ((R^T w_{i-1}) x z q', w x (w x l x) +
2 l' w x x).  The base moves with a = (0, -g) (seed section 4).  Ia S0 = 0 exactly, so
those rows and columns are set to zero rather than computed.

I = L D L^T block-wise from the tip, so I is positive definite iff every D_i is: the
pivots (D_qq > 0 and det D > tol D_qq D_ll for a 2x2, D > 0 for a 1x1) say so.
"""
from __future__ import annotations

from typing import Callable, Optional

import sympy as sp

from ..description import Robot
from .gibbs_appell import Recursion
from .symbolic import X, Z, Namer, cross

_ROWS = "012345"  # 0-2 moment (angular), 3-5 force (linear)
_JOINT_ROW = {"q": 2, "l": 3}  # S0 picks the z moment for q_i, the x force for l_i


def _blocks(R: sp.Matrix) -> sp.Matrix:
    return sp.diag(R, R)


def _shift(l) -> sp.Matrix:
    """Y: (w', a at O_i) -> (w', a at O_i + l x), frame i."""
    Y = sp.eye(6)
    Y[3:, :3] = -l * sp.Matrix([[0, 0, 0], [0, 0, -1], [0, 1, 0]])  # -(l x)~
    return Y


def _name6(name: Namer, M: sp.Matrix, tag: str) -> sp.Matrix:
    """Name the upper triangle of a symmetric 6x6 matrix and mirror it."""
    out = sp.zeros(6, 6)
    for a in range(6):
        for b in range(a, 6):
            out[a, b] = out[b, a] = name(M[a, b], f"{tag}_{_ROWS[a]}{_ROWS[b]}")
    return out


def _vec6(name: Namer, v: sp.Matrix, tag: str) -> sp.Matrix:
    return sp.Matrix([name(v[a], f"{tag}_{_ROWS[a]}") for a in range(6)])


def _factors(robot: Robot, i: int):
    """A_i = Rx(alpha_i) Rz(q_i): the symbolic factor Rz and the numeric twist Rx."""
    c, s = robot.cos[i], robot.sin[i]
    return sp.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]]), robot.joint_rotation(i, c=sp.Integer(1), s=sp.Integer(0))


def _turn(name: Namer, robot: Robot, i: int, v: sp.Matrix, tag: str, back: bool = False) -> sp.Matrix:
    """A_i v (frame i -> i-1), or A_i^T v with back=True, for 3-vectors stacked in v
    (3 or 6 rows): one factor at a time, 4 multiplications per 3-vector each, rather than
    the 9 of the product's entries."""
    Rz, Rx = _factors(robot, i)
    first, second = (Rx.T, Rz.T) if back else (Rz, Rx)
    k = v.rows // 3
    keys = "xyz" if k == 1 else _ROWS
    mid = sp.diag(*[first] * k) * v
    mid = sp.Matrix([name(mid[r], f"{tag}t_{keys[r]}") for r in range(v.rows)])
    out = sp.diag(*[second] * k) * mid
    return sp.Matrix([name(out[r], f"{tag}_{keys[r]}") for r in range(v.rows)])


def _rotate6(name: Namer, robot: Robot, i: int, M: sp.Matrix, tag: str) -> sp.Matrix:
    """R M R^T with R = blocks(A_i) = blocks(Rx(alpha_i)) blocks(Rz(q_i)), symmetric M:
    the symbolic Rz first, then the numeric twist (a no-op when alpha_i = 0)."""
    Rz, twist = _factors(robot, i)
    half = M * _blocks(Rz).T
    half = sp.Matrix(6, 6, lambda a, b: name(half[a, b], f"{tag}h_{_ROWS[a]}{_ROWS[b]}"))
    M = _name6(name, _blocks(Rz) * half, f"{tag}z")
    if twist == sp.eye(3):
        return M
    return _name6(name, _blocks(twist) * M * _blocks(twist).T, tag)


def _body(robot: Robot, name: Namer, i: int):
    """Inertia M_i (6x6) of rod i and its tip mass at O_{i+1}, frame i; constant."""
    L, mu = robot.L[i], robot.mu[i]
    rod = name(mu * L, f"mr{i + 1}")
    m = name(rod + (robot.tip_mass[i] if robot.payload else 0), f"m{i + 1}")
    hx = name(-rod * L / 2, f"hx{i + 1}")            # first moment about the tip, along x
    Ir = name(rod * L**2 / 3, f"Ir{i + 1}")           # the rod's mu L^3 / 3
    IP = name.sym_mat(L * robot.J(i) + Ir * (sp.eye(3) - X * X.T), f"IP{i + 1}")
    H = sp.Matrix([[0, 0, 0], [0, 0, -hx], [0, hx, 0]])  # h~
    M = sp.zeros(6, 6)
    M[:3, :3], M[:3, 3:], M[3:, :3], M[3:, 3:] = IP, H, H.T, m * sp.eye(3)
    return M, IP, hx


def derive_forward(robot: Robot, progress: Optional[Callable[[str], None]] = None) -> Recursion:
    """Theta'' (Theta order) from theta, dtheta and u by the articulated-body recursion: O(n).

    The result's pivots are D_qq and det D (2-DOF joints) or D (1-DOF joints), link by
    link from the tip; pivot_scales[k] is 0 or D_qq D_ll: valid iff pivot > tol * scale."""
    n = robot.n
    say = progress or (lambda _msg: None)
    name = Namer()
    l, dq, dl = robot.l, robot.dq, robot.dl
    free = [[k for k in ("q", "l") if robot.coord(k, i)] for i in range(n)]

    # Forward pass 1: angular velocities, the velocity part c_i of the acceleration at O_i
    # and the velocity part b_i of the body's force at its tip.
    say("velocities")
    w, wx, c, b = [None] * n, [None] * n, [None] * n, [None] * n
    for i in range(n):
        wp = _turn(name, robot, i, w[i - 1], f"wp{i + 1}", back=True) if i else sp.zeros(3, 1)
        w[i] = name.vec(wp + Z * dq[i], f"w{i + 1}")
        wx[i] = name.vec(cross(w[i], X), f"wx{i + 1}")
        c_ang = cross(wp, Z * dq[i])
        c_lin = l[i] * cross(w[i], wx[i]) + 2 * dl[i] * wx[i]
        c[i] = _vec6(name, sp.Matrix.vstack(c_ang, c_lin), f"c{i + 1}")
    bodies = [_body(robot, name, i) for i in range(n)]
    for i in range(n):
        _, IP, hx = bodies[i]
        b[i] = _vec6(name, sp.Matrix.vstack(cross(w[i], IP * w[i]), hx * cross(w[i], wx[i])),
                     f"b{i + 1}")

    # Backward pass: articulated inertias and bias forces, joint projections.
    say("articulated inertias")
    U, Dinv, uj = [None] * n, [None] * n, [None] * n
    pivots, scales = [], []
    child_I, child_p = None, None
    for i in range(n - 1, -1, -1):
        t = i + 1
        M = bodies[i][0] if child_I is None else bodies[i][0] + child_I
        p = b[i] if child_p is None else b[i] + child_p
        Y = _shift(l[i])
        It = _name6(name, Y.T * M * Y, f"It{t}")   # at O_i, frame i
        pt = _vec6(name, Y.T * p, f"pt{t}")
        rows = [_JOINT_ROW[k] for k in free[i]]
        U[i] = It[:, rows]
        D = It.extract(rows, rows)
        forces = {"q": robot.tau[i], "l": robot.force[i]}
        uj[i] = sp.Matrix([name(forces[k] - pt[_JOINT_ROW[k]], f"uj{t}{k}") for k in free[i]])
        if len(rows) == 2:
            a_, b_, d_ = D[0, 0], D[0, 1], D[1, 1]
            det = name(a_ * d_ - b_ * b_, f"det{t}")
            pivots += [a_, det]
            scales += [sp.S.Zero, a_ * d_ if b_ != 0 else sp.S.Zero]  # diagonal: det > 0 is it
            r = name(1 / det, f"rdet{t}")
            Dinv[i] = sp.Matrix([[name(d_ * r, f"Di{t}_qq"), name(-b_ * r, f"Di{t}_ql")],
                                 [0, name(a_ * r, f"Di{t}_ll")]])
            Dinv[i][1, 0] = Dinv[i][0, 1]
        else:
            pivots.append(D[0, 0])
            scales.append(sp.S.Zero)
            Dinv[i] = sp.Matrix([[name(1 / D[0, 0], f"Di{t}_{free[i][0]}{free[i][0]}")]])
        if i == 0:
            break
        W = U[i] * Dinv[i]  # U D^-1, 6 x (1 or 2)
        W = sp.Matrix(6, len(rows), lambda a, k: name(W[a, k], f"W{t}_{_ROWS[a]}{free[i][k]}"))
        Ia = It - W * U[i].T
        for r_ in rows:  # Ia S0 = 0 exactly
            Ia[r_, :] = sp.zeros(1, 6)
            Ia[:, r_] = sp.zeros(6, 1)
        Ia = _name6(name, Ia, f"Ia{t}")
        pa = _vec6(name, pt + Ia * c[i] + W * uj[i], f"pa{t}")
        say(f"articulated inertia of link {t}")
        child_I = _rotate6(name, robot, i, Ia, f"Ic{t}")  # into frame i-1, at O_i
        child_p = _turn(name, robot, i, pa, f"pc{t}")

    # Forward pass 2: accelerations and Theta''.
    say("accelerations")
    dd = {}
    a_parent = sp.Matrix.vstack(sp.zeros(3, 1), -robot.gravity)  # base: O_1, frame 0
    for i in range(n):
        t = i + 1
        ap = _vec6(name, _turn(name, robot, i, a_parent, f"ar{t}", back=True) + c[i], f"ap{t}")
        x = Dinv[i] * (uj[i] - U[i].T * ap)
        for k, kind in enumerate(free[i]):
            dd[kind, i] = name(x[k], f"dd{t}{kind}")
        if i == n - 1:
            break
        a = ap.copy()
        for kind in free[i]:
            a[_JOINT_ROW[kind]] += dd[kind, i]
        a_parent = _vec6(name, _shift(l[i]) * a, f"a{t}")  # at the tip O_{i+1}
    keys = [(k.kind, k.link) for k in robot.coords]
    inputs = robot.sin + robot.cos + robot.l + robot.dtheta + robot.u + robot.parameters
    return Recursion(robot, name.definitions, sp.Matrix([dd[k] for k in keys]),
                     [s for s in inputs if isinstance(s, sp.Symbol)], "articulated-body forward dynamics",
                     pivots, scales)
