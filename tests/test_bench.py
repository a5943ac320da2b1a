"""Smoke test of the benchmark (bench/): the C drivers build and print figures for n = 2,
and CasADi's generated C computes what ours does, which is what makes the comparison fair;
the tip pose, Jacobian and gravity rows (issue 16) too, and bench.py writes its tables into
a docs block.  No timed assertion: the figures are only checked to parse and be positive."""
from __future__ import annotations

import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))

pytest.importorskip("casadi")
import harness  # noqa: E402

from gen_rp.description import Robot  # noqa: E402
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("bench")]  # one harness build



@pytest.fixture(scope="module")
def h(tmp_path_factory):
    harness.BUILD = tmp_path_factory.mktemp("bench")
    return harness.Harness(Robot(2), runs=2, target_ms=0.5)


def _positive(figures: dict, expected: set):
    assert expected <= set(figures), figures
    for label, value in figures.items():
        assert math.isfinite(value) and value > 0, (label, value)


def test_our_driver_prints_every_function(h):
    expected = {"mass_matrix+rhs", "dynamics", "forward_dynamics", "sincos"}
    expected |= {"forward_dynamics_ldlt"} if h.has_ldlt else set()
    expected |= {"inverse_dynamics"} if h.has_id else set()
    expected |= {"tip_pose+tip_jacobian", "gravity"} if h.has_kin else set()
    expected |= {"tip_pose_jacobian"} if h.has_kin_fused else set()
    _positive(h.ours(), expected)


def test_casadi_driver_prints_every_function(h):
    _positive(h.casadi(), {"crba+rnea", "aba", "rnea", "tip_pose+tip_jacobian", "gravity_rnea", "gravity_dV"})


def test_the_generator_has_the_kinematic_functions(h):
    assert h.has_kin


def test_casadi_kinematics_agree_with_ours_on_every_state(h):
    """Tip position, rotation, Jacobian and both of CasADi's gravity models against our C,
    and our C against Pinocchio's Python (checks/pinocchio.py), on each bench state."""
    from gen_rp.checks.pinocchio import kinematics

    p = h.robot.params()
    for state in range(harness.N_STATES):
        ours, cas = h.check_ours(state=state), h.check_casadi(state)
        for key in ("tip_position", "tip_rotation", "tip_jacobian"):
            np.testing.assert_allclose(cas[key], ours[key], rtol=0, atol=1e-12)
        for key in ("gravity_rnea", "gravity_dV"):
            np.testing.assert_allclose(cas[key], ours["gravity"], rtol=0, atol=1e-10)
        pin = kinematics(p, h.st["theta"][state], h.st["dtheta"][state])
        np.testing.assert_allclose(ours["tip_position"], pin["position"], rtol=0, atol=1e-12)
        np.testing.assert_allclose(ours["tip_rotation"], pin["rotation"].ravel(), rtol=0, atol=1e-12)
        np.testing.assert_allclose(ours["tip_jacobian"], pin["jacobian"].ravel(), rtol=0, atol=1e-12)
        np.testing.assert_allclose(ours["gravity"], pin["gravity"], rtol=0, atol=1e-10)


def test_agreement_covers_the_new_outputs(h):
    import speed

    got = speed.agreement(h, None)
    keys = {"tip_position", "tip_rotation", "tip_jacobian", "gravity_rnea", "gravity_dV"}
    assert keys <= set(got["casadi"])
    assert max(got["casadi"].values()) < speed.TOLERANCE


def test_agreement_sees_a_difference(h, monkeypatch):
    """The check can fail: a Jacobian off by 1e-6 shows up."""
    import speed

    real = h.check_casadi

    def off(state=0):
        res = real(state)
        res["tip_jacobian"] = res["tip_jacobian"] + 1e-6
        return res

    monkeypatch.setattr(h, "check_casadi", off)
    assert speed.agreement(h, None)["casadi"]["tip_jacobian"] > speed.TOLERANCE


def test_instruction_counts(h):
    import instructions

    if not instructions.available():
        pytest.skip("no valgrind or <valgrind/callgrind.h>")
    counts = {who: instructions.count(cmd, reps=32) for who, cmd in h.commands().items()}
    assert {"tip_pose+tip_jacobian", "tip_pose_jacobian", "gravity", "sincos"} <= set(counts["ours"])
    assert {"tip_pose+tip_jacobian", "gravity_rnea", "gravity_dV"} <= set(counts["casadi"])
    for figures in counts.values():
        for label, d in figures.items():
            assert 0 < d["libm"] < d["ir"], (label, d)
    # two sine-cosine pairs per angle in the pair of calls (each function evaluates its own)
    pairs = counts["ours"]["tip_pose+tip_jacobian"]["libm"] / counts["ours"]["sincos"]["libm"]
    assert round(pairs) == 2 * h.robot.n
    # the fused function evaluates each pair once
    fused = counts["ours"]["tip_pose_jacobian"]["libm"] / counts["ours"]["sincos"]["libm"]
    assert round(fused) == h.robot.n


