"""A point-to-point move of the seed's arm by optimal control, twice: over gen-rp's CasADi
bridge (P_casadi_rk4_step and P_casadi_tip_pose with their jac_, docs/casadi.md) and over a
CasADi SX model of the same robot (bench/casadi_model.py, RK4 written in SX).

    python examples/ocp_reach.py [--links 3] [--intervals 50] [--time 1.5]

The arm starts at rest hanging down (q = -pi/2, 0, ..., extensions L/2) and must stop with
its tip at a target in 1.5 s: multiple shooting over K RK4 intervals, |tau| <= TAU_MAX,
|F| <= F_MAX, the stops as bounds (0 <= l_i <= L_i), minimising dt sum |u_k|^2.  Both are
solved by IPOPT from the same first guess, with the limited-memory Hessian (the bridge has
first derivatives only); the objectives agree to 1e-6 relative or the script exits 1.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
from casadi_model import Chain  # noqa: E402  (bench/ is not a package)

from gen_rp.backends.casadi.library import load  # noqa: E402
from gen_rp.description import Robot  # noqa: E402
from gen_rp.options import Options  # noqa: E402

TAU_MAX = 100.0  # N m, every revolute joint
F_MAX = 100.0    # N, every prismatic joint
IPOPT = {"ipopt.hessian_approximation": "limited-memory", "ipopt.tol": 1e-8,
         "ipopt.max_iter": 3000, "ipopt.print_level": 0, "print_time": False}


def sx_model(robot: Robot) -> dict:
    """rk4_step (x, u, dt) -> x_next and tip_pose (theta) -> position in SX, the numbers of
    the description (P_default_params) folded in."""
    chain = Chain(robot)
    p = chain.parameter_values()
    aba = chain.functions("sx")["aba"]
    N = robot.ndof
    x, u, dt = ca.SX.sym("x", 2 * N), ca.SX.sym("u", N), ca.SX.sym("dt")

    def f(z):
        return ca.vertcat(z[N:], aba(z[:N], z[N:], u, p))

    k1 = f(x)
    k2 = f(x + dt / 2 * k1)
    k3 = f(x + dt / 2 * k2)
    k4 = f(x + dt * k3)
    x_next = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    theta = ca.SX.sym("theta", N)
    rk4 = ca.Function("sx_rk4_step", [x, u, dt], [x_next], ["x", "u", "dt"], ["x_next"])
    tip = ca.Function("sx_tip_pose", [theta], [tip_position(chain, theta)], ["theta"], ["position"])
    return {"rk4_step": rk4, "tip_pose": tip}


def tip_position(chain: Chain, theta):
    """O_{n+1} in the base frame: the joint frames composed; the last link's body (its end)
    sits at its last joint's origin (RP, P) or at the extension along x (R)."""
    R, r = ca.SX.eye(3), ca.SX.zeros(3)
    for j in chain.joints:
        Rj, pj = chain.transform(j, theta[j.coord])
        r = r + ca.mtimes(R, pj)
        R = ca.mtimes(R, Rj)
    last = chain.robot.links[-1]
    end = float(last.extension) if last.joint == "R" else 0.0
    return r + ca.mtimes(R, ca.DM([end, 0, 0]))


def problem(robot: Robot):
    """Start, goal configuration (whose tip is the target) and bounds of u and Theta."""
    N = robot.ndof
    start, goal = np.zeros(N), np.zeros(N)
    for i, link in enumerate(robot.links):
        if link.joint != "P":
            q = robot.coord("q", i).index
            start[q] = -np.pi / 2 if i == 0 else 0.0
            goal[q] = [np.pi / 4, np.pi / 4, -np.pi / 4][i % 3]
        if link.joint != "R":
            l = robot.coord("l", i).index
            start[l], goal[l] = 0.5 * float(link.L), (0.7 - 0.1 * (i % 3)) * float(link.L)
    u_max = np.array([TAU_MAX if c.name.startswith("q") else F_MAX for c in robot.coords])
    lower, upper = robot.stops()
    return start, goal, u_max, np.array(lower, float), np.array(upper, float)


