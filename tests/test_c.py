"""The generated C: compiled strictly, loaded by cffi, compared with independent results."""
import subprocess
from pathlib import Path

import numpy as np
import pytest

from conftest import (DYNAMICS, SEED_DTHETA, SEED_I, SEED_RE_MOVING, SEED_THETA, random_chain, random_robot,
                      rel_err, robot_states, slow_from)
from gen_rp.checks import reference
from gen_rp.description import Robot
from gen_rp.checks.evaluate import evaluator
from gen_rp.ffi import load
from gen_rp.derive.lagrange import derive_lagrange
from gen_rp.params import Params
from gen_rp.options import Options
from gen_rp.pipeline import generate
from gen_rp.files import write_files

ROOT = Path(__file__).resolve().parents[1]
STRICT = ["-O2", "-Wall", "-Wextra", "-Wpedantic", "-Wshadow", "-Wconversion",
          "-Wdouble-promotion", "-Wfloat-equal", "-Werror"]


def _write(tmp_path, n, real, alpha=None):
    d = tmp_path / f"rp{n}_{real}"
    files = generate(Robot(n, alpha), Options(real=real, sim=True)).files
    write_files(files, d)
    return d


@pytest.mark.parametrize("real", ["double", "float"])
@pytest.mark.parametrize("n", slow_from([1, 3, 5], 3))
def test_compiles_warning_free_as_c99_and_cxx(tmp_path, n, real):
    d = _write(tmp_path, n, real, alpha=(0.4,) * n if n == 5 else None)
    src = d / f"rp{n}.c"
    for c in (src, d / f"rp{n}_sim.c"):
        # C++: its front end's rules (-fsyntax-only, a sixth of a compile); the warnings of the
        # optimiser (-Wmaybe-uninitialized, -Warray-bounds, ...) come from the C compile
        for cmd in (["gcc", "-std=c99", *STRICT, "-c", str(c), "-o", str(d / "c.o")],
                    ["g++", "-x", "c++", *STRICT, "-fsyntax-only", str(c)]):
            res = subprocess.run(cmd, capture_output=True, text=True)
            assert res.returncode == 0, res.stderr
    text = src.read_text()
    assert "pow(" not in text and "malloc" not in text
    # only the header, <math.h> and the freestanding <stdint.h> (and <float.h> for the
    # batches' sine/cosine in double)
    import re
    floats = ["<float.h>"] if real == "double" and "_batch(" in text else []
    assert re.findall(r"#include (\S+)", text) == [f'"rp{n}.h"', *floats, "<math.h>", "<stdint.h>"]
    if real == "float":
        assert "double" not in text.replace("/* ", "")


_LAGRANGE = {}


def _lagrange(robot):
    """Lagrange's I and Re in numpy, one per shape of robot (joints, twists, fixed
    coordinates): its numbers come from the Params it is called with, so the double and the
    float tests share it."""
    key = (robot.joints, robot.alpha, robot.payload, tuple((ln.angle, ln.extension) for ln in robot.links))
    if key not in _LAGRANGE:
        la = derive_lagrange(robot)
        _LAGRANGE[key] = evaluator(robot, [], la.inertia, la.rhs)
    return _LAGRANGE[key]


def _check_against_references(model, robot, p, count, rng, tol):
    model.params = p
    theta, dtheta, u = robot_states(rng, robot, count)
    I = model.mass_matrix(theta)
    Re = model.rhs(theta, dtheta, u)
    assert rel_err(I, reference.mass_matrix(p, theta)) <= tol
    assert rel_err(Re, reference.rhs(p, theta, dtheta, u)) <= tol
    I_la, Re_la = _lagrange(robot)(p, theta, dtheta, u)
    assert rel_err(I, I_la) <= tol
    assert rel_err(Re, Re_la) <= tol
    I2, Re2 = model.dynamics(theta, dtheta, u)
    assert rel_err(I2, I) <= tol and rel_err(Re2, Re) <= tol
    status, dd = model.forward_dynamics(theta, dtheta, u)
    assert (status == 0).all()
    expect = np.linalg.solve(I.astype(float), Re.astype(float)[..., None])[..., 0]
    assert rel_err(dd, expect) <= tol * 100


@pytest.mark.parametrize("n", slow_from([1, 2, 3, 4, 5], 5))
def test_c_double_matches_reference_and_lagrange(rng, n):
    robot, p = random_chain(rng, n, twist=False)
    _check_against_references(load(n, Options(functions=DYNAMICS)), robot, p, 200, rng, 1e-12)


def test_c_twisted_robot(rng):
    robot, p = random_chain(rng, 3, twist=True)
    _check_against_references(load(robot, Options(prefix="rp3t", functions=DYNAMICS)), robot, p, 200, rng, 1e-12)


@pytest.mark.parametrize("n", slow_from([1, 2, 3, 4, 5], 5))
def test_c_float_matches_reference(rng, n):
    robot, p = random_chain(rng, n, twist=False)
    model = load(n, Options(real="float", functions=DYNAMICS))
    assert model.mass_matrix(np.zeros(2 * n)).dtype == np.float32
    _check_against_references(model, robot, p, 200, rng, 1e-4)


