"""The generated derivatives in C (issue 17): P_inverse_dynamics_derivatives,
P_forward_dynamics_derivatives and P_rk4_step, runtime and baked, against Pinocchio's
computeRNEADerivatives / computeABADerivatives, against central differences of the C
itself (P_inverse_dynamics, P_forward_dynamics, P_rk4_step), against one step of the
simulator without stops, float against double, and bad input."""
import subprocess

import numpy as np
import pytest

from conftest import random_robot, robot_states
from gen_rp.checks import pinocchio as pin_check
from gen_rp.description import Link, Robot
from gen_rp.ffi import load
from gen_rp.files import write_files
from gen_rp.options import Options
from gen_rp.params import Params
from gen_rp.backends.c.derivatives import FD_RECURSION_MAX, fd_route
from gen_rp.pipeline import generate
from gen_rp.source_cache import sources

pytest.importorskip("pinocchio")


def rel_err(a, b):
    """Largest entry error over the largest reference entry (floored at 1e-6: a derivative
    that vanishes is exactly 0 here and round-off in Pinocchio), worst state."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    axes = tuple(range(1, a.ndim))
    return float(np.max(np.max(np.abs(a - b), axis=axes) / np.maximum(np.max(np.abs(b), axis=axes), 1e-6)))


# What these tests call: rk4_step brings both derivatives, forward_dynamics and mass_matrix.
DERIVATIVES = ("rk4_step", "inverse_dynamics")


def _robot(n, seed):
    return random_robot(np.random.default_rng(300 + 10 * n + seed), n)


def _states(robot, seed, count=8):
    rng = np.random.default_rng(seed)
    theta, dtheta, u = robot_states(rng, robot, count)
    return theta, dtheta, u, rng.normal(size=theta.shape)


def _against_pinocchio(model, robot, seed, tol=1e-9):
    p = robot.params()
    theta, dtheta, u, ddtheta = _states(robot, seed)
    status, dq, dv = model.inverse_dynamics_derivatives(theta, dtheta, ddtheta)
    assert (status == 0).all()
    ref = [pin_check.rnea_derivatives(p, *s) for s in zip(theta, dtheta, ddtheta)]
    assert rel_err(dq, [r[1] for r in ref]) <= tol
    assert rel_err(dv, [r[2] for r in ref]) <= tol
    status, dd, fq, fv, fu = model.forward_dynamics_derivatives(theta, dtheta, u)
    assert (status == 0).all()
    ref = [pin_check.aba_derivatives(p, *s) for s in zip(theta, dtheta, u)]
    for got, k in ((dd, 0), (fq, 1), (fv, 2), (fu, 3)):
        assert rel_err(got, [r[k] for r in ref]) <= tol


# the route of P_forward_dynamics_derivatives each random robot is given (N: its coordinates;
# "auto" would give the recursion up to FD_RECURSION_MAX = 6): both routes on small robots
@pytest.mark.parametrize("n, route", [(1, "recursion"), (2, "recursion"), (3, "recursion"), (4, "solve"),
                                      (5, "solve"), (6, "recursion"), (8, "solve")])
def test_runtime_parameters_against_pinocchio(n, route):
    robot = _robot(n, 0)   # N = 2, 4, 4, 8, 7, 8, 12
    model = load(robot, options=Options(prefix=f"d{n}", functions=DERIVATIVES, fd_route=route))
    _said_route(model, route)
    _against_pinocchio(model, robot, n)


@pytest.mark.parametrize("n, route", [(2, "recursion"), (5, "solve")])
def test_baked_against_pinocchio(n, route):
    robot = _robot(n, 1)   # N = 4, 7
    model = load(robot, options=Options(prefix=f"b{n}", bake=True, fd_route=route,
                                        functions=("inverse_dynamics_derivatives", "rk4_step")))
    _said_route(model, route)
    _against_pinocchio(model, robot, 10 + n)


def _said_route(model, route):
    """The header of the model's C says the route of its forward-dynamics derivatives."""
    header = (sources(model.robot, model.options) / f"{model.prefix}.h").read_text()
    assert ("3 NDOF right-hand sides, O(NDOF^3)" in header) == (route == "solve"), route


def _central(f, x, h):
    """d f / d x by central differences, one state x (k,) -> (len(f), k)."""
    cols = []
    for j in range(len(x)):
        e = np.zeros_like(x)
        e[j] = h
        cols.append((f(x + e) - f(x - e)) / (2 * h))
    return np.stack(cols, axis=1)


