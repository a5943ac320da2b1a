"""Compile generated C with cffi and call it with numpy arrays (tests, benches, simulate).

    model = load(3)                      # generates rp3 into a cache, builds, loads
    model = load(Robot(3, alpha), Options(real="float", sim=True))
    model.params = Params.seed(3)
    I = model.mass_matrix(theta)         # (N, N), or (B, N, N) for theta of shape (B, N)

Every entry takes (robot, options): load(robot, options, out_dir=), build(c_dir, robot,
options), Model(module, robot, options, header).
"""
from __future__ import annotations

import enum
import re
from pathlib import Path
from typing import Optional

import numpy as np

from .description import Robot
from .params import Params, check_params
from . import status
from .options import Options
from .ffi_derivatives import DerivativesMixin
from .source_cache import sources
from .ffi_kinematics import KinematicsMethods
from .ffi_batch import BatchMethods

from .ffi_build import CFLAGS, BuildError, _one_line, build, cache_dir  # noqa: F401  (public names)


def status_codes(header: str, prefix: str):
    """The return codes a header's text defines (P.h, and P_sim.h after it), as an IntEnum:
    what the header says, to compare with the table (status.codes)."""
    return enum.IntEnum(f"{prefix}_status", list(status.from_header(header, prefix).items()))


def _shape(shape) -> str:
    return "(" + ", ".join(map(str, shape)) + ("," if len(shape) == 1 else "") + ")"


