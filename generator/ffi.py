"""Compile generated C with cffi and call it with numpy arrays (tests, benches, simulate).

    model = load(3)                      # generates rp3 into a cache, builds, loads
    model.params = Params.seed(3)
    I = model.mass_matrix(theta)         # (N, N), or (B, N, N) for theta of shape (B, N)
"""
from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
from pathlib import Path
from typing import Optional

import numpy as np

from .description import Robot
from .reference import Params
from .render import FUNCTIONS, Options, cdef, generate, write_files

CFLAGS = ["-std=c99", "-O2"]


def cache_dir() -> Path:
    return Path(os.environ.get("GEN_RP_CACHE", Path.home() / ".cache" / "gen-rp"))


def build(c_dir: Path, robot: Robot, prefix: str, real: str, sim: bool = False,
          functions: tuple = FUNCTIONS):
    """Build the module for P.c (and P_sim.c) in c_dir, once per content, and import it."""
    import cffi

    c_dir = Path(c_dir)
    stems = [prefix] + ([f"{prefix}_sim"] if sim else [])
    source = "".join((c_dir / f"{s}.{e}").read_text() for s in stems for e in ("c", "h"))
    key = hashlib.sha256((source + real + " ".join(CFLAGS)).encode()).hexdigest()[:16]
    name = f"_genrp_{prefix}_{key}"
    if name in sys.modules:
        return sys.modules[name]
    out = cache_dir() / "ffi" / name
    lib_files = list(out.glob(f"{name}*.so")) if out.exists() else []
    if not lib_files:
        ffi = cffi.FFI()
        ffi.cdef(cdef(robot, prefix, real, sim, functions))
        ffi.set_source(name, "".join(f'#include "{s}.h"\n' for s in stems),
                       sources=[str((c_dir / f"{s}.c").resolve()) for s in stems],
                       include_dirs=[str(c_dir.resolve())], extra_compile_args=CFLAGS)
        out.mkdir(parents=True, exist_ok=True)
        lib_files = [Path(ffi.compile(tmpdir=str(out), verbose=False))]
    spec = importlib.util.spec_from_file_location(name, lib_files[0])
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    sys.modules[name] = module
    return module


