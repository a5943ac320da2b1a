"""The Gibbs-Appell derivation against Lagrange, the numpy reference and physics."""
import numpy as np
import pytest
import sympy as sp

from conftest import (SEED_DTHETA, SEED_I, SEED_RE_MOVING, SEED_RE_REST, SEED_THETA,
                      random_chain, rel_err, robot_states)
from gen_rp.checks import reference
from gen_rp.description import Robot
from gen_rp.checks.evaluate import evaluator
from gen_rp.derive.gibbs_appell import derive
from gen_rp.derive.lagrange import derive_lagrange
from gen_rp.derive.methods import derive_with, same_function, trig_difference
from gen_rp.params import Params


def evaluate(d):
    return evaluator(d.robot, d.definitions, d.inertia, d.rhs)


@pytest.mark.parametrize("method", [derive, derive_lagrange])
def test_seed_example(method):
    ev = evaluate(method(Robot(3)))
    p = Params.seed(3)
    I, Re = ev(p, SEED_THETA, np.zeros(6), np.ones(6))
    np.testing.assert_allclose(I[0], SEED_I, atol=1e-9, rtol=0)
    np.testing.assert_allclose(Re[0], SEED_RE_REST, atol=1e-9, rtol=0)
    _, Re = ev(p, SEED_THETA, SEED_DTHETA, np.ones(6))
    np.testing.assert_allclose(Re[0], SEED_RE_MOVING, atol=1e-9, rtol=0)


def test_numbers_substituted_on_request():
    robot = Robot(3)
    d = derive(robot).substitute(robot.parameter_values())
    I, Re = d.expanded()
    assert not (I.free_symbols | Re.free_symbols) & set(robot.parameters)
    sub = {robot.sin[i]: sp.sin(SEED_THETA[i]) for i in range(3)}
    sub.update({robot.cos[i]: sp.cos(SEED_THETA[i]) for i in range(3)})
    sub.update({robot.l[i]: SEED_THETA[3 + i] for i in range(3)})
    np.testing.assert_allclose(np.array(I.xreplace(sub), dtype=float), SEED_I, atol=1e-9)


@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_gibbs_appell_equals_lagrange_numerically(rng, n):
    robot, p = random_chain(rng, n)
    theta, dtheta, u = robot_states(rng, robot, 60)
    I_ga, Re_ga = evaluate(derive(robot))(p, theta, dtheta, u)
    I_la, Re_la = evaluate(derive_lagrange(robot))(p, theta, dtheta, u)
    assert rel_err(I_ga, I_la) <= 1e-12
    assert rel_err(Re_ga, Re_la) <= 1e-12


@pytest.mark.parametrize("method", ["lagrange", "kane"])
@pytest.mark.parametrize("n,alpha", [(1, (0,)), (2, (0, 0)), (2, (0, sp.pi / 2)), (3, (0, 0, 0))])
def test_gibbs_appell_equals_lagrange_and_kane_symbolically(method, n, alpha):
    robot = Robot(n, alpha)
    I_ga, Re_ga = derive(robot).expanded()
    other = derive_with(robot, method)
    for a, b in zip(list(I_ga) + list(Re_ga), list(other.inertia) + list(other.rhs)):
        assert trig_difference(robot, a, b) == {}


def test_symbolic_comparison_detects_a_wrong_term():
    """The exact comparison can fail: a term too many in Re and it must."""
    robot = Robot(2)
    _, Re_ga = derive(robot).expanded()
    la = derive_with(robot, "lagrange")
    wrong = robot.L[0] * robot.dq[1] ** 2 * robot.sin[1] ** 2
    assert trig_difference(robot, Re_ga[0] + wrong, la.rhs[0]) != {}
    # s^2 + c^2 - 1 is zero, whatever its coefficient
    assert trig_difference(robot, Re_ga[0] + wrong * (robot.sin[0]**2 + robot.cos[0]**2 - 1), la.rhs[0]) == {}
    assert same_function(robot, [Re_ga[0] + wrong], [la.rhs[0]]) == "no"
    assert same_function(robot, [Re_ga[0] + 1e-3 * wrong], [la.rhs[0]]) == "no"
    assert same_function(robot, [Re_ga[0] + 1e-15 * wrong], [la.rhs[0]]) == "yes (floats)"
    assert same_function(robot, [Re_ga[0]], [la.rhs[0]]) == "yes"


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 6])
def test_gibbs_appell_equals_numeric_reference(rng, n):
    robot, p = random_chain(rng, n, twist=n != 3)  # n = 3 planar, the others twisted
    theta, dtheta, u = robot_states(rng, robot, 200)
    I, Re = evaluate(derive(robot))(p, theta, dtheta, u)
    assert rel_err(I, reference.mass_matrix(p, theta)) <= 1e-12
    assert rel_err(Re, reference.rhs(p, theta, dtheta, u)) <= 1e-12


def test_anisotropic_J_matters_in_space(rng):
    """With a twist and a full J the gyroscopic term changes Re: the check is not vacuous."""
    robot, p = random_chain(rng, 2)
    theta, dtheta, u = robot_states(rng, robot, 20)
    _, Re = evaluate(derive(robot))(p, theta, dtheta, u)
    p_iso = Params(p.L, p.mu, np.tile(np.eye(3) * 1e-3, (2, 1, 1)), p.gravity, p.alpha)
    assert rel_err(Re, reference.rhs(p_iso, theta, dtheta, u)) > 1e-6


@pytest.mark.parametrize("n", [2, 5])
def test_inertia_symmetric_positive_definite(rng, n):
    robot, p = random_chain(rng, n)
    theta, dtheta, u = robot_states(rng, robot, 300)
    I, _ = evaluate(derive(robot))(p, theta, dtheta, u)
    np.testing.assert_array_equal(I, np.swapaxes(I, 1, 2))
    assert np.linalg.eigvalsh(I).min() > 0


@pytest.mark.parametrize("n", [2, 4])
def test_power_balance(rng, n):
    """d/dt (T + V) = u . Theta', with Theta'' from the derivation and T, V from the rods."""
    robot, p = random_chain(rng, n)
    theta, dtheta, u = robot_states(rng, robot, 30)
    I, Re = evaluate(derive(robot))(p, theta, dtheta, u)
    dd = np.linalg.solve(I, Re[..., None])[..., 0]
    h = 1e-5

    def E(t):  # T + V along Theta + t Theta' + t^2/2 Theta''
        T, V = reference.energy(p, theta + t * dtheta + t * t / 2 * dd, dtheta + t * dd)
        return T + V

    # central differences at h and h/2, Richardson-extrapolated: their h^2 error (large when
    # Theta'' is, ~1e-6 at |Theta''| = 50) cancels
    dE = (4 * (E(h / 2) - E(-h / 2)) / h - (E(h) - E(-h)) / (2 * h)) / 3
    power = np.sum(u * dtheta, axis=1)
    np.testing.assert_allclose(dE, power, rtol=1e-6, atol=1e-6)


def test_intermediates_keep_expressions_small():
    """Naming intermediates: no definition grows with n."""
    d = derive(Robot(12))
    assert max(sp.count_ops(e) for _, e in d.definitions) < 60
    assert all(sp.count_ops(e) < 60 for e in list(d.inertia) + list(d.rhs))