class Model(KinematicsMethods, DerivativesMixin, BatchMethods):
    """The generated functions of one robot, over numpy arrays (the kinematic ones in
    ffi_kinematics.py, the derivatives in ffi_derivatives.py).

    Every array is checked against the model before C sees it: theta, dtheta, u are (N,)
    or (B, N) and share one shape; real numbers only (bool, complex, object refused);
    any strides. A wrong one raises ValueError naming the argument, its shape and the
    expected one. Status: the return codes of P.h (and P_sim.h) as an IntEnum (Status.OK,
    ...), from the table in status.py; a header given must define the same codes."""

    def __init__(self, module, robot: Robot, options: Optional[Options] = None,
                 header: Optional[str] = None):
        options = Options.given(options)
        prefix, real = options.prefix_for(robot), options.real
        self.ffi, self.lib = module.ffi, module.lib
        self.robot, self.options = robot, options
        self.n, self.N, self.prefix, self.real = robot.n, robot.ndof, prefix, real
        self.dtype = np.dtype(np.float64 if real == "double" else np.float32)
        self.Status = status.enum_for(prefix, options.sim)
        if header is not None:
            have = status.from_header(header, prefix)
            if have != {s.name: int(s) for s in self.Status}:
                raise ValueError(f"the headers of {prefix} define the return codes {have}, not "
                                 "those of this gen-rp (status.py): regenerate them")
        self._p = self.ffi.new(f"{prefix}_params *")
        getattr(self.lib, f"{prefix}_default_params")(self._p)
        # None for a function that Options.functions left out
        self._mass = getattr(self.lib, f"{prefix}_mass_matrix", None)
        self._rhs = getattr(self.lib, f"{prefix}_rhs", None)
        self._dyn = getattr(self.lib, f"{prefix}_dynamics", None)

    @property
    def params(self) -> Params:
        """The numbers in the C struct, with the description's geometry (twists, joints)."""
        p = Params.from_robot(self.robot)
        for prm in self.robot.param_table:
            field = getattr(self._p, prm.name)
            shape = ((self.n,) if prm.per_link else ()) + prm.shape
            setattr(p, prm.name, np.array(self.ffi.unpack(self.ffi.cast(
                f"{self.prefix}_real *", self.ffi.addressof(field)), int(np.prod(shape)))).reshape(shape))
        return p

    @params.setter
    def params(self, value: Params):
        """Every field of the parameter table, of its shape (L (n,), J (n, 3, 3), gravity (3,), ...);
        all are checked before any is copied."""
        flats = []
        for prm in self.robot.param_table:
            shape = ((self.n,) if prm.per_link else ()) + prm.shape
            flats.append((prm, self._real(prm.name, getattr(value, prm.name, None), shape).ravel()))
        check_params(value, self.robot, real=self.real, where="params", stored=True)  # the one validation
        for prm, flat in flats:
            dst = self.ffi.cast(f"{self.prefix}_real *", self.ffi.addressof(getattr(self._p, prm.name)))
            for k, v in enumerate(flat):
                dst[k] = float(v)

    @property
    def c_params(self):
        return self._p

    # --- argument checks --------------------------------------------------------------
    @staticmethod
    def _real(name, x, shape=None):
        """x as a numpy array of real numbers (of `shape` if given), else ValueError."""
        if x is None:
            raise ValueError(f"{name} is missing")
        try:
            a = np.asarray(x)
        except (ValueError, TypeError) as exc:  # ragged lists
            raise ValueError(f"{name} is not an array of numbers: {_one_line(exc)}") from None
        if a.dtype.kind not in "iuf":
            raise ValueError(f"{name} has dtype {a.dtype}; expected real numbers (float or int)")
        if shape is not None and a.shape != tuple(shape):
            raise ValueError(f"{name} has shape {_shape(a.shape)}; expected {_shape(shape)}")
        return a

    def _inputs(self, **arrays):
        """Private C-contiguous copies of the model's dtype, all of theta's shape: (N,) or (B, N)."""
        N, out = self.N, []
        first, shape = None, None
        for name, x in arrays.items():
            a = self._real(name, x)
            if first is None:
                if not (a.ndim in (1, 2) and a.shape[-1] == N):
                    raise ValueError(f"{name} has shape {_shape(a.shape)}; expected ({N},) or (B, {N}) "
                                     f"for {self.prefix} ({N} coordinates)")
                first, shape = name, a.shape
            elif a.shape != shape:
                raise ValueError(f"{name} has shape {_shape(a.shape)}; expected {_shape(shape)} like {first}")
            out.append(np.array(np.atleast_2d(a), dtype=self.dtype, order="C", copy=True))
        return out

    def _out(self, out, shape, what="out", like=" like theta"):
        """out= : a writable array of the model's dtype and `shape` (what: its name)."""
        if not isinstance(out, np.ndarray):
            raise ValueError(f"{what} must be a numpy array, got {type(out).__name__}")
        if out.dtype != self.dtype:
            raise ValueError(f"{what} has dtype {out.dtype}; expected {self.dtype} ({self.real} model)")
        if out.shape != shape:
            raise ValueError(f"{what} has shape {_shape(out.shape)}; expected {_shape(shape)}{like}")
        if not out.flags.writeable:
            raise ValueError(f"{what} is read-only")
        return out

    def _ptr(self, a):
        return self.ffi.cast(f"{self.prefix}_real *", a.ctypes.data)

    def _require(self, fn, name):
        if fn is None:
            raise ValueError(f"{self.prefix}_{name} was not generated (see --functions)")

    def _status(self, code):
        """The code as a member of Status where the table names it, else the plain int."""
        try:
            return self.Status(code)
        except (TypeError, ValueError):
            return int(code)

    # --- the generated functions ------------------------------------------------------
    def mass_matrix(self, theta):
        """I(theta): (N, N) for theta (N,), (B, N, N) for theta (B, N)."""
        self._require(self._mass, "mass_matrix")
        (th,) = self._inputs(theta=theta)
        out = np.zeros((th.shape[0], self.N * self.N), self.dtype)
        for k in range(th.shape[0]):
            self._mass(self._p, self._ptr(th[k]), self._ptr(out[k]))
        out = out.reshape(-1, self.N, self.N)
        return out[0] if np.ndim(theta) == 1 else out

    def rhs(self, theta, dtheta, u):
        """Re(theta, dtheta, u), of theta's shape."""
        self._require(self._rhs, "rhs")
        th, dth, uu = self._inputs(theta=theta, dtheta=dtheta, u=u)
        out = np.zeros((th.shape[0], self.N), self.dtype)
        for k in range(th.shape[0]):
            self._rhs(self._p, self._ptr(th[k]), self._ptr(dth[k]), self._ptr(uu[k]), self._ptr(out[k]))
        return out[0] if np.ndim(theta) == 1 else out

    def dynamics(self, theta, dtheta, u):
        """(I, Re) from the fused P_dynamics."""
        self._require(self._dyn, "dynamics")
        th, dth, uu = self._inputs(theta=theta, dtheta=dtheta, u=u)
        I = np.zeros((th.shape[0], self.N * self.N), self.dtype)
        Re = np.zeros((th.shape[0], self.N), self.dtype)
        batched = self._batch("dynamics", np.ndim(theta) == 2, (th, dth, uu), (I, Re)) is not None
        for k in range(0 if batched else th.shape[0]):
            self._dyn(self._p, self._ptr(th[k]), self._ptr(dth[k]), self._ptr(uu[k]), self._ptr(I[k]),
                      self._ptr(Re[k]))
        I = I.reshape(-1, self.N, self.N)
        return (I[0], Re[0]) if np.ndim(theta) == 1 else (I, Re)

    def simulate(self, x, u, dt: float, steps: int, lock=None, trace: bool = True,
                 lower=None, upper=None):
        """Advance x = [theta, dtheta] (2N,) by `steps` RK4 steps of dt in C (P_simulate).

        u: (N,) or one value for all.  lower, upper: stops per coordinate of Theta, (N,) or
        one value (np.inf: none); None: those of P_sim_default_stops.  lock: (N,) of
        -1/0/+1, held at lower/free/held at upper.  Shapes and types are checked first
        (ValueError naming the argument); x itself is not changed.
        Returns (status, trace (steps, 2N) or None, x, lock (N,), stats dict); on a
        failure status the trace has stats["steps"] valid rows, x is the last good state."""
        N, real = self.N, f"{self.prefix}_real"
        xs = np.array(self._real("x", x, (2 * N,)), dtype=self.dtype, order="C", copy=True)
        uu = np.array(self._per_coordinate("u", u), dtype=self.dtype, order="C", copy=True)
        # Values (dt > 0, steps >= 0, lock entries -1/0/+1 on their stops) are P_simulate's
        # to refuse (P_SIM_ERR_ARGS); here only what could reach memory or cffi wrongly.
        if isinstance(dt, (bool, np.bool_)) or not isinstance(dt, (int, float, np.integer, np.floating)):
            raise ValueError(f"dt must be a number of seconds, got {dt!r}")
        long_max = 2 ** (8 * self.ffi.sizeof("long") - 1) - 1
        if isinstance(steps, (bool, np.bool_)) or not isinstance(steps, (int, np.integer)) \
                or not -long_max <= steps <= long_max:
            raise ValueError(f"steps must be a whole number within a C long, got {steps!r}")
        if lock is None:
            locks = [0] * N
        else:
            lk = self._real("lock", lock, (N,))
            if lk.dtype.kind == "f" or (lk.size and not (np.abs(lk) <= 2 ** 31 - 1).all()):
                raise ValueError(f"lock must hold integers (-1, 0 or 1), got {lk.tolist()}")
            locks = [int(v) for v in lk]
        bounds = {name: None if v is None else self._per_coordinate(name, v)
                  for name, v in (("lower", lower), ("upper", upper))}
        lock_c = self.ffi.new("int[]", locks)
        stops = self.ffi.new(f"{self.prefix}_sim_stops *")
        getattr(self.lib, f"{self.prefix}_sim_default_stops")(stops)
        for name, values in bounds.items():
            if values is not None:
                getattr(stops, name)[0:N] = [float(v) for v in values]
        stats = self.ffi.new(f"{self.prefix}_sim_stats *")
        try:
            out = np.zeros((max(int(steps), 0), 2 * N), self.dtype) if trace else None
        except MemoryError:
            raise ValueError(f"steps = {steps}: a trace of {steps} x {2 * N} values does not fit in "
                             "memory; call with fewer steps at a time, or trace=False") from None
        fn = getattr(self.lib, f"{self.prefix}_simulate")
        status = fn(self._p, stops, self._ptr(uu), self.ffi.cast(real, dt), int(steps), self._ptr(xs), lock_c,
                    self._ptr(out) if trace else self.ffi.NULL, stats)
        return (self._status(status), out, xs, np.array(list(lock_c)),
                dict(contacts=stats.contacts, releases=stats.releases, substeps=stats.substeps,
                     steps=stats.steps, t=float(stats.t), min_substep=float(stats.min_substep)))

    def _per_coordinate(self, name, v):
        """One value for all coordinates, or (N,): as an (N,) array."""
        a = self._real(name, v)
        if a.shape not in ((), (self.N,)):
            raise ValueError(f"{name} has shape {_shape(a.shape)}; expected ({self.N},) or one value")
        return np.broadcast_to(a, (self.N,))

    def forward_dynamics(self, theta, dtheta, u, out=None):
        """(status, ddtheta); status Status.OK (0) is success, ddtheta is left as it was otherwise.

        out: a writable array of theta's shape and the model's dtype, written where the
        status is OK and returned; by default a new array of zeros."""
        return self._checked("forward_dynamics", dict(theta=theta, dtheta=dtheta, u=u), out)

    # --- the O(n) routes and the LDL^T route by name (issue 8) ---------------------------
    def _checked(self, fn_name, inputs: dict, out=None):
        """(status, result) of an int P_...(p, theta, dtheta, third, result) function; the
        inputs by name (checked as _inputs does), out as forward_dynamics takes it."""
        fn = getattr(self.lib, f"{self.prefix}_{fn_name}", None)
        if fn is None:
            raise ValueError(f"{self.prefix}_{fn_name} was not generated (see --functions)")
        theta = next(iter(inputs.values()))
        th, dth, x = self._inputs(**inputs)
        if out is None:
            res = np.zeros((th.shape[0], self.N), self.dtype)
        else:
            self._out(out, np.shape(theta))
            res = np.array(np.atleast_2d(out), order="C", copy=True)
        status = self._batch(fn_name, np.ndim(theta) == 2, (th, dth, x), (res,))
        batched = status is not None
        status = status if batched else np.zeros(th.shape[0], int)
        for k in range(0 if batched else th.shape[0]):
            status[k] = fn(self._p, self._ptr(th[k]), self._ptr(dth[k]), self._ptr(x[k]), self._ptr(res[k]))
        if out is not None:
            out[...] = res.reshape(out.shape)
            res = out
        elif np.ndim(theta) == 1:
            res = res[0]
        if np.ndim(theta) == 1:
            return self._status(status[0]), res
        return status, res

    def inverse_dynamics(self, theta, dtheta, ddtheta, out=None):
        """(status, u): the joint torques and forces that give ddtheta (P_inverse_dynamics)."""
        return self._checked("inverse_dynamics", dict(theta=theta, dtheta=dtheta, ddtheta=ddtheta), out)

    def forward_dynamics_ldlt(self, theta, dtheta, u, out=None):
        """(status, ddtheta) by I and Re and their LDL^T."""
        return self._checked("forward_dynamics_ldlt", dict(theta=theta, dtheta=dtheta, u=u), out)


