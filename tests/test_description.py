"""Robot descriptions and files: every robot the format can say, checked against Pinocchio,
Lagrange and the numpy reference; runtime and baked numbers; the errors of bad files."""
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from conftest import DYNAMICS, gen_rp_here, random_robot, rel_err, robot_states, slow_from
from gen_rp.checks import pinocchio as pin_reference, reference
from gen_rp.description import Link, Robot, parse_angle
from gen_rp.checks.evaluate import evaluator
from gen_rp.ffi import load
from gen_rp.files import write_files
from gen_rp.derive.lagrange import derive_lagrange
from gen_rp.options import Options
from gen_rp.pipeline import generate
from gen_rp.robot_file import load_robot

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("*.toml"))


def _pinocchio(p, theta, dtheta, u):
    out = [pin_reference.dynamics(p, t, d, f) for t, d, f in zip(theta, dtheta, u)]
    return np.array([I for I, _ in out]), np.array([Re for _, Re in out])


@pytest.mark.parametrize("n", slow_from(range(1, 7), 3))
def test_random_robots_match_pinocchio_and_lagrange_runtime_and_baked(n):
    rng = np.random.default_rng(100 + n)
    robot = random_robot(rng, n)
    p = robot.params()
    theta, dtheta, u = robot_states(rng, robot, 40)
    I_pin, Re_pin = _pinocchio(p, theta, dtheta, u)
    la = derive_lagrange(robot)
    I_la, Re_la = evaluator(robot, [], la.inertia, la.rhs)(p, theta, dtheta, u)
    assert rel_err(I_la, I_pin) <= 1e-10 and rel_err(Re_la, Re_pin) <= 1e-10
    for bake in (False, True):
        model = load(robot, options=Options(bake=bake, functions=DYNAMICS))
        I, Re = model.dynamics(theta, dtheta, u)
        assert rel_err(I, I_pin) <= 1e-10, (bake, robot.joints)
        assert rel_err(Re, Re_pin) <= 1e-10, (bake, robot.joints)
        status, dd = model.forward_dynamics(theta, dtheta, u)
        assert (status == 0).all()
        assert rel_err(dd, reference.forward_dynamics(p, theta, dtheta, u)) <= 1e-10


def test_mixed_joints_drop_the_fixed_coordinates():
    robot = Robot(links=[Link(joint="R", extension=0.3), Link(joint="P", angle="pi/2"), Link()])
    assert [c.name for c in robot.coords] == ["q1", "q3", "l2", "l3"]
    assert robot.ndof == 4
    h = generate(robot).files["rp3.h"]
    assert "#define rp3_NDOF   4" in h
    assert "theta[2] = l2 (m), u[2] = F2 (N)" in h


@pytest.mark.slow
def test_baked_code_needs_no_params_and_is_smaller(tmp_path):
    robot = load_robot(ROOT / "examples" / "spatial.toml")
    gen = generate(robot)
    baked_gen = generate(robot, Options(bake=True))
    runtime, baked = gen.ops, baked_gen.ops
    # the kinematic functions that read no parameter have nothing to fold: the same code
    free = {f"spatial4_{name}" for name, fn in gen.functions.items() if all(s.arg != "p" for _, s in fn.reads)}
    assert free == {f"spatial4_{name}" for name in ("tip_pose", "frame_origins", "tip_jacobian",
                                                              "tip_pose_jacobian", "tip_bias")}
    for name in runtime:
        if name in free:
            assert baked[name] == runtime[name], name
        else:
            assert baked[name].arithmetic < runtime[name].arithmetic, name
    write_files(baked_gen.files, tmp_path)
    model = load(robot, options=Options(bake=True), out_dir=tmp_path)  # the files just compared
    rng = np.random.default_rng(7)
    theta, dtheta, u = robot_states(rng, robot, 5)
    ffi, lib = model.ffi, model.lib
    out = np.zeros(robot.ndof)
    status = lib.spatial4_forward_dynamics(ffi.NULL, model._ptr(np.ascontiguousarray(theta[0])),
                                           model._ptr(np.ascontiguousarray(dtheta[0])),
                                           model._ptr(np.ascontiguousarray(u[0])), model._ptr(out))
    assert status == 0
    np.testing.assert_allclose(out, reference.forward_dynamics(robot.params(), theta[:1], dtheta[:1], u[:1])[0],
                               rtol=1e-10, atol=1e-10)


def test_model_params_are_the_description_numbers():
    model = load(Robot(3, (0.3, 0.2, 0.1)), Options(functions=("forward_dynamics",)))
    np.testing.assert_allclose(model.params.alpha, [0.3, 0.2, 0.1])
    robot = load_robot(ROOT / "examples" / "spatial.toml")
    p = load(robot, Options(functions=("forward_dynamics",))).params
    np.testing.assert_allclose(p.J[2], np.array(robot.links[2].J))
    np.testing.assert_allclose(p.tip_mass, [0, 0, 0, 0.5])
    np.testing.assert_allclose(p.gravity, [0, 0, -9.81])
    np.testing.assert_allclose(p.alpha, [0, np.pi / 2, -np.pi / 2, np.pi / 2])


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_examples_generate_and_match_the_reference(path, tmp_path, capsys):
    res = gen_rp_here(capsys, "--robot", str(path), "--out", str(tmp_path), "-q")
    assert res.returncode == 0, res.stderr
    robot = load_robot(path)
    model = load(robot, out_dir=tmp_path)
    rng = np.random.default_rng(3)
    theta, dtheta, u = robot_states(rng, robot, 50)
    p = robot.params()
    I_pin, Re_pin = _pinocchio(p, theta, dtheta, u)
    I, Re = model.dynamics(theta, dtheta, u)
    assert rel_err(I, I_pin) <= 1e-10 and rel_err(Re, Re_pin) <= 1e-10


