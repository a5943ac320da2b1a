"""Analytical derivatives (derive/derivatives.py), evaluated with numpy: inverse dynamics
by forward mode through the recursion, forward dynamics by dFD/dx = -I^-1 dID/dx at
ddtheta = FD(x), against Pinocchio's computeRNEADerivatives / computeABADerivatives and
against central differences of the recursions, on random robots (RP, R, P joints,
twists, anisotropic J, tip masses, any gravity)."""
from functools import lru_cache

import numpy as np
import pytest

from conftest import random_robot, robot_states, slow_except
from gen_rp.checks import pinocchio as pin_check
from gen_rp.checks.evaluate import evaluator, jacobians_evaluator, recursion_evaluator
from gen_rp.cse import count_ops
from gen_rp.derive.aba import derive_forward
from gen_rp.derive.derivatives import inverse_dynamics_derivatives
from gen_rp.derive.gibbs_appell import derive, derive_inverse

def rel_err(a, b):
    """conftest.rel_err with the scale floored at 1e-6: a derivative that vanishes (du/dl_1
    of one P joint) is exactly 0 here and round-off (1e-17) in Pinocchio."""
    a, b = np.asarray(a), np.asarray(b)
    axes = tuple(range(1, a.ndim))
    scale = np.maximum(np.max(np.abs(b), axis=axes), 1e-6)
    return float(np.max(np.max(np.abs(a - b), axis=axes) / scale))


CASES = [(n, seed) for n in range(1, 7) for seed in (1, 2)]
FAST_SOME = slow_except(CASES, [(1, 1), (2, 2), (3, 1), (4, 2)])  # make test-fast


@lru_cache(maxsize=None)
def case(n, seed):
    rng = np.random.default_rng(1000 * n + seed)
    robot = random_robot(rng, n)
    inv = derive_inverse(robot)
    jac = inverse_dynamics_derivatives(robot, inv)
    ga = derive(robot)
    return (robot, jacobians_evaluator(jac), recursion_evaluator(inv), recursion_evaluator(derive_forward(robot)),
            evaluator(robot, ga.definitions, ga.inertia, ga.rhs))


def _states(robot, seed, count=12):
    rng = np.random.default_rng(seed)
    theta, dtheta, u = robot_states(rng, robot, count)
    return theta, dtheta, u, rng.normal(size=theta.shape)


def _pinocchio(fn, p, *arrays):
    rows = [fn(p, *xs) for xs in zip(*arrays)]
    return [np.array(col) for col in zip(*rows)]


@pytest.mark.parametrize("n, seed", FAST_SOME)
def test_inverse_dynamics_derivatives_equal_pinocchio(n, seed):
    robot, jac, _, _, _ = case(n, seed)
    p = robot.params()
    theta, dtheta, _, ddtheta = _states(robot, seed)
    got = jac(p, theta, dtheta, ddtheta)
    _, dq, dv, _ = _pinocchio(pin_check.rnea_derivatives, p, theta, dtheta, ddtheta)
    assert rel_err(got["du_dtheta"], dq) <= 1e-9
    assert rel_err(got["du_ddtheta"], dv) <= 1e-9


def _central(f, x, h):
    """Columns d f / d x_j by central differences, f: (B, N) -> (B, M)."""
    cols = []
    for j in range(x.shape[1]):
        e = np.zeros_like(x)
        e[:, j] = h
        cols.append((f(x + e) - f(x - e)) / (2 * h))
    return np.stack(cols, axis=2)


@pytest.mark.parametrize("n, seed", FAST_SOME)
def test_inverse_dynamics_derivatives_equal_central_differences_of_the_recursion(n, seed):
    robot, jac, inv, _, _ = case(n, seed)
    p = robot.params()
    theta, dtheta, _, ddtheta = _states(robot, 7 + seed)
    got = jac(p, theta, dtheta, ddtheta)
    h = 1e-6
    dq = _central(lambda t: inv(p, t, dtheta, ddtheta)[0], theta, h)
    dv = _central(lambda v: inv(p, theta, v, ddtheta)[0], dtheta, h)
    assert rel_err(got["du_dtheta"], dq) <= 1e-7
    assert rel_err(got["du_ddtheta"], dv) <= 1e-7


@pytest.mark.parametrize("n, seed", FAST_SOME)
def test_forward_dynamics_derivatives_by_carpentier_mansard_equal_pinocchio(n, seed):
    """dFD/dx = -I^-1 dID/dx at ddtheta = FD(x), dFD/du = I^-1: the route the C takes."""
    robot, jac, _, fd, ga = case(n, seed)
    p = robot.params()
    theta, dtheta, u, _ = _states(robot, 20 + seed)
    dd, _ = fd(p, theta, dtheta, u)
    I, _ = ga(p, theta, dtheta, u)
    d = jac(p, theta, dtheta, dd)
    Iinv = np.linalg.inv(I)
    ref_dd, ref_dq, ref_dv, ref_Minv = _pinocchio(pin_check.aba_derivatives, p, theta, dtheta, u)
    assert rel_err(dd, ref_dd) <= 1e-9
    assert rel_err(-Iinv @ d["du_dtheta"], ref_dq) <= 1e-9
    assert rel_err(-Iinv @ d["du_ddtheta"], ref_dv) <= 1e-9
    assert rel_err(Iinv, ref_Minv) <= 1e-9


def test_a_wrong_seed_is_caught():
    """The oracle can fail: dropping the cosine's seed (as if c_i were constant) breaks it."""
    robot = random_robot(np.random.default_rng(5), 2, joints=["RP", "RP"])
    from gen_rp.derive import derivatives

    seeds = derivatives.coordinate_seeds(robot)
    del seeds[robot.cos[1]]
    rec = derive_inverse(robot)
    N = robot.ndof
    dirs = [("theta", k) for k in range(N)] + [("dtheta", k) for k in range(N)]
    defs, rows, _ = derivatives.forward_mode(rec.definitions, list(rec.outputs), seeds, dirs)
    good = inverse_dynamics_derivatives(robot, rec)
    bad = derivatives.Jacobians(robot, defs, {"du_dtheta": good.matrices["du_dtheta"].__class__(
        N, N, lambda i, j: rows[i][j])}, rec.inputs, "bad")
    p = robot.params()
    theta, dtheta, _, ddtheta = _states(robot, 3)
    _, dq, _, _ = _pinocchio(pin_check.rnea_derivatives, p, theta, dtheta, ddtheta)
    assert rel_err(jacobians_evaluator(bad)(p, theta, dtheta, ddtheta)["du_dtheta"], dq) > 1e-3


def _new_definitions(n):
    robot = random_robot(np.random.default_rng(n), n, joints=["RP"] * n)
    rec = derive_inverse(robot)
    jac = inverse_dynamics_derivatives(robot, rec)
    return jac, len(jac.definitions) - len(rec.definitions)


def test_derivatives_stay_small_pieces_and_grow_as_n_squared():
    """No expansion: every definition and output is a short expression, and their number
    is O(n) per direction (2N directions), O(n^2) in all: doubling n at most quadruples
    it (measured: 779 new definitions at n = 4, 3275 at n = 8)."""
    jac4, new4 = _new_definitions(4)
    jac8, new8 = _new_definitions(8)
    for jac in (jac4, jac8):
        assert max(count_ops(e).arithmetic for _, e in jac.definitions) <= 40
        assert all(count_ops(e).arithmetic <= 40 for m in jac.matrices.values() for e in m)
    assert 0 < new8 <= 4.3 * new4
