"""The stops can be trusted: a property test over random starts (C and the Python twin,
each against the stops invariant itself), the chatter cases, adaptive against RK4, stops
on any coordinate, and the status codes of P_simulate."""
import math

import numpy as np
import pytest

from conftest import SEED_THETA, SIMULATED, random_chain
from gen_rp.description import Link, Robot
from gen_rp.ffi import load
from gen_rp.options import Options
from gen_rp.params import Params
from gen_rp.backends.c.sim import generate_sim
from gen_rp.checks.simulator import SimError
from gen_rp.checks.simulator import simulate as python_simulate
from gen_rp.stops import default_stops

ARGS, STALL, BLOWUP = 10, 11, 12


def _start(rng, p):
    """A random state: extensions often exactly on a stop, often at rest there."""
    n = p.n
    pick = rng.uniform(size=n)
    l = np.where(pick < 0.35, 0.0, np.where(pick < 0.7, p.L, rng.uniform(0, 1, n) * p.L))
    dtheta = rng.normal(size=2 * n) * rng.choice([0.0, 0.3, 1.0, 3.0])
    if rng.uniform() < 0.3:
        dtheta[n:][pick < 0.7] = 0.0
    u = rng.normal(size=2 * n) * rng.choice([1.0, 5.0, 20.0])
    return np.r_[rng.uniform(-np.pi, np.pi, n), l, dtheta], u


def _robot_of(p):
    """The seed's chain with the numbers of p (its stops follow p.L)."""
    links = [Link(twist=float(a), L=float(L), mu=float(mu), J=J.tolist())
             for a, L, mu, J in zip(p.alpha, p.L, p.mu, p.J)]
    return Robot(links=links, gravity=tuple(p.gravity))


def _within(rows, lower, upper):
    theta = rows[:, :len(lower)]
    return bool(((theta >= lower) & (theta <= upper)).all())


@pytest.fixture(scope="module")
def robots():
    """(model, params maker): the seed's arm, planar arms of random parameters, twisted arms."""
    out = [(load(3, Options(sim=True, functions=SIMULATED)), lambda rng: Params.seed(3))]
    for n in (1, 2, 4):
        out.append((load(n, Options(sim=True, functions=SIMULATED)), lambda rng, n=n: random_chain(rng, n, twist=False)[1]))
    for n, alpha in ((2, (0.7, -1.1)), (3, (0.0, 1.2, -0.4))):
        model = load(Robot(n, alpha), Options(prefix=f"rp{n}st", sim=True, functions=SIMULATED))

        def params(rng, n=n, alpha=alpha):
            p = random_chain(rng, n, twist=False)[1]
            p.alpha = np.array(alpha)
            return p
        out.append((model, params))
    return out


@pytest.mark.slow
@pytest.mark.xdist_group("stops-robots")  # one robots() per worker
def test_random_starts_never_cross_a_stop(robots):
    """1200 random starts: every trace row within the stops, the whole time simulated
    (or a failure status), sub-steps positive; the old loop let 31 of 1000 such runs
    end outside."""
    rng = np.random.default_rng(11)
    failures = contacts = 0
    for trial in range(1200):
        model, params = robots[0] if trial % 2 == 0 else robots[1 + trial % (len(robots) - 1)]
        p = params(rng)
        model.params = p
        lower, upper = default_stops(_robot_of(p))
        x0, u = _start(rng, p)
        dt, steps = float(rng.choice([1e-3, 3e-3, 1e-2])), 30
        status, trace, _, lock, stats = model.simulate(x0, u, dt, steps, lower=lower, upper=upper)
        rows = trace[:stats["steps"]]
        assert _within(rows, lower, upper), (trial, x0, u, dt)
        if status:
            assert status in (1, 2, STALL, BLOWUP) and stats["steps"] < steps
            failures += 1
            continue
        assert stats["steps"] == steps and stats["t"] == pytest.approx(steps * dt, rel=1e-12)
        assert stats["min_substep"] > 0
        assert all(((lock == -1) & (rows[-1, :p.n * 2] == lower)) | ((lock == 1) & (rows[-1, :p.n * 2] == upper))
                   | (lock == 0))
        contacts += stats["contacts"]
    assert failures <= 12 and contacts > 500  # the stops were really exercised