@pytest.mark.slow
def test_seed_file_is_the_links_3_chain():
    a, b = load_robot(ROOT / "examples" / "seed.toml"), Robot(3)
    assert a.seed_chain and [e.value for e in a.entries()] == [e.value for e in b.entries()]
    ga, gb = generate(a).ops, generate(b).ops
    assert [str(v) for v in ga.values()] == [str(v) for v in gb.values()]


def test_simulate_a_robot_file_names_columns_by_its_coordinates(tmp_path, capsys):
    csv = tmp_path / "m.csv"
    res = gen_rp_here(capsys, "simulate", "--robot", str(ROOT / "examples" / "mixed.toml"), "--duration", "0.5",
                      "--csv", str(csv), "--no-plot", "-q")
    assert res.returncode == 0, res.stderr
    header = csv.read_text().splitlines()[0]
    assert header == "t,q1,q3,l2,l3,dq1,dq3,dl2,dl3,tip_x,tip_y,tip_z,T,V,T+V,W"  # state, then issue 16
    X = np.loadtxt(csv, delimiter=",", skiprows=1)
    robot = load_robot(ROOT / "examples" / "mixed.toml")
    lower, upper = robot.stops()
    assert (X[:, 1:5] >= np.array(lower) - 1e-12).all() and (X[:, 1:5] <= np.array(upper) + 1e-12).all()


def test_simulate_a_twisted_chain_follows_its_twists():
    """The C loop runs the twisted robot (not the planar one): it agrees with the Python
    twin over the numpy reference of the same twists, and differs from the planar run."""
    from gen_rp.checks.simulator import simulate as twin
    from gen_rp.simulate import run
    from gen_rp.stops import default_stops

    robot = Robot(3, alpha=(0, "pi/2", 0.4))
    p = robot.params()
    x0 = np.r_[0.1, 0.2, 0.3, 0.5, 0.5, 0.5, np.zeros(6)]
    u = np.full(6, 0.5)
    _, X, _, _ = run(robot, x0, u, 1e-3, 0.05)
    Y = twin(p, x0, u, 1e-3, 50, *default_stops(robot))[0]
    np.testing.assert_allclose(X[1:], Y, atol=1e-9)
    _, Z, _, _ = run(Robot(3), x0, u, 1e-3, 0.05)
    assert np.abs(Z - X).max() > 1e-3


def test_sim_header_records_the_command_that_made_it(tmp_path, capsys):
    res = gen_rp_here(capsys, "--links", "2", "--sim", "--prefix", "arm", "--out", str(tmp_path), "-q")
    assert res.returncode == 0, res.stderr
    for name in ("arm.h", "arm_sim.h", "arm_sim.c"):
        assert "gen-rp --links 2 --prefix arm --sim" in (tmp_path / name).read_text(), name


def test_run_without_stops_uses_the_robot_files_stops():
    """simulate.run(robot=...) defaults to the file's stops, not [0, L] (spatial.toml:
    extension_stops [0.1, 0.7] and angle_stops [-2.5, 2.5] on link 1)."""
    from gen_rp.simulate import run
    from gen_rp.stops import default_stops

    robot = load_robot(ROOT / "examples" / "spatial.toml")
    lower, upper = default_stops(robot)
    np.testing.assert_array_equal(lower, [-2.5, -np.inf, -np.inf, -np.inf, 0.1, 0, 0, 0])
    np.testing.assert_array_equal(upper, [2.5, np.inf, np.inf, np.inf, 0.7, 0.6, 0.5, 0.3])
    x0 = np.r_[0, 0, 0, 0, 0.15, 0.3, 0.25, 0.15, 0, 0, 0, 0, -2.0, 0, 0, 0]  # l1 heads for its stop
    _, X, stats, _ = run(robot, x0, np.zeros(8), 1e-3, 0.2)
    assert stats["contacts"] >= 1 and X[:, 4].min() >= 0.1 - 1e-12


# --- twists as text -------------------------------------------------------------------------

def test_decimal_multiples_of_pi_stay_exact():
    assert parse_angle("0.5*pi") == sp.pi / 2 and parse_angle("pi/0.5") == 2 * sp.pi
    assert sp.cos(parse_angle("1.5*pi/3")) == 0


def test_twist_text_round_trips():
    """The header records --alpha from alpha_text: it must parse back to the same twists."""
    for text in ("-pi/2", "3/4", "0.3", "-2*pi/3", "1e-05", "0.5*pi", "12e-1*pi/6", "1e300"):
        robot = Robot(1, (text,))
        assert Robot(1, (robot.alpha_text(),)).alpha == robot.alpha