@pytest.mark.parametrize("n, route", [(2, "recursion"), (4, "recursion"), (5, "solve")])
def test_against_central_differences_of_the_c(n, route):
    robot = _robot(n, 2)   # N = 3, 5, 7
    model = load(robot, options=Options(prefix=f"c{n}", functions=DERIVATIVES, fd_route=route))
    _said_route(model, route)
    theta, dtheta, u, ddtheta = _states(robot, 20 + n, count=3)
    h, tol = 1e-6, 1e-6
    for th, dth, uu, dd in zip(theta, dtheta, u, ddtheta):
        _, dq, dv = model.inverse_dynamics_derivatives(th, dth, dd)
        assert rel_err([dq], [_central(lambda t: model.inverse_dynamics(t, dth, dd)[1], th, h)]) <= tol
        assert rel_err([dv], [_central(lambda v: model.inverse_dynamics(th, v, dd)[1], dth, h)]) <= tol
        _, _, fq, fv, fu = model.forward_dynamics_derivatives(th, dth, uu)
        assert rel_err([fq], [_central(lambda t: model.forward_dynamics(t, dth, uu)[1], th, h)]) <= tol
        assert rel_err([fv], [_central(lambda v: model.forward_dynamics(th, v, uu)[1], dth, h)]) <= tol
        assert rel_err([fu], [_central(lambda w: model.forward_dynamics(th, dth, w)[1], uu, h)]) <= tol
        x = np.concatenate([th, dth])
        for dt in (0.01, 0.1):
            _, x_next, A, B = model.rk4_step(x, uu, dt)
            step = lambda y, w: model.rk4_step(y, w, dt, jacobians=False)[1]
            assert (x_next == step(x, uu)).all(), route  # the same k on either route
            assert rel_err([A], [_central(lambda y: step(y, uu), x, h)]) <= tol
            assert rel_err([B], [_central(lambda w: step(x, w), uu, h)]) <= tol


def test_rk4_step_is_one_step_of_the_simulator_without_stops():
    robot = _robot(3, 3)
    model = load(robot, options=Options(prefix="s3", sim=True, functions=DERIVATIVES))
    theta, dtheta, u, _ = _states(robot, 33, count=5)
    N, dt = model.N, 0.02
    for th, dth, uu in zip(theta, dtheta, u):
        x = np.concatenate([th, dth])
        status, x_next, A, B = model.rk4_step(x, uu, dt)
        assert status == 0
        sim_status, _, x_sim, _, _ = model.simulate(x, uu, dt, 1, lower=-np.inf, upper=np.inf, trace=False)
        assert sim_status == 0
        assert rel_err([x_next], [x_sim]) <= 1e-14
        _, x_plain, none_a, none_b = model.rk4_step(x, uu, dt, jacobians=False)
        assert none_a is None and none_b is None and (x_plain == x_next).all()

        def f(y):  # numpy RK4 over P_forward_dynamics
            return np.concatenate([y[N:], model.forward_dynamics(y[:N], y[N:], uu)[1]])
        k1 = f(x)
        k2 = f(x + dt / 2 * k1)
        k3 = f(x + dt / 2 * k2)
        k4 = f(x + dt * k3)
        assert rel_err([x_next], [x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)]) <= 1e-14
        assert A.shape == (2 * N, 2 * N) and B.shape == (2 * N, N)


def test_batches_and_out():
    robot = _robot(3, 4)
    model = load(robot, options=Options(prefix="o3", functions=DERIVATIVES))
    theta, dtheta, u, ddtheta = _states(robot, 44, count=4)
    N = model.N
    _, dq, dv = model.inverse_dynamics_derivatives(theta, dtheta, ddtheta)
    for k in range(4):
        s, one_q, one_v = model.inverse_dynamics_derivatives(theta[k], dtheta[k], ddtheta[k])
        assert s == model.Status.OK and (one_q == dq[k]).all() and (one_v == dv[k]).all()
    out = (np.zeros((4, N, N)), np.zeros((4, N, N)))
    status, a, b = model.inverse_dynamics_derivatives(theta, dtheta, ddtheta, out=out)
    assert a is out[0] and b is out[1] and (a == dq).all() and (status == 0).all()
    x = np.concatenate([theta, dtheta], axis=1)
    status, xn, A, B = model.rk4_step(x, u, 0.01)
    assert xn.shape == (4, 2 * N) and A.shape == (4, 2 * N, 2 * N) and B.shape == (4, 2 * N, N)
    for bad, what in (((theta, dtheta[:2], ddtheta), "dtheta"), ((theta[:, :2], dtheta, ddtheta), "theta")):
        with pytest.raises(ValueError, match=what):
            model.inverse_dynamics_derivatives(*bad)
    with pytest.raises(ValueError, match="u has shape"):
        model.rk4_step(x, u[:3], 0.01)
    with pytest.raises(ValueError, match="out"):
        model.forward_dynamics_derivatives(theta, dtheta, u, out=(np.zeros((4, N)),))
    with pytest.raises(ValueError, match="dt"):
        model.rk4_step(x, u, "0.01")


