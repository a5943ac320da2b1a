"""Robot description: the joints in order, their free coordinates, and the parameter table.

One `Robot` drives the whole pipeline (docs/model.md): the derivation reads its symbols,
the C backend its parameter table and coordinate map, the numpy reference its numbers,
`simulate` its stops.  Each link i (1-based in names, 0-based in code) has a joint:
    "RP": q_i and l_i free (the seed's joint),
    "R":  q_i free, the extension fixed at `extension`,
    "P":  l_i free, the angle fixed at `angle`.
Theta holds the free angles in link order, then the free extensions in link order;
u holds the matching torques tau_i and forces F_i.  The physical parameters (the table
PARAMETERS) stay symbols, so one derivation serves any numbers; the twists alpha_i and
the fixed coordinates are numbers known when code is generated.  A Link's numbers follow
the one set of rules of params.check_params (params.link_problem); whether they fit the
real type of the C is params.check_numbers, run when code is generated; angle text is
parsed by angles.py.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Optional

import sympy as sp

from .angles import MAX_ANGLE_TEXT, MIN_ANGLE, angle_text, angle_value, parse_angle, trig_number  # noqa: F401
from .params import (PARAM, PARAMETERS, SEED_GRAVITY, SEED_J, SEED_L, SEED_MU, DescriptionError,  # noqa: F401
                     Entry, Param, Params, link_problem)

MAX_LINKS = 40
JOINTS = ("RP", "R", "P")

@dataclass(frozen=True)
class Coord:
    """Theta[index] is the angle ("q", rad) or extension ("l", m) of link `link`."""

    index: int
    link: int
    kind: str

    @property
    def name(self) -> str:
        return f"{self.kind}{self.link + 1}"

    @property
    def unit(self) -> str:
        return "rad" if self.kind == "q" else "m"

    @property
    def force_name(self) -> str:
        return f"{'tau' if self.kind == 'q' else 'F'}{self.link + 1}"

    @property
    def force_unit(self) -> str:
        return "N m" if self.kind == "q" else "N"


def _sym(name: str) -> sp.Symbol:
    return sp.Symbol(name, real=True)


def _matrix3(J) -> tuple:
    """A 3x3 tuple of floats from a number (isotropic), 6 entries (xx,xy,xz,yy,yz,zz) or 3x3."""
    if isinstance(J, (int, float)):
        return tuple(tuple(float(J) if a == b else 0.0 for b in range(3)) for a in range(3))
    J = list(J)
    if len(J) == 6 and all(isinstance(v, (int, float)) for v in J):
        xx, xy, xz, yy, yz, zz = (float(v) for v in J)
        return ((xx, xy, xz), (xy, yy, yz), (xz, yz, zz))
    if len(J) == 3 and all(len(row) == 3 for row in J):
        return tuple(tuple(float(v) for v in row) for row in J)
    raise DescriptionError("J must be one number, 6 numbers (xx,xy,xz,yy,yz,zz) or a 3x3 matrix")


# --- links and robots --------------------------------------------------------------------
@dataclass(frozen=True)
class Link:
    """One link and its joint.  Numbers in SI units; twist in rad (number or angle text)."""

    joint: str = "RP"
    twist: object = 0
    L: float = SEED_L
    mu: float = SEED_MU
    J: tuple = ((SEED_J, 0.0, 0.0), (0.0, SEED_J, 0.0), (0.0, 0.0, SEED_J))
    tip_mass: float = 0.0
    angle: object = None                 # the fixed q_i of a "P" joint, rad (number or text)
    extension: Optional[float] = None    # the fixed l_i of an "R" joint, m
    angle_stops: Optional[tuple] = None  # (lower, upper) of q_i, rad; None: no stops
    extension_stops: Optional[tuple] = None  # (lower, upper) of l_i, m; default (0, L)

    def __post_init__(self):
        if not isinstance(self.joint, str) or self.joint not in JOINTS:
            raise DescriptionError(f"joint must be one of {', '.join(JOINTS)}, got {self.joint!r}")
        object.__setattr__(self, "joint", str(self.joint))
        object.__setattr__(self, "twist", angle_value(self.twist))
        object.__setattr__(self, "J", _matrix3(self.J))
        for key in ("L", "mu", "tip_mass"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise DescriptionError(f"{key} must be a finite number, got {v!r}")
            object.__setattr__(self, key, float(v))
        if any(not math.isfinite(v) for row in self.J for v in row):
            raise DescriptionError("J must be finite")
        bad = link_problem(self.L, self.mu, self.J, self.tip_mass)  # the rules of params.check_params
        if bad:
            raise DescriptionError(f"{bad[0]} {bad[1]}")
        if self.joint == "P":
            if self.angle is None:
                raise DescriptionError("a P joint needs its fixed angle")
            object.__setattr__(self, "angle", angle_value(self.angle, "angle"))
        elif self.angle is not None:
            raise DescriptionError("angle is only for a P joint")
        if self.joint == "R":
            v = self.extension
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise DescriptionError(f"a R joint needs a finite extension, got {v!r}")
            object.__setattr__(self, "extension", float(v))
        elif self.extension is not None:
            raise DescriptionError("extension is only for a R joint")
        if self.joint == "R" and not 0.0 <= self.extension <= self.L:
            raise DescriptionError(f"extension {self.extension} of an R joint must lie in [0, L = {self.L}]")
        for key in ("angle_stops", "extension_stops"):
            v = getattr(self, key)
            if v is None:
                continue
            try:
                lo, hi = (float(x) for x in v)
            except (TypeError, ValueError):
                raise DescriptionError(f"{key} must be [lower, upper], got {v!r}") from None
            if not (lo < hi) or math.isnan(lo) or math.isnan(hi):
                raise DescriptionError(f"{key} must have lower < upper, got {v!r}")
            object.__setattr__(self, key, (lo, hi))

    @property
    def free(self) -> tuple:
        """The free coordinate kinds of this joint: ("q", "l"), ("q",) or ("l",)."""
        return {"RP": ("q", "l"), "R": ("q",), "P": ("l",)}[self.joint]

    @property
    def stops(self) -> dict:
        """kind -> (lower, upper) of the free coordinates; +-inf where there is none."""
        out = {}
        if "q" in self.free:
            out["q"] = self.angle_stops or (-math.inf, math.inf)
        if "l" in self.free:
            out["l"] = self.extension_stops or (0.0, self.L)
        return out


class Robot:
    """A serial chain of links with their numbers: the one description of the pipeline.

    Robot(3) or Robot(3, alpha=(0, "pi/2", 0)) is the seed's chain with Table 1 numbers;
    Robot(links=[Link(...), ...], gravity=(0, 0, -9.81), name="arm") any other.
    """

    def __init__(self, n=None, alpha=None, *, links=None, gravity=SEED_GRAVITY,
                 name: Optional[str] = None, source: Optional[str] = None,
                 payload: Optional[bool] = None):
        if links is None:
            if isinstance(n, bool) or not isinstance(n, int):
                raise DescriptionError(f"number of links must be an integer, got {n!r}")
            if not 1 <= n <= MAX_LINKS:
                raise DescriptionError(f"number of links must be in 1..{MAX_LINKS}, got {n}")
            alpha = (0,) * n if alpha is None else tuple(alpha)
            if len(alpha) != n:
                raise DescriptionError(f"need {n} twists alpha, got {len(alpha)}")
            links = [Link(twist=a) for a in alpha]
        elif n is not None or alpha is not None:
            raise DescriptionError("give either n (and alpha) or links, not both")
        links = tuple(links)
        if not links:
            raise DescriptionError("a robot needs at least one link")
        if len(links) > MAX_LINKS:
            raise DescriptionError(f"at most {MAX_LINKS} links, got {len(links)}")
        gravity = tuple(float(g) for g in gravity)
        if len(gravity) != 3 or not all(math.isfinite(g) for g in gravity):
            raise DescriptionError(f"gravity must be 3 finite numbers, got {gravity!r}")
        self.links, self.gravity_value = links, gravity
        self.name = name or f"rp{len(links)}"
        self.source = source  # where it came from: a file name, or None for built-ins
        # tip_mass is a field of P_params (and a term of the equations) only for robots
        # that have payloads: the seed's chain keeps its contract and its op count
        self.payload = any(ln.tip_mass for ln in links) if payload is None else bool(payload)
        if not self.payload and any(ln.tip_mass for ln in links):
            raise DescriptionError("a robot with tip masses needs payload=True")
        self.n = len(links)
        self.coords = tuple(Coord(k, i, kind) for k, (i, kind) in enumerate(
            [(i, "q") for i, ln in enumerate(links) if "q" in ln.free]
            + [(i, "l") for i, ln in enumerate(links) if "l" in ln.free]))
        self._coord = {(c.kind, c.link): c for c in self.coords}

    def __repr__(self):
        return f"Robot(name={self.name!r}, joints={self.joints!r})"

    @property
    def seed_chain(self) -> bool:
        """Made by Robot(n, alpha): all RP joints with the seed's numbers."""
        return (self.gravity_value == SEED_GRAVITY
                and all(replace(ln, twist=0) == Link() for ln in self.links))

    @property
    def joints(self) -> tuple:
        return tuple(ln.joint for ln in self.links)

    @property
    def alpha(self) -> tuple:
        return tuple(ln.twist for ln in self.links)

    def alpha_text(self, sep: str = ", ") -> str:
        return sep.join(angle_text(a) for a in self.alpha)

    # --- coordinates: Theta = [free q.., free l..] ----------------------------------------
    @property
    def ndof(self) -> int:
        return len(self.coords)

    def coord(self, kind: str, link: int) -> Optional[Coord]:
        """The coordinate of Theta that is `kind` of `link`, or None if it is fixed."""
        return self._coord.get((kind, link))

    def _per_link(self, stem: str, kind: str, fixed):
        return [_sym(f"{stem}{i + 1}") if (kind, i) in self._coord else fixed(i) for i in range(self.n)]

    def _fixed_angle(self, i):
        return self.links[i].angle

    # Per link: the symbol where the coordinate is free, its number (or 0 rate) where fixed.
    q = property(lambda self: self._per_link("q", "q", self._fixed_angle))          # rad
    l = property(lambda self: self._per_link("l", "l", lambda i: sp.Float(self.links[i].extension, 17)))
    dq = property(lambda self: self._per_link("dq", "q", lambda i: sp.S.Zero))
    dl = property(lambda self: self._per_link("dl", "l", lambda i: sp.S.Zero))
    ddq = property(lambda self: self._per_link("ddq", "q", lambda i: sp.S.Zero))
    ddl = property(lambda self: self._per_link("ddl", "l", lambda i: sp.S.Zero))
    tau = property(lambda self: self._per_link("tau", "q", lambda i: sp.S.Zero))    # N m
    force = property(lambda self: self._per_link("F", "l", lambda i: sp.S.Zero))    # N
    # s_i, c_i stand for sin(q_i), cos(q_i): computed once per state
    sin = property(lambda self: self._per_link("s", "q", lambda i: trig_number(sp.sin, self._fixed_angle(i))))
    cos = property(lambda self: self._per_link("c", "q", lambda i: trig_number(sp.cos, self._fixed_angle(i))))

    def _kind_list(self, qs, ls) -> list:
        return [(qs if c.kind == "q" else ls)[c.link] for c in self.coords]

    @property
    def theta(self):
        return self._kind_list(self.q, self.l)

    @property
    def dtheta(self):
        return self._kind_list(self.dq, self.dl)

    @property
    def ddtheta(self):
        return self._kind_list(self.ddq, self.ddl)

    @property
    def u(self):
        return self._kind_list(self.tau, self.force)

    @property
    def angle_coords(self):
        return [c for c in self.coords if c.kind == "q"]

    @property
    def trig(self):
        """(coordinate, s symbol, c symbol) of each free angle."""
        s, c = self.sin, self.cos
        return [(k, s[k.link], c[k.link]) for k in self.angle_coords]

    def stops(self):
        """(lower, upper) per coordinate of Theta; +-inf where there is none."""
        lo = [self.links[c.link].stops[c.kind][0] for c in self.coords]
        hi = [self.links[c.link].stops[c.kind][1] for c in self.coords]
        return lo, hi

    # --- parameters ---------------------------------------------------------------------
    def entries(self) -> list:
        """Every number of P_params, in struct order, with its symbol and value."""
        out = []
        for prm in self.param_table:
            for link in (range(self.n) if prm.per_link else [None]):
                value = self.gravity_value if link is None else getattr(self.links[link], prm.name)
                for idx in prm.indices():
                    v = value
                    for k in idx:
                        v = v[k]
                    out.append(Entry(prm, link, idx, _sym(prm.symbol_name(link, idx)), float(v)))
        return out

    @property
    def param_table(self) -> tuple:
        """The rows of PARAMETERS that this robot's P_params has."""
        return tuple(p for p in PARAMETERS if p.name != "tip_mass" or self.payload)

    @property
    def parameters(self):
        """Every parameter symbol, in struct order."""
        return [e.symbol for e in self.entries()]

    def parameter_values(self) -> dict:
        """symbol -> number, from the description."""
        return {e.symbol: e.value for e in self.entries()}

    def param_symbol(self, name: str, link: Optional[int] = None, index: tuple = ()) -> sp.Symbol:
        return _sym(PARAM[name].symbol_name(link, index))

    L = property(lambda self: [self.param_symbol("L", i) for i in range(self.n)])
    mu = property(lambda self: [self.param_symbol("mu", i) for i in range(self.n)])
    tip_mass = property(lambda self: [self.param_symbol("tip_mass", i) for i in range(self.n)])

    def J(self, i: int) -> sp.Matrix:
        """Symmetric cross-section inertia per unit length of link i (0-based), frame i."""
        return sp.Matrix(3, 3, lambda a, b: self.param_symbol("J", i, (min(a, b), max(a, b))))

    @property
    def gravity(self) -> sp.Matrix:
        return sp.Matrix([self.param_symbol("gravity", None, (a,)) for a in range(3)])

    def params(self):
        """The description's numbers as a numpy Params."""
        return Params.from_robot(self)

    # --- geometry ----------------------------------------------------------------------
    def joint_rotation(self, i: int, c=None, s=None) -> sp.Matrix:
        """A_i = ^{i-1}R_i = Rx(alpha_i) Rz(q_i) (0-based i), in the symbols c_i, s_i."""
        c = self.cos[i] if c is None else c
        s = self.sin[i] if s is None else s
        ca, sa = trig_number(sp.cos, self.alpha[i]), trig_number(sp.sin, self.alpha[i])
        rz = sp.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        rx = sp.Matrix([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
        return rx * rz
