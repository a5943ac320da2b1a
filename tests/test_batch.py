"""The batch functions (issue 19) against the single calls: P_forward_dynamics_batch,
P_inverse_dynamics_batch and P_dynamics_batch over random robots with every joint kind,
twists, anisotropic J and tip masses; runtime parameters and baked; double and float;
NaN and inf states mixed in; a status per state; counts around the block size.

The (B, N) path of the Python methods is the batch call (ffi_batch.py); the single call
is the (N,) path, one state at a time.  In double the batch's default sines and cosines
are within 1 ulp of the single calls' libm ones (tests/test_sincos.py), so round-off is
what the assertions allow; the bitwise checks build with -DP_SINCOS_V_LIBM.
"""
import subprocess

import numpy as np
import pytest

from conftest import random_robot, robot_states, slow_except
from gen_rp.backends.c.batch import BATCH_VECTOR_MAX, batch_route
from gen_rp.description import Link, Robot
from gen_rp.ffi import load
from gen_rp.files import write_files
from gen_rp.options import Options
from gen_rp.pipeline import generate

STRICT = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Wshadow", "-Wconversion",
          "-Wdouble-promotion", "-Wfloat-equal", "-Werror"]
TOL = {"double": 1e-13, "float": 1e-5}
BATCHES = ("forward_dynamics_batch", "inverse_dynamics_batch", "dynamics_batch")  # and their singles


def _singles(model, name, a, b, c):
    """(statuses, results) of the single call, state by state."""
    out = [getattr(model, name)(a[k], b[k], c[k]) for k in range(len(a))]
    if name == "dynamics":
        return None, (np.array([o[0] for o in out]).reshape(len(a), model.N, model.N),
                      np.array([o[1] for o in out]).reshape(len(a), model.N))
    return np.array([int(s) for s, _ in out]), np.array([r for _, r in out]).reshape(len(a), model.N)


def _same(batch, single, tol):
    """Equal to round-off where finite; NaN and inf at the same places."""
    batch, single = np.asarray(batch, float), np.asarray(single, float)
    assert batch.shape == single.shape
    finite = np.isfinite(single)
    assert (np.isfinite(batch) == finite).all()
    assert (np.isnan(batch) == np.isnan(single)).all()
    scale = np.maximum(1.0, np.abs(single[finite]))
    assert (np.abs(batch[finite] - single[finite]) <= tol * scale).all()


def _spoil(rng, theta, dtheta, third, count):
    """NaN, +inf and -inf planted in `count` random entries of the states."""
    arrays = (theta, dtheta, third)
    for _ in range(count):
        a = arrays[rng.integers(3)]
        a[rng.integers(a.shape[0]), rng.integers(a.shape[1])] = rng.choice([np.nan, np.inf, -np.inf])


def _compare(model, robot, rng, B, spoil, tol, reads):
    theta, dtheta, u = robot_states(rng, robot, B) if B else [np.zeros((0, robot.ndof))] * 3
    ddtheta = rng.normal(size=theta.shape)
    if B:
        _spoil(rng, theta, dtheta, u, spoil)
        _spoil(rng, theta, dtheta, ddtheta, spoil)
    for name, third in (("forward_dynamics", u), ("inverse_dynamics", ddtheta)):
        status, res = getattr(model, name)(theta, dtheta, third)
        s1, r1 = _singles(model, name, theta, dtheta, third)
        assert status.shape == (B,) and (status == s1).all(), (name, status, s1)
        _same(res, r1, tol)
        if B:  # a NaN or inf where the function reads: P_ERR_NONFINITE
            bad = np.zeros(B, bool)
            for arg, k in reads[name]:
                bad |= ~np.isfinite({"theta": theta, "dtheta": dtheta}.get(arg, third)[:, k])
            assert (status[bad] == 1).all() and (status[~bad] == 0).all(), (name, status, bad)
    I, Re = model.dynamics(theta, dtheta, u)
    _, (I1, Re1) = _singles(model, "dynamics", theta, dtheta, u)
    _same(I, I1, tol)
    _same(Re, Re1, tol)
    return theta, dtheta, u


JOINTS = [("RP", "R", "P"), ("P", "RP", "R", "RP"), ("R",), ("P", "P")]


@pytest.mark.parametrize("bake, real", slow_except([(False, "double"), (False, "float"), (True, "double"),
                                                  (True, "float")], [(False, "double")]))
