"""The RK4 loop in C with joint stops: energy, work, stops, and a pure-Python twin."""
import numpy as np
import pytest

from conftest import SEED_THETA, SIMULATED
from gen_rp.checks import reference
from gen_rp.description import Robot
from gen_rp.ffi import load
from gen_rp.options import Options
from gen_rp.params import Params
from gen_rp.checks.simulator import simulate as python_simulate
from gen_rp.stops import default_stops


def _energy(p, X):
    N = 2 * p.n
    T, V = reference.energy(p, X[:, :N], X[:, N:])
    return T + V


def _free_case(brisk=False):
    """u = 0, no gravity: no extension reaches a stop within 1.5 s (0.5 s if brisk)."""
    p = Params.seed(3)
    p.gravity = np.zeros(3)
    if brisk:
        return p, np.r_[0.3, -0.5, 0.8, 0.5, 0.5, 0.5, 2.0, -1.5, 1.8, 0.0, -0.3, -0.2]
    return p, np.r_[0.3, -0.5, 0.8, 0.5, 0.5, 0.5, 0.6, -0.4, 0.5, 0.05, -0.05, 0.02]


def _run(model, p, x0, u, dt, t_end):
    model.params = p
    steps = int(round(t_end / dt))
    status, trace, _, lock, stats = model.simulate(x0.copy(), u, dt, steps)
    assert status == 0
    return np.vstack([x0, trace]), lock, stats


@pytest.fixture(scope="module")
def model():
    return load(3, Options(sim=True, functions=SIMULATED))


def _drift(model, p, x0, dt, t_end):
    X, _, stats = _run(model, p, x0, np.zeros(6), dt, t_end)
    assert stats["contacts"] == 0
    assert (X[:, 3:6] > 0.01).all() and (X[:, 3:6] < 0.99).all()
    E = _energy(p, X)
    return np.max(np.abs(E - E[0])) / abs(E[0])


def test_energy_conserved(model):
    p, x0 = _free_case()
    assert _drift(model, p, x0, 1e-4, 1.5) <= 1e-8


def test_fourth_order(model):
    """Halving dt divides RK4's energy error by about 2^4 = 16."""
    p, x0 = _free_case(brisk=True)
    drifts = [_drift(model, p, x0, dt, 0.5) for dt in (0.02, 0.01, 0.005)]
    for coarse, fine in zip(drifts, drifts[1:]):
        assert 12 < coarse / fine < 20, drifts


@pytest.mark.parametrize("gravity,u", [
    (0.0, [12.0, 3.0, 0.5, 2.0, 1.0, 0.5]),
    (10.0, [0.3, -0.2, 0.1, 0.5, 0.4, 0.3]),  # gravity is in V: u alone balances T + V
])
def test_work_of_inputs_equals_energy_change(model, gravity, u):
    p = Params.seed(3)
    p.gravity = np.array([0.0, -gravity, 0.0])
    u = np.array(u)
    x0 = np.r_[0.0, 0.2, 0.4, 0.5, 0.5, 0.5, np.zeros(6)]
    dt = 1e-4
    X, _, stats = _run(model, p, x0, u, dt, 0.5)
    assert stats["contacts"] == 0
    power = X[:, 6:] @ u
    work = np.concatenate([[0.0], np.cumsum((power[1:] + power[:-1]) / 2 * dt)])
    dE = _energy(p, X) - _energy(p, X[:1])
    np.testing.assert_allclose(dE, work, atol=1e-7 * max(1.0, np.abs(dE).max()))
    assert np.abs(dE).max() > 0.1  # something really happened


@pytest.mark.slow
def test_seed_example_stays_within_stops_and_matches_python(model):
    p = Params.seed(3)
    x0 = np.r_[SEED_THETA, np.zeros(6)]
    dt, steps = 1e-3, 1500  # the seed's 1.5 s
    X, _, stats = _run(model, p, x0, np.ones(6), dt, steps * dt)
    l = X[:, 3:6]
    assert (l >= 0).all() and (l <= p.L).all()
    assert stats["contacts"] >= 3 and stats["releases"] >= 1  # stops hit, and left
    Y = np.vstack([x0, python_simulate(p, x0, np.ones(6), dt, steps, *default_stops(Robot(3)))[0]])
    np.testing.assert_allclose(X, Y, atol=1e-10)


