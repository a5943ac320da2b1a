"""The CasADi bridge (issue 17): P_casadi.c loaded by casadi.external.  Values and
casadi.jacobian of each function against the Python model's methods (the same C by cffi)
and against central differences of the CasADi functions themselves; CasADi's derivatives
are our jac_ (without it CasADi cannot differentiate, with a wrong one it is wrong); NULL
outputs, failing statuses, float and --bake, the command line; the OCP example in small."""
import importlib.util
import re
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from conftest import random_robot, robot_states
from gen_rp.backends.casadi.library import build, load
from gen_rp.backends.casadi.wrapper import generate_casadi
from gen_rp.description import Robot
from gen_rp.ffi import load as load_model
from gen_rp.options import CASADI_NEEDS, Options
from gen_rp.pipeline import generate

ca = pytest.importorskip("casadi")
ROOT = Path(__file__).resolve().parents[1]


def rel_err(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-6))


def _robots():
    mixed = random_robot(np.random.default_rng(17), 3, joints=["R", "P", "RP"])
    return {"seed3": Robot(3), "mixed": mixed}


ROBOTS = _robots()


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def case(request):
    """(robot, CasADi functions, the cffi model of the same C, random states)."""
    robot = ROBOTS[request.param]
    fns = load(robot, Options(prefix=f"cz_{request.param}", functions=("tip_pose",), casadi=True))
    model = load_model(robot, Options(prefix=f"cz_{request.param}", functions=CASADI_NEEDS))
    theta, dtheta, u = robot_states(np.random.default_rng(5), robot, 3)
    return robot, fns, model, list(zip(theta, dtheta, u))


def _value(f, *args):
    return np.array(f(*args), float).ravel()


def _jacobians(f, *args, wrt=None):
    """casadi.jacobian of f's output w.r.t. each input (or those of wrt), by CasADi's AD."""
    syms = [ca.MX.sym(f.name_in(i), f.size1_in(i)) for i in range(f.n_in())]
    out = f(*syms)
    wrt = range(f.n_in()) if wrt is None else wrt
    J = ca.Function("J", syms, [ca.jacobian(out, syms[i]) for i in wrt])
    res = J(*args)
    return [np.array(j, float) for j in (res if isinstance(res, (list, tuple)) else [res])]


def _central(f, args, i, h=1e-6):
    """Central differences of the CasADi function f in its input i."""
    base = [np.atleast_1d(np.array(a, float)) for a in args]
    cols = []
    for k in range(base[i].size):
        plus, minus = [a.copy() for a in base], [a.copy() for a in base]
        plus[i][k] += h
        minus[i][k] -= h
        cols.append((_value(f, *plus) - _value(f, *minus)) / (2 * h))
    return np.column_stack(cols)


def test_values_against_the_model(case):
    robot, fns, model, states = case
    N = robot.ndof
    for theta, dtheta, u in states:
        x = np.r_[theta, dtheta]
        assert rel_err(_value(fns["forward_dynamics"], theta, dtheta, u),
                       model.forward_dynamics(theta, dtheta, u)[1]) <= 1e-13
        assert rel_err(_value(fns["inverse_dynamics"], theta, dtheta, u),
                       model.inverse_dynamics(theta, dtheta, u)[1]) <= 1e-13
        assert rel_err(_value(fns["rk4_step"], x, u, 0.01), model.rk4_step(x, u, 0.01, jacobians=False)[1]) <= 1e-13
        assert rel_err(_value(fns["tip_pose"], theta), model.tip_pose(theta)[0]) <= 1e-13
        assert fns["rk4_step"].size1_out(0) == 2 * N


