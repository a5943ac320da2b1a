"""Tip pose, frame origins, tip Jacobian (alone and with the pose), bias, energy and gravity
(derive/kinematics.py),
evaluated numerically: against Pinocchio, central differences of the pose and of V,
d/dt (J Theta'), the numpy Newton-Euler reference (ID(Theta, 0, 0), I, its energy),
on random robots with RP, R and P joints, twists, anisotropic J, tip masses, any gravity."""
from functools import lru_cache

import numpy as np
import pytest

from conftest import random_robot, rel_err, robot_states, slow_from
from gen_rp.checks import pinocchio as pin_ref
from gen_rp.checks import reference
from gen_rp.checks.evaluate import outputs_evaluator
from gen_rp.derive import kinematics

SIZES = slow_from(range(1, 9), 7)
pytestmark = pytest.mark.xdist_group("kinematics")  # case() derives once per worker
STATES = 12


@lru_cache(maxsize=None)
def case(n):
    """A random robot, its kinematic functions in numpy, states and Pinocchio's values."""
    rng = np.random.default_rng(1600 + n)
    robot = random_robot(rng, n)
    fns = {f: outputs_evaluator(kinematics.DERIVE[f](robot)) for f in kinematics.FUNCTIONS}
    theta, dtheta, _ = robot_states(rng, robot, STATES)
    p = robot.params()
    pin = [pin_ref.kinematics(p, theta[b], dtheta[b]) for b in range(STATES)]
    ref = {key: np.array([r[key] for r in pin]) for key in pin[0]}
    return robot, p, fns, theta, dtheta, ref


def values(n):
    """Every output of the kinematic functions at case(n)'s states, keyed like Pinocchio's."""
    robot, p, f, theta, dtheta, _ = case(n)
    B, N = theta.shape
    pose = f["tip_pose"](p, theta)
    energy = f["energy"](p, theta, dtheta)
    return dict(position=pose[:, :3], rotation=pose[:, 3:].reshape(B, 3, 3),
                origins=f["frame_origins"](p, theta).reshape(B, n + 1, 3),
                jacobian=f["tip_jacobian"](p, theta).reshape(B, 6, N),
                bias=f["tip_bias"](p, theta, dtheta),
                kinetic=energy[:, 0], potential=energy[:, 1], gravity=f["gravity"](p, theta),
                **fused(f["tip_pose_jacobian"](p, theta), B, N))


def fused(out, B, N):
    """tip_pose_jacobian's outputs (position, rotation, jacobian end to end), keyed "pj_<key>"."""
    return dict(pj_position=out[:, :3], pj_rotation=out[:, 3:12].reshape(B, 3, 3),
                pj_jacobian=out[:, 12:].reshape(B, 6, N))


@pytest.mark.parametrize("n", SIZES)
def test_every_function_equals_pinocchio(n):
    ref = case(n)[-1]
    got = values(n)
    for key in ("position", "rotation", "origins", "jacobian", "bias", "gravity"):
        assert rel_err(got[key], ref[key]) <= 1e-10, key
    for key in ("position", "rotation", "jacobian"):  # tip_pose_jacobian
        assert rel_err(got[f"pj_{key}"], ref[key]) <= 1e-10, key
    for key in ("kinetic", "potential"):
        scale = np.maximum(np.abs(ref[key]), 1e-300)
        assert np.max(np.abs(got[key] - ref[key]) / scale) <= 1e-10, key


def test_pinocchio_check_can_fail():
    """The comparison sees a wrong robot: another gravity, another length."""
    robot, p, f, theta, dtheta, ref = case(3)
    other = robot.params()
    other.gravity = other.gravity + [0.0, 0.0, 1.0]
    assert rel_err(f["gravity"](other, theta), ref["gravity"]) > 1e-3
    other = robot.params()
    other.L = other.L * 1.01
    e = f["energy"](other, theta, dtheta)
    assert np.max(np.abs(e[:, 0] - ref["kinetic"]) / np.abs(ref["kinetic"])) > 1e-4


def _rotation_rate(Rp, Rm, R, h):
    """w from dR/dt R^T = w~ by central differences."""
    W = (Rp - Rm) / (2 * h) @ np.swapaxes(R, -1, -2)
    return np.stack([W[..., 2, 1], W[..., 0, 2], W[..., 1, 0]], axis=-1)