def test_stop_holds_while_pushed_and_releases_when_pulled(model):
    p = Params.seed(1)
    p.gravity = np.zeros(3)
    model1 = load(1, Options(sim=True, functions=SIMULATED))
    model1.params = p
    x = np.array([0.0, 0.5, 0.0, 0.0])
    status, trace, x, lock, stats = model1.simulate(x, np.array([0.0, 2.0]), 1e-3, 1500)
    assert status == 0 and lock[1] == 1 and stats["contacts"] == 1
    hit = np.argmax(trace[:, 1] >= 1.0)
    assert 0 < hit < 1500
    np.testing.assert_array_equal(trace[hit:, 1], 1.0)     # held at l = L while pushed
    np.testing.assert_array_equal(trace[hit:, 3], 0.0)
    status, trace, x, lock, stats = model1.simulate(x, np.array([0.0, -2.0]), 1e-3, 200, lock=lock)
    assert status == 0 and lock[1] == 0 and stats["releases"] == 1
    assert trace[-1, 1] < 1.0 and trace[-1, 3] < 0                   # pulled back off the stop
    assert (np.diff(trace[:, 1]) <= 0).all()


def test_inelastic_contact_loses_energy_and_stops_the_link(model):
    p = Params.seed(3)
    p.gravity = np.zeros(3)
    x0 = np.r_[0.0, 0.0, 0.0, 0.5, 0.5, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, -2.0]
    X, lock, stats = _run(model, p, x0, np.zeros(6), 1e-3, 0.4)
    assert stats["contacts"] >= 1 and lock[5] == -1
    assert X[-1, 5] == 0.0 and X[-1, 11] == 0.0
    E = _energy(p, X)
    assert E[-1] < E[0] - 1e-3


@pytest.mark.slow
def test_adaptive_method_agrees_with_c_rk4():
    """scipy's DOP853 with the stops as located events, against the C loop."""
    from gen_rp.simulate import run, run_adaptive

    robot = Robot(3)
    x0 = np.r_[SEED_THETA, np.zeros(6)]
    _, X_rk4, s_rk4, _ = run(robot, x0, np.ones(6), 5e-4, 1.5)
    _, X_ada, s_ada, _ = run_adaptive(robot, x0, np.ones(6), 1e-3, 1.5)
    assert X_ada.shape == (1501, 12)
    assert (s_rk4["contacts"], s_rk4["releases"]) == (s_ada["contacts"], s_ada["releases"])
    np.testing.assert_allclose(X_rk4[::2], X_ada, atol=1e-7)


def test_float_loop_follows_double():
    """--real float: the same loop in single precision stays close until the first contact."""
    p = Params.seed(3)
    x0 = np.r_[SEED_THETA, np.zeros(6)]
    m64, m32 = load(3, Options(sim=True, functions=SIMULATED)), load(3, Options(real="float", sim=True, functions=SIMULATED))
    m64.params = m32.params = p
    _, a, _, _, _ = m64.simulate(x0.copy(), np.ones(6), 1e-3, 200)
    status, b, _, _, _ = m32.simulate(x0.astype(np.float32), np.ones(6), 1e-3, 200)
    assert status == 0 and b.dtype == np.float32
    np.testing.assert_allclose(b, a, atol=1e-3)


def test_too_many_steps_is_a_value_error_not_memory(model):
    """10**12 steps: refused by name before anything is allocated or run (they were a
    MemoryError); the streaming rk4() plans them without making the time grid."""
    from gen_rp.simulate import plan, rk4, run

    x0 = np.r_[SEED_THETA, np.zeros(6)]
    with pytest.raises(ValueError, match="steps"):
        model.simulate(x0, np.ones(6), 1e-3, 10**12)
    with pytest.raises(ValueError, match="1000000"):
        run(Robot(3), x0, np.ones(6), 1e-9, 1e3)
    assert plan(1e-9, 1e3) == (10**12, 0.0)
    blocks = rk4(Robot(3), x0, np.ones(6), 1e-9, 1e3)
    (t0, X0), (t1, X1) = next(blocks), next(blocks)
    assert t0[0] == 0 and (X0[0] == x0).all() and len(t1) == 20000 and t1[-1] == pytest.approx(2e-5)
