"""The generated O(n) routes in C (P_forward_dynamics: articulated-body, P_inverse_dynamics)
and the LDL^T route (P_forward_dynamics_ldlt), through cffi, against numpy Newton-Euler,
the symbolic recursions and Pinocchio."""
import numpy as np
import pytest

from conftest import DYNAMICS, random_chain, random_robot, rel_err, robot_states, slow_from
from gen_rp.checks import reference
from gen_rp.checks.evaluate import recursion_evaluator
from gen_rp.description import Robot
from gen_rp.ffi import load
from gen_rp.derive.gibbs_appell import derive_inverse
from gen_rp.params import Params
from gen_rp.options import Options


def _check(model, p, states, tol):
    theta, dtheta, u = states
    rng = np.random.default_rng(len(theta))
    expect = reference.forward_dynamics(p, theta, dtheta, u)
    for route in (model.forward_dynamics, model.forward_dynamics_ldlt):
        status, dd = route(theta, dtheta, u)
        assert (status == 0).all()
        assert rel_err(dd, expect) <= tol
    ddtheta = rng.normal(size=theta.shape)
    status, tau = model.inverse_dynamics(theta, dtheta, ddtheta)
    assert (status == 0).all()
    assert rel_err(tau, reference.inverse_dynamics(p, theta, dtheta, ddtheta)) <= tol
    _, dd = model.forward_dynamics(theta, dtheta, u)
    _, back = model.inverse_dynamics(theta, dtheta, dd)
    assert rel_err(back, u) <= (1e-10 if model.real == "double" else 1e-3)
    return ddtheta, tau


@pytest.mark.parametrize("n", slow_from([1, 2, 3, 4, 6], 4))
def test_c_double_seed_chains(rng, n):
    robot, p = random_chain(rng, n, twist=n % 2 == 0)
    model = load(robot, Options(prefix=f"rp{n}f", functions=DYNAMICS))
    model.params = p
    states = robot_states(rng, robot, 100)
    ddtheta, tau = _check(model, p, states, 1e-12)
    # the C is its own symbolic recursion, printed and compiled
    sym = recursion_evaluator(derive_inverse(model.robot))
    assert rel_err(tau, sym(p, states[0], states[1], ddtheta)[0]) <= 1e-13


@pytest.mark.parametrize("n,seed", [(3, 1)] + [pytest.param(n, s, marks=pytest.mark.slow) for n, s in ((5, 2), (7, 3))])
def test_c_double_mixed_joints_and_tip_masses(n, seed):
    rng = np.random.default_rng(seed)
    robot = random_robot(rng, n)
    model = load(robot, Options(functions=DYNAMICS))
    _check(model, robot.params(), robot_states(rng, robot, 60), 1e-12)


@pytest.mark.parametrize("n", slow_from([1, 3, 5], 5))
def test_c_float(rng, n):
    robot, p = random_chain(rng, n, twist=n != 3)
    model = load(robot, Options(real="float", prefix=f"rp{n}f", functions=DYNAMICS))
    model.params = p
    assert model.inverse_dynamics(np.zeros(2 * n), np.zeros(2 * n), np.zeros(2 * n))[1].dtype == np.float32
    _check(model, p, robot_states(rng, robot, 100), 1e-4)


def test_errors_leave_output_untouched():
    model = load(2)
    theta, dtheta, u = np.array([0.1, 0.2, 0.5, 0.5]), np.zeros(4), np.ones(4)
    keep = np.full(4, 7.0)
    for bad in (np.nan, np.inf, -np.inf):
        for k in range(3):
            args = [theta.copy(), dtheta.copy(), u.copy()]
            args[k][1] = bad
            for route in (model.forward_dynamics, model.inverse_dynamics):
                status, out = route(*args, out=keep)
                assert status == 1 and (out == keep).all()
    p = Params.seed(2)
    p.mu[1] = 0.0
    p.J[1] = 0.0
    model.params = p
    status, out = model.forward_dynamics(theta, dtheta, u, out=keep)
    assert status == 2 and (out == keep).all()
    p.mu[1], p.J[1] = 2.0, np.eye(3) * 1e-3
    p.gravity[0] = np.nan
    model.params = p
    for route in (model.forward_dynamics, model.inverse_dynamics):
        status, out = route(theta, dtheta, u, out=keep)
        assert status == 1 and (out == keep).all()


def test_a_nonfinite_result_is_refused():
    """Finite inputs, an overflowing result: refused, nothing written."""
    model = load(2)
    keep = np.full(4, 7.0)
    theta = np.array([0.1, 0.2, 0.5, 0.5])
    status, out = model.inverse_dynamics(theta, np.full(4, 1e200), np.zeros(4), out=keep)
    assert status == 1 and (out == keep).all()
    status, out = model.forward_dynamics(theta, np.full(4, 1e200), np.zeros(4), out=keep)
    assert status == 1 and (out == keep).all()