def solve(fns: dict, robot: Robot, intervals: int, horizon: float, target, planar: bool,
          options: dict = IPOPT) -> dict:
    """IPOPT over fns["rk4_step"] and fns["tip_pose"]: objective, iterations, seconds (the
    whole opti.solve), dynamics_seconds (in the constraints and their Jacobian), X, U."""
    N = robot.ndof
    start, goal, u_max, lower, upper = problem(robot)
    dt = horizon / intervals
    opti = ca.Opti()
    X = opti.variable(2 * N, intervals + 1)
    U = opti.variable(N, intervals)
    step = fns["rk4_step"].map(intervals)
    opti.subject_to(X[:, 1:] == step(X[:, :-1], U, dt))       # multiple shooting
    opti.subject_to(X[:, 0] == np.r_[start, np.zeros(N)])
    rows = slice(0, 2) if planar else slice(0, 3)            # a planar arm's tip has z = 0
    opti.subject_to(fns["tip_pose"](X[:N, -1])[rows] == target[rows])
    opti.subject_to(X[N:, -1] == 0)
    u_bound = np.tile(u_max[:, None], intervals)
    opti.subject_to(opti.bounded(-u_bound, U, u_bound))
    for k in range(N):
        if np.isfinite(lower[k]) or np.isfinite(upper[k]):
            opti.subject_to(opti.bounded(lower[k], X[k, :], upper[k]))
    opti.minimize(dt * ca.sumsqr(U))
    # first guess: a straight line in Theta at constant rate, no force
    s = np.linspace(0, 1, intervals + 1)
    opti.set_initial(X[:N, :], start[:, None] + (goal - start)[:, None] * s)
    opti.set_initial(X[N:, :], np.tile(((goal - start) / horizon)[:, None], intervals + 1))
    opti.set_initial(U, 0)
    opti.solver("ipopt", options)
    t0 = time.perf_counter()
    sol = opti.solve()
    seconds = time.perf_counter() - t0
    stats = sol.stats()
    return dict(objective=float(sol.value(opti.f)), iterations=int(stats["iter_count"]), seconds=seconds,
                status=stats["return_status"], X=np.array(sol.value(X)).reshape(2 * N, -1),
                U=np.array(sol.value(U)).reshape(N, -1),
                dynamics_seconds=stats["t_wall_nlp_g"] + stats["t_wall_nlp_jac_g"])


def run(n: int = 3, intervals: int = 50, horizon: float = 1.5, jit: bool = False) -> dict:
    """Both solutions of the seed's n-link arm: {"bridge": ..., "sx": ...} (solve's dicts);
    jit adds "sx-jit": the SX problem generated as C by CasADi and compiled (gcc -O2) by
    IPOPT's setup, whose seconds include that compilation."""
    robot = Robot(n)
    sx = sx_model(robot)
    goal = problem(robot)[1]
    target = np.array(sx["tip_pose"](goal)).ravel()
    planar = all(float(a) == 0 for a in robot.alpha)
    bridge = load(robot, Options(functions=("rk4_step",), casadi=True))
    out = {"bridge": solve(bridge, robot, intervals, horizon, target, planar),
           "sx": solve(sx, robot, intervals, horizon, target, planar)}
    if jit:
        out["sx-jit"] = solve(sx, robot, intervals, horizon, target, planar, dict(
            IPOPT, jit=True, compiler="shell", jit_options={"flags": ["-O2"]}))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--links", type=int, default=3)
    ap.add_argument("--intervals", type=int, default=50)
    ap.add_argument("--time", type=float, default=1.5, help="horizon, s")
    ap.add_argument("--jit", action="store_true", help="also the SX problem compiled by CasADi's jit")
    args = ap.parse_args(argv)
    out = run(args.links, args.intervals, args.time, args.jit)
    for name, r in out.items():
        print(f"{name:6s}: objective {r['objective']:.12g}, {r['iterations']} IPOPT iterations, "
              f"{r['seconds']:.3f} s wall ({r['dynamics_seconds']:.3f} s in the dynamics and their "
              f"Jacobian), {r['status']}")
    rel = max(abs(r["objective"] - out["sx"]["objective"]) / abs(out["sx"]["objective"]) for r in out.values())
    print(f"largest relative difference of the objectives: {rel:.2e}")
    return 0 if rel <= 1e-6 else 1


if __name__ == "__main__":
    sys.exit(main())
