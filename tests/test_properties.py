"""Property-based checks (hypothesis) of the compiled C over random robots and states.

The invariants, each against something the code under test does not compute itself:
  - I(Theta) is symmetric (both triangles written alike) and positive definite;
  - P_dynamics gives exactly what P_mass_matrix and P_rhs give apart (up to rounding);
  - P_forward_dynamics solves I Theta'' = Re (its residual);
  - power balance with the numpy reference energy: d/dt (T + V) = u . Theta' along the
    motion that P_forward_dynamics gives (reference.energy shares no formula with the C);
  - power balance within the C: Theta' . Re = u . Theta' - 1/2 Theta'^T I' Theta'
    + Theta' . Re(Theta, 0, 0), I' by differencing P_mass_matrix along Theta'
    (the Coriolis and centrifugal terms must be exactly those that the kinetic energy
    1/2 Theta'^T I Theta' implies, and gravity those of Re at rest).
Twists and joints are compiled in, so robots come from a fixed pool of shapes (planar
chains n = 1..5, random joints/twists/payloads n = 1..5) whose builds are cached; the
numbers (L, mu, J, gravity, tip masses) and the states are drawn freely.
"""
import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from conftest import DYNAMICS, random_robot  # noqa: E402
from gen_rp.checks import reference  # noqa: E402
from gen_rp.description import Robot  # noqa: E402
from gen_rp.ffi import load  # noqa: E402
from gen_rp.options import Options  # noqa: E402

SETTINGS = settings(max_examples=30, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("properties")]  # one pool of builds


_POOL = {}


def _robot(key):
    """A robot of the pool and its model (built once per session; the C cached on disk)."""
    if key not in _POOL:
        kind, n = key
        if kind == "planar":
            robot = Robot(n)
        else:
            robot = random_robot(np.random.default_rng(1000 + n), n, name=f"prop{n}")
        _POOL[key] = (robot, load(robot, Options(functions=DYNAMICS)))
    return _POOL[key]


finite = dict(allow_nan=False, allow_infinity=False)


@st.composite
def cases(draw):
    """(robot, model, Params, theta, dtheta, u): a robot of the pool with drawn numbers."""
    key = (draw(st.sampled_from(["planar", "random"])), draw(st.integers(1, 5)))
    robot, model = _robot(key)
    n, N = robot.n, robot.ndof
    p = reference.Params.from_robot(robot)
    p.L = np.array(draw(st.lists(st.floats(0.2, 3.0, **finite), min_size=n, max_size=n)))
    p.mu = np.array(draw(st.lists(st.floats(0.2, 5.0, **finite), min_size=n, max_size=n)))
    J = []
    for _ in range(n):  # diagonally dominant: symmetric positive definite
        d = draw(st.lists(st.floats(1e-4, 1e-2, **finite), min_size=3, max_size=3))
        o = draw(st.lists(st.floats(-0.3, 0.3, **finite), min_size=3, max_size=3))
        m = min(d)
        J.append([[d[0], o[0] * m, o[1] * m], [o[0] * m, d[1], o[2] * m], [o[1] * m, o[2] * m, d[2]]])
    p.J = np.array(J)
    p.gravity = np.array(draw(st.lists(st.floats(-20, 20, **finite), min_size=3, max_size=3)))
    if robot.payload:
        p.tip_mass = np.array(draw(st.lists(st.floats(0, 2, **finite), min_size=n, max_size=n)))
    model.params = p
    theta = np.array([draw(st.floats(-np.pi, np.pi, **finite)) if c.kind == "q"
                      else draw(st.floats(0, 1, **finite)) * p.L[c.link] for c in robot.coords])
    dtheta = np.array(draw(st.lists(st.floats(-3, 3, **finite), min_size=N, max_size=N)))
    u = np.array(draw(st.lists(st.floats(-10, 10, **finite), min_size=N, max_size=N)))
    return robot, model, p, theta, dtheta, u


def over_cases(test):
    """The test over SETTINGS' examples of cases()."""
    return SETTINGS(given(cases())(test))


def accelerations(model, theta, dtheta, u):
    """Theta'' from P_forward_dynamics, which must succeed."""
    status, dd = model.forward_dynamics(theta, dtheta, u)
    assert status == model.Status.OK
    return dd


@over_cases
def test_inertia_symmetric_positive_definite(case):
    _, model, _, theta, _, _ = case
    I = model.mass_matrix(theta)
    assert np.array_equal(I, I.T)
    w = np.linalg.eigvalsh(I)
    assert w.min() > 1e-12 * w.max(), w


