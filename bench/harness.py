"""Builds and runs the C timing drivers of bench/c for one robot: gen-rp's generated C,
CasADi's generated C (bench/casadi_model.py) and Pinocchio's C++, on the same states.

    h = Harness(Robot(3))
    h.ours()            -> {"mass_matrix+rhs": ns, "dynamics": ns, ..., "tip_pose+tip_jacobian": ns,
                            "gravity": ns, "sincos": ns}
    h.casadi()          -> {"crba+rnea": ns, "aba": ns, "rnea": ns, "tip_pose+tip_jacobian": ns,
                            "gravity_rnea": ns, "gravity_dV": ns}
    h.pinocchio()       -> {"crba+nonLinearEffects": ns, "aba": ns, "rnea": ns,
                            "framesForwardKinematics+computeFrameJacobian": ns,
                            "computeGeneralizedGravity": ns}
    h.check_*(state=0)  -> the outputs at one of the states, in gen-rp's coordinate order

Objects are cached in build/bench by the hash of their source and flags; each records how
long gcc took, its peak memory and the object's size (compile cost).
"""
from __future__ import annotations

import hashlib
import json
import os
import re
import shlex
import subprocess
import sysconfig
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from gen_rp.description import Robot
from gen_rp.options import FUNCTIONS, Options
from gen_rp.pipeline import Generated, generate

# What make bench times: the per-state functions and their derivatives (issue 17); the
# batches have a bench of their own (bench/batch.py), and P_rk4_step is four of the others.
TIMED = Options(functions=tuple(f for f in FUNCTIONS if not f.endswith("_batch") and f != "rk4_step"))
EVERY = Options()   # the compile cost of rp20 with every function (issue 17's goal)
from gen_rp.files import write_files

ROOT = Path(__file__).resolve().parents[1]
BENCH_C = ROOT / "bench" / "c"
BUILD = Path(os.environ.get("GEN_RP_BENCH_BUILD", ROOT / "build" / "bench"))
CC = os.environ.get("CC", "gcc")
CXX = os.environ.get("CXX", "g++")
CFLAGS = ["-std=c99", "-O2"]   # gen-rp's and CasADi's C, and the C drivers
PIN_FLAGS = ["-std=c++17", "-O3", "-DNDEBUG", "-DBOOST_MPL_LIMIT_LIST_SIZE=30",
             "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30", "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
             "-DBOOST_FUSION_INVOKE_MAX_ARITY=12"]
N_STATES = 16


def machine() -> dict:
    """CPU model, compilers and flags, for the header of every table."""
    cpu = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass

    def version(cmd):
        try:
            return subprocess.run([cmd, "--version"], capture_output=True, text=True).stdout.splitlines()[0]
        except (OSError, IndexError):
            return f"{cmd}: not found"

    return dict(cpu=cpu, cores=os.cpu_count(), cc=version(CC), cxx=version(CXX),
                cflags=" ".join(CFLAGS), pin_flags=" ".join(PIN_FLAGS[:3]))


# --- compiling, with a cache and the compile cost ------------------------------------------
@dataclass
class Compiled:
    path: Path
    seconds: float
    peak_mb: float
    size: int
    cached: bool
    cpu: Optional[float] = None   # user + system seconds of gcc (the load inflates the wall time)


def _key(*parts) -> str:
    h = hashlib.sha256()
    for p in parts:
        h.update(str(p).encode())
        h.update(b"\0")
    return h.hexdigest()[:16]


def compile_object(source: Path, flags: list, name: str, cxx: bool = False, deps=()) -> Compiled:
    """source -> BUILD/obj/<name>-<hash>.o, once per text of the source, its deps (the
    headers it includes) and the flags."""
    compiler = CXX if cxx else CC
    key = _key(Path(source).read_text(), *(Path(d).read_text() for d in deps), compiler, *flags)
    obj = BUILD / "obj" / f"{name}-{key}.o"
    meta = obj.with_suffix(".json")
    if obj.exists() and meta.exists():
        m = json.loads(meta.read_text())
        return Compiled(obj, m["seconds"], m["peak_mb"], obj.stat().st_size, True, m.get("cpu_seconds"))
    obj.parent.mkdir(parents=True, exist_ok=True)
    tmp = obj.with_suffix(".tmp.o")
    cmd = [compiler, *flags, "-c", str(source), "-o", str(tmp)]
    seconds, peak, cpu = _time_cmd(cmd)
    os.replace(tmp, obj)
    meta.write_text(json.dumps(dict(seconds=seconds, peak_mb=peak, cpu_seconds=cpu, cmd=cmd)))
    return Compiled(obj, seconds, peak, obj.stat().st_size, False, cpu)