def test_float_against_double():
    robot = Robot(3, (0, 0.4, 0))
    double = load(robot, options=Options(prefix="fd3", functions=DERIVATIVES))
    single = load(robot, options=Options(prefix="ff3", real="float", functions=DERIVATIVES))
    theta, dtheta, u, ddtheta = _states(robot, 55, count=6)
    x = np.concatenate([theta, dtheta], axis=1)
    for call, args in ((lambda m, *a: m.inverse_dynamics_derivatives(*a), (theta, dtheta, ddtheta)),
                       (lambda m, *a: m.forward_dynamics_derivatives(*a), (theta, dtheta, u)),
                       (lambda m, *a: m.rk4_step(*a), (x, u, 0.01))):
        d_status, *d_out = call(double, *args)
        f_status, *f_out = call(single, *args)
        assert (d_status == 0).all() and (f_status == 0).all()
        for a, b in zip(f_out, d_out):
            assert a.dtype == np.float32
            assert rel_err(a, b) <= 2e-4


def test_nonfinite_and_singular_leave_outputs_untouched():
    model = load(2, options=Options(prefix="e2", functions=DERIVATIVES))
    theta, dtheta, u = np.array([0.1, 0.2, 0.5, 0.5]), np.array([0.3, -0.1, 0.2, 0.1]), np.ones(4)
    x = np.concatenate([theta, dtheta])

    def calls():
        yield lambda a: model.inverse_dynamics_derivatives(*a, out=(np.full((4, 4), 7.0), np.full((4, 4), 7.0)))
        yield lambda a: model.forward_dynamics_derivatives(
            *a, out=(np.full(4, 7.0),) + tuple(np.full((4, 4), 7.0) for _ in range(3)))
        yield lambda a: model.rk4_step(np.concatenate(a[:2]), a[2], 0.01,
                                       out=(np.full(8, 7.0), np.full((8, 8), 7.0), np.full((8, 4), 7.0)))
    for bad in (np.nan, np.inf):
        for k in range(3):
            args = [theta.copy(), dtheta.copy(), u.copy()]
            args[k][1] = bad
            for call in calls():
                status, *outs = call(args)
                assert status == model.Status.ERR_NONFINITE and all((o == 7).all() for o in outs)
    for dt in (np.nan, np.inf):
        keep = np.full(8, 7.0)
        status, xn, _, _ = model.rk4_step(x, u, dt, out=(keep, np.zeros((8, 8)), np.zeros((8, 4))))
        assert status == model.Status.ERR_NONFINITE and (xn == 7).all()
    for call in calls():  # finite inputs, an overflowing result
        status, *outs = call([theta, np.full(4, 1e200), u])
        assert status == model.Status.ERR_NONFINITE and all((o == 7).all() for o in outs)
    p = Params.seed(2)
    p.mu[1], p.J[1] = 0.0, 0.0  # link 2 without mass: I singular
    model.params = p
    for call in list(calls())[1:]:
        status, *outs = call([theta, dtheta, u])
        assert status == model.Status.ERR_NOT_SPD and all((o == 7).all() for o in outs)
    p = Params.seed(2)
    p.gravity[0] = np.nan
    model.params = p
    for call in calls():
        status, *outs = call([theta, dtheta, u])
        assert status == model.Status.ERR_NONFINITE and all((o == 7).all() for o in outs)


def test_one_prismatic_joint():
    """A single P joint: u = F does not change with l or l' (every derivative is 0, no
    function per direction); the functions still compile and agree with Pinocchio."""
    from gen_rp.description import Link

    robot = Robot(links=[Link(joint="P", angle=0.7, tip_mass=0.5)], gravity=(0.0, -9.81, 0.0), name="slide1")
    model = load(robot, options=Options())
    _against_pinocchio(model, robot, 5)
    status, dq, dv = model.inverse_dynamics_derivatives([0.3], [0.2], [0.1])
    assert status == 0 and (dq == 0).all() and (dv == 0).all()
    # no output reads l_1, so it is not tested (as in the kinematic functions); u is
    status, dq, _ = model.inverse_dynamics_derivatives([np.nan], [0.2], [0.1])
    assert status == 0 and (dq == 0).all()
    assert model.forward_dynamics_derivatives([0.3], [0.2], [np.nan])[0] == model.Status.ERR_NONFINITE