def test_jacobians_against_the_model_and_differences(case):
    robot, fns, model, states = case
    for theta, dtheta, u in states:
        x, dt = np.r_[theta, dtheta], 0.01
        _, _, fq, fv, fu = model.forward_dynamics_derivatives(theta, dtheta, u)
        got = _jacobians(fns["forward_dynamics"], theta, dtheta, u)
        for g, ref in zip(got, (fq, fv, fu)):
            assert rel_err(g, ref) <= 1e-12
        _, dq, dv = model.inverse_dynamics_derivatives(theta, dtheta, u)
        got = _jacobians(fns["inverse_dynamics"], theta, dtheta, u)
        for g, ref in zip(got, (dq, dv, model.mass_matrix(theta))):
            assert rel_err(g, ref) <= 1e-12
        _, _, A, B = model.rk4_step(x, u, dt)
        got = _jacobians(fns["rk4_step"], x, u, dt)
        assert rel_err(got[0], A) <= 1e-12 and rel_err(got[1], B) <= 1e-12
        step = lambda h: model.rk4_step(x, u, dt + h, jacobians=False)[1]  # noqa: E731
        assert rel_err(got[2].ravel(), (step(1e-6) - step(-1e-6)) / 2e-6) <= 1e-6
        got = _jacobians(fns["tip_pose"], theta)
        assert rel_err(got[0], model.tip_jacobian(theta)[:3]) <= 1e-12
        # and each against central differences of the CasADi function itself
        for name, args in (("forward_dynamics", (theta, dtheta, u)), ("inverse_dynamics", (theta, dtheta, u)),
                           ("rk4_step", (x, u, dt)), ("tip_pose", (theta,))):
            for i, g in enumerate(_jacobians(fns[name], *args)):
                assert rel_err(g, _central(fns[name], args, i)) <= 1e-6, (name, i)


def _chain(robot):
    sys.path.insert(0, str(ROOT / "bench"))
    from casadi_model import Chain
    return Chain(robot)


def test_against_the_sx_model(case):
    """An independent oracle: bench/casadi_model.py (Featherstone's spatial algebra in SX),
    its ABA and RNEA and CasADi's own AD of them."""
    robot, fns, model, states = case
    chain = _chain(robot)
    sx, p = chain.functions("ref"), chain.parameter_values()
    for theta, dtheta, u in states:
        for name, ref in (("forward_dynamics", sx["aba"]), ("inverse_dynamics", sx["rnea"])):
            ours = _jacobians(fns[name], theta, dtheta, u)
            x = [ca.SX.sym(k, robot.ndof) for k in ("a", "b", "c")]
            theirs = ca.Function("J", x, [ca.jacobian(ref(*x, p), v) for v in x])(theta, dtheta, u)
            assert rel_err(_value(fns[name], theta, dtheta, u), _value(ref, theta, dtheta, u, p)) <= 1e-10
            for a, b in zip(ours, theirs):
                assert rel_err(a, np.array(b)) <= 1e-9


def test_parameters_as_an_input():
    """--casadi-params: p last (Robot.entries() order, as the SX model's), not differentiable."""
    robot = ROBOTS["mixed"]
    options = Options(prefix="czp", functions=("rk4_step",), casadi=True, casadi_params=True)
    fns = load(robot, options)
    chain = _chain(robot)
    sx, p0 = chain.functions("ref"), chain.parameter_values()
    p1 = p0 * np.random.default_rng(4).uniform(0.7, 1.3, p0.size)
    theta, dtheta, u = (a[0] for a in robot_states(np.random.default_rng(2), robot, 1))
    fd = fns["forward_dynamics"]
    assert fd.n_in() == 4 and not fd.is_diff_in(3) and fd.is_diff_in(0)
    for p in (p0, p1):
        assert rel_err(_value(fd, theta, dtheta, u, p), _value(sx["aba"], theta, dtheta, u, p)) <= 1e-10
    assert rel_err(_value(fd, theta, dtheta, u, p1), _value(fd, theta, dtheta, u, p0)) > 1e-3
    x = ca.MX.sym("x", robot.ndof)
    pm = ca.MX.sym("p", p0.size)
    J = ca.Function("J", [x, pm], [ca.jacobian(fd(x, dtheta, u, pm), x), ca.jacobian(fd(x, dtheta, u, pm), pm)])
    dx, dp = J(theta, p1)
    xs = ca.SX.sym("x", robot.ndof)
    ref = ca.Function("R", [xs], [ca.jacobian(sx["aba"](xs, dtheta, u, p1), xs)])(theta)
    assert rel_err(np.array(dx), np.array(ref)) <= 1e-9
    assert dp.sparsity().nnz() == 0
    rk4 = fns["rk4_step"]
    assert rel_err(_value(rk4, np.r_[theta, dtheta], u, 0.01, p0),
                   _value(load(robot, Options(prefix="czq", functions=("rk4_step",)))["rk4_step"],
                          np.r_[theta, dtheta], u, 0.01)) <= 1e-14
    with pytest.raises(RuntimeError, match="failed"):
        fd(theta, dtheta, u, np.full(p0.size, np.nan))


