"""Honest failures of P_simulate, in builds with -O2 and with -O2 -ffast-math.

tests/c/sim_contract.c drives the generated P_simulate over random and extreme arguments
(huge and tiny rates, NaN and infinite entries, odd stops and locks, wild parameters) and
checks its contract on every call: a known status; a refused call changes nothing; on any
status x and lock are the last good state (the caller's, or a new state that is finite by
its bits, within P_SIM_STATE_LIMIT and the stops, and a valid one to go on from); trace rows
finite and within the stops; P_OK only when every step was made.  The generated files are
compiled with the flags under test, the driver without -ffast-math (its tests of NaN must
mean what they say).  The old loop broke the contract in 274 to 2333 of 4007 such calls.
"""
import hashlib
import math
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from conftest import SIMULATED
from gen_rp.description import Robot
from gen_rp.ffi import cache_dir, load
from gen_rp.options import Options
from gen_rp.pipeline import generate
from gen_rp.robot_file import load_robot

ROOT = Path(__file__).resolve().parents[1]
DRIVER = ROOT / "tests" / "c" / "sim_contract.c"
RUNS = 20000
BUILDS = {"O2": ["-O2"], "O2-fast-math": ["-O2", "-ffast-math"]}
ROBOTS = {
    "rp3-double": (lambda: Robot(3), "double"),
    "rp3-twisted-float": (lambda: Robot(3, ("-pi/3", "0.4", "pi/2")), "float"),
    "mixed-double": (lambda: load_robot(ROOT / "examples" / "mixed.toml"), "double"),
    "spatial-double": (lambda: load_robot(ROOT / "examples" / "spatial.toml"), "double"),
}


def _executable(robot_key, build_key):
    make, real = ROBOTS[robot_key]
    files = generate(make(), Options(prefix="san", real=real, sim=True, functions=SIMULATED)).files
    flags = BUILDS[build_key]
    key = hashlib.sha256(("".join(files[k] for k in sorted(files)) + DRIVER.read_text()
                          + (DRIVER.parent / "fuzz.h").read_text() + " ".join(flags)).encode()).hexdigest()[:16]
    d = cache_dir() / "contract" / f"{robot_key}-{build_key}-{key}"
    exe = d / "contract"
    if exe.exists():
        return exe
    d.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (d / name).write_text(text)
    define = ["-DSAN_FLOAT"] if real == "float" else []
    steps = [["gcc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", *define, f"-I{d}", "-c", str(DRIVER),
              "-o", str(d / "driver.o")]]
    for src in ("san", "san_sim"):
        steps.append(["gcc", "-std=c99", *flags, "-Wall", "-Wextra", "-Werror", f"-I{d}", "-c",
                      str(d / f"{src}.c"), "-o", str(d / f"{src}.o")])
    steps.append(["gcc", *flags, str(d / "driver.o"), str(d / "san.o"), str(d / "san_sim.o"), "-lm",
                  "-o", str(exe)])  # linked with -ffast-math too: denormals flushed, as a user's build
    for cmd in steps:
        res = subprocess.run(cmd, capture_output=True, text=True)
        assert res.returncode == 0, res.stderr
    return exe


@pytest.mark.slow
@pytest.mark.parametrize("build_key", list(BUILDS))
@pytest.mark.parametrize("robot_key", list(ROBOTS))
def test_contract_over_random_and_extreme_arguments(robot_key, build_key):
    res = subprocess.run([str(_executable(robot_key, build_key)), str(RUNS)], capture_output=True, text=True)
    assert res.returncode == 0 and " 0 failures" in res.stdout, res.stdout[-3000:]
    counts = {name: int(v) for v, name in re.findall(r"(\d+) ([A-Z_]+)[,)]", res.stdout)}
    # the common outcomes were all reached, so the contract was tried on each
    assert all(counts[k] > 50 for k in ("OK", "NONFINITE", "NOT_SPD", "ARGS", "BLOWUP")), res.stdout


