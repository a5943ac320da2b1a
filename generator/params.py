"""The parameter table and the numbers of a robot.

PARAMETERS is the one list of P_params' fields: the symbols, the C struct and its reads,
P_default_params, the cffi getters and setters, the CSV columns and the simulate options
are all generated from it.  Params holds one robot's numbers as numpy arrays.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
import sympy as sp

# Seed, section 7, Table 1.
SEED_L = 1.0
SEED_MU = 2.0
SEED_J = 0.0008
SEED_GRAVITY = (0.0, -10.0, 0.0)

_AXES = "xyz"
_J_INDEX = {(0, 0): "xx", (0, 1): "xy", (0, 2): "xz", (1, 1): "yy", (1, 2): "yz", (2, 2): "zz"}


# --- the parameter table -----------------------------------------------------------------
@dataclass(frozen=True)
class Param:
    """One field of P_params.  shape () is a scalar, (3,) a vector, (3, 3) a symmetric
    matrix of which only the upper triangle is read."""

    name: str        # C field, Params attribute, TOML key
    per_link: bool
    shape: tuple
    unit: str
    meaning: str
    stem: str        # symbol stem: L -> L1, J -> J1xx, gravity -> gx

    def indices(self):
        """The entries that are read, as index tuples within one link (or the global)."""
        if self.shape == ():
            return [()]
        if self.shape == (3,):
            return [(a,) for a in range(3)]
        return [(a, b) for a in range(3) for b in range(a, 3)]

    def symbol_name(self, link: Optional[int], index: tuple) -> str:
        link_text = "" if link is None else str(link + 1)
        if self.shape == ():
            return f"{self.stem}{link_text}"
        if self.shape == (3,):
            return f"{self.stem}{link_text}{_AXES[index[0]]}"
        return f"{self.stem}{link_text}{_J_INDEX[index]}"


# The order of the P_params struct: the seed's contract first, new fields after it.
PARAMETERS = (
    Param("gravity", False, (3,), "m/s^2", "gravity in the base frame", "g"),
    Param("L", True, (), "m", "total length of link i", "L"),
    Param("mu", True, (), "kg/m", "mass per unit length of link i", "mu"),
    Param("J", True, (3, 3), "kg m", "cross-section inertia per unit length of link i, frame i", "J"),
    Param("tip_mass", True, (), "kg", "point mass at the tip O_{i+1} of link i (a payload)", "mt"),
)
PARAM = {p.name: p for p in PARAMETERS}


@dataclass(frozen=True)
class Entry:
    """One number of P_params: parameter, link (None for a global), index, symbol, value."""

    param: Param
    link: Optional[int]
    index: tuple
    symbol: sp.Symbol
    value: float



@dataclass
class Params:
    """The numbers of a robot, SI units: the fields of PARAMETERS (description.py) by name,
    L (n,), mu (n,), J (n, 3, 3), gravity (3,), tip_mass (n,), and its fixed geometry:
    alpha (n,), joints ("RP" | "R" | "P" per link), angle / extension (n,): the fixed
    coordinates of P / R joints (ignored elsewhere).  Theta holds the free coordinates,
    as description.Robot orders them."""

    L: np.ndarray
    mu: np.ndarray
    J: np.ndarray
    gravity: np.ndarray
    alpha: np.ndarray
    tip_mass: np.ndarray = None
    joints: tuple = None
    angle: np.ndarray = None
    extension: np.ndarray = None

    def __post_init__(self):
        n = len(self.L)
        self.L, self.mu = np.asarray(self.L, float), np.asarray(self.mu, float)
        self.J, self.gravity = np.asarray(self.J, float), np.asarray(self.gravity, float)
        self.alpha = np.zeros(n) if self.alpha is None else np.asarray(self.alpha, float)
        self.tip_mass = np.zeros(n) if self.tip_mass is None else np.asarray(self.tip_mass, float)
        self.joints = ("RP",) * n if self.joints is None else tuple(self.joints)
        self.angle = np.zeros(n) if self.angle is None else np.asarray(self.angle, float)
        self.extension = np.zeros(n) if self.extension is None else np.asarray(self.extension, float)

    @classmethod
    def seed(cls, n: int, alpha=None) -> "Params":
        return cls(np.full(n, SEED_L), np.full(n, SEED_MU), np.tile(np.eye(3) * SEED_J, (n, 1, 1)),
                   np.array(SEED_GRAVITY), np.zeros(n) if alpha is None else np.asarray(alpha, float))

    @classmethod
    def from_robot(cls, robot) -> "Params":
        links = robot.links
        return cls(np.array([ln.L for ln in links]), np.array([ln.mu for ln in links]),
                   np.array([ln.J for ln in links]), np.array(robot.gravity_value),
                   np.array([float(ln.twist) for ln in links]), np.array([ln.tip_mass for ln in links]),
                   robot.joints, np.array([float(ln.angle or 0) for ln in links]),
                   np.array([ln.extension or 0.0 for ln in links]))

    def value(self, entry) -> float:
        """The number for one description.Entry (a symbol of the equations)."""
        v = getattr(self, entry.param.name)
        v = v if entry.link is None else v[entry.link]
        for k in entry.index:
            v = v[k]
        return float(v)

    @property
    def n(self) -> int:
        return len(self.L)

    @property
    def free(self) -> np.ndarray:
        """Indices of Theta's coordinates in the full layout [q_1..q_n, l_1..l_n]."""
        n = self.n
        return np.array([i for i in range(n) if self.joints[i] != "P"]
                        + [n + i for i in range(n) if self.joints[i] != "R"], int)

    @property
    def ndof(self) -> int:
        return len(self.free)

    def full(self, theta, rates: bool = False):
        """Free Theta (B, N) -> (B, 2n): fixed coordinates at their values (rates: 0)."""
        theta = np.atleast_2d(np.asarray(theta, float))
        out = np.zeros((theta.shape[0], 2 * self.n))
        if not rates:
            out[:] = np.r_[self.angle, self.extension]
        out[:, self.free] = theta
        return out