@pytest.mark.slow
@pytest.mark.xdist_group("stops-robots")
def test_python_twin_obeys_the_stops_on_its_own(robots):
    """The twin over 150 random starts: the same invariant checked on it directly (it does
    not share the C's code), time only forward, and the C agrees with it."""
    rng = np.random.default_rng(12)
    agree = 0
    for trial in range(150):
        model, params = robots[trial % len(robots)]
        p = params(rng)
        model.params = p
        lower, upper = default_stops(_robot_of(p))
        x0, u = _start(rng, p)
        dt, steps = float(rng.choice([1e-3, 1e-2])), 10
        log = []
        try:
            Y, _, stats = python_simulate(p, x0, u, dt, steps, lower, upper, dynamics=model.dynamics, log=log)
        except SimError:
            continue
        assert _within(Y, lower, upper), (trial, x0, u, dt)
        t = np.array(log)
        assert (t[:, 1] >= 0).all() and (np.diff(t[:, 0]) >= 0).all()
        ends = t[:, 0] + t[:, 1]
        assert ends.max() == pytest.approx(steps * dt, rel=1e-12)
        status, trace, _, _, _ = model.simulate(x0, u, dt, steps, lower=lower, upper=upper)
        agree += status == 0 and np.allclose(trace, Y, atol=1e-8)
    assert agree >= 140


def test_issue_case_extension_starting_on_a_stop_moving_out():
    """l3 = 0 with l3' < 0 at t = 0: caught at once, not integrated to -0.0249."""
    model = load(3, Options(sim=True, functions=SIMULATED))
    model.params = Params.seed(3)
    x0 = np.r_[-1.51, -2.61, -0.71, 0, 0, 0, -0.98, -2.41, 1.53, -0.8, -1.8, -1.04]
    status, trace, x, lock, stats = model.simulate(x0, np.ones(6), 1e-6, 1)
    assert status == 0 and (trace[0, 3:6] >= 0).all()
    assert stats["contacts"] >= 3


def test_chatter_case_u50_finishes():
    """u = 50, dt = 10 ms, 20 s: release at L and re-catch used to stall 1902 of 2000
    steps; now every step is whole and the sub-steps are not tiny."""
    model = load(3, Options(sim=True, functions=SIMULATED))
    model.params = Params.seed(3)
    x0 = np.r_[SEED_THETA, np.zeros(6)]
    status, trace, _, _, stats = model.simulate(x0, np.full(6, 50.0), 1e-2, 2000)
    assert status == 0 and stats["steps"] == 2000 and stats["t"] == pytest.approx(20.0)
    assert stats["min_substep"] > 1e-6
    assert stats["substeps"] < 2 * 2000 + 50 * stats["releases"]
    lower, upper = default_stops(Robot(3))
    assert _within(trace, lower, upper)
    assert np.ptp(trace[1000:, 0]) > 1.0  # still moving after t = 10 s, not a flat line


def test_near_massless_link_fails_clearly():
    """mu_3 = 1e-9, J = 1e-12: RK4 at 1 ms cannot follow it; a status, not a stall."""
    model = load(3, Options(sim=True, functions=SIMULATED))
    p = Params.seed(3)
    p.mu[2], p.J[:] = 1e-9, np.eye(3) * 1e-12
    model.params = p
    status, trace, x, _, stats = model.simulate(np.r_[SEED_THETA, np.zeros(6)], np.ones(6), 1e-3, 1500)
    assert status in (1, BLOWUP) and 0 < stats["steps"] < 1500
    assert np.isfinite(x).all() and np.abs(x).max() <= 1e12      # the last good state
    assert stats["t"] == pytest.approx(stats["steps"] * 1e-3, abs=1e-3)


@pytest.mark.slow
def test_adaptive_agrees_with_rk4_at_u50():
    """The case where adaptive held l2 at L while the stop pulled (2.45 rad off at 0.5 s)."""
    from gen_rp.simulate import run, run_adaptive

    robot = Robot(3)
    x0 = np.r_[SEED_THETA, np.zeros(6)]
    u = np.full(6, 50.0)
    _, fine, s_fine, _ = run(robot, x0, u, 1e-5, 0.5)
    _, coarse, s_coarse, _ = run(robot, x0, u, 1e-4, 0.5)
    seen = []
    _, ada, s_ada, _ = run_adaptive(robot, x0, u, 1e-3, 0.5, progress=lambda t, total: seen.append(t))
    rk4_spread = np.abs(coarse[::10] - fine[::100]).max()
    assert rk4_spread < 1e-7
    assert np.abs(ada - fine[::100]).max() < max(10 * rk4_spread, 1e-7)
    assert (s_ada["contacts"], s_ada["releases"]) == (s_fine["contacts"], s_fine["releases"]) \
        == (s_coarse["contacts"], s_coarse["releases"])
    assert len(seen) >= 10 and seen == sorted(seen) and seen[-1] == pytest.approx(0.5)


