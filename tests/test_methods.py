"""Kane's method, the methods' way to the generator's inputs, and C from each method."""
import pytest
import sympy as sp

from conftest import random_chain, random_robot, rel_err, robot_states
from gen_rp.checks import reference
from gen_rp.cli import main
from gen_rp.description import Robot
from gen_rp.checks.evaluate import evaluator
from gen_rp.ffi import Model, build
from gen_rp.derive.gibbs_appell import Derivation, derive
from gen_rp.ir import sources
from gen_rp.derive.kane import derive_kane
from gen_rp.derive.methods import METHODS, derive_with, for_generator
from gen_rp.options import Options
from gen_rp.pipeline import generate
from gen_rp.files import write_files


def evaluate(d):
    return evaluator(d.robot, d.definitions, d.inertia, d.rhs)


@pytest.mark.parametrize("n,joints", [(1, ["RP"]), (2, ["RP", "RP"]), (2, ["R", "P"]), (3, ["RP", "P", "R"])])
def test_kane_matches_gibbs_appell_and_reference(rng, n, joints):
    """Random twists, numbers, anisotropic J, tip masses, gravity; mixed joints."""
    robot = random_robot(rng, n, joints)
    p = robot.params()
    theta, dtheta, u = robot_states(rng, robot, 40)
    I_k, Re_k = evaluate(derive_kane(robot))(p, theta, dtheta, u)
    I_ga, Re_ga = evaluate(derive(robot))(p, theta, dtheta, u)
    assert rel_err(I_k, I_ga) <= 1e-12 and rel_err(Re_k, Re_ga) <= 1e-12
    assert rel_err(I_k, reference.mass_matrix(p, theta)) <= 1e-12
    assert rel_err(Re_k, reference.rhs(p, theta, dtheta, u)) <= 1e-12


def test_kane_planar_seed_chain_without_payload(rng):
    robot, p = random_chain(rng, 2, twist=False)
    theta, dtheta, u = robot_states(rng, robot, 40)
    I_k, Re_k = evaluate(derive_kane(robot))(p, theta, dtheta, u)
    assert rel_err(I_k, reference.mass_matrix(p, theta)) <= 1e-12
    assert rel_err(Re_k, reference.rhs(p, theta, dtheta, u)) <= 1e-12


@pytest.mark.parametrize("method", METHODS)
def test_for_generator_leaves_only_inputs(rng, method):
    robot = random_robot(rng, 2, ["P", "RP"])
    d = derive_with(robot, method)
    exprs = list(d.inertia) + list(d.rhs) + [e for _, e in d.definitions]
    free = set().union(*(sp.sympify(e).free_symbols for e in exprs))
    allowed = set(sources(robot)) | {s for s, _ in d.definitions}
    assert free <= allowed
    assert all(s.is_real for s in free)
    assert not any(sp.sympify(e).atoms(sp.sin, sp.cos) for e in exprs)
    assert isinstance(d.inertia, sp.MatrixBase) and d.inertia.shape == (robot.ndof, robot.ndof)


def test_for_generator_expands_sums_of_angles_and_refuses_other_arguments():
    robot = Robot(2)
    q1, q2 = robot.q
    s1, s2, c1, c2 = robot.sin + robot.cos
    d = Derivation(robot, [], sp.eye(4) * sp.sin(q1 + q2), sp.Matrix([sp.cos(q1), 0, 0, sp.sin(sp.Rational(3, 4))]))
    out = for_generator(d)
    assert sp.expand(out.inertia[0, 0] - (s1 * c2 + c1 * s2)) == 0
    assert out.rhs[0] == c1 and out.rhs[3].is_Float
    bad = Derivation(robot, [], sp.eye(4), sp.Matrix([sp.sin(robot.l[0]), 0, 0, 0]))
    with pytest.raises(ValueError, match="free angles"):
        for_generator(bad)


def _model(tmp_path, robot, method):
    d = tmp_path / method
    write_files(generate(robot, Options(prefix="arm"), derivation=derive_with(robot, method)).files, d)
    return Model(build(d, robot, Options(prefix="arm")), robot, Options(prefix="arm"))


@pytest.mark.parametrize("case", ["planar3", "mixed2"])
@pytest.mark.slow
def test_c_from_lagrange_and_kane_equals_gibbs_appell_c(tmp_path, rng, case):
    """Compiled through the same CSE, printer and flags; random states and parameters.
    (n = 1, 2 twisted are checked through `gen-rp compare` in test_compare.py.)"""
    if case == "planar3":
        robot, p = random_chain(rng, 3, twist=False)
        theta, dtheta, u = robot_states(rng, robot, 100)
    else:
        robot = random_robot(rng, 2, ["P", "R"])  # twisted, tip masses, fixed coordinates
        p = robot.params()
        theta, dtheta, u = robot_states(rng, robot, 100)
    models = {m: _model(tmp_path, robot, m) for m in METHODS}
    for m in models.values():
        m.params = p
    I_ga, Re_ga = models["gibbs-appell"].dynamics(theta, dtheta, u)
    assert rel_err(I_ga, reference.mass_matrix(p, theta)) <= 1e-12
    for method in ("lagrange", "kane"):
        I, Re = models[method].mass_matrix(theta), models[method].rhs(theta, dtheta, u)
        assert rel_err(I, I_ga) <= 1e-12, method
        assert rel_err(Re, Re_ga) <= 1e-12, method


@pytest.mark.slow
def test_method_option(tmp_path, capsys):
    assert main(["--links", "2", "--method", "kane", "--out", str(tmp_path)]) == 0
    text = (tmp_path / "rp2.c").read_text()
    assert "gen-rp --links 2 --method kane" in text and "void rp2_mass_matrix(" in text
    ga = tmp_path / "ga"
    assert main(["--links", "2", "--out", str(ga), "-q"]) == 0
    # the same interface: the headers differ only in their preamble (command, op counts)
    body = lambda text: text.split("*/", 1)[1]  # noqa: E731
    assert body((tmp_path / "rp2.h").read_text()) == body((ga / "rp2.h").read_text())
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        main(["--links", "2", "--method", "newton", "--out", str(tmp_path / "bad")])
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2 and len(err) == 1 and "--method" in err[0]
    assert not (tmp_path / "bad").exists()


def test_cse_drops_temporaries_that_cancel_after_inlining():
    """Lagrange's sums can cancel once trivial temporaries are inlined (t = -x makes
    x*w + t*w zero); the temporaries left unread would be -Wunused-variable errors."""
    from gen_rp.cse import optimize

    x, y, z, t, w, v = sp.symbols("x y z t w v", real=True)
    block = optimize([(t, -x), (w, 2 * y), (v, x * w + t * w)], [v * z + y], [x, y, z])
    assert block.assignments == [] and block.outputs == [y]