def _time_cmd(cmd: list) -> tuple:
    """(wall seconds, peak resident MB, user + system CPU seconds) of cmd and the children it
    waited for (gcc's cc1)."""
    import tempfile

    with tempfile.TemporaryFile() as err:
        t0 = time.perf_counter()
        pid = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err).pid
        # wait4 gives the child's rusage, its waited-for children (cc1) included
        _, status, usage = os.wait4(pid, 0)
        seconds = time.perf_counter() - t0
        if os.waitstatus_to_exitcode(status):
            err.seek(0)
            raise RuntimeError(f"{shlex.join(cmd)} failed:\n{err.read().decode(errors='replace')[-4000:]}")
    return seconds, usage.ru_maxrss / 1024.0, usage.ru_utime + usage.ru_stime


def link(objects: list, out: Path, libs: list, cxx: bool = False, extra: Optional[list] = None):
    out.parent.mkdir(parents=True, exist_ok=True)
    cmd = [CXX if cxx else CC, *[str(o) for o in objects], *(extra or []), *libs, "-o", str(out)]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return out


def run_driver(cmd: list) -> dict:
    """'label ns' lines -> {label: ns}."""
    out = subprocess.run([str(c) for c in cmd], check=True, capture_output=True, text=True).stdout
    return {label: float(v) for label, v in (line.rsplit(" ", 1) for line in out.splitlines())}


def run_check(cmd: list, state: int = 0) -> dict:
    """'label v1 v2 ..' lines -> {label: array}."""
    out = subprocess.run([str(c) for c in cmd] + ["check", str(state)], check=True, capture_output=True,
                         text=True).stdout
    res = {}
    for line in out.splitlines():
        label, *vals = line.split()
        res[label] = np.array([float(v) for v in vals])
    return res


# --- the states ------------------------------------------------------------------------------
def states(robot: Robot, count: int = N_STATES, seed: int = 8) -> dict:
    """Random states in Theta order: angles in [-pi, pi], extensions within each rod
    (0.2..0.8 L), rates, forces and accelerations ~ N(0, 1)."""
    rng = np.random.default_rng(seed)
    N = robot.ndof
    theta = np.empty((count, N))
    for c in robot.coords:
        if c.kind == "q":
            theta[:, c.index] = rng.uniform(-np.pi, np.pi, count)
        else:
            theta[:, c.index] = robot.links[c.link].L * rng.uniform(0.2, 0.8, count)
    return dict(theta=theta, dtheta=rng.normal(size=(count, N)), u=rng.normal(size=(count, N)),
                ddtheta=rng.normal(size=(count, N)))


def write_states(path: Path, st: dict, params=(), perm=None):
    """The state file of timing.h; perm: the column order (Pinocchio's)."""
    S, N = st["theta"].shape
    cols = np.arange(N) if perm is None else np.asarray(perm)
    lines = [f"{S} {N} {len(params)}"]
    for s in range(S):
        lines.append(" ".join(f"{x:.17g}" for key in ("theta", "dtheta", "u", "ddtheta")
                              for x in st[key][s][cols]))
    lines.append(" ".join(f"{x:.17g}" for x in params))
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
    return path


