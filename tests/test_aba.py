"""O(n) forward dynamics (articulated-body) and inverse dynamics (Gibbs-Appell with the
accelerations in), evaluated numerically, against numpy Newton-Euler, the mass-matrix
route and Pinocchio, on random robots with RP, R and P joints, twists and tip masses."""
from functools import lru_cache

import numpy as np
import pytest
import sympy as sp

from conftest import random_robot, rel_err, robot_states, slow_from
from gen_rp.checks import reference
from gen_rp.derive.aba import derive_forward
from gen_rp.description import Link, Robot
from gen_rp.checks.evaluate import evaluator, recursion_evaluator
from gen_rp.derive.gibbs_appell import Recursion, derive, derive_inverse


@lru_cache(maxsize=None)
def case(n, seed):
    """A random robot and its three derivations, evaluated with numpy (shared by tests)."""
    rng = np.random.default_rng(seed)
    robot = random_robot(rng, n)
    fd, inv, ga = derive_forward(robot), derive_inverse(robot), derive(robot)
    return robot, recursion_evaluator(fd), recursion_evaluator(inv), evaluator(robot, ga.definitions,
                                                                                 ga.inertia, ga.rhs)


SIZES = slow_from(range(1, 11), 6)
pytestmark = pytest.mark.xdist_group("aba")  # case() derives once per worker


@pytest.mark.parametrize("n", SIZES)
def test_forward_dynamics_equals_solve_of_newton_euler(n):
    robot, fd, _, ga = case(n, 100 + n)
    p = robot.params()
    rng = np.random.default_rng(n)
    theta, dtheta, u = robot_states(rng, robot, 100)
    dd, pivots = fd(p, theta, dtheta, u)
    I_ref = reference.mass_matrix(p, theta)
    expect = np.linalg.solve(I_ref, reference.rhs(p, theta, dtheta, u)[..., None])[..., 0]
    assert rel_err(dd, expect) <= 1e-12
    I, Re = ga(p, theta, dtheta, u)  # and the symbolic mass-matrix route
    assert rel_err(dd, np.linalg.solve(I, Re[..., None])[..., 0]) <= 1e-12
    assert (pivots > 0).all()


@pytest.mark.parametrize("n", SIZES)
def test_inverse_dynamics_inverts_forward_and_equals_I_ddtheta_minus_Re(n):
    robot, fd, inv, ga = case(n, 100 + n)
    p = robot.params()
    rng = np.random.default_rng(50 + n)
    theta, dtheta, u = robot_states(rng, robot, 100)
    dd, _ = fd(p, theta, dtheta, u)
    back, _ = inv(p, theta, dtheta, dd)
    assert rel_err(back, u) <= 1e-10
    ddtheta = rng.normal(size=theta.shape)
    tau, _ = inv(p, theta, dtheta, ddtheta)
    I, Re0 = ga(p, theta, dtheta, np.zeros_like(u))
    assert rel_err(tau, np.einsum("bij,bj->bi", I, ddtheta) - Re0) <= 1e-12
    assert rel_err(tau, reference.inverse_dynamics(p, theta, dtheta, ddtheta)) <= 1e-12


def _determinant_pivots(robot):
    """Indices of det D_i among the pivots: from the tip, a 2-DOF joint gives
    (D_qq, det D), a 1-DOF joint (D)."""
    out, k = [], 0
    for i in range(robot.n - 1, -1, -1):
        k += len(robot.links[i].free)
        out.append(k - 1)
    return out


@pytest.mark.slow
def test_pivots_factor_the_determinant_of_I():
    """The ABA is a block LDL^T of I from the tip: det I = prod det D_i.  A pivot list
    that is not that (a wrong D, a missing joint) fails here."""
    for n in (1, 4, 7):
        robot, fd, _, ga = case(n, 100 + n)
        p = robot.params()
        theta, dtheta, u = robot_states(np.random.default_rng(n), robot, 30)
        _, pivots = fd(p, theta, dtheta, u)
        I, _ = ga(p, theta, dtheta, u)
        det = np.prod(pivots[:, _determinant_pivots(robot)], axis=1)
        np.testing.assert_allclose(det, np.linalg.det(I), rtol=1e-10)


