"""The generated kinematic C functions (P_tip_pose .. P_gravity, P_tip_pose_jacobian), runtime and baked, double
and float: against Pinocchio, central differences of the C itself, the numpy reference,
P_mass_matrix and P_inverse_dynamics; their errors, their Python arrays, the power balance
of a free simulation."""
import subprocess
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

from conftest import random_robot, robot_states, slow_from
from gen_rp.checks import pinocchio as pin_ref
from gen_rp.checks import reference
from gen_rp.description import Robot
from gen_rp.ffi import load
from gen_rp.files import write_files
from gen_rp.options import Options
from gen_rp.pipeline import generate
from gen_rp.robot_file import load_robot

MIXED = Path(__file__).resolve().parents[1] / "examples" / "mixed.toml"
KIN = ("tip_pose", "frame_origins", "tip_jacobian", "tip_pose_jacobian", "tip_bias", "energy", "gravity")
SIZES = slow_from(range(1, 9), 4)
pytestmark = pytest.mark.xdist_group("c_kinematics")  # model_of() builds once per worker
STATES = 8


@lru_cache(maxsize=None)
def robot_of(n):
    return random_robot(np.random.default_rng(1700 + n), n)


@lru_cache(maxsize=None)
def model_of(n, bake=False, real="double"):
    functions = KIN + ("mass_matrix", "inverse_dynamics")
    return load(robot_of(n), options=Options(prefix=f"k{n}", real=real, bake=bake, functions=functions))


@lru_cache(maxsize=None)
def states_of(n):
    theta, dtheta, _ = robot_states(np.random.default_rng(n), robot_of(n), STATES)
    return theta, dtheta


def rel(a, b, batch=False):
    """conftest.rel_err (per state if batch), but 0 where both are zero (the bias of an
    arm that only slides)."""
    a, b = np.asarray(a), np.asarray(b)
    if not batch:
        a, b = a[None], b[None]
    axes = tuple(range(1, a.ndim))
    return float(np.max(np.max(np.abs(a - b), axis=axes) / np.maximum(np.max(np.abs(b), axis=axes), 1e-300)))


def c_values(model, theta, dtheta):
    position, rotation = model.tip_pose(theta)
    T, V = model.energy(theta, dtheta)
    pj = model.tip_pose_jacobian(theta)
    return dict(position=position, rotation=rotation, origins=model.frame_origins(theta),
                jacobian=model.tip_jacobian(theta), bias=model.tip_bias(theta, dtheta),
                kinetic=T, potential=V, gravity=model.gravity(theta),
                pj_position=pj[0], pj_rotation=pj[1], pj_jacobian=pj[2])


@pytest.mark.parametrize("bake", [False, True], ids=["runtime", "baked"])
@pytest.mark.parametrize("n", SIZES)
def test_c_equals_pinocchio(n, bake):
    model = model_of(n, bake)
    theta, dtheta = states_of(n)
    got = c_values(model, theta, dtheta)
    p = robot_of(n).params()
    for b in range(STATES):
        ref = pin_ref.kinematics(p, theta[b], dtheta[b])
        for key in ("position", "rotation", "origins", "jacobian", "bias", "gravity"):
            assert rel(got[key][b], ref[key]) <= 1e-10, (key, b)
        for key in ("position", "rotation", "jacobian"):  # P_tip_pose_jacobian
            assert rel(got[f"pj_{key}"][b], ref[key]) <= 1e-10, (key, b)
        for key in ("kinetic", "potential"):
            assert abs(got[key][b] - ref[key]) <= 1e-10 * abs(ref[key]), (key, b)