def test_bench_writes_its_tables_into_the_docs_block(h, tmp_path):
    """bench.py --sizes 2 writes the speed and op-count tables, the new rows among them,
    between the markers of a docs file and the plot beside it; the rest of the file stays."""
    import bench
    import report

    doc = tmp_path / "benchmarks.md"
    doc.write_text(f"# Title\n\nprose\n\n{report.BEGIN}\nold figures\n{report.END}\n\nafter\n")
    argv = ["--sizes", "2", "--no-pin", "--rounds", "1", "--runs", "1", "--target-ms", "0.2",
            "--only", "speed,ops", "--count-sizes", "2", "--docs", str(doc), "--out", str(tmp_path / "out")]
    bench.main(argv)
    text = doc.read_text()
    assert text.startswith("# Title\n\nprose\n\n" + report.BEGIN) and text.endswith(report.END + "\n\nafter\n")
    assert "old figures" not in text
    block = text.split(report.BEGIN)[1].split(report.END)[0]
    assert "python bench/bench.py --sizes 2" in block and harness.machine()["cpu"] in block
    for needle in ("ours tip_pose+tip_jacobian", "CasADi tip_pose+tip_jacobian", "ours gravity",
                   "ours inverse_dynamics_derivatives", "CasADi rnea_derivatives",
                   "ours forward_dynamics_derivatives", "CasADi aba_derivatives",
                   "ours inverse_dynamics_derivatives+mass_matrix",
                   "The NaN/inf checks", "with no checks",
                   "CasADi gravity_rnea", "CasADi gravity_dV", "CasADi/tip_pose+tip_jacobian",
                   "ours tip_jacobian", "Agreement before timing"):
        assert needle in block, needle
    assert (tmp_path / "bench.png").read_bytes().startswith(b"\x89PNG")


def test_docs_block_needs_one_pair_of_markers():
    import report

    with pytest.raises(ValueError):
        report.replace_block("no markers", "x")
    with pytest.raises(ValueError):
        report.replace_block(f"{report.END} {report.BEGIN}", "x")


def test_casadi_agrees_with_ours(h):
    ours, cas = h.check_ours(), h.check_casadi()
    u = h.st["u"][0]
    assert ours["status"][0] == 0
    np.testing.assert_allclose(cas["M"], ours["dynamics_M"], rtol=0, atol=1e-10)
    np.testing.assert_allclose(u - cas["bias"], ours["dynamics_Re"], rtol=0, atol=1e-10)
    np.testing.assert_allclose(cas["aba"], ours["forward_dynamics"], rtol=0, atol=1e-10)
    if h.has_ldlt:
        np.testing.assert_allclose(cas["aba"], ours["forward_dynamics_ldlt"], rtol=0, atol=1e-10)
    if h.has_id:
        np.testing.assert_allclose(cas["rnea"], ours["inverse_dynamics"], rtol=0, atol=1e-10)
    # CasADi's RNEA (the peer of P_inverse_dynamics) undoes our forward dynamics
    st = h.st
    u_back = h.casadi_functions["rnea"](st["theta"][0], st["dtheta"][0], ours["forward_dynamics"],
                                        h.chain.parameter_values())
    np.testing.assert_allclose(np.array(u_back).ravel(), u, rtol=0, atol=1e-10)


def test_floor_build_computes_the_same(h):
    """The trig-lookup build (the floor) gives the default build's numbers exactly."""
    base, table = h.check_ours(), h.check_ours("table")
    for key in base:
        np.testing.assert_array_equal(table[key], base[key])