def test_massless_tip_link_has_a_zero_pivot():
    robot = Robot(links=[Link(), Link(mu=0.0, J=0.0)])
    fd = recursion_evaluator(derive_forward(robot))
    with np.errstate(divide="ignore", invalid="ignore"):  # 1/det = inf: the result is void
        _, pivots = fd(robot.params(), [0.1, 0.2, 0.5, 0.5], [0.0] * 4, [1.0] * 4)
    assert pivots[0, 0] == 0 and pivots[0, 1] == 0  # link 2's D is exactly 0


@pytest.mark.parametrize("n,joints", [(3, None), (4, ("RP", "R", "P", "RP"))])
def test_pinocchio_rnea_and_aba_agree(n, joints):
    pin = pytest.importorskip("pinocchio")
    from gen_rp.checks.pinocchio import build_model, order

    rng = np.random.default_rng(7 + n)
    robot = random_robot(rng, n, joints)
    p = robot.params()
    fd, inv = recursion_evaluator(derive_forward(robot)), recursion_evaluator(derive_inverse(robot))
    model = build_model(p)
    data = model.createData()
    k = order(p)
    theta, dtheta, u = robot_states(rng, robot, 20)
    dd, _ = fd(p, theta, dtheta, u)
    ddtheta = rng.normal(size=theta.shape)
    tau, _ = inv(p, theta, dtheta, ddtheta)
    for b in range(len(theta)):
        q, v, a, f = (np.zeros(robot.ndof) for _ in range(4))
        q[k], v[k], a[k], f[k] = theta[b], dtheta[b], ddtheta[b], u[b]
        assert rel_err(tau[b][None], pin.rnea(model, data, q, v, a)[k][None]) <= 1e-12
        assert rel_err(dd[b][None], pin.aba(model, data, q, v, f)[k][None]) <= 1e-11


def _planted(rec: Recursion, symbol_name: str, drop) -> Recursion:
    """A copy of rec with `drop` set to 0 inside the definition of one intermediate."""
    defs = [(s, e.xreplace({drop: 0}) if s.name == symbol_name else e) for s, e in rec.definitions]
    assert defs != rec.definitions, "the planted error changed nothing"
    return Recursion(rec.robot, defs, rec.outputs, rec.inputs, rec.method, rec.pivots, rec.pivot_scales)


def test_a_dropped_coriolis_term_is_caught():
    """Planted errors: the slide's Coriolis term 2 l' w x x of link 2 left out of the
    ABA's velocity term c_2 and out of the inverse dynamics' a_S of link 2."""
    robot = random_robot(np.random.default_rng(3), 3, ("RP", "RP", "RP"))
    p = robot.params()
    theta, dtheta, u = robot_states(np.random.default_rng(4), robot, 50)
    dl2 = robot.dl[1]
    fd = derive_forward(robot)
    wrong_fd = recursion_evaluator(_planted(fd, "c2_4", dl2))(p, theta, dtheta, u)[0]
    right_fd = recursion_evaluator(fd)(p, theta, dtheta, u)[0]
    expect = reference.forward_dynamics(p, theta, dtheta, u)
    assert rel_err(right_fd, expect) <= 1e-12
    assert rel_err(wrong_fd, expect) > 1e-6
    inv = derive_inverse(robot)
    wrong_id = recursion_evaluator(_planted(inv, "aAS2_y", dl2))(p, theta, dtheta, expect)[0]
    assert rel_err(wrong_id, u) > 1e-6


@pytest.mark.slow
def test_intermediates_keep_expressions_small():
    robot = Robot(12, alpha=(0.3,) * 12)
    for rec in (derive_forward(robot), derive_inverse(robot)):
        assert max(sp.count_ops(e) for _, e in rec.definitions) < 60
        assert all(sp.count_ops(e) < 60 for e in rec.outputs)


def test_outputs_read_only_their_inputs():
    robot = random_robot(np.random.default_rng(5), 4)
    for rec, other in ((derive_forward(robot), robot.ddtheta), (derive_inverse(robot), robot.u)):
        defined = {s for s, _ in rec.definitions}
        used = set().union(*(e.free_symbols for _, e in rec.definitions), *(e.free_symbols for e in rec.outputs))
        assert used - defined <= set(rec.inputs)
        assert not used & set(other)