def _write_if_changed(files: dict, out_dir: Path):
    """Rewrite only files whose text changed (the object cache keys on text anyway)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    if all((out_dir / k).exists() and (out_dir / k).read_text() == v for k, v in files.items()):
        return
    write_files(files, out_dir)


# --- the three drivers ------------------------------------------------------------------------
def sleef_available() -> bool:
    return any(Path(d, "sleef.h").exists() for d in ("/usr/include", "/usr/include/x86_64-linux-gnu",
                                                     "/usr/local/include"))


class Harness:
    """One robot: its generated C, its CasADi C, its Pinocchio model and one set of states."""

    def __init__(self, robot: Robot, generated: Optional[Generated] = None, runs: int = 15,
                 target_ms: float = 2.0):
        self.robot = robot
        self.P = robot.name
        self.generated = generated or generate(robot, TIMED)
        self.runs, self.target_ms = runs, target_ms
        self.dir = BUILD / "robots" / self.P
        self.src = self.dir / "src"
        _write_if_changed(self.generated.files, self.src)
        header = self.generated.files[f"{self.P}.h"]
        # the functions this generator emits, found in the header's text
        self.has_ldlt = f"{self.P}_forward_dynamics_ldlt(" in header
        self.has_id = f"{self.P}_inverse_dynamics(" in header
        self.has_kin = all(f"{self.P}_{f}(" in header for f in ("tip_pose", "tip_jacobian", "gravity"))
        self.has_kin_fused = f"{self.P}_tip_pose_jacobian(" in header
        self.has_deriv = all(f"{self.P}_{f}_derivatives(" in header for f in ("inverse_dynamics", "forward_dynamics"))
        self.st = states(robot)
        self.states_path = write_states(self.dir / "states.txt", self.st)
        self.compiled = {}

    # gen-rp -----------------------------------------------------------------------------
    def _unchecked_source(self) -> Path:
        """A copy of our C without its NaN/inf checks (each one line: `if ((P_expbits(..) | ..)
        >> 63) return P_ERR_NONFINITE;`), to measure what they cost; the same outputs otherwise."""
        P, out = self.P, self.dir / "unchecked"
        text = self.generated.files[f"{P}.c"]
        stripped = re.sub(rf"^[ \t]*if \(\({P}_expbits\(.*>> 63\) return {P}_ERR_NONFINITE;\n", "", text, flags=re.M)
        # the derivatives test their results in loops: `bits |= P_expbits(..)`, then `if (bits >> 63)`
        # (or `bits = P_expbits_all(res, K);`, the arrays in vectors), then `if (bits >> 63)`
        stripped = re.sub(rf"^[ \t]*(for \(i = 0; i < \d+; \+\+i\) bits \|= {P}_expbits\(.*;|uint64_t bits;"
                          rf"|bits \|?= {P}_expbits_all\(.*;|if \(bits >> 63\) return {P}_ERR_NONFINITE;)\n", "",
                          stripped, flags=re.M)
        # left: the definition, P_expbits_all's tail and the tests of a refused pivot (off the timed path)
        refused = re.findall(rf"^static (?:int {P}_\w+_refused|uint64_t {P}_expbits_all)\(.*?\n\}}\n", stripped,
                             flags=re.M | re.S)
        left = stripped.count(f"{P}_expbits(") - sum(r.count(f"{P}_expbits(") for r in refused)
        if left != 1:
            raise RuntimeError(f"{P}.c: a NaN/inf check of another shape; the unchecked copy would be wrong")
        _write_if_changed({f"{P}.c": stripped, f"{P}.h": self.generated.files[f"{P}.h"]}, out)
        return out / f"{P}.c"

    def _ours_exe(self, trig: str = "libm") -> Path:
        """trig: "libm" (the default hook), "sleef" (SLEEF's sincos), "table" (values
        looked up: the floor with trigonometry nearly free) or "unchecked" (libm, the C
        without its NaN/inf checks)."""
        P, tag = self.P, "" if trig == "libm" else f"-{trig}"
        hook, driver_hook, libs, deps = [], [], ["-lm"], []
        source = self._unchecked_source() if trig == "unchecked" else self.src / f"{P}.c"
        if trig in ("sleef", "table"):
            header = BENCH_C / ("sleef_sincos.h" if trig == "sleef" else "trig_table.h")
            binding = "bench_sleef_sincos((x),&(s),&(c))" if trig == "sleef" else "bench_trig_lookup((x),&(s),&(c))"
            include = ["-include", str(header)]
            hook = include + [f"-D{P}_SINCOS(x,s,c)={binding}"]
            driver_hook = ["-D_POSIX_C_SOURCE=199309L", *include, f"-DBENCH_SINCOS(x,s,c)={binding}"]
            driver_hook += ["-DBENCH_TRIG_TABLE"] if trig == "table" else []
            libs = ["-lsleef", "-lm"] if trig == "sleef" else libs
            deps = [header]
        obj = compile_object(source, CFLAGS + hook, P + tag, deps=[self.src / f"{P}.h", *deps])
        self.compiled[trig] = obj
        feats = (["-DHAVE_FD_LDLT"] if self.has_ldlt else []) + (["-DHAVE_ID"] if self.has_id else []) + \
            (["-DHAVE_KIN"] if self.has_kin else []) + (["-DHAVE_KIN_FUSED"] if self.has_kin_fused else []) + \
            (["-DHAVE_DERIV"] if self.has_deriv else [])
        drv = compile_object(BENCH_C / "bench_rp.c", CFLAGS + [f"-DP={P}", f'-DHEADER="{P}.h"', f"-I{self.src}",
                                                                f"-I{BENCH_C}", *feats, *driver_hook],
                             f"bench_rp-{P}{tag}", deps=[self.src / f"{P}.h", BENCH_C / "timing.h", *deps])
        return link([drv.path, obj.path], self.dir / f"bench_rp{tag.replace('-', '_')}", libs)

    def ours(self, trig: str = "libm") -> dict:
        return run_driver([self._ours_exe(trig), self.states_path, self.runs, self.target_ms])

    def check_ours(self, trig: str = "libm", state: int = 0) -> dict:
        return run_check([self._ours_exe(trig), self.states_path], state)

    # CasADi -----------------------------------------------------------------------------
    def _casadi_exe(self) -> Path:
        from casadi_model import Chain, generate_c

        out = self.dir / "casadi"
        self.chain = Chain(self.robot)
        if not hasattr(self, "casadi_functions"):
            self.casadi_functions = generate_c(self.robot, out)
        obj = compile_object(out / "cas.c", CFLAGS, f"cas-{self.P}")
        deriv = compile_object(out / "cas_deriv.c", CFLAGS, f"cas_deriv-{self.P}")
        self.compiled["casadi"], self.compiled["casadi_deriv"] = obj, deriv
        drv = compile_object(BENCH_C / "bench_casadi.c", CFLAGS + [f"-I{out}", f"-I{BENCH_C}"],
                             f"bench_casadi-{self.P}", deps=[out / "cas.h", out / "cas_deriv.h", BENCH_C / "timing.h"])
        self.cas_states = write_states(self.dir / "states_casadi.txt", self.st, self.chain.parameter_values())
        return link([drv.path, obj.path, deriv.path], self.dir / "bench_casadi", ["-lm"])

    def casadi(self) -> dict:
        exe = self._casadi_exe()
        return run_driver([exe, self.cas_states, self.runs, self.target_ms])

    def check_casadi(self, state: int = 0) -> dict:
        exe = self._casadi_exe()
        return run_check([exe, self.cas_states], state)

    # Pinocchio --------------------------------------------------------------------------
    def _pin_inputs(self):
        from gen_rp.checks.pinocchio import build_model, order

        p = self.robot.params()
        model = build_model(p)
        k = order(p)          # Theta[i] is Pinocchio's coordinate k[i]
        perm = np.argsort(k)  # Pinocchio's coordinate j is Theta[perm[j]]
        lines = [str(model.njoints - 1)]
        for j in range(1, model.njoints):
            kind = model.joints[j].shortname().replace("JointModel", "")
            M, I = model.jointPlacements[j], model.inertias[j]
            nums = [*M.rotation.ravel(), *M.translation, I.mass, *I.lever, *I.inertia.ravel()]
            lines.append(f"{kind} {model.parents[j]} " + " ".join(f"{x:.17g}" for x in nums))
        lines.append(" ".join(f"{x:.17g}" for x in model.gravity.linear))
        tip = model.frames[model.getFrameId("tip")]   # O_{n+1}, oriented as frame n
        nums = [*tip.placement.rotation.ravel(), *tip.placement.translation]
        lines.append(f"{tip.parentJoint} " + " ".join(f"{x:.17g}" for x in nums))
        model_path = self.dir / "pin_model.txt"
        model_path.write_text("\n".join(lines) + "\n")
        return model_path, write_states(self.dir / "states_pin.txt", self.st, perm=perm), k

    def pinocchio(self, exe: Path) -> dict:
        model, st, _ = self._pin_inputs()
        return run_driver([exe, model, st, self.runs, self.target_ms])

    def check_pinocchio(self, exe: Path, state: int = 0) -> dict:
        model, st, k = self._pin_inputs()
        res = run_check([exe, model, st], state)
        N = self.robot.ndof
        M = res["M"].reshape(N, N)[np.ix_(k, k)]
        out = dict(M=M.ravel(), **{key: res[key][k] for key in ("bias", "aba", "rnea", "gravity")},
                   tip_position=res["tip_position"], tip_rotation=res["tip_rotation"],
                   tip_jacobian=res["tip_jacobian"].reshape(6, N)[:, k].ravel())
        if "dtau_dq" in res:   # the derivatives (issue 17); M and Minv: Pinocchio fills the upper triangle
            sym = lambda a: np.triu(a) + np.triu(a, 1).T  # noqa: E731
            mats = dict(du_dtheta=res["dtau_dq"], du_ddtheta=res["dtau_dv"], rnea_M=sym(res["rnea_M"].reshape(N, N)),
                        dfd_dtheta=res["ddq_dq"], dfd_ddtheta=res["ddq_dv"], dfd_du=sym(res["Minv"].reshape(N, N)))
            out.update({key: m.reshape(N, N)[np.ix_(k, k)].ravel() for key, m in mats.items()},
                       fdd_ddtheta=res["aba_ddq"][k])
        return out

    def commands(self, pin_exe: Optional[Path] = None) -> dict:
        """Each driver with its input files (the timing and check modes append theirs)."""
        cmds = dict(ours=[self._ours_exe(), self.states_path], casadi=[self._casadi_exe(), self.cas_states],
                    ours_unchecked=[self._ours_exe("unchecked"), self.states_path])
        if pin_exe:
            model, st, _ = self._pin_inputs()
            cmds["pinocchio"] = [pin_exe, model, st]
        return cmds


def pin_prefix() -> Path:
    return Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix"


def build_pinocchio() -> Path:
    """The Pinocchio driver (one binary for every robot); about 2 minutes the first time."""
    src = BENCH_C / "bench_pin.cpp"
    prefix = pin_prefix()
    if not (prefix / "include" / "pinocchio").exists():
        raise RuntimeError(f"no Pinocchio headers under {prefix} (pip install '.[bench]')")
    flags = PIN_FLAGS + [f"-I{BENCH_C}", f"-I{prefix / 'include'}", f"-I{prefix / 'include' / 'eigen3'}"]
    obj = compile_object(src, flags, "bench_pin", cxx=True, deps=[BENCH_C / "timing.h"])
    exe = BUILD / f"bench_pin-{obj.path.stem}"
    if not exe.exists():
        link([obj.path], exe, [f"-L{prefix / 'lib'}", f"-Wl,-rpath,{prefix / 'lib'}", "-lpinocchio_default"],
             cxx=True)
    return exe


def compile_cost(n: int, generated: Optional[Generated] = None, options: Options = TIMED) -> Compiled:
    """gcc -O2 on rp<n>.c: seconds, peak MB, object bytes (cached per source text)."""
    robot = Robot(n)
    g = generated or generate(robot, options)
    tag = "" if options == TIMED else "-every"
    src = BUILD / "robots" / robot.name / f"src{tag}"
    _write_if_changed(g.files, src)
    return compile_object(src / f"{robot.name}.c", CFLAGS, robot.name + tag)
