"""The generated C on Cortex-M under QEMU (embedded/run.py): the same checks as `make embedded`.

Cortex-M4F in float (hard float) and Cortex-M3 in double (soft float), -Os and -O2, the seed's
rp3 and a twisted chain; every printed value against the host's double build."""
import importlib.util
import os
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("embedded_run", ROOT / "embedded" / "run.py")
emb = importlib.util.module_from_spec(_spec)
sys.modules["embedded_run"] = emb  # dataclasses look their module up
_spec.loader.exec_module(emb)


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    try:
        emb.check_tools()
    except emb.Missing as exc:
        if os.environ.get("CI"):
            pytest.fail(f"CI must run the embedded checks: {exc}")
        pytest.skip(str(exc))
    return emb.run_all(tmp_path_factory.mktemp("embedded"), log=lambda _m: None)


def builds(results):
    return {k: v for k, v in results.items() if k != "float cost"}


def test_every_build_ran_and_matches_the_host_double(results):
    b = builds(results)
    expected = {f"{r} {t.name} {t.real} {o}" for r in emb.ROBOTS for t in emb.TARGETS for o in emb.OPTS}
    assert expected <= set(b)
    for name, r in b.items():
        assert {"mass_matrix", "rhs", "forward_dynamics"} <= set(r["errors"]), name
        if r["all_rp"]:  # the RK4 stretch too (its stops take Theta = [q.., l..])
            assert "simulate" in r["errors"] and r["sim_steps"] >= emb.SIM_CHUNK, name
        for f, e in r["errors"].items():
            assert e <= r["tol"], f"{name}: {f} relative error {e:.2e} > {r['tol']}"
        if r["target"].real == "float":
            # the float target really computed in float: not bit-equal to the host's double
            assert max(r["errors"].values()) > 1e-9, name


def test_float_builds_pull_in_no_double_precision(results):
    for name, r in builds(results).items():
        if r["target"].real == "float":
            assert r["forbidden"] == [] and r["elf_double_helpers"] == [], name
            assert {"sinf", "cosf"} & set(r["undefined"]) or r["hook"], name
        else:  # the same rule finds the double helpers where they belong
            assert "__aeabi_dmul" in emb.forbidden(r["undefined"]) and "sin" in r["undefined"], name


def test_goals_of_the_m4f_float_build(results):
    r = results["rp3 m4f float -Os"]
    assert 0 < emb.controller_text(r) <= emb.GOAL_TEXT_BYTES
    assert max(frame for frame, _, _ in r["stack"].values()) <= emb.GOAL_FRAME_BYTES
    # the static frames bound what the painted stack shows was touched (libm adds a little)
    for f in ("mass_matrix", "rhs", "forward_dynamics"):
        assert r["stack"][f"rp3_{f}"][1] <= r["measured_stack"][f] <= r["stack"][f"rp3_{f}"][1] + 256
    assert emb.check(results) == []


def test_float_costs_little_accuracy(results):
    fc = results["float cost"]
    assert fc["failed"] == 0
    assert 1e-8 < fc["median"] <= fc["p99"] <= fc["worst"] <= emb.GOAL_FLOAT_REL


def test_instruction_counts_are_calibrated(results):
    """-icount shift=0: 1 ns per instruction; the boards' SysTick runs at 25 MHz: 40 per tick."""
    r = results["rp3 m4f float -Os"]
    assert r["instr_per_tick"] == pytest.approx(40, rel=1e-3)
    assert 0 < r["instructions"]["mass_matrix"] < r["instructions"]["forward_dynamics"]


def test_check_reports_failures(results):
    """check() is not blind: a too-large error and a double helper are both reported."""
    name = "rp3 m4f float -Os"
    bad = dict(results[name], errors=dict(results[name]["errors"], rhs=1.0), forbidden=["__aeabi_dadd"])
    assert len(emb.check({name: bad})) == 2


def test_sincos_hook(results):
    """The P_SINCOS hook: the firmware's own polynomial sine/cosine, no sinf/cosf left."""
    hooked = [r for r in builds(results).values() if r["hook"]]
    assert hooked, "no build exercised the P_SINCOS hook"
    for r in hooked:
        assert not {"sinf", "cosf"} & set(r["undefined"])
        assert "fw_sincosf" in r["undefined"]
        assert all(e <= r["tol"] for e in r["errors"].values())


def test_fw_sincos_polynomial_on_the_host(tmp_path):
    """The firmware's sine/cosine itself, compiled for the host, against numpy's."""
    import cffi

    ffi = cffi.FFI()
    ffi.cdef("void fw_sincosf(float x, float *s, float *c);")
    ffi.set_source("_fw_sincos", '#include "fw_sincos.h"', sources=[str(ROOT / "embedded" / "fw_sincos.c")],
                   include_dirs=[str(ROOT / "embedded")], extra_compile_args=["-std=c99", "-O2"])
    lib_path = ffi.compile(tmpdir=str(tmp_path), verbose=False)
    spec = importlib.util.spec_from_file_location("_fw_sincos", lib_path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    x = np.linspace(-50, 50, 20001).astype(np.float32)
    s, c = ffi.new("float *"), ffi.new("float *")
    got = []
    for v in x:
        mod.lib.fw_sincosf(float(v), s, c)
        got.append((s[0], c[0]))
    got = np.array(got)
    assert np.max(np.abs(got[:, 0] - np.sin(x.astype(float)))) < 2e-7
    assert np.max(np.abs(got[:, 1] - np.cos(x.astype(float)))) < 2e-7
