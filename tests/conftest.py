import contextlib
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gen_rp.description import Robot
# what `gen-rp simulate` loads: the tests' simulator models are the same, one generation each
from gen_rp.simulate.engine import FUNCTIONS as SIMULATED  # noqa: F401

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



def shared_library(source, so, flags, libs=("-lm",)):
    """gcc -std=c99 -fPIC: source compiled under flags, then linked into the shared library so
    without them: gcc 12 links crtfastmath.o into a -shared -ffast-math link, and loading that
    would set flush-to-zero for this whole test process (check_subnormals_survive)."""
    obj = Path(so).with_suffix(".o")
    for cmd in (["gcc", "-std=c99", "-fPIC", *flags, "-c", str(source), "-o", str(obj)],
                ["gcc", "-shared", str(obj), "-o", str(so), *libs]):
        res = subprocess.run(cmd, capture_output=True, text=True)
        assert res.returncode == 0, res.stderr
    return so


@pytest.fixture(autouse=True)
def check_subnormals_survive():
    """After every test: subnormal numbers still work in this process (a library loaded
    with flush-to-zero or denormals-are-zero set would change every later test's numbers)."""
    yield
    tiny = np.array([1e-310, 2.2250738585072014e-308 / 4])  # subnormal, and so are their halves
    assert (tiny * np.float64(1.0) == tiny).all() and (tiny / 2 > 0).all(), \
        "flush-to-zero or denormals-are-zero got set in this process: a library built with -ffast-math was loaded"


def slow_except(values, fast):
    """values for parametrize, all but those in `fast` marked slow (make test-fast runs only
    those; make test runs them all).  A tuple value is several arguments (one per name of
    the parametrize): a single argument that is a tuple needs pytest.param by hand."""
    fast = set(fast)
    return [v if v in fast else pytest.param(*(v if isinstance(v, tuple) else (v,)), marks=pytest.mark.slow)
            for v in values]


def slow_from(values, first_slow):
    """values for parametrize, those >= first_slow marked slow: make test-fast leaves them
    out, make test runs them all."""
    return [pytest.param(v, marks=pytest.mark.slow) if v >= first_slow else v for v in values]


def pytest_collection_modifyitems(config, items):
    """Under pytest -n (a worker's collection is the order in which make test hands tests
    out): the embedded build first, the tests marked slow next, then the rest, so that the
    longest work starts first and the short tests fill the workers up at the end."""
    if not os.environ.get("PYTEST_XDIST_WORKER"):
        return

    def rank(item):
        group = item.get_closest_marker("xdist_group")
        if group and group.args == ("embedded",):
            return 0
        return 1 if item.get_closest_marker("slow") else 2

    items.sort(key=rank)

def rel_err(a, b):
    """Largest entry error relative to the largest entry, per state; the worst state."""
    a, b = np.asarray(a), np.asarray(b)
    axes = tuple(range(1, a.ndim))
    return float(np.max(np.max(np.abs(a - b), axis=axes) / np.max(np.abs(b), axis=axes)))


@pytest.fixture
def rng():
    return np.random.default_rng(20261212)


# The dynamics, without the derivatives and batches: a test that calls only these asks
# load() for them (Options(functions=DYNAMICS)); the derivatives are most of the
# generation time from n = 4 (docs/development.md, Tests).
DYNAMICS = ("mass_matrix", "rhs", "dynamics", "forward_dynamics", "forward_dynamics_ldlt", "inverse_dynamics")


def random_robot(rng, n, joints=None, twist=True, payload=True, name=None):
    """The one random robot of the suite: a description.Robot of n links, its numbers drawn
    (robot.params() gives them as Params).

    joints: one of RP, R, P per link (drawn, RP twice as often, unless given); twist: each
    link's twist exactly 0 or pi/2 a quarter of the time each, else in [-1.6, 1.6], never all
    0 (twist=False: planar); lengths, densities, anisotropic J, a fixed extension (R) or
    angle (P); tip masses on the last link and about half the others (payload=False: none);
    gravity in any direction.  joints=("RP",) * n, payload=False is the seed's chain with
    random numbers: load(n) runs it when planar, with model.params = robot.params()."""
    from gen_rp.description import Link

    links = []
    for i in range(n):
        joint = joints[i] if joints else str(rng.choice(["RP", "RP", "R", "P"]))
        A = rng.normal(size=(3, 3)) * 0.1
        J = A @ A.T + 1e-3 * np.eye(3)
        L = float(rng.uniform(0.5, 2.0))
        pick, angle = int(rng.integers(4)), float(rng.uniform(-1.6, 1.6))
        alpha = (0, "pi/2", angle, angle)[pick] if twist else 0
        if twist and i == n - 1 and all(ln.twist == 0 for ln in links) and alpha == 0:
            alpha = float(rng.uniform(-1.6, 1.6))  # twisted means at least one twist
        tip = float(rng.uniform(0, 2)) if payload and (i == n - 1 or rng.random() < 0.5) else 0.0
        links.append(Link(joint=joint, twist=alpha, L=L, mu=float(rng.uniform(0.5, 3.0)), J=J.tolist(),
                          tip_mass=tip, angle=float(rng.uniform(-np.pi, np.pi)) if joint == "P" else None,
                          extension=float(rng.uniform(0, L)) if joint == "R" else None))
    return Robot(links=links, gravity=tuple(rng.normal(size=3) * 5), name=name or f"rand{n}", payload=payload)


def random_chain(rng, n, twist=True):
    """random_robot's seed chain (all RP, no tip masses) and its Params."""
    robot = random_robot(rng, n, joints=("RP",) * n, twist=twist, payload=False)
    return robot, robot.params()


def robot_states(rng, robot, count):
    """Random (theta, dtheta, u) for a Robot: angles in [-pi, pi], extensions within [0, L]."""
    theta = np.array([[rng.uniform(-np.pi, np.pi) if c.kind == "q" else rng.uniform(0, robot.links[c.link].L)
                       for c in robot.coords] for _ in range(count)])
    return theta, rng.normal(size=theta.shape), rng.normal(size=theta.shape)


# --- the command lines ---------------------------------------------------------------------

def run_cli(argv):
    """gen_rp.cli.main in this process, as the gen-rp script calls it: the exit status."""
    from gen_rp import cli

    try:
        return cli.main(argv)
    except SystemExit as exc:  # argparse's own exits (parser.error, parser.exit)
        return exc.code


def gen_rp(*args, cwd=None, env=None, module="gen_rp.cli", **popen):
    """gen-rp in a fresh interpreter (python -m module): the CompletedProcess, as text."""
    return subprocess.run([sys.executable, "-m", module, *args], capture_output=True, text=True, cwd=cwd,
                          env=env, **popen)


def gen_rp_here(capsys, *args, cwd=None):
    """gen-rp in this process (run_cli, in cwd): a CompletedProcess like gen_rp()'s."""
    capsys.readouterr()
    with contextlib.chdir(cwd or os.getcwd()):
        status = run_cli(list(args))
    out, err = capsys.readouterr()
    return subprocess.CompletedProcess(list(args), status, out, err)


def one_line(err: str) -> str:
    """The one line of an error message, and no traceback."""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]
