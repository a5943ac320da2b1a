"""What the entry points now promise (issue 12), beyond the bad-input suite: values that
start with '-', help, `python -m gen_rp`, Ctrl-C, unique include guards, prefixes that
would shadow system headers, twists, the numpy API on slices, status codes from the header."""
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from gen_rp import angles, cli
from gen_rp.description import DescriptionError, Robot, parse_angle
from gen_rp.ffi import load, status_codes
from gen_rp.options import Options, check_prefix
from gen_rp.pipeline import generate

ROOT = Path(__file__).resolve().parents[1]
C99_HEADERS = ("assert complex ctype errno fenv float inttypes iso646 limits locale math setjmp "
               "signal stdarg stdbool stddef stdint stdio stdlib string tgmath time wchar wctype").split()


def run_cli(argv):
    try:
        return cli.main(argv)
    except SystemExit as exc:
        return exc.code


def gen_rp(*args, cwd=None, **popen):
    return subprocess.run([sys.executable, "-m", "gen_rp", *args], capture_output=True, text=True,
                          cwd=cwd, **popen)


# --- values that start with '-' -----------------------------------------------------------

def test_negative_twists_in_both_spellings(tmp_path, capsys):
    spellings = [["--alpha", "-pi/2,0,-0.3"], ["--alpha=-pi/2,0,-0.3"], ["--alph", "-pi/2,0,-0.3"]]
    for k, spelling in enumerate(spellings):
        assert run_cli(["--links", "3", *spelling, "--out", str(tmp_path / str(k)), "-q"]) == 0, \
            capsys.readouterr().err
    first = {p.name: p.read_bytes() for p in (tmp_path / "0").iterdir()}
    for k in (1, 2):
        assert {p.name: p.read_bytes() for p in (tmp_path / str(k)).iterdir()} == first
    header = first["rp3.h"].decode()
    assert "twists alpha = (-pi/2, 0, -0.3)" in header and "--alpha -pi/2,0,-0.3" in header


def test_negative_simulate_values_in_both_spellings(tmp_path, capsys):
    base = ["simulate", "--links", "3", "--duration", "0.02", "--no-plot", "-q"]
    values = [("--theta0", "-0.5,0.2,0,0.5,0.5,0.5"), ("--u", "-1,0.5,-2,1,-1,0.3"),
              ("--dtheta0", "-0.1,0,0,0,0,0"), ("--gravity", "0,-9.81,0")]
    runs = {}
    for how in ("space", "equals"):
        args = [a for opt, v in values for a in ([opt, v] if how == "space" else [f"{opt}={v}"])]
        csv = tmp_path / f"{how}.csv"
        assert run_cli(base + args + ["--csv", str(csv)]) == 0, capsys.readouterr().err
        runs[how] = csv.read_text()
    assert runs["space"] == runs["equals"]
    first = [float(v) for v in runs["space"].splitlines()[1].split(",")]
    assert first[1] == -0.5 and first[7] == -0.1  # q1 and dq1 as given


def test_help_lists_subcommands_negative_values_and_exit_statuses():
    res = gen_rp("--help")
    assert res.returncode == 0
    text = res.stdout
    assert "gen-rp simulate" in text and "subcommands:" in text
    assert "--alpha -pi/2,0,0" in text and "--alpha=-pi/2,0,0" in text
    assert "exit status" in text and "2 bad input" in text
    sim = gen_rp("simulate", "--help")
    assert sim.returncode == 0 and "--theta0 -0.5" in " ".join(sim.stdout.split())


def test_python_m_gen_rp_and_the_script(tmp_path):
    res = gen_rp("--links", "1", "--out", str(tmp_path / "m"), "-q")
    assert res.returncode == 0, res.stderr
    assert sorted(p.name for p in (tmp_path / "m").iterdir()) == ["rp1.c", "rp1.h"]
    script = Path(sys.executable).with_name("gen-rp")
    if not script.exists():
        pytest.skip("no gen-rp script next to this Python")
    res = subprocess.run([str(script), "--links", "1", "--out", "", "-q"], capture_output=True, text=True,
                         cwd=tmp_path)
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == [tmp_path / "m"]


# --- Ctrl-C -------------------------------------------------------------------------------

