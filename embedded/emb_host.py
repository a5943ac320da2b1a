"""The host side of embedded/run.py: the states the firmware evaluates (cases.h), the host's
double results for them, the parse of the firmware's output and the comparison."""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from emb_toolchain import Failed

HERE = Path(__file__).resolve().parent
SEED_THETA = (0.0, 0.0, math.pi / 2, 0.4, 0.25, 0.25)   # seed section 7
SEED_DTHETA = (0.5, -0.3, 0.8, 0.1, -0.2, 0.3)          # MODEL.md's check of Re
NCASES = 12           # the seed's state and 11 random ones (random only for other robots)
SIM_DT = 2.0 ** -10   # s; exact in float and double, so both sides step the same time
SIM_CHUNK, SIM_CHUNKS = 20, 10   # at most 0.195 s, cut before the first contact (seed: 0.245 s)
SPIN_ROUNDS = 200000  # calibration loop, 2 instructions a round
TICK_REPS = 200       # calls per instruction count
FLOAT_STATES = 20000  # random states for the float-cost statistic
# The kinematic functions (issue 16), as main.c prints them ("kin <name> ...").
KINEMATICS = ("tip_pose", "frame_origins", "tip_jacobian", "tip_bias", "energy", "gravity")
# task_space.c on rp3: from the seed's state at rest to this target, TS_CHUNKS x TS_CHUNK steps.
TS_TARGET = (0.45, 0.5, 0.0)   # m, base frame; the tip starts at (0.65, 0.25, 0)
TS_CHUNK, TS_CHUNKS = 50, 8    # 400 steps of 2^-10 s: 0.39 s


def f32(a):
    return np.asarray(a, np.float32).astype(np.float64)


def random_states(rng, count, robot, margin=0.0):
    """Free angles in [-pi, pi], free extensions in [margin, 1 - margin] L_i, rates in
    [-1, 1], u in [-2, 2]; all rounded to float so that the float and double sides start
    from the same numbers."""
    N = robot.ndof
    theta = np.array([rng.uniform(-np.pi, np.pi, count) if c.kind == "q" else
                      rng.uniform(margin, 1 - margin, count) * robot.links[c.link].L
                      for c in robot.coords]).T
    return (f32(theta), f32(rng.uniform(-1, 1, (count, N))), f32(rng.uniform(-2, 2, (count, N))),
            f32(rng.uniform(-1, 1, (count, N))))


def fixed_cases(robot):
    """The seed's state (section 7; MODEL.md's rates) for the seed's chain, then random ones;
    the RK4 stretch starts at the seed's state, or at q = 0, l = L/4 (gen-rp simulate's)."""
    N = robot.ndof
    th, dth, u, ddth = random_states(np.random.default_rng(10), NCASES, robot, margin=0.05)
    if robot.n == 3 and N == 6 and robot.seed_chain:
        th[0], dth[0], u[0], ddth[0] = f32(SEED_THETA), f32(SEED_DTHETA), np.ones(N), np.zeros(N)
        x0 = th[0]
    else:
        x0 = f32([0.0 if c.kind == "q" else robot.links[c.link].L / 4 for c in robot.coords])
    return dict(theta=th, dtheta=dth, u=u, ddtheta=ddth, x0=np.concatenate([x0, np.zeros(N)]),
                sim_u=np.ones(N), ts_target=f32(TS_TARGET))


def cases_h(cases, real):
    """The states as C, exact: hex literals of float-representable numbers."""
    suffix = "F" if real == "float" else ""
    lit = lambda v: float(v).hex() + suffix
    row = lambda r: "{" + ", ".join(lit(v) for v in r) + "}"
    table = lambda name, m: (f"static const real {name}[NCASES][NDOF] = {{\n    "
                             + ",\n    ".join(row(r) for r in m) + "\n};\n")
    return ("/* Written by embedded/run.py: the states the firmware evaluates. */\n"
            f"#define NCASES {len(cases['theta'])}\n"
            f"#define SIM_DT {lit(SIM_DT)}\n#define SIM_CHUNK {SIM_CHUNK}\n"
            f"#define SIM_CHUNKS {cases['chunks']}\n"
            f"#define SPIN_ROUNDS {SPIN_ROUNDS}u\n#define TICK_REPS {TICK_REPS}u\n"
            f"#define TS_CHUNK {TS_CHUNK}u\n#define TS_CHUNKS {TS_CHUNKS}u\n"
            + "".join(table(f"case_{k}", cases[k]) for k in ("theta", "dtheta", "u", "ddtheta"))
            + f"static const real sim_x0[2 * NDOF] = {row(cases['x0'])};\n"
            + f"static const real sim_u[NDOF] = {row(cases['sim_u'])};\n"
            + f"static const real ts_target[3] = {row(cases['ts_target'])};\n")


# ---- the host's reference ---------------------------------------------------------------