class Model:
    """The generated functions of one robot, over numpy arrays."""

    def __init__(self, module, robot: Robot, prefix: str, real: str):
        self.ffi, self.lib = module.ffi, module.lib
        self.robot = robot
        self.n, self.N, self.prefix, self.real = robot.n, robot.ndof, prefix, real
        self.dtype = np.float64 if real == "double" else np.float32
        self._p = self.ffi.new(f"{prefix}_params *")
        getattr(self.lib, f"{prefix}_default_params")(self._p)
        # None for a function that Options.functions left out
        self._mass = getattr(self.lib, f"{prefix}_mass_matrix", None)
        self._rhs = getattr(self.lib, f"{prefix}_rhs", None)
        self._fd = getattr(self.lib, f"{prefix}_forward_dynamics", None)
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
        for prm in self.robot.param_table:
            shape = ((self.n,) if prm.per_link else ()) + prm.shape
            flat = np.asarray(getattr(value, prm.name), float).reshape(shape).ravel()
            dst = self.ffi.cast(f"{self.prefix}_real *", self.ffi.addressof(getattr(self._p, prm.name)))
            for k, v in enumerate(flat):
                dst[k] = float(v)

    @property
    def c_params(self):
        return self._p

    def _arr(self, x):
        return np.ascontiguousarray(np.atleast_2d(x), dtype=self.dtype)

    def _ptr(self, a):
        return self.ffi.cast(f"{self.prefix}_real *", a.ctypes.data)

    def mass_matrix(self, theta):
        th = self._arr(theta)
        out = np.zeros((th.shape[0], self.N * self.N), self.dtype)
        for k in range(th.shape[0]):
            self._mass(self._p, self._ptr(th[k]), self._ptr(out[k]))
        out = out.reshape(-1, self.N, self.N)
        return out[0] if np.ndim(theta) == 1 else out

    def rhs(self, theta, dtheta, u):
        th, dth, uu = self._arr(theta), self._arr(dtheta), self._arr(u)
        out = np.zeros((th.shape[0], self.N), self.dtype)
        for k in range(th.shape[0]):
            self._rhs(self._p, self._ptr(th[k]), self._ptr(dth[k]), self._ptr(uu[k]), self._ptr(out[k]))
        return out[0] if np.ndim(theta) == 1 else out

    def dynamics(self, theta, dtheta, u):
        """(I, Re) from the fused P_dynamics."""
        th, dth, uu = self._arr(theta), self._arr(dtheta), self._arr(u)
        I = np.zeros((th.shape[0], self.N * self.N), self.dtype)
        Re = np.zeros((th.shape[0], self.N), self.dtype)
        for k in range(th.shape[0]):
            self._dyn(self._p, self._ptr(th[k]), self._ptr(dth[k]), self._ptr(uu[k]), self._ptr(I[k]),
                      self._ptr(Re[k]))
        I = I.reshape(-1, self.N, self.N)
        return (I[0], Re[0]) if np.ndim(theta) == 1 else (I, Re)

    def simulate(self, x, u, dt: float, steps: int, lock=None, trace: bool = True,
                 lower=None, upper=None):
        """Advance x = [theta, dtheta] by `steps` RK4 steps of dt in C (P_simulate).

        lower, upper: stops per coordinate of Theta (np.inf: none); None: those of
        P_sim_default_stops.  lock: (N,) -1/0/+1 held at lower/free/held at upper.
        Returns (status, trace (steps, 2N) or None, x, lock (N,), stats dict); on a
        failure status the trace has stats["steps"] valid rows, x is the last good state."""
        N, real = self.N, f"{self.prefix}_real"
        x = np.array(x, dtype=self.dtype).reshape(2 * N)
        lock_c = self.ffi.new("int[]", [0] * N if lock is None else [int(v) for v in lock])
        stops = self.ffi.new(f"{self.prefix}_sim_stops *")
        getattr(self.lib, f"{self.prefix}_sim_default_stops")(stops)
        for name, values in (("lower", lower), ("upper", upper)):
            if values is not None:
                getattr(stops, name)[0:N] = [float(v) for v in np.broadcast_to(values, N)]
        stats = self.ffi.new(f"{self.prefix}_sim_stats *")
        out = np.zeros((max(steps, 0), 2 * N), self.dtype) if trace else None
        fn = getattr(self.lib, f"{self.prefix}_simulate")
        uu = np.ascontiguousarray(np.broadcast_to(np.asarray(u, self.dtype), N))
        status = fn(self._p, stops, self._ptr(uu), self.ffi.cast(real, dt), steps, self._ptr(x), lock_c,
                    self._ptr(out) if trace else self.ffi.NULL, stats)
        return (int(status), out, x, np.array(list(lock_c)),
                dict(contacts=stats.contacts, releases=stats.releases, substeps=stats.substeps,
                     steps=stats.steps, t=float(stats.t), min_substep=float(stats.min_substep)))

    def forward_dynamics(self, theta, dtheta, u, out=None):
        """(status, ddtheta); status 0 is success, ddtheta is left as it was otherwise."""
        th, dth, uu = self._arr(theta), self._arr(dtheta), self._arr(u)
        res = np.zeros((th.shape[0], self.N), self.dtype) if out is None else self._arr(out).copy()
        status = np.zeros(th.shape[0], int)
        for k in range(th.shape[0]):
            status[k] = self._fd(self._p, self._ptr(th[k]), self._ptr(dth[k]), self._ptr(uu[k]),
                                 self._ptr(res[k]))
        if np.ndim(theta) == 1:
            return int(status[0]), res[0]
        return status, res


    # --- the O(n) routes and the LDL^T route by name (issue 8) ---------------------------
    def _checked(self, fn_name, theta, dtheta, third, out=None):
        """(status, result) of an int P_...(p, theta, dtheta, third, result) function."""
        fn = getattr(self.lib, f"{self.prefix}_{fn_name}")
        th, dth, x = self._arr(theta), self._arr(dtheta), self._arr(third)
        res = np.zeros((th.shape[0], self.N), self.dtype) if out is None else self._arr(out).copy()
        status = np.zeros(th.shape[0], int)
        for k in range(th.shape[0]):
            status[k] = fn(self._p, self._ptr(th[k]), self._ptr(dth[k]), self._ptr(x[k]), self._ptr(res[k]))
        if np.ndim(theta) == 1:
            return int(status[0]), res[0]
        return status, res

    def inverse_dynamics(self, theta, dtheta, ddtheta, out=None):
        """(status, u): the joint torques and forces that give ddtheta (P_inverse_dynamics)."""
        return self._checked("inverse_dynamics", theta, dtheta, ddtheta, out)

    def forward_dynamics_ldlt(self, theta, dtheta, u, out=None):
        """(status, ddtheta) by I and Re and their LDL^T."""
        return self._checked("forward_dynamics_ldlt", theta, dtheta, u, out)


def load(robot, real: str = "double", alpha=None, directory: Optional[Path] = None,
         prefix: Optional[str] = None, sim: bool = False, options: Optional[Options] = None) -> Model:
    """Generate (unless `directory` holds P.h and P.c already), build and load.

    robot: a description.Robot, or n for the seed's chain (with `alpha`, its twists).
    sim=True adds P_sim.c, the RK4 loop with joint stops (Model.simulate)."""
    if not isinstance(robot, Robot):
        robot = Robot(robot, alpha)
    options = options or Options(prefix=prefix, real=real, sim=sim)
    prefix, real, sim = options.prefix_for(robot), options.real, options.sim
    if directory is None:
        files = generate(robot, options).files
        key = hashlib.sha256("".join(files.values()).encode()).hexdigest()[:16]
        directory = cache_dir() / "src" / f"{prefix}_{key}"
        if not (directory / f"{prefix}.c").exists():
            write_files(files, directory)
    return Model(build(Path(directory), robot, prefix, real, sim, options.functions), robot, prefix, real)