def test_unchecked_copy_computes_the_same(h):
    """The copy without NaN/inf checks (what they cost) has none left and the same outputs."""
    text = h._unchecked_source().read_text()
    # a refused pivot's input test (P_<f>_refused) runs only after the work is given up;
    # P_expbits_all, the test of the derivatives' arrays, is left defined and not called
    text = re.sub(rf"^static (?:int {h.P}_\w+_refused|uint64_t {h.P}_expbits_all)\(.*?\n\}}\n", "", text,
                  flags=re.M | re.S)
    assert f"{h.P}_expbits_all(" not in text
    assert f"{h.P}_ERR_NONFINITE" not in text and text.count(f"{h.P}_expbits(") == 1
    guarded = h.generated.files[f"{h.P}.h"].count(f"\nint {h.P}_")  # each tests its results at least
    assert guarded >= 9 and h.generated.files[f"{h.P}.c"].count(f"return {h.P}_ERR_NONFINITE;") >= guarded
    base, bare = h.check_ours(state=5), h.check_ours("unchecked", 5)
    for key in base:
        np.testing.assert_array_equal(bare[key], base[key])


def test_driver_refuses_another_robots_states(h, tmp_path):
    other = harness.write_states(tmp_path / "s.txt", harness.states(Robot(3), count=2))
    exe = h._ours_exe("libm")
    proc = subprocess.run([str(exe), str(other), "1", "1"], capture_output=True, text=True)
    assert proc.returncode == 2 and "another robot" in proc.stderr


def with_stand_ins(robot: Robot):
    """generate(robot) with P_forward_dynamics_ldlt and P_inverse_dynamics (issue 8); where
    the generator lacks them, stand-ins: the LDL^T route under its new name, and inverse
    dynamics as I ddtheta - Re(u = 0) from P_dynamics."""
    from gen_rp.pipeline import generate
    from harness import TIMED

    g = generate(robot, TIMED)
    P, N = robot.name, robot.ndof
    h_text, c_text = g.files[f"{P}.h"], g.files[f"{P}.c"]
    if f"{P}_inverse_dynamics(" in h_text and f"{P}_forward_dynamics_ldlt(" in h_text:
        return g  # the generator has them: the real functions
    decl = (f"int {P}_forward_dynamics_ldlt(const {P}_params *p, const {P}_real theta[{P}_NDOF],\n"
            f"        const {P}_real dtheta[{P}_NDOF], const {P}_real u[{P}_NDOF], {P}_real ddtheta[{P}_NDOF]);\n"
            f"int {P}_inverse_dynamics(const {P}_params *p, const {P}_real theta[{P}_NDOF],\n"
            f"        const {P}_real dtheta[{P}_NDOF], const {P}_real ddtheta[{P}_NDOF], {P}_real u[{P}_NDOF]);\n")
    h_text = h_text.replace("\n#ifdef __cplusplus\n}", "\n" + decl + "\n#ifdef __cplusplus\n}")
    c_text += (f"int {P}_forward_dynamics_ldlt(const {P}_params *p, const {P}_real theta[{P}_NDOF],\n"
               f"        const {P}_real dtheta[{P}_NDOF], const {P}_real u[{P}_NDOF], {P}_real ddtheta[{P}_NDOF])\n"
               f"{{ return {P}_forward_dynamics(p, theta, dtheta, u, ddtheta); }}\n"
               f"int {P}_inverse_dynamics(const {P}_params *p, const {P}_real theta[{P}_NDOF],\n"
               f"        const {P}_real dtheta[{P}_NDOF], const {P}_real ddtheta[{P}_NDOF], {P}_real u[{P}_NDOF])\n"
               f"{{\n    {P}_real zero[{N}] = {{0}}, I[{N * N}], Re[{N}];\n    int a, b;\n"
               f"    {P}_dynamics(p, theta, dtheta, zero, I, Re);\n"
               f"    for (a = 0; a < {N}; ++a) {{\n        u[a] = -Re[a];\n"
               f"        for (b = 0; b < {N}; ++b) u[a] += I[a * {N} + b] * ddtheta[b];\n    }}\n"
               f"    return 0;\n}}\n")
    g.files[f"{P}.h"], g.files[f"{P}.c"] = h_text, c_text
    return g


def test_new_functions_are_picked_up_from_the_header(tmp_path):
    """When the header declares P_forward_dynamics_ldlt and P_inverse_dynamics (issue 8),
    the driver times and checks them."""
    robot = Robot(2)
    g = with_stand_ins(robot)
    harness.BUILD = tmp_path
    h = harness.Harness(robot, g, runs=1, target_ms=0.2)
    assert h.has_ldlt and h.has_id
    _positive(h.ours(), {"forward_dynamics_ldlt", "inverse_dynamics"})
    ours, cas = h.check_ours(), h.check_casadi()
    np.testing.assert_allclose(cas["rnea"], ours["inverse_dynamics"], rtol=0, atol=1e-10)
    np.testing.assert_allclose(cas["aba"], ours["forward_dynamics_ldlt"], rtol=0, atol=1e-10)