@pytest.mark.parametrize("n", SIZES)
def test_c_jacobian_and_bias_are_derivatives_of_the_c_pose(n):
    model = model_of(n)
    theta, dtheta = states_of(n)
    B, N = theta.shape
    h = 1e-6
    cols = []
    _, R = model.tip_pose(theta)
    for k in range(N):
        e = np.zeros(N)
        e[k] = h
        (pp, Rp), (pm, Rm) = model.tip_pose(theta + e), model.tip_pose(theta - e)
        W = (Rp - Rm) / (2 * h) @ np.swapaxes(R, 1, 2)  # dR R^T = w~
        cols.append(np.concatenate([(pp - pm) / (2 * h), np.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], 1)], 1))
    assert rel(model.tip_jacobian(theta), np.stack(cols, axis=2), batch=True) <= 1e-7

    def twist(th):  # J Theta' along Theta + t Theta' (Theta'' = 0)
        return np.einsum("bij,bj->bi", model.tip_jacobian(th), dtheta)

    rate = (twist(theta + h * dtheta) - twist(theta - h * dtheta)) / (2 * h)
    assert rel(model.tip_bias(theta, dtheta), rate, batch=True) <= 1e-7


@pytest.mark.parametrize("n", SIZES)
def test_c_fused_jacobian_is_the_derivative_of_its_pose(n):
    """P_tip_pose_jacobian: its J against central differences of its own pose, and its
    three outputs those of P_tip_pose and P_tip_jacobian (the same derivation) to round-off."""
    model = model_of(n)
    theta, _ = states_of(n)
    B, N = theta.shape
    h = 1e-6
    _, R, J = model.tip_pose_jacobian(theta)
    cols = []
    for k in range(N):
        e = np.zeros(N)
        e[k] = h
        (pp, Rp, _), (pm, Rm, _) = model.tip_pose_jacobian(theta + e), model.tip_pose_jacobian(theta - e)
        W = (Rp - Rm) / (2 * h) @ np.swapaxes(R, 1, 2)
        cols.append(np.concatenate([(pp - pm) / (2 * h), np.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], 1)], 1))
    assert rel(J, np.stack(cols, axis=2), batch=True) <= 1e-7
    position, rotation = model.tip_pose(theta)
    got = model.tip_pose_jacobian(theta)
    for mine, apart in zip(got, (position, rotation, model.tip_jacobian(theta))):
        assert np.max(np.abs(mine - apart)) <= 1e-13 * max(1.0, np.max(np.abs(apart)))


@pytest.mark.parametrize("n", SIZES)
def test_c_gravity_energy_against_dynamics(n):
    """P_gravity = P_inverse_dynamics(Theta, 0, 0) = the reference's = dV/dTheta (central
    differences of P_energy); kinetic = 1/2 Theta'^T I Theta' with I from P_mass_matrix."""
    model = model_of(n)
    theta, dtheta = states_of(n)
    B, N = theta.shape
    u = model.gravity(theta)
    zero = np.zeros_like(theta)
    status, held = model.inverse_dynamics(theta, zero, zero)
    assert (status == 0).all() and rel(u, held, batch=True) <= 1e-12
    assert rel(u, reference.inverse_dynamics(robot_of(n).params(), theta, zero, zero), batch=True) <= 1e-10
    h = 1e-6
    grad = np.stack([(model.energy(theta + h * np.eye(N)[k], zero)[1] - model.energy(theta - h * np.eye(N)[k], zero)[1])
                     / (2 * h) for k in range(N)], axis=1)
    assert rel(u, grad, batch=True) <= 1e-7
    T, _ = model.energy(theta, dtheta)
    half = 0.5 * np.einsum("bi,bij,bj->b", dtheta, model.mass_matrix(theta), dtheta)
    assert np.max(np.abs(T - half) / half) <= 1e-12


@pytest.mark.parametrize("n", slow_from([2, 5], 5))
def test_float_matches_double(n):
    single, double = model_of(n, real="float"), model_of(n)
    theta, dtheta = states_of(n)
    f, d = c_values(single, theta, dtheta), c_values(double, theta, dtheta)
    for key in d:
        assert f[key].dtype == np.float32
        scale = np.maximum(np.max(np.abs(d[key])), 1.0) if key in ("kinetic", "potential") else None
        err = np.max(np.abs(f[key] - d[key])) / scale if scale else rel(f[key], d[key], batch=True)
        assert err <= 1e-4, key