def _inverse(model, theta, dtheta, ddtheta):
    fn = getattr(model.lib, f"{model.prefix}_inverse_dynamics", None)
    if fn is None:
        return None
    out = np.zeros(model.N)
    arr = lambda a: np.ascontiguousarray(a, np.float64)
    t, d, dd = arr(theta), arr(dtheta), arr(ddtheta)
    status = fn(model.c_params, model._ptr(t), model._ptr(d), model._ptr(dd), model._ptr(out))
    return int(status), out


def _kinematics(model, th, dth):
    """name -> the reals the firmware prints, in its order; NaN where the C said no."""
    position, rotation = model.tip_pose(th)
    return {"tip_pose": np.concatenate([position, rotation.ravel()]),
            "frame_origins": model.frame_origins(th).ravel(), "tip_jacobian": model.tip_jacobian(th).ravel(),
            "tip_bias": model.tip_bias(th, dth), "energy": np.array(model.energy(th, dth)),
            "gravity": model.gravity(th)}


def task_space_gains():
    """K, D, DT of task_space.h: the firmware's numbers are the host's."""
    text = (HERE / "task_space.h").read_text()
    found = dict(re.findall(r"#define TASK_SPACE_(\w+) \(\(rp3_real\)([0-9.]+)\)", text))
    return float(found["K"]), float(found["D"]), float(found["DT"])


def task_space_twin(model, target, theta):
    """task_space.c in numpy over the host's double C: u = J_v^T K (x_target - x_tip) - D dtheta
    + g; forward dynamics; dtheta += dt ddtheta, then theta += dt dtheta; Failed if an
    extension leaves [0, L] (nothing models the stops).  Returns one row per chunk (chunk 0
    before the first step): tip error, theta, dtheta."""
    K, D, dt = task_space_gains()
    ext = [k for k, c in enumerate(model.robot.coords) if c.kind != "q"]
    length = np.array([model.robot.links[model.robot.coords[k].link].L for k in ext])
    theta, dtheta, rows = theta.copy(), np.zeros(model.N), []
    for c in range(TS_CHUNKS + 1):
        for _ in range(TS_CHUNK if c else 0):
            position, _ = model.tip_pose(theta)
            u = model.tip_jacobian(theta)[:3].T @ (K * (target - position)) - D * dtheta + model.gravity(theta)
            status, ddtheta = model.forward_dynamics(theta, dtheta, u)
            if status:
                raise Failed(f"host task-space twin: forward_dynamics status {status}")
            dtheta = dtheta + dt * ddtheta
            theta = theta + dt * dtheta
            if np.any((theta[ext] < 0) | (theta[ext] > length)):  # no stops in the example
                raise Failed(f"host task-space twin: an extension left [0, L]: {theta[ext]}")
        rows.append(np.concatenate([target - model.tip_pose(theta)[0], theta, dtheta]))
    return np.array(rows)


def host_reference(model, cases, task_space=False):
    ref = dict(mm=[], rhs=[], fd=[], id=[], kin=[])
    for k in range(len(cases["theta"])):
        th, dth, u = cases["theta"][k], cases["dtheta"][k], cases["u"][k]
        ref["mm"].append(model.mass_matrix(th).ravel())
        ref["rhs"].append(model.rhs(th, dth, u))
        ref["fd"].append(model.forward_dynamics(th, dth, u))
        ref["id"].append(_inverse(model, th, dth, cases["ddtheta"][k]))
        ref["kin"].append(_kinematics(model, th, dth))
    # chunks of SIM_CHUNK steps, as the firmware runs them, up to the first contact
    x, ref["sim"] = cases["x0"].copy(), []
    for _ in range(SIM_CHUNKS):
        status, _, x_next, _, stats = model.simulate(x.copy(), cases["sim_u"], SIM_DT, SIM_CHUNK, trace=False)
        if status or stats["contacts"] or stats["releases"]:
            break
        x = x_next
        ref["sim"].append(x.copy())
    if not ref["sim"]:
        raise Failed(f"host RK4 stretch: a contact within the first {SIM_CHUNK} steps")
    cases["chunks"] = len(ref["sim"])
    if task_space:
        ref["ts"] = task_space_twin(model, cases["ts_target"], cases["x0"][:model.N])
    return ref


def rel(a, ref):
    """Largest difference over the largest magnitude of the reference."""
    a, ref = np.asarray(a, float), np.asarray(ref, float)
    return float(np.max(np.abs(a - ref)) / max(np.max(np.abs(ref)), 1e-300))


# ---- the firmware's output --------------------------------------------------------------

