"""The generated C on Cortex-M under QEMU (embedded/run.py): the same checks as `make embedded`.

Cortex-M4F in float (hard float) and Cortex-M3 in double (soft float), -Os and -O2, the seed's
rp3, a twisted chain and a spatial robot file; every printed value (the dynamics, the kinematic
functions, the RK4 stretch and, on rp3, the task-space example) against the host's double build."""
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
KINEMATICS = emb.emb_host.KINEMATICS  # issue 16's six functions
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("embedded")]  # one shared build, one worker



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
        assert set(KINEMATICS) <= set(r["errors"]), name  # issue 16's six functions
        assert ("task_space" in r["errors"]) == (r["prefix"] == emb.TASK_SPACE_PREFIX), name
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
    assert emb.worst_frame(r) <= emb.GOAL_FRAME_BYTES
    # the derivatives (issue 17) are left out of that goal, and only they
    big = {f for f, (frame, _, _) in r["stack"].items() if frame > emb.GOAL_FRAME_BYTES}
    assert big and all(f[len("rp3_"):].startswith(emb.DERIVATIVES) for f in big), big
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


def test_kinematic_functions_sized_and_counted(results):
    """Each new function has its own .text, a stack measured on the target and an instruction
    count, on the M4F in float and the M3 in double."""
    for name in ("rp3 m4f float -Os", "rp3 m3 double -Os", "spatial4 m4f float -Os"):
        r = results[name]
        P = r["prefix"]
        funcs = r["files"][f"{P}.o"][1]
        for f in KINEMATICS:
            assert funcs[f"{P}_{f}"] > 0, (name, f)
            assert 0 < r["instructions"][f] < r["instructions"]["simulate"], (name, f)
            assert r["stack"][f"{P}_{f}"][1] <= r["measured_stack"][f] <= r["stack"][f"{P}_{f}"][1] + 256
    # soft-float double costs many more instructions than the FPU's float
    assert results["rp3 m3 double -Os"]["instructions"]["tip_jacobian"] > \
        3 * results["rp3 m4f float -Os"]["instructions"]["tip_jacobian"]


def test_task_space_example(results):
    """task_space.c on every rp3 build: the tip error shrinks below 10 % of the first in 400
    steps on the target, and the firmware's trajectory is the host double's within the
    target's tolerance (float: 1e-4)."""
    rp3 = [r for r in builds(results).values() if r["prefix"] == "rp3"]
    assert len(rp3) == 5
    for r in rp3:
        e, host = r["tip_errors"], r["host_tip_errors"]
        assert len(e) == emb.TS_CHUNKS + 1 and e[0] > 0.25  # the tip starts 0.32 m away
        assert e[-1] < emb.GOAL_TS_SHRINK * e[0], e
        assert host[-1] < emb.GOAL_TS_SHRINK * host[0], host
        assert r["errors"]["task_space"] <= r["tol"]
        assert abs(e[-1] - host[-1]) <= r["tol"] * e[0]
        assert r["instructions"]["task_space_tick"] > r["instructions"]["tip_jacobian"]
    # check() sees an error that does not shrink
    name = "rp3 m4f float -Os"
    stuck = dict(results[name], tip_errors=[0.3] * (emb.TS_CHUNKS + 1))
    assert any("task space" in b for b in emb.check({name: stuck}))


def test_docs_block(results, tmp_path):
    """The measured block of docs/embedded.md: written between its markers through
    write_files, the rest of the page byte for byte; a page without markers is refused."""
    page = (ROOT / "docs" / "embedded.md").read_text()
    copy = tmp_path / "embedded.md"
    copy.write_text(page)
    text = emb.emb_report.write_docs(copy, results, date="2000-01-01")
    assert copy.read_text() == text
    before, after = emb.emb_report.split_docs(page)
    assert text.startswith(before) and text.endswith(after)
    block = text[len(before):len(text) - len(after)]
    assert "Measured 2000-01-01 by `make embedded`" in block
    r = results["rp3 m4f float -Os"]
    for f in KINEMATICS:
        row = next(line for line in block.splitlines() if line.startswith(f"| {f} |"))
        assert f"| {r['files']['rp3.o'][1]['rp3_' + f]} |" in row
        assert f"| {r['instructions'][f]:.0f} |" in row
    assert emb.emb_report.write_docs(copy, results, date="2000-01-01") == text  # deterministic
    with pytest.raises(ValueError, match="embedded:begin"):
        emb.emb_report.split_docs(page.replace(emb.emb_report.BEGIN, ""))


def test_docs_show_the_example_as_compiled():
    """The control step printed in docs/embedded.md is the one task_space.c compiles."""
    page = (ROOT / "docs" / "embedded.md").read_text().splitlines()
    start = page.index("    int task_space_tick(const rp3_params *p, const rp3_real target[3], "
                       "const rp3_real theta[rp3_NDOF],")
    end = page.index("    }", start)
    shown = "\n".join(line[4:] for line in page[start:end + 1])
    assert shown in (ROOT / "embedded" / "task_space.c").read_text()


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