def test_one_block_asked_for(case):
    """CasADi passes NULL for the blocks it does not need: each alone is still right."""
    robot, fns, model, states = case
    theta, dtheta, u = states[0]
    x = np.r_[theta, dtheta]
    rk4 = fns["rk4_step"]
    full = _jacobians(rk4, x, u, 0.02)
    for i in range(3):
        assert np.array_equal(_jacobians(rk4, x, u, 0.02, wrt=[i])[0], full[i])
    fd = fns["forward_dynamics"]
    assert np.array_equal(_jacobians(fd, theta, dtheta, u, wrt=[2])[0], _jacobians(fd, theta, dtheta, u)[2])


def _edited(robot, options, old, new):
    files = dict(generate(robot, replace(options, casadi=True)).files)
    name = f"{options.prefix}_casadi.c"
    assert old in files[name]
    files[name] = files[name].replace(old, new)
    return load(robot, options, files=files)


def test_casadi_differentiates_through_our_jac_only():
    """Without jac_ CasADi has no derivative (finite differences are off by default); with a
    deliberately wrong one (dFD/dtheta written for dFD/du) its jacobian is that wrong one."""
    robot = Robot(2)
    options = Options(prefix="czj", functions=("tip_pose",))
    theta, dtheta, u = robot_states(np.random.default_rng(8), robot, 1)
    theta, dtheta, u = theta[0], dtheta[0], u[0]
    right = load(robot, options)["forward_dynamics"]
    args = (theta, dtheta, u)
    J = _jacobians(right, *args)[2]
    assert rel_err(J, _central(right, args, 2)) <= 1e-6
    gone = _edited(robot, options, "jac_czj_casadi_", "nojac_czj_casadi_")["forward_dynamics"]
    assert rel_err(_value(gone, *args), _value(right, *args)) == 0
    with pytest.raises(RuntimeError, match="Derivatives cannot be calculated"):
        _jacobians(gone, *args)
    wrong = _edited(robot, options, "czj_casadi_write(dfd_du, czj_NDOF, czj_NDOF, res[2]);",
                    "czj_casadi_write(dfd_dtheta, czj_NDOF, czj_NDOF, res[2]);")["forward_dynamics"]
    got = _jacobians(wrong, *args)
    assert np.array_equal(got[2], got[0])  # what our jac_ wrote, not a derivative
    assert rel_err(got[2], J) > 1e-2


def test_failing_status_is_an_evaluation_error(case):
    robot, fns, model, states = case
    theta, dtheta, u = states[0]
    bad = theta.copy()
    bad[0] = np.nan
    x = np.r_[theta, dtheta]
    for f, args in ((fns["forward_dynamics"], (bad, dtheta, u)), (fns["inverse_dynamics"], (bad, dtheta, u)),
                    (fns["rk4_step"], (x, u, np.inf)), (fns["tip_pose"], (bad,))):
        with pytest.raises(RuntimeError, match="failed"):
            f(*args)
        with pytest.raises(RuntimeError, match="failed"):
            _jacobians(f, *args)


def test_float_and_bake():
    robot = ROBOTS["mixed"]
    theta, dtheta, u = (a[0] for a in robot_states(np.random.default_rng(9), robot, 1))
    x = np.r_[theta, dtheta]
    double = load(robot, Options(prefix="czd", functions=("rk4_step",)))
    single = load(robot, Options(prefix="czf", functions=("rk4_step",), real="float"))
    baked = load(robot, Options(prefix="czb", functions=("rk4_step",), bake=True))
    for name, args in (("forward_dynamics", (theta, dtheta, u)), ("rk4_step", (x, u, 0.01)), ("tip_pose", (theta,))):
        ref, J = _value(double[name], *args), _jacobians(double[name], *args)
        assert rel_err(_value(single[name], *args), ref) <= 1e-4
        assert rel_err(_value(baked[name], *args), ref) <= 1e-12
        for a, b, c in zip(J, _jacobians(single[name], *args), _jacobians(baked[name], *args)):
            assert rel_err(b, a) <= 1e-3 and rel_err(c, a) <= 1e-11