def _calls(model):
    """Each C function with sentinel outputs: name -> (call(theta, dtheta), outputs)."""
    ffi, lib, P, N, n = model.ffi, model.lib, model.prefix, model.N, model.n
    real = f"{P}_real[]"
    outs = dict(tip_pose=(3, 9), frame_origins=(3 * (n + 1),), tip_jacobian=(6 * N,),
                tip_pose_jacobian=(3, 9, 6 * N), tip_bias=(6,), energy=(1, 1), gravity=(N,))
    calls = {}
    for name, sizes in outs.items():
        bufs = [ffi.new(real, [7.0] * size) for size in sizes]
        fn = getattr(lib, f"{P}_{name}")
        takes_rate = name in ("tip_bias", "energy")
        calls[name] = (lambda th, dth, fn=fn, bufs=bufs, r=takes_rate:
                       fn(model.c_params, ffi.new(real, list(th)), *([ffi.new(real, list(dth))] if r else []), *bufs),
                       bufs)
    return calls


def test_nonfinite_inputs_parameters_and_results_leave_outputs_untouched():
    model = load(load_robot(MIXED), options=Options(prefix="kbad", functions=KIN))
    N = model.N
    theta, dtheta = np.linspace(0.1, 0.5, N), np.linspace(-0.3, 0.3, N)
    for name, (call, bufs) in _calls(model).items():
        for k in (0, N - 1):
            for bad in (np.nan, np.inf, -np.inf):
                th = theta.copy()
                th[k] = bad
                assert call(th, dtheta) == 1, (name, k, bad)
        if name in ("tip_bias", "energy"):
            dth = dtheta.copy()
            dth[0] = np.nan
            assert call(theta, dth) == 1
            assert call(theta, np.full(N, 1e200)) == 1, name  # finite in, overflowing out
        assert all(list(b) == [7.0] * len(b) for b in bufs), name
        assert call(theta, dtheta) == 0 and all(np.isfinite(list(b)).all() for b in bufs), name
    p = model.params
    p.gravity[1] = np.nan
    model.params = p
    for name in ("energy", "gravity"):
        call, bufs = _calls(model)[name]
        assert call(theta, dtheta) == 1 and all(list(b) == [7.0] * len(b) for b in bufs)
    call, bufs = _calls(model)["tip_pose"]
    assert call(theta, dtheta) == 0  # the pose reads no parameter
    call, bufs = _calls(model)["tip_pose_jacobian"]
    assert call(theta, dtheta) == 0
    # Python: the failed state's rows are NaN, the others computed
    th = np.stack([theta, theta])
    th[1, 0] = np.nan
    u = model.gravity(th)
    assert np.isnan(u[0]).all() and np.isnan(u[1]).all()
    p.gravity[1] = -9.81
    model.params = p
    u = model.gravity(th)
    assert np.isfinite(u[0]).all() and np.isnan(u[1]).all()
    position, rotation = model.tip_pose(th)
    assert np.isfinite(position[0]).all() and np.isnan(rotation[1]).all()