# --- the derivatives (issue 17) ----------------------------------------------------------------
DERIVATIVE_LABELS = {"inverse_dynamics_derivatives", "inverse_dynamics_derivatives+mass_matrix",
                     "forward_dynamics_derivatives"}


def test_derivative_rows_are_timed(h):
    assert h.has_deriv
    _positive(h.ours(), DERIVATIVE_LABELS)
    _positive(h.casadi(), {"rnea_derivatives", "aba_derivatives"})


def test_derivative_agreement_with_casadi(h):
    """Both drivers print the same derivative outputs, the agreement check covers them, and
    CasADi's Jacobians of its RNEA and ABA agree with ours."""
    import speed

    got = speed.agreement(h, None)["casadi"]
    assert set(speed.DERIVATIVE_KEYS) <= set(got)
    assert max(got[k] for k in speed.DERIVATIVE_KEYS) < speed.TOLERANCE
    N = h.robot.ndof
    ours = h.check_ours(state=3)
    assert ours["dfd_du"].shape == (N * N,) and ours["fdd_ddtheta"].shape == (N,)
    # dFD/du = I^-1: the product with our mass matrix is the identity (not a copy of it)
    I = ours["mass_matrix"].reshape(N, N)
    np.testing.assert_allclose(ours["dfd_du"].reshape(N, N) @ I, np.eye(N), rtol=0, atol=1e-10)


@pytest.mark.parametrize("key", ["du_dtheta", "dfd_dtheta", "dfd_du", "fdd_ddtheta"])
def test_derivative_agreement_sees_a_difference(h, monkeypatch, key):
    import speed

    real = h.check_casadi

    def off(state=0):
        res = real(state)
        res[key] = res[key] + 1e-6
        return res

    monkeypatch.setattr(h, "check_casadi", off)
    assert speed.agreement(h, None)["casadi"][key] > speed.TOLERANCE


@pytest.fixture(scope="module")
def pin_exe():
    """Pinocchio's driver, built in the checkout's build/bench (minutes the first time, then
    cached there, as make bench does).  Only where the bench's extra is installed (Eigen's
    headers, `pip install '.[bench]'`, as make bench does): the C++ build takes minutes,
    and make bench checks the same agreement before it times anything."""
    pytest.importorskip("pinocchio")
    if not (harness.pin_prefix() / "include" / "eigen3" / "Eigen" / "Core").exists():
        pytest.skip("Eigen's headers are not installed (pip install '.[bench]'; make bench does)")
    keep = harness.BUILD
    harness.BUILD = harness.ROOT / "build" / "bench"
    try:
        return harness.build_pinocchio()
    finally:
        harness.BUILD = keep


def test_pinocchio_derivatives_agree_with_ours(h, pin_exe):
    """computeRNEADerivatives (with its M) and computeABADerivatives (with ddq and Minv) as
    the driver prints them, in our coordinate order: equal to ours and to Pinocchio's Python
    (checks/pinocchio.py) at a bench state, and the agreement check covers them."""
    import speed
    from gen_rp.checks.pinocchio import aba_derivatives, rnea_derivatives

    N, st, p = h.robot.ndof, h.st, h.robot.params()
    pin = h.check_pinocchio(pin_exe, 2)
    _, dq, dv, M = rnea_derivatives(p, st["theta"][2], st["dtheta"][2], st["ddtheta"][2])
    dd, fq, fv, Minv = aba_derivatives(p, st["theta"][2], st["dtheta"][2], st["u"][2])
    for key, ref in (("du_dtheta", dq), ("du_ddtheta", dv), ("rnea_M", M), ("fdd_ddtheta", dd),
                     ("dfd_dtheta", fq), ("dfd_ddtheta", fv), ("dfd_du", Minv)):
        np.testing.assert_allclose(pin[key], np.ravel(ref), rtol=0, atol=1e-9, err_msg=key)
    got = speed.agreement(h, pin_exe)["pinocchio"]
    assert set(speed.DERIVATIVE_KEYS) | {"rnea_M"} <= set(got)
    assert max(got.values()) < speed.TOLERANCE
    _positive(h.pinocchio(pin_exe), {"computeRNEADerivatives", "computeABADerivatives"})
    real = h.check_pinocchio

    def off(exe, state=0):
        res = real(exe, state)
        res["rnea_M"] = res["rnea_M"] + 1e-6
        return res

    h.check_pinocchio = off
    try:
        assert speed.agreement(h, pin_exe)["pinocchio"]["rnea_M"] > speed.TOLERANCE
    finally:
        del h.check_pinocchio