def test_a_singular_inner_joint_is_refused():
    """Link 1 of a planar arm without mass: its four joints move link 2, a body with three
    planar degrees of freedom, so I is singular at every state.  Give link 1 a rotational
    inertia J_1 (still no mass) and it has four, except with link 2 in line (q_2 = 0),
    where l_1 and l_2 slide link 2 along the same line.  Both routes agree."""
    model = load(2)
    p = Params.seed(2)
    theta = np.array([[0.3, 0.0, 0.5, 0.5], [-1.0, 0.5, 0.2, 0.9]])
    for J1, expect in ((0.0, [2, 2]), (1e-3, [2, 0])):
        p.mu[0], p.J[0] = 0.0, np.eye(3) * J1
        model.params = p
        for route in (model.forward_dynamics, model.forward_dynamics_ldlt):
            assert list(route(theta, np.zeros((2, 4)), np.ones((2, 4)))[0]) == expect


def test_forward_dynamics_alone_needs_no_mass_matrix(tmp_path):
    """functions=("forward_dynamics",) emits the O(n) route without I, Re or the LDL^T."""
    model = load(3, options=Options(prefix="rp3only", functions=("forward_dynamics",)))
    assert not hasattr(model.lib, "rp3only_dynamics")
    p = Params.seed(3)
    theta, dtheta, u = robot_states(np.random.default_rng(0), Robot(3), 20)
    status, dd = model.forward_dynamics(theta, dtheta, u)
    assert (status == 0).all() and rel_err(dd, reference.forward_dynamics(p, theta, dtheta, u)) <= 1e-12


@pytest.mark.slow
def test_c_matches_pinocchio(rng):
    pin = pytest.importorskip("pinocchio")
    from gen_rp.checks.pinocchio import build_model, order

    robot = random_robot(rng, 4, joints=("RP", "R", "P", "RP"))
    model = load(robot, Options(functions=DYNAMICS))
    p = robot.params()
    pm = build_model(p)
    data = pm.createData()
    k = order(p)
    theta, dtheta, u = robot_states(rng, robot, 20)
    ddtheta = rng.normal(size=theta.shape)
    _, dd = model.forward_dynamics(theta, dtheta, u)
    _, tau = model.inverse_dynamics(theta, dtheta, ddtheta)
    for b in range(len(theta)):
        q, v, a, f = (np.zeros(robot.ndof) for _ in range(4))
        q[k], v[k], a[k], f[k] = theta[b], dtheta[b], ddtheta[b], u[b]
        assert rel_err(dd[b][None], pin.aba(pm, data, q, v, f)[k][None]) <= 1e-11
        assert rel_err(tau[b][None], pin.rnea(pm, data, q, v, a)[k][None]) <= 1e-12


@pytest.mark.slow
@pytest.mark.parametrize("real", ["double", "float"])
def test_ldlt_in_loops_beyond_the_unrolled_size(rng, tmp_path, real):
    """N > LDLT_UNROLL_MAX: the LDL^T runs as loops; same answers, strict C and C++."""
    import subprocess

    from gen_rp.backends.c.ldlt import LDLT_UNROLL_MAX
    from gen_rp.pipeline import generate
    from gen_rp.files import write_files

    n = LDLT_UNROLL_MAX // 2 + 1
    robot = Robot(n, alpha=tuple(rng.uniform(-1, 1, n)))
    files = generate(robot, Options(real=real, functions=("forward_dynamics_ldlt", "forward_dynamics"))).files
    assert "for (j = 0; j <" in files[f"rp{n}.c"]
    write_files(files, tmp_path)
    for cmd in (["gcc", "-std=c99"], ["g++", "-x", "c++"]):
        res = subprocess.run([*cmd, "-O1", "-Wall", "-Wextra", "-Wpedantic", "-Wshadow", "-Wconversion",
                              "-Wdouble-promotion", "-Wfloat-equal", "-Werror", "-c", str(tmp_path / f"rp{n}.c"),
                              "-o", str(tmp_path / "x.o")], capture_output=True, text=True)
        assert res.returncode == 0, res.stderr
    model = load(robot, Options(real=real, functions=("forward_dynamics_ldlt", "forward_dynamics")),
                 out_dir=tmp_path)  # the files just compiled
    p = robot.params()
    theta, dtheta, u = robot_states(rng, robot, 50)
    s1, a = model.forward_dynamics_ldlt(theta, dtheta, u)
    s2, b = model.forward_dynamics(theta, dtheta, u)
    assert (s1 == 0).all() and (s2 == 0).all()
    expect = reference.forward_dynamics(p, theta, dtheta, u)
    assert rel_err(a, expect) <= (1e-11 if real == "double" else 1e-3)
    p0 = robot.params()
    p0.mu[-1] = 0.0
    p0.J[-1] = 0.0  # a massless tip link: I singular, code 2, output untouched
    model.params = p0
    out = np.full(robot.ndof, 7.0, model.dtype)
    status, _ = model.forward_dynamics_ldlt(theta[0], dtheta[0], u[0], out=out)
    assert status == 2 and (out == 7.0).all()