def test_slices_and_any_strides_give_the_contiguous_results():
    model = load(3)
    rng = np.random.default_rng(7)
    big = rng.uniform(0.1, 0.9, (4, 12))
    theta, dtheta, u = big[:, ::2], big[:, 1::2], np.asfortranarray(rng.normal(size=(4, 6)))
    assert not theta.flags.c_contiguous
    I = model.mass_matrix(theta)
    np.testing.assert_array_equal(I, model.mass_matrix(theta.copy()))
    np.testing.assert_array_equal(model.rhs(theta, dtheta, u), model.rhs(theta.copy(), dtheta.copy(), u.copy()))
    out = np.zeros((6, 4)).T  # a non-contiguous out
    status, res = model.forward_dynamics(theta, dtheta, u, out=out)
    assert res is out and (status == 0).all()
    np.testing.assert_array_equal(out, model.forward_dynamics(theta.copy(), dtheta.copy(), u.copy())[1])


def test_checked_in_c_gives_seed_values():
    model = load(3, out_dir=ROOT / "generated" / "rp3")
    I = model.mass_matrix(SEED_THETA)
    np.testing.assert_allclose(I, SEED_I, atol=1e-9, rtol=0)
    np.testing.assert_allclose(model.rhs(SEED_THETA, SEED_DTHETA, np.ones(6)), SEED_RE_MOVING,
                               atol=1e-9, rtol=0)
    np.testing.assert_allclose(model.params.L, Params.seed(3).L)


def test_forward_dynamics_errors_leave_output_untouched():
    model = load(2)
    theta, dtheta, u = np.array([0.1, 0.2, 0.5, 0.5]), np.zeros(4), np.ones(4)
    keep = np.full(4, 7.0)
    for bad in (np.nan, np.inf):
        th = theta.copy()
        th[1] = bad
        status, out = model.forward_dynamics(th, dtheta, u, out=keep)
        assert status == model.Status.ERR_NONFINITE and out is keep and (keep == 7.0).all()
    p = Params.seed(2)
    p.mu[1] = 0.0
    p.J[1] = 0.0
    model.params = p
    status, out = model.forward_dynamics(theta, dtheta, u, out=keep)
    assert status == model.Status.ERR_NOT_SPD and (keep == 7.0).all()
    p.gravity[0] = np.nan
    p.mu[1] = 2.0
    model.params = p
    status, _ = model.forward_dynamics(theta, dtheta, u, out=keep)
    assert status == model.Status.ERR_NONFINITE


def test_plain_c_seed_example(tmp_path):
    """tests/c/test_seed.c against generated/rp3, built like `make ctest` builds it."""
    exe = tmp_path / "test_seed"
    gen = ROOT / "generated" / "rp3"
    subprocess.run(["gcc", "-std=c99", *STRICT, f"-I{gen}", str(ROOT / "tests" / "c" / "test_seed.c"),
                    str(gen / "rp3.c"), "-lm", "-o", str(exe)], check=True)
    res = subprocess.run([str(exe)], capture_output=True, text=True)
    assert res.returncode == 0, res.stdout
    assert "1 passed, 0 failed" in res.stdout


@pytest.mark.parametrize("n,twist", [(3, False), pytest.param(4, True, marks=pytest.mark.slow)])
def test_c_matches_pinocchio(rng, n, twist):
    """An established library, modelled apart (revolute + prismatic joint per link)."""
    pytest.importorskip("pinocchio")
    from gen_rp.checks.pinocchio import dynamics

    robot, p = random_chain(rng, n, twist=twist)
    model = load(robot, Options(prefix=f"rp{n}pin", functions=DYNAMICS))
    model.params = p
    theta, dtheta, u = robot_states(rng, robot, 50)
    for k in range(len(theta)):
        I_pin, Re_pin = dynamics(p, theta[k], dtheta[k], u[k])
        assert rel_err(model.mass_matrix(theta[k])[None], I_pin[None]) <= 1e-12
        assert rel_err(model.rhs(theta[k], dtheta[k], u[k])[None], Re_pin[None]) <= 1e-12