@pytest.mark.slow
def test_the_driver_finds_a_broken_contract(tmp_path):
    """The same driver on a P_simulate that hands back a NaN state fails: the check can fail."""
    make, real = ROBOTS["rp3-double"]
    files = generate(make(), Options(prefix="san", real=real, sim=True, functions=SIMULATED)).files
    commit = "    for (k = 0; k < 2 * N_; ++k) x[k] = y[k];\n"
    broken = files["san_sim.c"].replace(commit, commit + "    x[0] = x[0] / 0.0 * 0.0;\n")
    assert broken != files["san_sim.c"]
    files["san_sim.c"] = broken
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    exe = tmp_path / "contract"
    res = subprocess.run(["gcc", "-std=c99", "-O2", f"-I{tmp_path}", str(DRIVER), str(tmp_path / "san.c"),
                          str(tmp_path / "san_sim.c"), "-lm", "-o", str(exe)], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    res = subprocess.run([str(exe), "200"], capture_output=True, text=True)
    assert res.returncode == 1 and "FAIL x not finite" in res.stdout, res.stdout


# --- the cases, through the Python API (the default -O2 build) ------------------------

@pytest.fixture(scope="module")
def mixed():
    return load(load_robot(ROOT / "examples" / "mixed.toml"), Options(sim=True, functions=SIMULATED))


def test_huge_rates_at_the_stops_leave_the_callers_state(mixed):
    """mixed3, x = [0, 0, 0.6, 0.4, 0, 0, 1e308, 1e308]: l2, l3 on their upper stops moving
    out at 1e308 m/s.  It was status 1 with NaN in x; now a failure with x as given."""
    x0 = np.array([0, 0, 0.6, 0.4, 0, 0, 1e308, 1e308])
    status, _, x, lock, stats = mixed.simulate(x0, np.ones(4), 1e-3, 5)
    assert status in (1, 12) and stats["steps"] == 0 and stats["t"] == 0
    np.testing.assert_array_equal(x, x0)
    assert list(lock) == [0, 0, 0, 0]


def test_every_failure_leaves_a_state_to_go_on_from(mixed):
    """1000 starts on and off the stops with huge rates and inputs: whatever the status, x
    and lock are a good state (finite, within the stops, taken back by a call of 0 steps),
    and the trace rows before the failure are finite and within the stops."""
    rng = np.random.default_rng(18)
    lower, upper = np.array([-np.inf, -np.inf, 0.0, 0.0]), np.array([np.inf, np.inf, 0.6, 0.4])
    moved = 0
    for trial in range(1000):
        theta = np.r_[rng.uniform(-3, 3, 2), [rng.choice([0.0, 0.6, 0.3]), rng.choice([0.0, 0.4, 0.2])]]
        rates = rng.normal(size=4) * 10.0 ** rng.uniform(0, 308, 4) * (rng.uniform(size=4) < 0.5)
        x0, u = np.r_[theta, rates], rng.normal(size=4) * 10.0 ** rng.uniform(0, 30)
        status, trace, x, lock, stats = mixed.simulate(x0, u, 1e-3, 5)
        rows = trace[:stats["steps"]]
        assert np.isfinite(rows).all() and (rows[:, :4] >= lower).all() and (rows[:, :4] <= upper).all()
        if status == 0 or (x == x0).all():
            continue
        moved += 1
        assert np.isfinite(x).all() and (x[:4] >= lower).all() and (x[:4] <= upper).all(), (trial, x0, x)
        assert mixed.simulate(x, u, 1e-3, 0, lock)[0] == 0, (trial, x0, x, lock)
    assert moved > 30  # failures after some progress were really tried


@pytest.mark.parametrize("where,value", [("lower", math.nan), ("upper", math.nan),
                                         ("lower", math.inf), ("upper", -math.inf)])
def test_a_nan_or_wrong_side_stop_is_refused(mixed, where, value):
    stops = dict(lower=np.array([-np.inf, -np.inf, 0.0, 0.0]), upper=np.array([np.inf, np.inf, 0.6, 0.4]))
    stops[where][2] = value
    x0 = np.array([0, 0, 0.3, 0.2, 0, 0, 0, 0])
    status, _, x, _, stats = mixed.simulate(x0, np.ones(4), 1e-3, 5, **stops)
    assert status == 10 and stats["steps"] == 0
    np.testing.assert_array_equal(x, x0)