def test_stops_on_an_angle_and_on_the_extension_from_the_robot():
    """Stops per coordinate: q_1 in [-0.5, 0.3] from generate_sim, l_1 in [0.2, 0.9]."""
    robot = Robot(1)
    files = generate_sim(robot, Options(prefix="rp1a"), lower=[-0.5, 0.2], upper=[0.3, 0.9])
    assert "s->lower[0] = -0.5;" in files["rp1a_sim.c"] and "s->upper[1] = 0.9;" in files["rp1a_sim.c"]
    model = load(1, Options(prefix="rp1a", sim=True, functions=SIMULATED))  # default stops: none on q, [0, 1] on l
    p = Params.seed(1)
    p.gravity = np.zeros(3)
    model.params = p
    lower, upper = np.array([-0.5, 0.2]), np.array([0.3, 0.9])
    x0 = np.array([0.0, 0.5, 0.0, 0.0])
    status, trace, x, lock, stats = model.simulate(x0, [2.0, 3.0], 1e-3, 1500, lower=lower, upper=upper)
    assert status == 0 and list(lock) == [1, 1] and stats["contacts"] == 2
    assert trace[:, 0].max() == 0.3 and trace[:, 1].max() == 0.9 and _within(trace, lower, upper)
    status, trace, x, lock, stats = model.simulate(x, [-2.0, 3.0], 1e-3, 300, lock, lower=lower, upper=upper)
    assert status == 0 and list(lock) == [0, 1] and stats["releases"] == 1
    assert trace[-1, 0] < 0.3 and (np.diff(trace[:, 0]) <= 0).all()
    _, trace, _, lock, _ = model.simulate(x0, [2.0, 3.0], 1e-3, 1500)  # the rendered defaults
    assert trace[:, 0].max() > 0.3 and trace[:, 1].max() == 1.0


def test_simulate_codes_for_bad_arguments():
    """P_simulate validates its arguments (it used to return OK and do nothing)."""
    model = load(3, Options(sim=True, functions=SIMULATED))
    model.params = Params.seed(3)
    x0, u = np.r_[SEED_THETA, np.zeros(6)], np.ones(6)
    for dt, steps in ((0.0, 10), (-1e-3, 10), (math.nan, 10), (math.inf, 10), (1e-3, -1)):
        status, _, x, _, stats = model.simulate(x0, u, dt, steps)
        assert status == ARGS and stats["steps"] == 0 and (x == x0).all(), (dt, steps)
    assert model.simulate(x0, u, 1e-3, 0)[0] == 0
    lower, upper = default_stops(Robot(3))
    bad_lower = lower.copy()
    bad_lower[4] = 1.0  # = upper
    assert model.simulate(x0, u, 1e-3, 5, lower=bad_lower, upper=upper)[0] == ARGS
    nan_upper = upper.copy()
    nan_upper[3] = math.nan
    assert model.simulate(x0, u, 1e-3, 5, lower=lower, upper=nan_upper)[0] == ARGS
    outside = x0.copy()
    outside[5] = -1e-3
    assert model.simulate(outside, u, 1e-3, 5)[0] == ARGS
    assert model.simulate(x0, u, 1e-3, 5, lock=[0, 0, 0, 0, 0, 2])[0] == ARGS
    assert model.simulate(x0, u, 1e-3, 5, lock=[0, 0, 0, 0, 0, -1])[0] == ARGS  # l3 = 0.25, not on 0
    on_stop = x0.copy()
    on_stop[5] = 0.0
    assert model.simulate(on_stop, u, 1e-3, 5, lock=[0, 0, 0, 0, 0, -1])[0] == 0
    fn = getattr(model.lib, "rp3_simulate")
    lock = model.ffi.new("int[]", 6)
    xs = model.ffi.new("double[]", list(x0))
    assert fn(model.ffi.NULL, model.ffi.NULL, model.ffi.new("double[]", 6), 1e-3, 1, xs, lock,
              model.ffi.NULL, model.ffi.NULL) == ARGS


