"""Smoke test of the benchmark (bench/): the C drivers build and print figures for n = 2,
and CasADi's generated C computes what ours does, which is what makes the comparison fair.
No timed assertion: the figures are only checked to parse and be positive."""
from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))

pytest.importorskip("casadi")
import harness  # noqa: E402

from gen_rp.description import Robot  # noqa: E402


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
    _positive(h.ours(), expected)


def test_casadi_driver_prints_every_function(h):
    _positive(h.casadi(), {"crba+rnea", "aba", "rnea"})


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


def test_driver_refuses_another_robots_states(h, tmp_path):
    other = harness.write_states(tmp_path / "s.txt", harness.states(Robot(3), count=2))
    exe = h._ours_exe("libm")
    proc = subprocess.run([str(exe), str(other), "1", "1"], capture_output=True, text=True)
    assert proc.returncode == 2 and "another robot" in proc.stderr
