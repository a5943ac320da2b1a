"""Recursive Gibbs-Appell derivation of I(Theta) and Re (seed section 6, steps 1-6).

The Gibbs function of link i (seed eqs. 7-8) is integrated over the rod with the moments
B0 = int mu, B3 = int mu eta, B7 = int mu eta^2 and B8 = int J (eqs. 9, 12, 16, 17) taken
over eta in [l_i - L_i, l_i] (the seed's lower bound "(L_i - l_i)" is a misprint).
Its derivatives with respect to the pseudo-accelerations (eqs. 18-19, 35-37) give
    Re (eqs. 45-52): the velocity-and-gravity parts S_i, T_i of link i, summed from the
    tip inwards as phi (force, eq. 50) and chi (moment about O_j, eq. 49);
    I (eqs. 38-44): coefficients of the pseudo-accelerations, from the links beyond
    each joint (the composite sums sigma, psi, U, xi, gamma, lambda).
Every intermediate is named as a symbol (Namer), so the expressions stay small for any n.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Optional

import sympy as sp

from ..description import Robot
from .symbolic import X, Z, ZERO, Namer, cross, skew, substitute_all


@dataclass
class Derivation:
    """I(Theta) Theta'' = Re, in terms of the inputs and of named intermediates.

    inertia: 2n x 2n sympy Matrix (full, symmetric); rhs: 2n x 1 Matrix.
    definitions: (symbol, expression) pairs in dependency order.
    """

    robot: Robot
    definitions: list
    inertia: sp.Matrix
    rhs: sp.Matrix
    method: str = "gibbs-appell"

    def substitute(self, values: dict) -> "Derivation":
        """The same equations with numbers for some symbols (e.g. robot.parameter_values())."""
        defs = [(s, e.xreplace(values)) for s, e in self.definitions]
        return Derivation(self.robot, defs, self.inertia.xreplace(values), self.rhs.xreplace(values),
                          self.method)

    def expanded(self):
        """I and Re with every intermediate inlined (for small n and for checks)."""
        flat = substitute_all(self.definitions, list(self.inertia) + list(self.rhs))
        N = self.robot.ndof
        return sp.Matrix(N, N, flat[: N * N]), sp.Matrix(flat[N * N:])


@dataclass
class Recursion:
    """Outputs of an O(n) recursion, in terms of the inputs and of named intermediates.

    outputs: N x 1 Matrix in Theta order (robot.coords); definitions: (symbol, expression)
    pairs in dependency order.  pivots (forward dynamics only): named symbols that must be
    > tol * pivot_scales[k] for the result to be valid (the articulated inertia of each
    joint positive definite), in the order they are defined; a scale of 0 means > 0.
    """

    robot: Robot
    definitions: list
    outputs: sp.Matrix
    inputs: list              # the symbols the outputs may read
    method: str
    pivots: list = field(default_factory=list)
    pivot_scales: list = field(default_factory=list)

    def substitute(self, values: dict) -> "Recursion":
        defs = [(s, e.xreplace(values)) for s, e in self.definitions]
        return Recursion(self.robot, defs, self.outputs.xreplace(values), self.inputs, self.method,
                         [p.xreplace(values) for p in self.pivots],
                         [sp.sympify(p).xreplace(values) for p in self.pivot_scales])


# --- the pieces of the recursion, shared by derive (I, Re) and derive_inverse (u) ---------
def _moments(robot: Robot, name: Namer):
    """Moments of the rod (eqs. 9, 12, 16, 17), plus the tip mass m_t at eta = l_i: it moves
    as the rod's material point at the tip, so it only adds to B0, B3 and B7."""
    l = robot.l
    B0, B3, B7, B8 = [], [], [], []
    for i in range(robot.n):
        L, mu = robot.L[i], robot.mu[i]
        mt = robot.tip_mass[i] if robot.payload else 0
        rod = name(mu * L, f"B0_{i + 1}")  # the rod's mass
        B0.append(name(rod + mt, f"B0t_{i + 1}"))
        B3.append(name(rod * (l[i] - L / 2) + mt * l[i], f"B3_{i + 1}"))
        B7.append(name(rod * (l[i] * (l[i] - L) + L**2 / 3) + mt * l[i]**2, f"B7_{i + 1}"))
        B8.append(name.sym_mat(L * robot.J(i), f"B8_{i + 1}"))
    return B0, B3, B7, B8


# Names of the acceleration-dependent intermediates: the velocity parts (derive) or the
# full accelerations with Theta'' in them (derive_inverse).
_VELOCITY_PART = dict(wv="wv", aO="aO", aOp="aOp", aS="aS", S="S", T="T", phi="phi", chi="chi")
_WITH_ACCEL = dict(wv="dw", aO="aA", aOp="aAp", aS="aAS", S="SA", T="TA", phi="phiA", chi="chiA")


