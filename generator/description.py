"""Robot description: n revolute-prismatic links and their symbols (../shared/MODEL.md).

Theta = [q_1..q_n, l_1..l_n]; u = [tau_1..tau_n, F_1..F_n].  The physical parameters
(L_i, mu_i, J_i, gravity) stay symbols so that one derivation serves every robot of that
shape; the twists alpha_i are fixed numbers, known at generation time.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field

import sympy as sp

MAX_LINKS = 40

# Seed, section 7, Table 1.
SEED_L = 1.0
SEED_MU = 2.0
SEED_J = 0.0008
SEED_GRAVITY = (0.0, -10.0, 0.0)

J_ENTRIES = ("xx", "xy", "xz", "yy", "yz", "zz")
_J_INDEX = {(0, 0): "xx", (0, 1): "xy", (0, 2): "xz", (1, 1): "yy", (1, 2): "yz", (2, 2): "zz"}


class DescriptionError(ValueError):
    """A robot description that makes no sense (bad n, twist, parameter)."""


_NUMBER = r"(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?"
_ANGLE = re.compile(rf"\s*([+-])?\s*(?:({_NUMBER})\s*(?:/\s*({_NUMBER}))?"
                    rf"|(?:({_NUMBER})\s*\*?\s*)?pi\s*(?:/\s*({_NUMBER}))?)\s*\Z")


def parse_angle(text: str) -> sp.Expr:
    """'0.3', '3/4', '-pi/2', '2*pi/3', '1e-3' -> an exact or float angle; never evaluates code."""
    m = _ANGLE.match(text)
    if not m:
        raise DescriptionError(f"twist alpha {text!r} is not a number such as 0.3, pi/2 or -2*pi/3")
    sign, num, den, coef, pi_den = m.groups()

    def exact(t):
        return sp.Rational(t) if re.fullmatch(r"\d+", t) else sp.Float(t, 30)

    v = exact(num) if num else (exact(coef) if coef else sp.Integer(1)) * sp.pi
    den = den or pi_den
    if den:
        if float(den) == 0:
            raise DescriptionError(f"twist alpha {text!r} divides by zero")
        v = v / exact(den)
    return -v if sign == "-" else v


def _sym(name: str) -> sp.Symbol:
    return sp.Symbol(name, real=True)


@dataclass(frozen=True)
class Robot:
    """A serial chain of n revolute-prismatic links.

    alpha: fixed twist of each joint about x_{i-1}, radians (sympy-able: 0, pi/2, 0.3).
    """

    n: int
    alpha: tuple = field(default=None)

    def __post_init__(self):
        if isinstance(self.n, bool) or not isinstance(self.n, int):
            raise DescriptionError(f"number of links must be an integer, got {self.n!r}")
        if not 1 <= self.n <= MAX_LINKS:
            raise DescriptionError(f"number of links must be in 1..{MAX_LINKS}, got {self.n}")
        alpha = self.alpha if self.alpha is not None else (0,) * self.n
        if len(alpha) != self.n:
            raise DescriptionError(f"need {self.n} twists alpha, got {len(alpha)}")
        parsed = []
        for a in alpha:
            v = parse_angle(a) if isinstance(a, str) else sp.sympify(a)
            if not isinstance(v, sp.Expr) or v.free_symbols or not v.is_real or not v.is_finite:
                raise DescriptionError(f"twist alpha {a!r} is not a finite real number")
            parsed.append(v)
        object.__setattr__(self, "alpha", tuple(parsed))

    def alpha_text(self, sep: str = ", ") -> str:
        """The twists as short text: 0, pi/2, 0.3 (floats in their shortest exact form)."""
        return sep.join(repr(float(a)) if isinstance(a, sp.Float) else str(a) for a in self.alpha)

    # --- coordinates -----------------------------------------------------------------
    @property
    def ndof(self) -> int:
        return 2 * self.n

    def _per_link(self, stem: str):
        return [_sym(f"{stem}{i}") for i in range(1, self.n + 1)]

    q = property(lambda self: self._per_link("q"))          # joint angles, rad
    l = property(lambda self: self._per_link("l"))          # extensions, m
    dq = property(lambda self: self._per_link("dq"))
    dl = property(lambda self: self._per_link("dl"))
    tau = property(lambda self: self._per_link("tau"))      # joint torques, N m
    force = property(lambda self: self._per_link("F"))      # joint forces, N
    sin = property(lambda self: self._per_link("s"))        # s_i stands for sin(q_i): computed once
    cos = property(lambda self: self._per_link("c"))

    @property
    def theta(self):
        return self.q + self.l

    @property
    def dtheta(self):
        return self.dq + self.dl

    @property
    def u(self):
        return self.tau + self.force

    # --- parameters ------------------------------------------------------------------
    L = property(lambda self: self._per_link("L"))          # total link lengths, m
    mu = property(lambda self: self._per_link("mu"))        # mass per unit length, kg/m

    def J(self, i: int) -> sp.Matrix:
        """Symmetric cross-section inertia per unit length of link i (0-based), frame i."""
        return sp.Matrix(3, 3, lambda a, b: _sym(f"J{i + 1}{_J_INDEX[(min(a, b), max(a, b))]}"))

    @property
    def gravity(self) -> sp.Matrix:
        return sp.Matrix([_sym("gx"), _sym("gy"), _sym("gz")])

    # --- geometry --------------------------------------------------------------------
    def joint_rotation(self, i: int, c=None, s=None) -> sp.Matrix:
        """A_i = ^{i-1}R_i = Rx(alpha_i) Rz(q_i) (0-based i), in the symbols c_i, s_i."""
        c = self.cos[i] if c is None else c
        s = self.sin[i] if s is None else s
        ca, sa = sp.cos(self.alpha[i]), sp.sin(self.alpha[i])
        rz = sp.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        rx = sp.Matrix([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
        return rx * rz

    def parameter_values(self, L=None, mu=None, J=None, gravity=None) -> dict:
        """Numbers for the parameter symbols; defaults are the seed's Table 1."""
        n = self.n
        L = [SEED_L] * n if L is None else list(L)
        mu = [SEED_MU] * n if mu is None else list(mu)
        if J is None:
            J = [[[SEED_J if a == b else 0.0 for b in range(3)] for a in range(3)]] * n
        gravity = SEED_GRAVITY if gravity is None else tuple(gravity)
        values = {}
        for i in range(n):
            values[self.L[i]] = L[i]
            values[self.mu[i]] = mu[i]
            Ji = self.J(i)
            for a in range(3):
                for b in range(a, 3):
                    values[Ji[a, b]] = J[i][a][b]
        values.update(zip(self.gravity, gravity))
        return values

    @property
    def parameters(self):
        """Every parameter symbol, in a fixed order."""
        out = list(self.L) + list(self.mu)
        for i in range(self.n):
            Ji = self.J(i)
            out += [Ji[a, b] for a in range(3) for b in range(a, 3)]
        return out + list(self.gravity)