def test_simulate_codes_for_non_finite_state_and_blow_up():
    model = load(3, Options(sim=True, functions=SIMULATED))
    model.params = Params.seed(3)
    x0 = np.r_[SEED_THETA[:5], 0.0, np.zeros(6)]
    for lock in (None, [0, 0, 0, 0, 0, -1]):  # with a lock active it used to say 2
        x = x0.copy()
        x[7] = math.nan
        assert model.simulate(x, np.ones(6), 1e-3, 5, lock=lock)[0] == 1
    assert model.simulate(x0, [1, 1, math.nan, 1, 1, 1], 1e-3, 5)[0] == 1
    p = Params.seed(3)
    p.mu[2], p.J[:] = 1e-9, np.eye(3) * 1e-12
    model.params = p
    status, trace, x, _, stats = model.simulate(np.r_[SEED_THETA, np.zeros(6)], np.ones(6), 1e-3, 1500)
    assert status in (1, BLOWUP) and np.isfinite(trace[:stats["steps"]]).all()


def test_float_loop_keeps_the_stops():
    """--real float: the same rules in single precision (its own round-off band)."""
    model = load(3, Options(real="float", sim=True, functions=SIMULATED))
    rng = np.random.default_rng(13)
    for trial in range(200):
        p = Params.seed(3)
        model.params = p
        lower, upper = default_stops(Robot(3))
        x0, u = _start(rng, p)
        status, trace, _, _, stats = model.simulate(x0.astype(np.float32), u, 1e-3, 20,
                                                    lower=lower, upper=upper)
        assert _within(trace[:stats["steps"]], lower.astype(np.float32), upper.astype(np.float32))
        assert status == 0 or status in (1, 2, STALL, BLOWUP)


def test_robot_file_stops_reach_the_c():
    """A robot file's angle_stops / extension_stops become P_sim_default_stops (Theta =
    [q1, q2, l2] here: an R joint, then an RP one), and hold over random starts."""
    from gen_rp.robot_file import robot_from_dict

    robot = robot_from_dict({"name": "stops2", "link": [
        {"joint": "R", "extension": 0.3, "angle_stops": [-0.4, 0.5], "L": 1.0, "mu": 2.0},
        {"joint": "RP", "extension_stops": [0.1, 0.8], "twist": 0.3, "L": 1.0, "mu": 1.0}]})
    lower, upper = (np.array(v) for v in robot.stops())
    np.testing.assert_array_equal(lower, [-0.4, -np.inf, 0.1])
    model = load(robot, Options(sim=True, functions=SIMULATED))
    p = model.params
    rng = np.random.default_rng(14)
    held = 0
    for trial in range(300):
        theta = np.r_[rng.choice([-0.4, 0.5, 0.0]), rng.uniform(-3, 3), rng.choice([0.1, 0.8, 0.45])]
        x0 = np.r_[theta, rng.normal(size=3) * rng.choice([0.0, 1.0, 3.0])]
        u = rng.normal(size=3) * 5
        status, trace, _, lock, stats = model.simulate(x0, u, 2e-3, 25)  # the rendered stops
        assert status == 0 and _within(trace, lower, upper), (trial, x0, u)
        held += int(lock[0] != 0)
        if trial < 20:
            Y, _, _ = python_simulate(p, x0, u, 2e-3, 25, lower, upper, dynamics=model.dynamics)
            np.testing.assert_allclose(Y, trace, atol=1e-8)
    assert held > 30  # the angle stop really held


# --- stops that disagree with the model are refused, naming the key (issue 18, item 4) -------

def test_good_stops_pass():
    from gen_rp.stops import check_stops

    for fields in (dict(extension_stops=(0.0, 1.0)), dict(extension_stops=(0.1, 0.7)),
                   dict(angle_stops=(-2.5, 2.5)), dict(angle_stops=(-math.inf, 0.5)),
                   dict(joint="R", extension=0.3, angle_stops=(-1.0, 1.0))):
        robot = Robot(links=[Link(**dict(dict(L=1.0, mu=2.0), **fields))], name="stop1")
        lower, upper = check_stops(robot)
        np.testing.assert_array_equal(lower, robot.stops()[0])
        np.testing.assert_array_equal(upper, robot.stops()[1])