def _forward(robot: Robot, name: Namer, At, stem: dict, ddq, ddl):
    """Step 2: forward recursions for w_i, w'_i and a_{O_i} (frame i).  With ddq = ddl = 0
    they give the seed's velocity parts w'_{v,i}, a_{Ov,i}; with Theta'' in, the full
    accelerations.  Gravity enters as the base accelerating by -g (seed section 4)."""
    n, l, dq, dl = robot.n, robot.l, robot.dq, robot.dl
    w, wv, aO = [None] * n, [None] * n, [None] * n
    w[0] = Z * dq[0]
    wv[0] = Z * ddq[0]
    aO[0] = name.vec(At[0] * (-robot.gravity), f"{stem['aO']}1")
    for i in range(1, n):
        r, dr = l[i - 1] * X, dl[i - 1] * X  # eqs. 32-33
        wp = name.vec(At[i] * w[i - 1], f"wp{i + 1}")  # w_{i-1} seen in frame i
        w[i] = name.vec(wp + Z * dq[i], f"w{i + 1}")
        # seed step 2, with ^iR_{i-1}(w x ^{i-1}R_i z) rewritten as (^iR_{i-1} w) x z
        wv[i] = name.vec(At[i] * wv[i - 1] + cross(wp, Z * dq[i]) + Z * ddq[i], f"{stem['wv']}{i + 1}")
        inner = (cross(wv[i - 1], r) + cross(w[i - 1], 2 * dr + cross(w[i - 1], r)) + aO[i - 1]
                 + ddl[i - 1] * X)
        aO[i] = name.vec(At[i] * name.vec(inner, f"{stem['aOp']}{i + 1}"), f"{stem['aO']}{i + 1}")
    return w, wv, aO


def _link_terms(robot: Robot, name: Namer, moments, w, wv, aO, stem: dict, ddl):
    """S_i (eq. 46), the force int mu a_Q, and T_i (eq. 47), its moment about O_i plus the
    cross-section inertia's, in frame i: the velocity parts, or all of it with Theta'' in."""
    B0, B3, B7, B8 = moments
    dl = robot.dl
    S, T = [], []
    for i in range(robot.n):
        wx = name.vec(cross(w[i], X), f"wx{i + 1}")
        # a_O + Coriolis of the slide (+ the slide's own acceleration)
        aS = name.vec(aO[i] + 2 * dl[i] * wx + ddl[i] * X, f"{stem['aS']}{i + 1}")
        S.append(name.vec(B0[i] * aS + B3[i] * (cross(wv[i], X) + cross(w[i], wx)), f"{stem['S']}{i + 1}"))
        # The last term, w x (B8 w), is the gyroscopic part of the cross-section
        # inertia that the seed's eqs. 7, 47 leave out (exact only for isotropic J_i).
        Jw = B8[i] * w[i]
        T.append(name.vec(B3[i] * cross(X, aS)
                          + B7[i] * cross(X, cross(wv[i], X) + cross(w[i], wx))
                          + B8[i] * wv[i] + cross(w[i], Jw), f"{stem['T']}{i + 1}"))
    return S, T


def _backward(robot: Robot, name: Namer, A, S, T, stem: dict):
    """Step 3: the backward recursions phi (eq. 50) and chi (eq. 49), frame j."""
    n, l = robot.n, robot.l
    phi, chi = [None] * n, [None] * n
    phi[n - 1] = ZERO
    chi[n - 1] = T[n - 1]
    for j in range(n - 2, -1, -1):
        phi[j] = name.vec(A[j + 1] * (S[j + 1] + phi[j + 1]), f"{stem['phi']}{j + 1}")
        chi[j] = name.vec(T[j] + cross(l[j] * X, phi[j]) + A[j + 1] * chi[j + 1], f"{stem['chi']}{j + 1}")
    return phi, chi