def test_nonfinite_refused_under_fast_math(tmp_path):
    files = generate(Robot(2), Options(prefix="fm", functions=KIN)).files
    write_files(files, tmp_path)
    (tmp_path / "main.c").write_text("""#include <math.h>
#include <stdio.h>
#include "fm.h"
int main(void) {
    fm_params p; fm_default_params(&p);
    fm_real th[4] = {0.1, 0.2, 0.3, NAN}, dth[4] = {0}, pos[3] = {7, 7, 7}, rot[9] = {7};
    fm_real J[24] = {7}, T = 7, V = 7, u[4] = {7, 7, 7, 7};
    printf("%d ", fm_tip_pose(&p, th, pos, rot));
    printf("%d ", fm_tip_jacobian(&p, th, J));
    printf("%d ", fm_tip_pose_jacobian(&p, th, pos, rot, J));
    printf("%d ", fm_energy(&p, th, dth, &T, &V));
    th[3] = 0.5; p.mu[0] = INFINITY;
    printf("%d ", fm_gravity(&p, th, u));
    printf("%d ", pos[0] == 7 && rot[0] == 7 && J[0] == 7 && T == 7 && V == 7 && u[0] == 7);
    p.mu[0] = 2;
    printf("%d ", fm_gravity(&p, th, u));
    printf("%d", u[0] != 7);
    return 0;
}
""")
    exe = tmp_path / "a.out"
    res = subprocess.run(["gcc", "-std=c99", "-O2", "-ffast-math", f"-I{tmp_path}", str(tmp_path / "main.c"),
                          str(tmp_path / "fm.c"), "-lm", "-o", str(exe)], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
    assert out == "1 1 1 1 1 1 0 1", out


def test_sincos_hook_once_per_angle_and_call(tmp_path):
    files = generate(Robot(3, (0, "pi/2", 0.3)), Options(prefix="hk", functions=KIN)).files
    write_files(files, tmp_path)
    (tmp_path / "hook.h").write_text("extern int hook_calls;\n")
    (tmp_path / "main.c").write_text("""#include <stdio.h>
#include "hk.h"
int hook_calls = 0;
int main(void) {
    hk_params p; hk_default_params(&p);
    hk_real th[6] = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6}, dth[6] = {1, 1, 1, 1, 1, 1};
    hk_real pos[3], rot[9], O[12], J[36], b[6], T, V, u[6];
    hk_tip_pose(&p, th, pos, rot); printf("%d ", hook_calls); hook_calls = 0;
    hk_frame_origins(&p, th, O); printf("%d ", hook_calls); hook_calls = 0;
    hk_tip_jacobian(&p, th, J); printf("%d ", hook_calls); hook_calls = 0;
    hk_tip_bias(&p, th, dth, b); printf("%d ", hook_calls); hook_calls = 0;
    hk_energy(&p, th, dth, &T, &V); printf("%d ", hook_calls); hook_calls = 0;
    hk_gravity(&p, th, u); printf("%d ", hook_calls); hook_calls = 0;
    hk_tip_pose_jacobian(&p, th, pos, rot, J); printf("%d", hook_calls);
    return 0;
}
""")
    exe = tmp_path / "a.out"
    hook = "-Dhk_SINCOS(x,s,c)=(++hook_calls,(s)=sin(x),(c)=cos(x))"
    res = subprocess.run(["gcc", "-std=c99", "-O2", hook, "-include", str(tmp_path / "hook.h"), f"-I{tmp_path}",
                          str(tmp_path / "main.c"), str(tmp_path / "hk.c"), "-lm", "-o", str(exe)],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
    # the pose needs every angle; the frame origins too (O_4 = O_3 + l_3 x_3)
    assert out == "3 3 3 3 3 3 3", out


def test_functions_option_emits_only_those():
    files = generate(Robot(2), Options(prefix="only", functions=("tip_pose", "gravity"))).files
    h, c = files["only.h"], files["only.c"]
    for name in ("tip_pose", "gravity"):
        assert f"int only_{name}(" in h and f"int only_{name}(" in c
    for name in ("tip_jacobian", "tip_bias", "energy", "frame_origins", "mass_matrix"):
        assert f"only_{name}(" not in h + c
    model = load(Robot(2), options=Options(prefix="only", functions=("tip_pose", "gravity")))
    with pytest.raises(ValueError, match="only_energy was not generated"):
        model.energy(np.zeros(4), np.zeros(4))


def test_arrays_batches_and_out():
    model = model_of(3)
    theta, dtheta = states_of(3)
    N, n = model.N, model.n
    # a batch is its states one by one
    J = model.tip_jacobian(theta)
    assert J.shape == (STATES, 6, N) and np.array_equal(J[2], model.tip_jacobian(theta[2]))
    T, V = model.energy(theta[0], dtheta[0])
    assert np.ndim(T) == 0 and np.ndim(V) == 0
    assert model.frame_origins(theta[0]).shape == (n + 1, 3)
    # out= is written and returned, of the results' shapes
    pos, rot = np.zeros((STATES, 3)), np.zeros((STATES, 3, 3))
    got = model.tip_pose(theta, out=(pos, rot))
    assert got[0] is pos and got[1] is rot and np.array_equal(pos, model.tip_pose(theta)[0])
    outs = (np.zeros((STATES, 3)), np.zeros((STATES, 3, 3)), np.zeros((STATES, 6, N)))
    got = model.tip_pose_jacobian(theta, out=outs)
    assert all(g is o for g, o in zip(got, outs)) and np.array_equal(outs[2], J)
    assert model.tip_pose_jacobian(theta[2])[1].shape == (3, 3)
    u = np.zeros(N)
    assert model.gravity(theta[1], out=u) is u and np.array_equal(u, model.gravity(theta[1]))
    Tk, Vp = np.zeros(()), np.zeros(())
    model.energy(theta[0], dtheta[0], out=(Tk, Vp))
    assert Tk == T and Vp == V
    # strided and integer inputs are taken
    wide = np.zeros((STATES, 2 * N))
    wide[:, ::2] = theta
    assert np.array_equal(model.gravity(wide[:, ::2]), model.gravity(theta))
    model.gravity(np.arange(N))


def _energy_drift(model, x0, u, dt, t_end):
    """max |H(t) - H(0)| / scale along a free P_simulate run, H = T + V - u.Theta (u
    constant, so the work of u is u.(Theta - Theta_0)), and the trace."""
    N = model.N
    steps = int(round(t_end / dt))
    status, trace, _, _, stats = model.simulate(x0, u, dt, steps, lower=-np.inf, upper=np.inf)
    assert status == 0 and stats["contacts"] == 0
    x = np.vstack([x0, trace])
    T, V = model.energy(x[:, :N], x[:, N:])
    H = T + V - x[:, :N] @ u
    scale = np.max(np.abs(T)) + np.max(np.abs(V))
    return np.max(np.abs(H - H[0])) / scale, x, T + V


@pytest.mark.parametrize("which", ["seed", "mixed"])
def test_power_balance_of_a_free_simulation(which):
    """d/dt (T + V) = u . Theta' along P_simulate without stops: the drift of
    T + V - u.Theta is RK4's (it falls ~16x when dt halves), and the rate of T + V by
    central differences of the trace is u . Theta'."""
    robot = Robot(3) if which == "seed" else load_robot(MIXED)
    # P_sim.c also calls P_mass_matrix (at a contact), which Options.wanted() leaves out today
    functions = KIN + ("mass_matrix", "dynamics", "forward_dynamics")
    model = load(robot, options=Options(prefix=f"pb{which}", functions=functions, sim=True))
    N = model.N
    rng = np.random.default_rng(16)
    theta, dtheta, u = robot_states(rng, robot, 1)
    x0 = np.concatenate([theta[0], 0.5 * dtheta[0]])
    u = 0.5 * u[0]
    coarse, _, _ = _energy_drift(model, x0, u, 2.0 ** -8, 1.0)
    fine, x, E = _energy_drift(model, x0, u, 2.0 ** -9, 1.0)
    assert fine <= 1e-9, fine
    assert coarse / fine >= 10, (coarse, fine)
    dt = 2.0 ** -9
    rate = (E[2:] - E[:-2]) / (2 * dt)
    power = x[1:-1, N:] @ u
    assert np.max(np.abs(rate - power)) <= 2e-4 * np.max(np.abs(power)), np.max(np.abs(rate - power))