def parse(text, real):
    dtype, width = (np.float32, 8) if real == "float" else (np.float64, 16)
    ints = lambda ws: [int(w, 16) for w in ws]
    reals = lambda ws: [float(np.frombuffer(int(w, 16).to_bytes(width // 2, "little"), dtype)[0]) for w in ws]
    got = dict(mm={}, rhs={}, fd={}, id={}, sim={}, kin={}, ts={}, stack={}, ticks={})
    for line in text.splitlines():
        tag, *w = line.split()
        if tag in ("mm", "rhs"):
            got[tag][int(w[0], 16)] = reals(w[1:])
        elif tag in ("fd", "id", "ts"):
            got[tag][int(w[0], 16)] = (int(w[1], 16), reals(w[2:]))
        elif tag == "kin":
            got["kin"].setdefault(w[0], {})[int(w[1], 16)] = (int(w[2], 16), reals(w[3:]))
        elif tag == "sim":
            got["sim"][int(w[0], 16)] = (int(w[1], 16), int(w[2], 16), reals(w[3:]))
        elif tag == "stack":
            got["stack"][w[0]] = int(w[1], 16)
        elif tag == "ticks":
            got["ticks"][w[0]] = tuple(ints(w[1:]))
    return got


def compare(got, ref):
    """Worst relative error per function over the cases; statuses must agree."""
    err = {}
    k_all = range(len(ref["mm"]))
    err["mass_matrix"] = max(rel(got["mm"][k], ref["mm"][k]) for k in k_all)
    err["rhs"] = max(rel(got["rhs"][k], ref["rhs"][k]) for k in k_all)
    for k in k_all:
        if got["fd"][k][0] != ref["fd"][k][0]:
            raise Failed(f"forward_dynamics case {k}: status {got['fd'][k][0]} vs host {ref['fd'][k][0]}")
    err["forward_dynamics"] = max(rel(got["fd"][k][1], ref["fd"][k][1]) for k in k_all)
    if got["id"]:
        if ref["id"][0] is None:
            raise Failed("the target has inverse_dynamics, the host's cffi build does not")
        err["inverse_dynamics"] = max(rel(got["id"][k][1], ref["id"][k][1]) for k in k_all)
    for name, by_case in got["kin"].items():
        for k in k_all:  # every state here is finite: both sides must say P_OK
            if by_case[k][0] != 0 or not np.all(np.isfinite(ref["kin"][k][name])):
                raise Failed(f"{name} case {k}: status {by_case[k][0]} on the target, host "
                             f"{'finite' if np.all(np.isfinite(ref['kin'][k][name])) else 'not finite'}")
        err[name] = max(rel(by_case[k][1], ref["kin"][k][name]) for k in k_all)
    for c, (status, contacts, x) in got["sim"].items():
        if status or contacts:
            raise Failed(f"RK4 chunk {c}: status {status}, {contacts} contacts on the target")
    if len(got["sim"]) != len(ref["sim"]):
        raise Failed(f"RK4: {len(got['sim'])} chunks on the target, {len(ref['sim'])} on the host")
    if ref["sim"]:
        err["simulate"] = max(rel(got["sim"][c][2], ref["sim"][c]) for c in range(len(ref["sim"])))
    if got["ts"]:
        err["task_space"] = compare_task_space(got["ts"], ref["ts"])
    return err


def compare_task_space(got_ts, ref_ts):
    """The state over its largest magnitude per chunk (as simulate), the tip error over the
    initial one (it shrinks towards 0, where a relative error would mean nothing)."""
    if sorted(got_ts) != list(range(len(ref_ts))) or any(s for s, _ in got_ts.values()):
        raise Failed(f"task space: chunks/statuses {sorted((c, s) for c, (s, _) in got_ts.items())}")
    got = np.array([got_ts[c][1] for c in range(len(ref_ts))])
    e0 = np.max(np.abs(ref_ts[0, :3]))
    return max(float(np.max(np.abs(got[:, :3] - ref_ts[:, :3])) / e0),
               max(rel(got[c, 3:], ref_ts[c, 3:]) for c in range(len(ref_ts))))


def tip_errors(got_ts):
    """|x_target - x_tip| of each chunk, from the firmware's own numbers."""
    return [float(np.linalg.norm(got_ts[c][1][:3])) for c in sorted(got_ts)]


def instructions(got):
    """Instructions per call: virtual ns per SysTick tick from the 2-instruction spin loop."""
    rounds, ticks = got["ticks"]["spin"]
    per_tick = 2 * rounds / ticks
    return {f: t * per_tick / reps for f, (reps, t) in got["ticks"].items() if f != "spin"}, per_tick


# ---- what float costs -------------------------------------------------------------------

def float_cost(model_d, model_f, count=FLOAT_STATES, seed=7):
    """Relative error of forward_dynamics in float vs double at random states (host build)."""
    th, dth, u, _ = random_states(np.random.default_rng(seed), count, model_d.robot)
    sd, dd = model_d.forward_dynamics(th, dth, u)
    sf, df = model_f.forward_dynamics(th, dth, u)
    ok = (sd == 0) & (sf == 0)
    e = np.max(np.abs(df.astype(float) - dd), axis=1) / np.max(np.abs(dd), axis=1)
    e, cond = e[ok], np.linalg.cond(model_d.mass_matrix(th[ok]))
    worst = int(np.argmax(e))
    return dict(states=count, failed=int(np.sum(~ok)), median=float(np.median(e)),
                p99=float(np.quantile(e, 0.99)), worst=float(e[worst]), worst_cond=float(cond[worst]),
                max_cond=float(cond.max()), max_over_cond=float(np.max(e / (cond * 2.0 ** -24))))