def _interrupt(args, cwd):
    """Start, wait for the first progress line (the work is under way), send SIGINT."""
    proc = subprocess.Popen([sys.executable, "-m", "gen_rp", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=cwd)
    first = proc.stderr.readline()
    proc.send_signal(signal.SIGINT)
    _, rest = proc.communicate(timeout=120)
    return proc.returncode, first, rest


def test_ctrl_c_while_generating(tmp_path):
    status, first, rest = _interrupt(["--links", "9", "--out", "big"], tmp_path)
    assert "forward recursion" in first or "s]" in first, first
    assert status == 130 and rest.strip().splitlines() == ["gen-rp: error: interrupted"], rest
    assert not (tmp_path / "big").exists()


def test_ctrl_c_while_simulating(tmp_path):
    # the adaptive runner is slow enough to show progress (once a second) before it ends
    status, first, rest = _interrupt(["simulate", "--links", "3", "--method", "adaptive", "--duration", "500",
                                      "--dt", "0.01", "--csv", "s.csv", "--no-plot"], tmp_path)
    assert "t = " in first, first
    assert status == 130 and "Traceback" not in rest, rest
    assert rest.strip().splitlines()[-1] == "gen-rp simulate: error: interrupted"
    assert not (tmp_path / "s.csv").exists()


# --- prefixes and include guards ----------------------------------------------------------

@pytest.mark.parametrize("stem", C99_HEADERS)
def test_prefixes_that_shadow_a_c99_header_are_refused(stem):
    for prefix in (stem, stem.upper(), stem.capitalize()):  # case-insensitive file systems too
        with pytest.raises(ValueError, match="shadows the standard header|reserved word"):
            check_prefix(prefix)
    check_prefix(stem + "_arm")


def test_include_guards_differ_for_prefixes_differing_in_case(tmp_path):
    """Both headers in one translation unit: each must declare its names."""
    for prefix in ("rp3", "RP3"):
        for name, text in generate(Robot(3), Options(prefix=prefix, sim=True)).files.items():
            (tmp_path / name).write_text(text)
    (tmp_path / "both.c").write_text(
        '#include "rp3_sim.h"\n#include "RP3_sim.h"\n#include "rp3.h"\n#include "RP3.h"\n'
        "int main(void) { rp3_params a; RP3_params b; rp3_sim_stats s; RP3_sim_stats t;\n"
        "  (void)a; (void)b; (void)s; (void)t; return rp3_NDOF - RP3_NDOF; }\n")
    res = subprocess.run(["gcc", "-std=c99", "-Wall", "-Werror", f"-I{tmp_path}", "-c", str(tmp_path / "both.c"),
                          "-o", str(tmp_path / "both.o")], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr


def test_include_guards_are_all_distinct():
    guards = []
    for prefix in ("a", "A", "a_sim", "a_SIM", "A_SIM", "a_H"):
        for name, text in generate(Robot(1), Options(prefix=prefix, sim=True)).files.items():
            if name.endswith(".h"):
                guards.append(next(line.split()[1] for line in text.splitlines() if line.startswith("#ifndef")))
    assert len(set(guards)) == len(guards) == 12, guards


# --- twists -------------------------------------------------------------------------------

def test_twist_overflow_is_refused_as_inf_is():
    for text in ("1e400", "-1e400", "1e300/1e-300", "1e999999999*pi"):
        with pytest.raises(DescriptionError, match="double"):
            parse_angle(text)
    with pytest.raises(DescriptionError):
        Robot(1, (sp.Float("1e400"),))


def test_exact_rational_twist_prints_a_literal_in_every_function():
    text = generate(Robot(2, ("0", "3/4"))).files["rp2.c"]
    assert "cos((3" not in text and "sin((3" not in text and "3.0/4.0" not in text
    literal = repr(float(np.cos(0.75)))[:12]
    assert text.count(literal) >= 3, literal  # mass_matrix, rhs, dynamics at least


def test_decimal_multiples_of_pi_stay_exact():
    assert parse_angle("0.5*pi") == sp.pi / 2 and parse_angle("pi/0.5") == 2 * sp.pi
    assert sp.cos(parse_angle("1.5*pi/3")) == 0


def test_long_twists_never_reach_the_pattern(monkeypatch):
    """Linear time: the pattern sees the stripped text, at most MAX_ANGLE_TEXT characters
    (the old one, with \\s* on both sides of an optional sign, took 29 s on 40000 spaces)."""
    class Trap:
        def match(self, text):
            raise AssertionError(f"pattern run on {len(text)} characters")

    monkeypatch.setattr(angles, "_ANGLE", Trap())  # parse_angle lives in angles.py
    for text in (" " * 40000, " " * 40000 + "x", "1" + " " * 40000 + "2"):
        with pytest.raises(DescriptionError, match="longer than"):
            parse_angle(text)


def test_twist_text_round_trips():
    """The header records --alpha from alpha_text: it must parse back to the same twists."""
    for text in ("-pi/2", "3/4", "0.3", "-2*pi/3", "1e-05", "0.5*pi", "12e-1*pi/6", "1e300"):
        robot = Robot(1, (text,))
        assert Robot(1, (robot.alpha_text(),)).alpha == robot.alpha


# --- the numpy API ------------------------------------------------------------------------

@pytest.fixture(scope="module")
def model():
    return load(3)


def test_slices_and_any_strides_give_the_contiguous_results(model):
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


def test_status_codes_come_from_the_header(model):
    header = (ROOT / "generated" / "rp3" / "rp3.h").read_text()
    assert {s.name: int(s) for s in model.Status} == {"OK": 0, "ERR_NONFINITE": 1, "ERR_NOT_SPD": 2}
    for s in model.Status:
        assert f"#define rp3_{s.name}" in header
    other = status_codes(header.replace("rp3_ERR_NOT_SPD     2", "rp3_ERR_NOT_SPD     7")
                         + "#define rp3_ERR_NEW 9\n", "rp3")
    assert other.ERR_NOT_SPD == 7 and other.ERR_NEW == 9  # read, not re-spelled
    status, _ = model.forward_dynamics(np.full(6, np.nan), np.zeros(6), np.ones(6))
    assert status is model.Status.ERR_NONFINITE


def test_params_of_the_wrong_shape_leave_the_struct_alone(model):
    from gen_rp.params import Params
    p = Params.seed(3)
    p.L = np.array([1.0, 2.0, 3.0, 4.0])  # one too many: once silently cut to 3
    before = model.params.L.copy()
    with pytest.raises(ValueError, match=r"L has shape \(4,\); expected \(3,\)"):
        model.params = p
    np.testing.assert_array_equal(model.params.L, before)