def test_batch_equals_single_calls_on_random_robots(rng, tmp_path, real, bake):
    for k, joints in enumerate(JOINTS[: 2 if bake else 4]):
        robot = random_robot(rng, len(joints), joints=joints)
        options = Options(prefix="bt", real=real, bake=bake, functions=BATCHES)
        gen = generate(robot, options)
        write_files(gen.files, tmp_path / str(k))
        model, fns = load(robot, options, out_dir=tmp_path / str(k)), gen.functions
        reads = {name: {(src.arg, src.index[0]) for _, src in fns[name].reads if src.arg != "p"}
                 for name in ("forward_dynamics", "inverse_dynamics")}
        for B in (0, 1, 7, 8, 9, 37):
            _compare(model, robot, rng, B, spoil=B // 4, tol=TOL[real], reads=reads)


@pytest.mark.parametrize("real,bake", [("double", False), ("float", True)])
def test_loop_route_equals_single_calls(rng, tmp_path, real, bake):
    """batch_route "loop" (auto's route beyond BATCH_VECTOR_MAX coordinates): the same
    statuses and results as the single calls, P_dynamics_batch's status included."""
    for k, joints in enumerate(JOINTS[:2]):
        robot = random_robot(rng, len(joints), joints=joints)
        options = Options(prefix="bl", real=real, bake=bake, functions=BATCHES, batch_route="loop")
        gen = generate(robot, options)
        text = gen.files["bl.c"]
        assert "bl_BATCH_LANES" not in text and "bl_SINCOS_V" not in text  # no lane loop
        assert "one single call per state (the loop route" in gen.files["bl.h"]
        assert "status[k] = bl_forward_dynamics(p, theta + k * (bl_NDOF)" in text
        write_files(gen.files, tmp_path / str(k))
        model, fns = load(robot, options, out_dir=tmp_path / str(k)), gen.functions
        reads = {name: {(src.arg, src.index[0]) for _, src in fns[name].reads if src.arg != "p"}
                 for name in ("forward_dynamics", "inverse_dynamics")}
        for B in (0, 1, 9):
            _compare(model, robot, rng, B, spoil=B // 3, tol=TOL[real], reads=reads)


def test_batch_route_by_size():
    assert [batch_route(Options(), N) for N in (1, BATCH_VECTOR_MAX, BATCH_VECTOR_MAX + 1)] == \
        ["vector", "vector", "loop"]
    assert batch_route(Options(batch_route="vector"), 80) == "vector"
    assert batch_route(Options(batch_route="loop"), 2) == "loop"
    with pytest.raises(ValueError, match="batch route must be one of auto, vector, loop, got 'simd'"):
        Options(batch_route="simd")


@pytest.mark.parametrize("route", ["vector", "loop"])
def test_dynamics_batch_status_on_both_routes(route):
    """P_dynamics_batch: P_ERR_NONFINITE for a state with a NaN input it reads (q1, which
    only Re reads), for every state when a parameter is not finite; I and Re written for
    every state either way."""
    robot = Robot(2)
    model = load(robot, Options(prefix=f"bd{route[0]}", functions=("dynamics_batch",), batch_route=route))
    theta = np.tile([0.1, 0.2, 0.3, 0.4], (5, 1))
    theta[2, 0] = np.nan
    zeros = np.zeros_like(theta)

    def call():  # the batch call's own statuses (model.dynamics returns I and Re only)
        I, Re = np.full((5, 16), 7.0), np.full((5, 4), 7.0)
        return model._batch("dynamics", True, (theta, zeros, zeros), (I, Re)), I, Re

    status, I, Re = call()
    assert list(status) == [0, 0, 1, 0, 0]
    assert np.isfinite(np.delete(I, 2, axis=0)).all() and (I != 7.0).any(axis=1).all() and (Re != 7.0).all()
    p = model.params
    p.L[1] = np.nan
    model.params = p
    status, I, _ = call()
    assert (status == 1).all() and (I != 7.0).any()


def test_statuses_per_state_not_spd_and_nonfinite():
    """A massless last link (mu = 0, J = 0: allowed, params.check_params) makes its joint's
    articulated inertia singular: P_ERR_NOT_SPD for every finite state, P_ERR_NONFINITE for
    a state with a NaN (as the single call)."""
    robot = Robot(2)
    model = load(robot, Options(prefix="bts", functions=("forward_dynamics_batch",)))
    p = model.params
    p.mu[1], p.J[1] = 0.0, 0.0
    model.params = p
    theta = np.tile([0.1, 0.2, 0.3, 0.4], (11, 1))
    theta[4, 1] = np.nan
    dtheta = np.zeros_like(theta)
    out = np.full_like(theta, 7.0)
    status, res = model.forward_dynamics(theta, dtheta, dtheta, out=out)
    assert res is out and (out == 7.0).all()
    Status = model.Status
    assert list(status) == [Status.ERR_NOT_SPD] * 4 + [Status.ERR_NONFINITE] + [Status.ERR_NOT_SPD] * 6
    p.mu[1], p.J[1] = 2.0, np.eye(3) * 8e-4
    p.L[0] = np.inf  # a parameter is every state's: all refused, nothing written
    model.params = p
    status, _ = model.forward_dynamics(theta, dtheta, dtheta, out=out)
    assert (status == Status.ERR_NONFINITE).all() and (out == 7.0).all()
    p.L[0] = 1.0
    model.params = p
    status, _ = model.forward_dynamics(theta, dtheta, dtheta, out=out)
    assert list(status) == [0] * 4 + [Status.ERR_NONFINITE] + [0] * 6
    assert (out[4] == 7.0).all() and np.isfinite(np.delete(out, 4, axis=0)).all()


def test_a_batch_function_brings_its_single_one():
    opts = Options(prefix="btf", functions=("inverse_dynamics_batch", "dynamics_batch"))
    assert opts.wanted() == ("dynamics", "inverse_dynamics", "inverse_dynamics_batch", "dynamics_batch")
    text = generate(Robot(2), opts).files["btf.h"]
    for name in ("btf_inverse_dynamics(", "btf_inverse_dynamics_batch(", "btf_dynamics_batch(",
                 "btf_dynamics("):
        assert name in text
    assert "btf_forward_dynamics(" not in text and "btf_forward_dynamics_batch(" not in text
    # no batch function: the (B, N) path loops over the single call, as before
    model = load(Robot(2), Options(prefix="btn", functions=("forward_dynamics", "inverse_dynamics")))
    assert not hasattr(model.lib, "btn_forward_dynamics_batch")
    th = np.tile([0.1, 0.2, 0.3, 0.4], (3, 1))
    status, dd = model.forward_dynamics(th, np.zeros_like(th), np.ones_like(th))
    assert (status == 0).all() and np.isfinite(dd).all()


@pytest.mark.parametrize("case", slow_except(["one", "prismatic-only", "float-baked", "lanes-3", "lanes-1", "table",
                                               "avx", "avx-lanes-3", "no-transpose", "avx-two-entries",
                                               "loop", "loop-float-baked", "loop-fd-only", "loop-id-float-baked"],
                                              ["one", "lanes-3", "loop", "loop-fd-only"]))
def test_strict_c99_and_cxx_for_any_subset(tmp_path, case):
    """No unused helper or hook whatever the subset: -Wall -Wextra ... -Werror, C and C++."""
    robot, options, extra = {
        "one": (Robot(3), Options(prefix="w", functions=("inverse_dynamics_batch",)), []),
        "prismatic-only": (Robot(links=[Link(joint="P", angle=0.3), Link(joint="P", angle=-1.0)], name="w"),
                           Options(prefix="w", functions=("forward_dynamics_batch", "dynamics_batch")), []),
        "float-baked": (Robot(2, (0.5, 0)), Options(prefix="w", real="float", bake=True), []),
        "lanes-3": (Robot(2), Options(prefix="w"), ["-Dw_BATCH_LANES=3"]),
        "lanes-1": (Robot(2), Options(prefix="w"), ["-Dw_BATCH_LANES=1"]),
        "table": (Robot(6), Options(prefix="w", functions=("dynamics_batch",)), []),  # SSE2 transposes
        "avx": (Robot(6), Options(prefix="w", functions=("dynamics_batch",)), ["-mavx"]),
        "avx-lanes-3": (Robot(6), Options(prefix="w"), ["-mavx", "-Dw_BATCH_LANES=3"]),
        "no-transpose": (Robot(6), Options(prefix="w", functions=("dynamics_batch",)), ["-Dw_BATCH_TRANSPOSE=0"]),
        "loop": (Robot(2), Options(prefix="w", batch_route="loop"), []),
        "loop-fd-only": (Robot(1), Options(prefix="w", functions=("forward_dynamics_batch",), batch_route="loop"), []),
        "loop-id-float-baked": (Robot(2), Options(prefix="w", functions=("inverse_dynamics_batch",), real="float",
                                                  bake=True, batch_route="loop"), []),
        "loop-float-baked": (Robot(2, (0.5, 0)), Options(prefix="w", real="float", bake=True, batch_route="loop"),
                             []),
        "avx-two-entries": (Robot(links=[Link(joint="P", angle=0.3), Link(joint="R", extension=0.5)], name="w"),
                            Options(prefix="w", functions=("forward_dynamics_batch",)), ["-mavx"]),
    }[case]
    write_files(generate(robot, options).files, tmp_path)
    # C++: its front end's rules (-fsyntax-only); the optimiser's warnings come from the C compile
    for cmd in (["gcc", *STRICT, "-c", "-o", str(tmp_path / "w.o")], ["g++", "-x", "c++", *STRICT[1:], "-fsyntax-only"]):
        res = subprocess.run([*cmd, *extra, str(tmp_path / "w.c")], capture_output=True, text=True)
        assert res.returncode == 0, res.stderr


def test_vector_hook_is_what_the_batch_calls(tmp_path):
    """P_SINCOS_V gets every angle of a block in one call (P_BATCH_LANES of each), and a
    hook bound by the user replaces libm: here sin = 0, cos = 1, the arm stretched out."""
    robot = Robot(3)
    write_files(generate(robot, Options(prefix="vh", functions=("inverse_dynamics_batch",))).files, tmp_path)
    (tmp_path / "main.c").write_text("""#include <stdio.h>
#include "vh.h"
int calls = 0, values = 0;
void my_sincos_v(const double *x, double *s, double *c, int n)
{
    int k;
    ++calls;
    values += n;
    for (k = 0; k < n; ++k) { s[k] = 0.0 * x[k]; c[k] = 1.0; }
}
int main(void)
{
    vh_params p;
    double th[20 * 6], dth[20 * 6] = {0}, dd[20 * 6] = {0}, u[20 * 6], one[6];
    int st[20], k;
    long bad;
    vh_default_params(&p);
    for (k = 0; k < 20 * 6; ++k) th[k] = k % 6 < 3 ? 0.1 * (k % 7) : 0.5;
    bad = vh_inverse_dynamics_batch(&p, 20, th, dth, dd, u, st);
    for (k = 0; k < 6; ++k) th[k] = k < 3 ? 0.0 : 0.5;
    vh_inverse_dynamics(&p, th, dth, dd, one);
    printf("%ld %d %d %d\\n", bad, calls, values, u[19 * 6 + 1] == one[1] && u[1] == one[1]);
    return 0;
}
""")
    hook = "-Dvh_SINCOS_V(x,s,c,n)=my_sincos_v((x),(s),(c),(n))"
    decl = tmp_path / "decl.h"
    decl.write_text("void my_sincos_v(const double *x, double *s, double *c, int n);\n")
    exe = tmp_path / "a.out"
    res = subprocess.run(["gcc", "-std=c99", "-O2", hook, "-include", str(decl), f"-I{tmp_path}",
                          str(tmp_path / "main.c"), str(tmp_path / "vh.c"), "-lm", "-o", str(exe)],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split()
    # 20 states: 3 blocks of 8 lanes, 3 angles each; the last block repeats state 19
    assert out == ["0", "3", str(3 * 3 * 8), "1"], out


def test_dynamics_batch_through_the_index_table(rng):
    """Past STRAIGHT_MAX stores per state (I and Re of 12 coordinates: 156) the copy goes
    through a table of entries; the same numbers, NaN where the single call has them."""
    robot = Robot(6, (0.3, 0, -0.5, 0, 1.1, 0))
    options = Options(prefix="btt", functions=("dynamics_batch",))
    assert "btt_dynamics_batch_inertia[144]" in generate(robot, options).files["btt.c"]
    model = load(robot, options)
    theta, dtheta, u = robot_states(rng, robot, 11)
    theta[3, 2], u[7, 0] = np.nan, np.inf
    I, Re = model.dynamics(theta, dtheta, u)
    _, (I1, Re1) = _singles(model, "dynamics", theta, dtheta, u)
    _same(I, I1, TOL["double"])
    _same(Re, Re1, TOL["double"])
    assert np.isnan(I[3]).any() and np.isfinite(I[7]).all() and not np.isfinite(Re[7]).all()


AVX = "avx" in open("/proc/cpuinfo").read().split() if __import__("os").path.exists("/proc/cpuinfo") else False


X86 = __import__("platform").machine() in ("x86_64", "AMD64")


@pytest.mark.skipif(not X86, reason="the copy by transposes is x86-64's")
@pytest.mark.parametrize("prefix,flags", [("bta", ["-mavx"]), pytest.param("btz", ["-Dbtz_BATCH_TRANSPOSE=0"],
                                                                         marks=pytest.mark.slow)],
                         ids=["avx", "no-transpose"])
def test_the_copy_by_transposes_moves_the_same_numbers(rng, monkeypatch, tmp_path, prefix, flags):
    """Past STRAIGHT_MAX stores per state P_dynamics_batch copies four states at a time
    through P_batch_t4 (the 4 x 4 transposes of batch.c.jinja: SSE2 by default, AVX with
    -mavx), or one number at a time with P_BATCH_TRANSPOSE=0: the same numbers to the bit
    in both, for counts around the block size and NaN and inf states; the smaller copies
    stay straight lines (the comparisons of the other functions under the same flags); the
    preprocessed C shows which copy each build compiles."""
    from gen_rp import ffi_build

    if "-mavx" in flags and not AVX:
        pytest.skip("no AVX on this CPU")
    assert "batch_t4" not in generate(Robot(3), Options(prefix="av", functions=BATCHES)).files["av.c"]
    files = generate(Robot(6), Options(prefix="av", functions=("dynamics_batch",))).files
    write_files(files, tmp_path)
    for cflags, used in ((["-mavx"], True), (["-mavx", "-Dav_BATCH_TRANSPOSE=0"], False), ([], True),
                         (["-Dav_BATCH_TRANSPOSE=0"], False)):
        pre = subprocess.run(["gcc", "-std=c99", "-E", *cflags, str(tmp_path / "av.c")], capture_output=True,
                             text=True, check=True).stdout
        assert ("av_batch_t4(inertia + k" in pre) == used, cflags
        assert ("_mm256_loadu_pd(r0)" in pre) == (used and "-mavx" in cflags), cflags
    # libm per lane (the default kernel is within 1 ulp of it): the single calls' bits
    flags = [*flags, f"-D{prefix}_SINCOS_V_LIBM"]
    monkeypatch.setattr(ffi_build, "CFLAGS", ffi_build.CFLAGS + flags)  # its own cache key
    for k, joints in enumerate(JOINTS):
        robot = random_robot(rng, len(joints), joints=joints)
        options = Options(prefix=prefix, functions=BATCHES)
        gen = generate(robot, options)
        write_files(gen.files, tmp_path / str(k))
        model, fns = load(robot, options, out_dir=tmp_path / str(k)), gen.functions
        reads = {name: {(src.arg, src.index[0]) for _, src in fns[name].reads if src.arg != "p"}
                 for name in ("forward_dynamics", "inverse_dynamics")}
        for B in (0, 1, 3, 4, 5, 7, 8, 9, 37):
            _compare(model, robot, rng, B, spoil=B // 3, tol=TOL["double"], reads=reads)
    for robot in (Robot(6, (0.3, 0, -0.5, 0, 1.1, 0)),  # past STRAIGHT_MAX: the copy by transposes
                  random_robot(rng, 6, joints=("RP", "RP", "R", "RP", "RP", "RP"))):  # 11: 3 entries left
        model = load(robot, Options(prefix=prefix, functions=("dynamics_batch",)))
        for B in (1, 3, 4, 5, 8, 9, 13, 37):
            theta, dtheta, u = robot_states(rng, robot, B)
            theta[B // 2, 2], u[B - 1, 0] = np.nan, np.inf
            I, Re = model.dynamics(theta, dtheta, u)
            _, (I1, Re1) = _singles(model, "dynamics", theta, dtheta, u)
            assert np.array_equal(I, I1, equal_nan=True) and np.array_equal(Re, Re1, equal_nan=True)


def test_loop_and_vector_routes_agree_over_many_states(rng):
    """2000 random states of a robot with every joint kind, NaN and inf planted in 300
    entries: both routes give the same status per state and the same results, the three
    batch functions and P_dynamics_batch's own statuses included."""
    robot = random_robot(rng, 3, joints=("RP", "R", "P"))
    vec, loop = (load(robot, Options(prefix=f"ba{r[0]}", functions=BATCHES, batch_route=r)) for r in ("vector", "loop"))
    theta, dtheta, u = robot_states(rng, robot, 2000)
    ddtheta = rng.normal(size=theta.shape)
    _spoil(rng, theta, dtheta, u, 150)
    _spoil(rng, theta, dtheta, ddtheta, 150)
    for name, third in (("forward_dynamics", u), ("inverse_dynamics", ddtheta)):
        (s1, r1), (s2, r2) = (getattr(m, name)(theta, dtheta, third) for m in (vec, loop))
        assert (s1 == s2).all() and 0 < (s1 != 0).sum() < len(s1), name
        _same(r2, r1, TOL["double"])
    shapes = ((2000, robot.ndof ** 2), (2000, robot.ndof))
    got = []
    for m in (vec, loop):
        I, Re = (np.zeros(s) for s in shapes)
        got.append((m._batch("dynamics", True, (theta, dtheta, u), (I, Re)), I, Re))
    assert (got[0][0] == got[1][0]).all() and (got[0][0] != 0).any()
    _same(got[1][1], got[0][1], TOL["double"])
    _same(got[1][2], got[0][2], TOL["double"])
