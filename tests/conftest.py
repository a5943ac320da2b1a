import numpy as np
import pytest

from gen_rp.description import Robot
from gen_rp.params import Params

SEED_THETA = np.array([0.0, 0.0, np.pi / 2, 0.4, 0.25, 0.25])
SEED_DTHETA = np.array([0.5, -0.3, 0.8, 0.1, -0.2, 0.3])
# MODEL.md, independent values at the seed's initial state with u = 1
SEED_I = np.array([
    [1.5374, 0.709933333333333, 0.292466666666667, 0.5, 0.5, 1.3],
    [0.709933333333333, 0.709933333333333, 0.292466666666667, 0.5, 0.5, 0.5],
    [0.292466666666667, 0.292466666666667, 0.292466666666667, 0.5, 0.5, 0.0],
    [0.5, 0.5, 0.5, 6.0, 4.0, 0.0],
    [0.5, 0.5, 0.5, 4.0, 4.0, 0.0],
    [1.3, 0.5, 0.0, 0.0, 0.0, 2.0]])
SEED_RE_REST = np.array([-13.0, 1, 1, 1, 1, -19])
SEED_RE_MOVING = np.array([-12.982, 1.23, 1.355, 2.55, 2.6, -19.54])


def random_case(rng, n, twist=True, planar_gravity=False):
    """A robot with random twists, lengths, densities, anisotropic J and gravity."""
    alpha = rng.uniform(-1.2, 1.2, n) if twist else np.zeros(n)
    A = rng.normal(size=(n, 3, 3)) * 0.1
    J = A @ np.swapaxes(A, 1, 2) + 1e-3 * np.eye(3)
    p = Params(rng.uniform(0.5, 2.0, n), rng.uniform(0.5, 3.0, n), J, rng.normal(size=3) * 5, alpha)
    return Robot(n, tuple(float(a) for a in alpha)), p


def random_states(rng, p, count):
    n = p.n
    theta = np.concatenate([rng.uniform(-np.pi, np.pi, (count, n)),
                            rng.uniform(0, 1, (count, n)) * p.L], axis=1)
    dtheta = rng.normal(size=(count, 2 * n))
    u = rng.normal(size=(count, 2 * n))
    return theta, dtheta, u


def rel_err(a, b):
    """Largest entry error relative to the largest entry, per state; the worst state."""
    a, b = np.asarray(a), np.asarray(b)
    axes = tuple(range(1, a.ndim))
    return float(np.max(np.max(np.abs(a - b), axis=axes) / np.max(np.abs(b), axis=axes)))


@pytest.fixture
def rng():
    return np.random.default_rng(20261212)


def random_robot(rng, n, joints=None, payload=True):
    """A description.Robot with random joints (RP, R, P), twists, numbers, anisotropic J,
    tip masses and gravity in any direction."""
    from gen_rp.description import Link

    links = []
    for i in range(n):
        joint = joints[i] if joints else str(rng.choice(["RP", "RP", "R", "P"]))
        A = rng.normal(size=(3, 3)) * 0.1
        J = A @ A.T + 1e-3 * np.eye(3)
        L = float(rng.uniform(0.5, 2.0))
        kw = {}
        if joint == "R":
            kw["extension"] = float(rng.uniform(0, L))
        if joint == "P":
            kw["angle"] = float(rng.uniform(-3, 3))
        links.append(Link(joint=joint, twist=float(rng.uniform(-1.6, 1.6)), L=L,
                          mu=float(rng.uniform(0.5, 3.0)), J=J.tolist(),
                          tip_mass=float(rng.uniform(0, 1)) if payload else 0.0, **kw))
    return Robot(links=links, gravity=tuple(rng.normal(size=3) * 5), name=f"rand{n}",
                 payload=payload)


def robot_states(rng, robot, count):
    """Random (theta, dtheta, u) for a Robot: angles in [-pi, pi], extensions within [0, L]."""
    theta = np.array([[rng.uniform(-np.pi, np.pi) if c.kind == "q" else rng.uniform(0, robot.links[c.link].L)
                       for c in robot.coords] for _ in range(count)])
    return theta, rng.normal(size=theta.shape), rng.normal(size=theta.shape)