@over_cases
def test_dynamics_is_mass_matrix_and_rhs(case):
    _, model, _, theta, dtheta, u = case
    I, Re = model.dynamics(theta, dtheta, u)
    I1, Re1 = model.mass_matrix(theta), model.rhs(theta, dtheta, u)
    np.testing.assert_allclose(I, I1, rtol=0, atol=1e-13 * np.abs(I1).max())
    np.testing.assert_allclose(Re, Re1, rtol=0, atol=1e-12 * max(1.0, np.abs(Re1).max()))


@over_cases
def test_forward_dynamics_residual(case):
    _, model, _, theta, dtheta, u = case
    dd = accelerations(model, theta, dtheta, u)
    I, Re = model.dynamics(theta, dtheta, u)
    scale = np.abs(I).max() * np.abs(dd).max() + np.abs(Re).max()
    assert np.abs(I @ dd - Re).max() <= 1e-10 * scale


def _richardson(f, h):
    """df/dt at 0 from central differences at h and h/2 (error O(h^4))."""
    d1 = (f(h) - f(-h)) / (2 * h)
    d2 = (f(h / 2) - f(-h / 2)) / h
    return (4 * d2 - d1) / 3


@over_cases
def test_power_balance_with_reference_energy(case):
    _, model, p, theta, dtheta, u = case
    dd = accelerations(model, theta, dtheta, u)

    def E(t):  # T + V along theta(t) = theta + t theta' + t^2/2 theta''
        T, V = reference.energy(p, (theta + t * dtheta + t * t / 2 * dd)[None], (dtheta + t * dd)[None])
        return T[0] + V[0]

    # a step well within the motion's time scale keeps the O(h^4) error small
    h = 1e-3 / max(1.0, np.abs(dtheta).max(), np.sqrt(np.abs(dd).max()))
    dE = _richardson(E, h)
    power = u @ dtheta
    Re = model.rhs(theta, dtheta, u)
    Re_rest = model.rhs(theta, np.zeros_like(dtheta), np.zeros_like(u))
    scale = np.abs(dtheta) @ (np.abs(u) + np.abs(Re) + np.abs(Re_rest)) + 1e-3
    assert abs(dE - power) <= 1e-7 * scale, (dE, power)


@over_cases
def test_power_balance_within_the_c(case):
    _, model, _, theta, dtheta, u = case
    Re = model.rhs(theta, dtheta, u)
    Re_rest = model.rhs(theta, np.zeros_like(dtheta), np.zeros_like(u))  # -gravity terms

    def kinetic_metric(t):
        return dtheta @ model.mass_matrix(theta + t * dtheta) @ dtheta

    dI = _richardson(kinetic_metric, 1e-3 / max(1.0, np.abs(dtheta).max()))  # Theta'^T I' Theta'
    lhs = dtheta @ Re
    rhs = u @ dtheta - dI / 2 + dtheta @ Re_rest
    scale = np.abs(dtheta) @ (np.abs(Re) + np.abs(Re_rest) + np.abs(u)) + abs(dI) + 1
    assert abs(lhs - rhs) <= 1e-8 * scale, (lhs, rhs)


@SETTINGS
@given(shape=st.lists(st.integers(0, 7), min_size=0, max_size=3),
       dtype=st.sampled_from(["float64", "float32", "int64", "bool", "complex128"]),
       which=st.sampled_from(["mass_matrix", "rhs", "dynamics", "forward_dynamics", "inverse_dynamics"]))
def test_any_array_shape_is_taken_or_refused_never_misread(shape, dtype, which):
    """Over random shapes and dtypes: (N,) and (B, N) real arrays give results of the
    matching shape; anything else is a ValueError naming an argument, never a bad read."""
    model = _robot(("planar", 3))[1]
    N = model.N
    a = np.full(shape, 0.3).astype(dtype)
    ok = dtype in ("float64", "float32", "int64") and (a.shape == (N,) or (a.ndim == 2 and a.shape[1] == N))
    fn = getattr(model, which)
    args = (a,) if which == "mass_matrix" else (a, np.zeros(a.shape), np.zeros(a.shape))
    if not ok:
        with pytest.raises(ValueError, match="theta|dtheta|u|ddtheta"):
            fn(*args)
        return
    out = fn(*args)
    res = out[1] if which in ("forward_dynamics", "inverse_dynamics") else out
    res = res[0] if which == "dynamics" else res
    lead = a.shape[:-1]
    assert np.shape(res)[:len(lead)] == lead and np.all(np.isfinite(res))