def _driver(tmp_path, body, flags=(), n=3, real="double"):
    """Compile generated rp<n> with a small C main and run it; returns its stdout."""
    d = _write(tmp_path, n, real)
    main = tmp_path / "main.c"
    main.write_text(f'#include <math.h>\n#include <stdio.h>\n#include "rp{n}.h"\n'
                    f"int hook_calls = 0;\nint main(void) {{\n{body}\nreturn 0;\n}}\n")
    exe = tmp_path / "a.out"
    res = subprocess.run(["gcc", "-std=c99", "-O2", *flags, f"-I{d}", str(main), str(d / f"rp{n}.c"),
                          "-lm", "-o", str(exe)], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    return subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout


STATE = """rp3_params p; rp3_default_params(&p);
rp3_real th[6] = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6}, dth[6] = {0}, u[6] = {1, 1, 1, 1, 1, 1};
rp3_real out[6] = {7, 7, 7, 7, 7, 7}, I[36], Re[6];
(void)I; (void)Re;"""


@pytest.mark.parametrize("flags", [pytest.param((), marks=pytest.mark.slow), ("-ffast-math",),
                                   pytest.param(("-ffinite-math-only",), marks=pytest.mark.slow)])
def test_nonfinite_inputs_and_results_are_refused_even_under_fast_math(tmp_path, flags):
    body = STATE + """
    th[2] = NAN;
    printf("%d ", rp3_forward_dynamics(&p, th, dth, u, out));
    th[2] = 0.3; p.L[1] = INFINITY;
    printf("%d ", rp3_forward_dynamics(&p, th, dth, u, out));
    p.L[1] = 1.0; dth[0] = 1e154;  /* finite input, overflowing result */
    printf("%d ", rp3_forward_dynamics(&p, th, dth, u, out));
    printf("%d ", out[0] == 7 && out[5] == 7);  /* untouched by the three failures */
    dth[0] = 0.5;
    printf("%d ", rp3_forward_dynamics(&p, th, dth, u, out));
    printf("%d", out[0] != 7 && isfinite(out[0]));
    """
    out = _driver(tmp_path, body, flags)
    assert out == "1 1 1 1 0 1", out


def test_sincos_hook_is_called_once_per_angle(tmp_path):
    hook = "-Drp3_SINCOS(x,s,c)=(++hook_calls,(s)=sin(x),(c)=cos(x))"
    inc = tmp_path / "hook.h"
    inc.write_text("extern int hook_calls;\n")
    body = STATE + """
    rp3_dynamics(&p, th, dth, u, I, Re); printf("%d ", hook_calls); hook_calls = 0;
    rp3_forward_dynamics(&p, th, dth, u, out); printf("%d ", hook_calls); hook_calls = 0;
    rp3_mass_matrix(&p, th, I); rp3_rhs(&p, th, dth, u, Re); printf("%d", hook_calls);
    """
    out = _driver(tmp_path, body, (hook, "-include", str(inc)))
    # I and Re together: each of the 3 angles once; the pair computes theirs apart (2 + 3:
    # q1 does not enter I)
    assert out == "3 3 5", out


@pytest.mark.parametrize("functions, route", [(("dynamics",), "auto"),
                                              (("dynamics", "mass_matrix", "forward_dynamics_ldlt"), "auto"),
                                              (("dynamics_batch",), "vector")])
def test_dynamics_by_calls_beyond_the_fused_size(monkeypatch, rng, tmp_path, functions, route):
    """Beyond DYNAMICS_FUSED_MAX coordinates P_dynamics calls P_mass_matrix and P_rhs (static
    where not asked for): the same I and Re as the fused code, its op count their sum, and
    strict C99 without a warning.  Shown on a small robot with the bound lowered to 0."""
    from gen_rp.backends.c import backend

    robot = random_robot(rng, 3, joints=("RP", "R", "P"))
    options = Options(prefix="dc", functions=functions, batch_route=route)
    fused = generate(robot, options)
    monkeypatch.setattr(backend, "DYNAMICS_FUSED_MAX", 0)
    calls = generate(robot, options)
    # the fused code is lowered only for a vectorised P_dynamics_batch, which runs it
    assert bool(calls.functions["dynamics"].temporaries) == (route == "vector")
    text = calls.files["dc.c"]
    assert "    dc_mass_matrix(p, theta, inertia);\n    dc_rhs(p, theta, dtheta, u, Re);\n}" in text
    assert ("static void dc_mass_matrix(" in text) == ("mass_matrix" not in functions)
    assert "static void dc_rhs(" in text and "dc_rhs(" not in calls.files["dc.h"]
    assert calls.ops["dc_dynamics"] == calls.functions["mass_matrix"].ops + calls.functions["rhs"].ops
    write_files(calls.files, tmp_path / "calls")
    write_files(fused.files, tmp_path / "fused")
    res = subprocess.run(["gcc", "-std=c99", *STRICT, "-c", str(tmp_path / "calls" / "dc.c"),
                          "-o", str(tmp_path / "dc.o")], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    # from the files (load() without out_dir would cache the patched route under the shipped key)
    a = load(robot, options, out_dir=tmp_path / "fused")
    b = load(robot, options, out_dir=tmp_path / "calls")
    theta, dtheta, u = robot_states(rng, robot, 20)
    Ia, Rea = a.dynamics(theta, dtheta, u)
    Ib, Reb = b.dynamics(theta, dtheta, u)
    assert rel_err(Ib, Ia) <= 1e-12 and rel_err(Reb, Rea) <= 1e-12
    if "forward_dynamics_ldlt" in functions:
        np.testing.assert_allclose(b.forward_dynamics_ldlt(theta, dtheta, u)[1],
                                   a.forward_dynamics_ldlt(theta, dtheta, u)[1], rtol=1e-10, atol=1e-12)
    assert "dc_dynamics" in fused.ops and "    dc_mass_matrix(p, theta, inertia);" not in fused.files["dc.c"]