def load(robot, options: Optional[Options] = None, *, out_dir: Optional[Path] = None) -> Model:
    """Generate (unless `out_dir` holds P.h and P.c already), build and load.

    robot: a description.Robot, or n for the seed's chain Robot(n) (twists: pass a Robot).
    options: an options.Options (default Options()); sim=True adds P_sim.c, the RK4 loop
    with joint stops (Model.simulate).  out_dir: a folder gen-rp wrote (P.h, P.c and with
    sim P_sim.h, P_sim.c), whose P.h must be of the robot's size and options.real, else
    ValueError.  BuildError if the cache cannot be written or the C not compiled."""
    if not isinstance(robot, Robot):
        if isinstance(robot, bool) or not isinstance(robot, (int, np.integer)):
            raise TypeError(f"robot must be a description.Robot or a number of links, got {robot!r}")
        robot = Robot(int(robot))
    options = Options.given(options)
    prefix, real, sim = options.prefix_for(robot), options.real, options.sim
    if out_dir is None:
        out_dir = sources(robot, options)  # generated once per (generator, robot, options)
    out_dir = Path(out_dir)
    header = _header_of(out_dir, robot, prefix, real, sim)
    return Model(build(out_dir, robot, options), robot, options, header)


def _header_of(directory: Path, robot: Robot, prefix: str, real: str, sim: bool) -> str:
    """The text of P.h (and P_sim.h), after checking that they are the size and type asked for."""
    for stem in [prefix] + ([f"{prefix}_sim"] if sim else []):
        for ext in ("h", "c"):
            if not (directory / f"{stem}.{ext}").is_file():
                raise ValueError(f"{directory} holds no {stem}.{ext}")
    path = directory / f"{prefix}.h"
    header = path.read_text()
    sim_header = (directory / f"{prefix}_sim.h").read_text() if sim else ""
    links = re.search(rf"^#define[ \t]+{prefix}_NLINKS[ \t]+(\d+)", header, re.M)
    ndof = re.search(rf"^#define[ \t]+{prefix}_NDOF[ \t]+(\d+)", header, re.M)
    typ = re.search(rf"^typedef[ \t]+(\w+)[ \t]+{prefix}_real;", header, re.M)
    if not (links and ndof and typ):
        raise ValueError(f"{path} is not a gen-rp header of prefix {prefix}")
    have = (int(links.group(1)), int(ndof.group(1)), typ.group(1))
    if have != (robot.n, robot.ndof, real):
        raise ValueError(f"{path} is for {have[0]} links, {have[1]} coordinates in {have[2]}, "
                         f"not {robot.n} links, {robot.ndof} coordinates in {real}")
    return header + sim_header