def test_functions_bring_what_they_call():
    model = load(3, options=Options(prefix="only3", functions=("rk4_step",)))
    for name in ("rk4_step", "forward_dynamics_derivatives", "inverse_dynamics_derivatives",
                 "forward_dynamics", "mass_matrix"):
        assert hasattr(model.lib, f"only3_{name}"), name
    for name in ("rhs", "dynamics", "inverse_dynamics", "forward_dynamics_ldlt"):
        assert not hasattr(model.lib, f"only3_{name}"), name
    alone = load(3, options=Options(prefix="idd3", functions=("inverse_dynamics_derivatives",)))
    assert not hasattr(alone.lib, "idd3_mass_matrix") and not hasattr(alone.lib, "idd3_forward_dynamics")


def test_sincos_hook(tmp_path):
    """Every sine and cosine goes through P_SINCOS: once per angle in each lowered function
    (the forward-dynamics derivatives are one since forward mode runs through the ABA
    recursion), and in the functions each of the RK4 step's four stages calls (with A, B:
    P_forward_dynamics for the values, P_forward_dynamics_derivatives)."""
    files = generate(Robot(3), Options(functions=("rk4_step",))).files
    write_files(files, tmp_path / "rp3")
    (tmp_path / "hook.h").write_text("extern int hook_calls;\n")
    main = tmp_path / "main.c"
    main.write_text("""#include <stdio.h>
#include "rp3.h"
int hook_calls = 0;
int main(void) {
    rp3_params p; rp3_default_params(&p);
    rp3_real x[12] = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.1, 0, 0, 0, 0, 0}, u[6] = {1, 1, 1, 1, 1, 1};
    rp3_real xn[12], A[144], B[72], dd[6], a[36], b[36], c[36];
    rp3_inverse_dynamics_derivatives(&p, x, x + 6, u, a, b); printf("%d ", hook_calls); hook_calls = 0;
    rp3_forward_dynamics_derivatives(&p, x, x + 6, u, dd, a, b, c); printf("%d ", hook_calls); hook_calls = 0;
    rp3_rk4_step(&p, x, u, 0.01, xn, A, B); printf("%d ", hook_calls); hook_calls = 0;
    rp3_rk4_step(&p, x, u, 0.01, xn, NULL, NULL); printf("%d", hook_calls);
    return 0;
}
""")
    exe = tmp_path / "a.out"
    hook = "-Drp3_SINCOS(x,s,c)=(++hook_calls,(s)=sin(x),(c)=cos(x))"
    res = subprocess.run(["gcc", "-std=c99", "-O2", hook, "-include", str(tmp_path / "hook.h"),
                          f"-I{tmp_path / 'rp3'}", str(main), str(tmp_path / "rp3" / "rp3.c"), "-lm",
                          "-o", str(exe)], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
    assert out == "3 3 24 12", out


def _chain(N):
    """A seed chain (R-P links) of N coordinates, a last R joint if N is odd."""
    return Robot(links=[Link()] * (N // 2) + [Link(joint="R", extension=0.5)] * (N % 2), name=f"ch{N}")


def _route_files(N, route):
    robot = _chain(N)
    assert robot.ndof == N
    return generate(robot, Options(prefix="ch", functions=("forward_dynamics_derivatives",), fd_route=route)).files


def test_route_switches_after_fd_recursion_max():
    """N <= FD_RECURSION_MAX: forward mode through the ABA recursion (a function per
    direction, no LDL^T); one more coordinate: the composed LDL^T solve; the header says which."""
    for N, route in ((FD_RECURSION_MAX, "recursion"), (FD_RECURSION_MAX + 1, "solve")):
        assert fd_route(N) == route
        _check_route(_route_files(N, "auto"), route)


def test_the_route_option_overrides_the_size():
    """Options.fd_route (gen-rp --fd-route): the solve for a small robot, the recursion for
    one past FD_RECURSION_MAX, a bad name refused."""
    assert fd_route(4, "solve") == "solve" and fd_route(FD_RECURSION_MAX + 5, "recursion") == "recursion"
    assert fd_route(4) == "recursion" and fd_route(FD_RECURSION_MAX + 1) == "solve"
    _check_route(_route_files(4, "solve"), "solve")
    _check_route(_route_files(FD_RECURSION_MAX + 1, "recursion"), "recursion")
    with pytest.raises(ValueError, match="fd route must be one of auto, recursion, solve"):
        Options(fd_route="fast")


def _check_route(files, route):
    c, h = files["ch.c"], files["ch.h"]
    solve = route == "solve"
    assert ("static int ch_deriv_ldlt(" in c) == solve
    assert ("static void ch_forward_dynamics_derivatives_0(" in c) == (not solve)
    assert ("ch_inverse_dynamics_derivatives(p, theta, dtheta, dd, jq, jv);" in c) == solve
    assert ("3 NDOF right-hand sides, O(NDOF^3)" in h) == solve
    assert ("differentiation of its articulated-body recursion" in h) == (not solve)