@pytest.mark.parametrize("fused", [False, True], ids=["apart", "tip_pose_jacobian"])
@pytest.mark.parametrize("n", SIZES)
def test_jacobian_is_the_derivative_of_the_pose(n, fused):
    robot, p, f, theta, _, _ = case(n)
    B, N = theta.shape
    if fused:  # its Jacobian against differences of its own pose
        pose_of = lambda th: f["tip_pose_jacobian"](p, th)[:, :12]  # noqa: E731
        J = f["tip_pose_jacobian"](p, theta)[:, 12:].reshape(B, 6, N)
    else:
        pose_of = lambda th: f["tip_pose"](p, th)  # noqa: E731
        J = f["tip_jacobian"](p, theta).reshape(B, 6, N)
    pose = pose_of(theta)
    h = 1e-6
    cols = []
    for k in range(N):
        e = np.zeros(N)
        e[k] = h
        plus, minus = pose_of(theta + e), pose_of(theta - e)
        lin = (plus[:, :3] - minus[:, :3]) / (2 * h)
        ang = _rotation_rate(plus[:, 3:].reshape(B, 3, 3), minus[:, 3:].reshape(B, 3, 3),
                             pose[:, 3:].reshape(B, 3, 3), h)
        cols.append(np.concatenate([lin, ang], axis=1))
    assert rel_err(J, np.stack(cols, axis=2)) <= 1e-7


@pytest.mark.parametrize("n", SIZES)
def test_bias_is_the_rate_of_J_dtheta(n):
    """Along Theta(t) = Theta + t Theta' (Theta'' = 0): d/dt (J Theta') = dJ/dt Theta'."""
    robot, p, f, theta, dtheta, _ = case(n)
    B, N = theta.shape
    h = 1e-6

    def twist(th):
        return np.einsum("bij,bj->bi", f["tip_jacobian"](p, th).reshape(B, 6, N), dtheta)

    rate = (twist(theta + h * dtheta) - twist(theta - h * dtheta)) / (2 * h)
    assert rel_err(f["tip_bias"](p, theta, dtheta), rate) <= 1e-7


@pytest.mark.parametrize("n", SIZES)
def test_gravity_is_inverse_dynamics_at_rest_and_the_gradient_of_V(n):
    robot, p, f, theta, _, _ = case(n)
    B, N = theta.shape
    u = f["gravity"](p, theta)
    zero = np.zeros_like(theta)
    assert rel_err(u, reference.inverse_dynamics(p, theta, zero, zero)) <= 1e-10
    h = 1e-6
    grad = []
    for k in range(N):
        e = np.zeros(N)
        e[k] = h
        grad.append((f["energy"](p, theta + e, zero)[:, 1] - f["energy"](p, theta - e, zero)[:, 1]) / (2 * h))
    assert rel_err(u, np.stack(grad, axis=1)) <= 1e-7


@pytest.mark.parametrize("n", SIZES)
def test_kinetic_energy_is_half_dtheta_I_dtheta(n):
    robot, p, f, theta, dtheta, _ = case(n)
    energy = f["energy"](p, theta, dtheta)
    I = reference.mass_matrix(p, theta)
    half = 0.5 * np.einsum("bi,bij,bj->b", dtheta, I, dtheta)
    assert np.max(np.abs(energy[:, 0] - half) / half) <= 1e-10
    T, V = reference.energy(p, theta, dtheta)  # the reference's own integral over the rods
    assert np.max(np.abs(energy[:, 0] - T) / T) <= 1e-10
    assert np.max(np.abs(energy[:, 1] - V) / np.abs(V)) <= 1e-10


def test_origins_start_at_the_base_and_end_at_the_tip():
    for n in (1, 4):
        robot, p, f, theta, _, _ = case(n)
        origins = f["frame_origins"](p, theta).reshape(len(theta), n + 1, 3)
        assert np.all(origins[:, 0] == 0)
        assert np.array_equal(origins[:, -1], f["tip_pose"](p, theta)[:, :3])
        # each link's length from O_i to O_{i+1} is its extension l_i
        full = p.full(theta)
        steps = np.linalg.norm(np.diff(origins, axis=1), axis=2)
        assert np.allclose(steps, np.abs(full[:, n:]), rtol=1e-12, atol=1e-15)


def test_seed_robot_at_its_initial_state():
    """The seed's arm (Table 1) at q = (0, 0, pi/2), l = (0.4, 0.25, 0.25), by hand: the tip
    is (0.65, 0.25, 0), frame 3 is turned by pi/2 about z; rods 1 and 2 lie on the x axis
    and rod 3's centre is at y = 0.25 - 0.5, so V = m g_y y = 2 * 10 * (-0.25) = -5."""
    from gen_rp.description import Robot

    from conftest import SEED_DTHETA, SEED_THETA

    robot = Robot(3)
    p = robot.params()
    pose = outputs_evaluator(kinematics.tip_pose(robot))(p, SEED_THETA)[0]
    assert np.allclose(pose[:3], [0.65, 0.25, 0.0], atol=1e-15)
    assert np.allclose(pose[3:].reshape(3, 3), [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)
    T, V = outputs_evaluator(kinematics.energy(robot))(p, SEED_THETA, SEED_DTHETA)[0]
    assert abs(V - (-5.0)) <= 1e-13
    ref = pin_ref.kinematics(p, SEED_THETA, SEED_DTHETA)
    assert abs(T - ref["kinetic"]) <= 1e-13 * ref["kinetic"]