@pytest.mark.slow
def test_command_line(tmp_path):
    """--casadi brings what the bridge calls along with any --functions; the files compile
    cleanly (-Wall -Wextra -pedantic -Werror) and are the same on a rerun."""
    out = []
    for k in range(2):
        folder = tmp_path / f"run{k}"
        done = subprocess.run([sys.executable, "-m", "gen_rp.cli", "--links", "2", "--casadi", "--functions", "mass_matrix", "-q",
                               "-o", str(folder)], capture_output=True, text=True, cwd=tmp_path)
        assert done.returncode == 0, done.stderr
        out.append({p.name: p.read_bytes() for p in folder.iterdir()})
    assert out[0] == out[1] and sorted(out[0]) == ["rp2.c", "rp2.h", "rp2_casadi.c"]
    c = out[0]["rp2.c"].decode()
    for fn in CASADI_NEEDS:
        assert f"rp2_{fn}(" in c
    assert b"gen-rp --links 2 --functions mass_matrix --casadi" in out[0]["rp2_casadi.c"]
    done = subprocess.run(["gcc", "-std=c99", "-O0", "-Wall", "-Wextra", "-pedantic", "-Werror", "-fPIC", "-shared",
                           "rp2.c", "rp2_casadi.c", "-o", "lib.so", "-lm"], cwd=tmp_path / "run0",
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "--casadi" in subprocess.run([sys.executable, "-m", "gen_rp.cli", "--help"], capture_output=True, text=True).stdout


def test_options(tmp_path):
    with pytest.raises(ValueError, match="casadi must be True or False"):
        Options(casadi="yes")
    with pytest.raises(ValueError, match="casadi_params must be True or False"):
        Options(casadi=True, casadi_params=1)
    with pytest.raises(ValueError, match="needs casadi"):
        Options(casadi_params=True)
    with pytest.raises(ValueError, match="bake folds"):
        Options(casadi=True, casadi_params=True, bake=True)
    done = subprocess.run([sys.executable, "-m", "gen_rp.cli", "--links", "2", "--casadi-params", "--bake",
                           "-o", str(tmp_path / "out")], capture_output=True, text=True)
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1
    assert "--bake" in done.stderr and not (tmp_path / "out").exists()
    assert set(CASADI_NEEDS) <= set(Options(functions=("rhs",), casadi=True).wanted())
    with pytest.raises(ValueError, match="the CasADi bridge calls"):
        generate_casadi(Robot(1), Options(functions=("rhs",)), "gen-rp")
    assert "rp1_casadi.c" not in generate(Robot(1), Options(functions=("rhs",))).files
    assert build(Robot(1), Options(functions=("rhs",))).is_file()  # casadi implied


def test_no_compiler_is_a_build_error(tmp_path, monkeypatch):
    from gen_rp.ffi_build import BuildError

    monkeypatch.setenv("GEN_RP_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", "false")
    with pytest.raises(BuildError, match="cannot compile rp1_casadi.c with false"):
        build(Robot(1), Options(functions=("rhs",)))
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    with pytest.raises(BuildError, match="cannot run"):
        build(Robot(1), Options(functions=("rhs",)))
    assert not list((tmp_path / "cache" / "casadi").iterdir())  # nothing half-built left


def _example():
    spec = importlib.util.spec_from_file_location("ocp_reach", ROOT / "examples" / "ocp_reach.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_ocp_example_small():
    """The OCP of examples/ocp_reach.py, 2 links and 10 intervals: the same optimum over the
    bridge and over the SX model; the SX tip agrees with P_tip_pose."""
    ocp = _example()
    others = [random_robot(np.random.default_rng(6), 2, joints=j) for j in (["P", "R"], ["R", "P"])]
    for k, robot in enumerate([Robot(2), ROBOTS["mixed"]] + others):
        sx = ocp.sx_model(robot)
        model = load_model(robot, Options(prefix=f"czo{k}", functions=("tip_pose",)))
        for theta in robot_states(np.random.default_rng(3), robot, 4)[0]:
            assert rel_err(np.array(sx["tip_pose"](theta)).ravel(), model.tip_pose(theta)[0]) <= 1e-12
    out = ocp.run(n=2, intervals=10)
    a, b = out["bridge"], out["sx"]
    for r in (a, b):
        assert r["status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    assert abs(a["objective"] - b["objective"]) <= 1e-6 * abs(b["objective"])
    assert np.max(np.abs(a["U"] - b["U"])) <= 1e-3 * np.max(np.abs(b["U"]))


def test_needs_are_what_the_template_calls():
    """Every public function of P.c that the bridge's template calls is in CASADI_NEEDS."""
    from gen_rp.options import FUNCTIONS

    template = (ROOT / "templates" / "casadi" / "casadi.c.jinja").read_text()
    called = {f for f in re.findall(r"\{\{ P \}\}_(\w+)\(", template) if f in FUNCTIONS}
    assert called == set(CASADI_NEEDS)
