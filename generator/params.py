"""The parameter table, the numbers of a robot, and the one validation of those numbers.

PARAMETERS is the one list of P_params' fields: the symbols, the C struct and its reads,
P_default_params, the cffi getters and setters, the CSV columns and the simulate options
are all generated from it.  Params holds one robot's numbers as numpy arrays.

check_params is the one set of rules for these numbers, whoever gives them: a robot file
(through Link, and check_numbers before code is written), the options of gen-rp simulate,
and the Python API (ffi.Model.params).  check_numbers adds the other numbers that are
written into the C (fixed extensions, stops).  Rules:
  - L > 0; mu, tip_mass >= 0; J symmetric positive semi-definite; all finite;
  - each number fits the real type it is written or stored in: finite there, and, where
    it is written as a literal (a description), zero or a normal number of the type
    (float: 1.2e-38 .. 3.4e38, double: 2.2e-308 .. 1.8e308), never flushed to zero;
  - the magnitudes the generated code forms from them fit too (see _magnitudes);
  - a massless rod (mu = 0, even with J = 0 and no tip mass) is allowed everywhere:
    whether I(Theta) is positive definite depends on the state (a massless link 1 with
    J_1 > 0 under a massive link 2 gives I singular only where q_2 = 0), so the generated
    code checks it on every call (P_ERR_NOT_SPD) and simulate reports it with t.
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from typing import Optional

import numpy as np
import sympy as sp

class DescriptionError(ValueError):
    """A robot description that makes no sense (bad n, twist, parameter, file)."""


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


# --- the one validation -----------------------------------------------------------------
# The largest finite and the smallest normal number of each real type.
REAL_RANGE = {"double": (sys.float_info.max, sys.float_info.min),
              "float": (float(np.finfo(np.float32).max), float(np.finfo(np.float32).tiny))}
_SIGN_RULES = {"L": (lambda v: v > 0, "must be positive"), "mu": (lambda v: v >= 0, "must not be negative"),
               "tip_mass": (lambda v: v >= 0, "must not be negative")}


def real_range(real: str) -> tuple:
    if real not in REAL_RANGE:
        raise ValueError(f"real type must be one of {', '.join(REAL_RANGE)}, got {real!r}")
    return REAL_RANGE[real]


def link_problem(L, mu, J, tip_mass=0.0) -> Optional[tuple]:
    """The first broken rule of one link's numbers as (key, text), or None.  Non-finite
    numbers are not judged here (check_params refuses them, or leaves them to the C)."""
    for key, v in (("L", L), ("mu", mu), ("tip_mass", tip_mass)):
        ok, text = _SIGN_RULES[key]
        if math.isfinite(v) and not ok(v):
            return key, f"{text}, got {v:g}"
    J = np.asarray(J, float)
    if not np.isfinite(J).all():
        return None
    if np.abs(J - J.T).max() > 1e-12 * max(1.0, np.abs(J).max()):
        return "J", "must be symmetric"
    if np.linalg.eigvalsh(J).min() < -1e-12 * max(1.0, np.abs(J).max()):
        return "J", "must be positive semi-definite (a cross-section inertia)"
    return None


def _label(where: str, name: str, link: Optional[int], index: tuple = ()) -> str:
    """How a message names a number: a robot file (or robot), a simulate option, the API."""
    prm = PARAM.get(name)
    if where.startswith("column:") and prm is not None:  # a row of a batch file: its column
        idx = [index] if index or prm.shape == () else [prm.indices()[0], prm.indices()[-1]]
        return f"{where[7:]}, column " + "..".join(prm.symbol_name(link, i) for i in idx)
    entry = ""
    if index and prm is not None:
        entry = prm.symbol_name(None, index)[len(prm.stem):]  # xy, z
    if where == "options":
        inside = ", ".join(x for x in (f"link {link + 1}" if link is not None else "", entry and f"entry {entry}") if x)
        return f"--{name.replace('_', '-')}" + (f" ({inside})" if inside else "")
    if where == "params":
        return f"params.{name}" + ("" if link is None else f"[{link}]") + "".join(f"[{k}]" for k in index)
    at = f"{where}: " + ("" if link is None else f"link {link + 1}: ")
    return at + name + (f" {entry}" if entry else "")


def _fit(v: float, real: str, stored: bool) -> Optional[str]:
    """Why v does not fit `real`, or None.  Literals: zero or normal; stored: not inf, not 0."""
    big, tiny = real_range(real)
    if abs(v) > big:
        return f"= {v!r} overflows a {real} (the largest is {big:.3g})"
    if stored:
        if v != 0 and float(np.float32(v) if real == "float" else v) == 0:
            return f"= {v!r} would be stored as 0 in a {real}"
    elif 0 < abs(v) < tiny:
        return (f"= {v!r} is below the smallest normal {real} ({tiny:.3g}): it would be flushed "
                "to zero; write 0 or a larger number")
    return None


def check_params(values, robot=None, *, real: str = "double", where: str = "robot",
                 stored: bool = False) -> None:
    """Every rule of the module docstring on `values` (a Params, or anything with the
    fields of PARAMETERS as arrays: L (n,), mu (n,), J (n, 3, 3), gravity (3,), tip_mass (n,)).

    robot: gives the fields that P_params has (tip_mass only with payloads); where: how a
    message names a number: "options" (--mu (link 2)), "params" (params.mu[1]), else a
    robot file or name ("arm.toml: link 2: mu"), "column:TEXT" a row of a batch file
    ("TEXT, column mu2").  stored: the numbers go into a P_params
    struct, not into the C as literals (the Python API): a non-finite number is left for
    the C's own check (P_ERR_NONFINITE), and subnormal numbers are kept.
    Raises DescriptionError, one line, naming the number and the rule."""
    names = [p.name for p in (robot.param_table if robot is not None else PARAMETERS)]
    arrays = {name: np.asarray(getattr(values, name), float) for name in names}
    n = len(arrays["L"])
    finite = all(np.isfinite(a).all() for a in arrays.values())
    for name in names:
        prm, a = PARAM[name], arrays[name]
        for link in (range(n) if prm.per_link else [None]):
            for idx in prm.indices():
                v = float(a[(link,) + idx] if link is not None else a[idx])
                if not math.isfinite(v):
                    if stored:
                        continue
                    raise DescriptionError(f"{_label(where, name, link, idx)} must be a finite number, got {v!r}")
                why = _fit(v, real, stored)
                if why:
                    raise DescriptionError(f"{_label(where, name, link, idx)} {why}")
    for link in range(n):
        tip = float(arrays["tip_mass"][link]) if "tip_mass" in arrays else 0.0
        bad = link_problem(float(arrays["L"][link]), float(arrays["mu"][link]), arrays["J"][link], tip)
        if bad:
            raise DescriptionError(f"{_label(where, bad[0], link)} {bad[1]}")
    if finite:
        _magnitudes(arrays, real, where)


def _log10(x: float) -> float:
    return -math.inf if x == 0 else math.log10(abs(x))


def _lsum(logs) -> float:
    """log10 of a sum of positive numbers given by their log10s (no overflow on the way)."""
    logs = list(logs)
    top = max(logs)
    return top if top == -math.inf else top + math.log10(sum(10 ** (x - top) for x in logs))


def _magnitudes(a: dict, real: str, where: str) -> None:
    """The products the generated code forms must fit `real` as well as the numbers.

    Bounds, computed in log10 so that nothing overflows here: the reach R = sum L_i, the
    masses m_i = mu_i L_i + tip_mass_i and M = sum m_i, the inertia scale
    S = sum_i (m_i R^2 + mu_i L_i^3 + |J_i| L_i) (kg m^2, at least every entry of I) and the
    torque scale M |g| R.  The O(n) forward dynamics multiplies an inertia by a mass in its
    2x2 pivot determinants (D_qq D_ll - D_ql^2), so S M must be finite and, unless it is 0,
    normal; M |g| R must be finite.  Measured against the C (tests/test_params.py, a
    3-link chain with tip masses, each parameter scaled by powers of ten): the first power
    refused / the first where the C fails is, in float, mu 19/20, L 9/10, J 38/38,
    tip_mass 19/20, g 38/38; in double mu 154/155, L 77/77, J 307/308, tip_mass 154/155,
    g 307/308.  Downwards only the certain underflows are refused (in float L = 1e-36 is;
    1e-35 passes here and fails in the C, which reports it: P_ERR_NONFINITE)."""
    big, tiny = real_range(real)
    n = len(a["L"])
    L, mu = [_log10(x) for x in a["L"]], [_log10(x) for x in a["mu"]]
    tip = [_log10(x) for x in a.get("tip_mass", np.zeros(n))]
    J = [_log10(np.abs(x).max()) for x in a["J"]]
    R = _lsum(L)
    m = [_lsum([mu[i] + L[i], tip[i]]) for i in range(n)]
    S_i = [_lsum([m[i] + 2 * R, mu[i] + 3 * L[i], J[i] + L[i]]) for i in range(n)]
    M = _lsum(m)
    SM, G = _lsum(S_i) + M, M + _log10(np.abs(a["gravity"]).max()) + R
    k = int(np.argmax(S_i))
    if SM > math.log10(big) or (SM != -math.inf and SM < math.log10(tiny)):
        way = "overflows" if SM > 0 else "underflows"
        raise DescriptionError(
            f"{_culprit(a, k, where)}: the inertia scale times the mass of the chain, about "
            f"1e{SM:+.0f} kg^2 m^2, {way} a {real} (range {tiny:.3g} .. {big:.3g}); the pivots of "
            "the forward dynamics would be inf or 0: give the robot other units or numbers")
    if G > math.log10(big):
        raise DescriptionError(
            f"{_label(where, 'gravity', None)}: the gravity torque scale M |g| R, about 1e{G:+.0f} N m, "
            f"overflows a {real} (the largest is {big:.3g})")


def _culprit(a: dict, k: int, where: str) -> str:
    """The number of link k that is farthest from 1 in size: mu = 1e+300, say."""
    keys = [key for key in ("mu", "L", "tip_mass", "J") if key in a]
    size = {key: (abs(_log10(np.abs(a[key][k]).max())) if np.abs(a[key][k]).max() else -1) for key in keys}
    key = max(keys, key=lambda x: size[x])
    v = float(np.abs(a[key][k]).max())
    return f"{_label(where, key, k)} = {v!r}" + (" (largest entry)" if key == "J" else "")


def check_numbers(robot, real: str = "double") -> None:
    """Every number a description writes into the C of real type `real`: the parameters
    (check_params) and the fixed extensions and finite stops (literals too).  The file,
    link and key are named; raises DescriptionError."""
    where = robot.source or f"robot {robot.name}"
    check_params(Params.from_robot(robot), robot, real=real, where=where)
    for i, ln in enumerate(robot.links):
        extra = [("extension", ln.extension)] if ln.extension is not None else []
        for key in ("angle_stops", "extension_stops"):
            extra += [(key, v) for v in (getattr(ln, key) or ()) if math.isfinite(v)]
        for key, v in extra:
            why = _fit(float(v), real, stored=False)
            if why:
                raise DescriptionError(f"{_label(where, key, i)} {why}")