def derive(robot: Robot, progress: Optional[Callable[[str], None]] = None) -> Derivation:
    """I and Re of the free coordinates of `robot` (Theta as in robot.coords).

    The recursion runs over every link's angle and extension; a fixed one enters as its
    number, with zero rate, and its rows and columns are left out at the end."""
    n = robot.n
    say = progress or (lambda _msg: None)
    name = Namer()
    l = robot.l

    # Step 1: joint rotations A_i = ^{i-1}R_i and their transposes ^iR_{i-1}.
    A = [robot.joint_rotation(i) for i in range(n)]
    At = [a.T for a in A]
    B0, B3, B7, B8 = moments = _moments(robot, name)

    say("forward recursion")
    zero = [0] * n
    w, wv, aO = _forward(robot, name, At, _VELOCITY_PART, zero, zero)
    S, T = _link_terms(robot, name, moments, w, wv, aO, _VELOCITY_PART, zero)

    say("backward recursion")
    phi, chi = _backward(robot, name, A, S, T, _VELOCITY_PART)
    # Re of each (kind, link), kept for the free coordinates only
    rhs = {}
    for j in range(n):
        rhs["q", j] = robot.tau[j] - chi[j][2]                  # eq. 48
        rhs["l", j] = robot.force[j] - phi[j][0] - S[j][0]       # eq. 52

    # Steps 4-5: the inertia sums.  The seed's pairwise sums (eqs. 38-43) are the
    # links beyond max(j, k) seen from O_j: their mass (lambda), first moment
    # (gamma, xi) and rotational inertia about O_j (sigma, psi, U).  We build these
    # once per k about O_k (mb, hb, Tb), from the tip inwards, and carry their action
    # on a unit pseudo-acceleration down to joint j as a force/moment pair.
    say("inertia sums")
    mb, hb, Tb = [None] * n, [None] * n, [None] * n
    own_T = [B7[i] * (sp.eye(3) - X * X.T) + B8[i] for i in range(n)]  # about O_i
    mb[n - 1], hb[n - 1], Tb[n - 1] = B0[n - 1], B3[n - 1] * X, own_T[n - 1]
    for k in range(n - 2, -1, -1):
        R, p = A[k + 1], l[k] * X
        hp = name.vec(R * hb[k + 1], f"hp{k + 1}")
        mb[k] = name(B0[k] + mb[k + 1], f"mb{k + 1}")
        hb[k] = name.vec(B3[k] * X + hp + mb[k + 1] * p, f"hb{k + 1}")
        P, H = skew(p), skew(hp)
        Tb[k] = name.sym_mat(own_T[k] + R * Tb[k + 1] * R.T - P * H - H * P - mb[k + 1] * P * P,
                             f"Tb{k + 1}")

    # Step 6: assembly of I (eq. 44), one pseudo-acceleration column at a time.
    say("assembly of I")
    full = {}  # ((kind, link), (kind, link)) -> entry, both orders

    def carry(f, m, k, tag):
        """Fill rows j <= k of column `tag` from force f and moment m about O_k."""
        rows = []
        for j in range(k, -1, -1):
            if j < k:
                f = name.vec(A[j + 1] * f, f"f{tag}_{j + 1}")
                m = name.vec(A[j + 1] * m + cross(l[j] * X, f), f"m{tag}_{j + 1}")
            rows.append((j, m[2], f[0]))
        return rows

    def put(a, b, value):
        full[a, b] = full[b, a] = value

    for k in range(n):
        # unit q_k'': links >= k turn about z_k through O_k (eqs. 35-36)
        if robot.coord("q", k):
            for j, mz, fx in carry(cross(Z, hb[k]), Tb[k] * Z, k, f"q{k + 1}"):
                put(("q", j), ("q", k), mz)
                put(("l", j), ("q", k), fx)
        # unit l_k'': links >= k slide along x_k (eq. 37)
        if robot.coord("l", k):
            for j, mz, fx in carry(mb[k] * X, cross(hb[k], X), k, f"l{k + 1}"):
                if j < k:
                    put(("q", j), ("l", k), mz)
                put(("l", j), ("l", k), fx)
    keys = [(c.kind, c.link) for c in robot.coords]
    inertia = sp.Matrix(len(keys), len(keys), lambda a, b: full[keys[a], keys[b]])
    return Derivation(robot, name.definitions, inertia, sp.Matrix([rhs[k] for k in keys]))


def derive_inverse(robot: Robot, progress: Optional[Callable[[str], None]] = None) -> Recursion:
    """u = [tau, F] (Theta order) that gives the accelerations robot.ddtheta: O(n).

    The seed's recursions with Theta'' in: w'_i and a_{O_i} are the full accelerations,
    so S_i, T_i are the whole Gibbs derivatives of link i and I Theta'' - Re(u) = 0 reads
    tau_j = chi_j . z (eq. 48) and F_j = (phi_j + S_j) . x (eq. 52)."""
    n = robot.n
    say = progress or (lambda _msg: None)
    name = Namer()
    A = [robot.joint_rotation(i) for i in range(n)]
    At = [a.T for a in A]
    moments = _moments(robot, name)
    say("forward recursion with accelerations")
    w, dw, aA = _forward(robot, name, At, _WITH_ACCEL, robot.ddq, robot.ddl)
    S, T = _link_terms(robot, name, moments, w, dw, aA, _WITH_ACCEL, robot.ddl)
    say("backward recursion")
    phi, chi = _backward(robot, name, A, S, T, _WITH_ACCEL)
    u = {}
    for j in range(n):
        u["q", j] = chi[j][2]
        u["l", j] = phi[j][0] + S[j][0]
    keys = [(c.kind, c.link) for c in robot.coords]
    inputs = robot.sin + robot.cos + robot.l + robot.dtheta + robot.ddtheta + robot.parameters
    return Recursion(robot, name.definitions, sp.Matrix([u[k] for k in keys]),
                     [s for s in inputs if isinstance(s, sp.Symbol)], "gibbs-appell inverse dynamics")
