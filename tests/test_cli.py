"""gen-rp on the command line: goldens, determinism, options, the outputs of a run, values
that start with '-', help, `python -m gen_rp` and the script, Ctrl-C.  (Bad input: test_bad_input.py.)"""
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import gen_rp, gen_rp_here, run_cli

ROOT = Path(__file__).resolve().parents[1]
GOLDENS = [(["--links", str(n)], f"rp{n}") for n in (1, 2, 3)] + \
    [(["--robot", str(ROOT / "examples" / "mixed.toml")], "mixed3")]


@pytest.mark.parametrize("args,name", GOLDENS, ids=[name for _, name in GOLDENS])
def test_goldens_are_byte_identical(tmp_path, capsys, args, name):
    """generated/ is what gen-rp writes now (`make goldens` rewrites it)."""
    res = gen_rp_here(capsys, *args, "--out", str(tmp_path), "--quiet")
    assert res.returncode == 0, res.stderr
    for file in (f"{name}.h", f"{name}.c"):
        assert (tmp_path / file).read_bytes() == (ROOT / "generated" / name / file).read_bytes(), \
            f"{file} differs from the golden: run `make goldens` if the change is intended"


HASHED = ("--links", "4", "--alpha", "0,pi/2,0.3,0", "-q")


@pytest.fixture(scope="module")
def hashed_reference(tmp_path_factory):
    """rp4 (twisted) written under PYTHONHASHSEED=777, once for the module."""
    ref = tmp_path_factory.mktemp("ref")
    assert gen_rp(*HASHED, "--out", str(ref), env=dict(os.environ, PYTHONHASHSEED="777")).returncode == 0
    return ref


@pytest.mark.slow
@pytest.mark.xdist_group("cli-hash")  # one hashed_reference per worker
@pytest.mark.parametrize("seed", ["0", "1", "12345"])
def test_deterministic_under_hash_seeds(tmp_path, hashed_reference, seed):
    res = gen_rp(*HASHED, "--out", str(tmp_path / seed), env=dict(os.environ, PYTHONHASHSEED=seed))
    assert res.returncode == 0, res.stderr
    for name in ("rp4.h", "rp4.c"):
        assert (tmp_path / seed / name).read_bytes() == (hashed_reference / name).read_bytes()


def test_default_output_and_report(tmp_path, capsys):
    res = gen_rp_here(capsys, "--links", "2", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "generated" / "rp2" / "rp2.c").exists()
    assert "rp2_mass_matrix:" in res.stdout and "the seed's algorithm: 751" in res.stdout


def test_prefix_and_float(tmp_path, capsys):
    res = gen_rp_here(capsys, "--links", "2", "--prefix", "arm", "--real", "float", "--out", str(tmp_path))
    assert res.returncode == 0, res.stderr
    h = (tmp_path / "arm.h").read_text()
    assert "typedef float arm_real;" in h and "int arm_forward_dynamics(" in h
    assert "#define arm_NDOF   4" in h


def test_sim_files_on_request(tmp_path, capsys):
    res = gen_rp_here(capsys, "--links", "2", "--sim", "--out", str(tmp_path))
    assert res.returncode == 0, res.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rp2.c", "rp2.h", "rp2_sim.c", "rp2_sim.h"]
    assert "int rp2_simulate(" in (tmp_path / "rp2_sim.h").read_text()


@pytest.mark.slow
def test_progress_shown_for_large_robots(tmp_path, capsys):
    res = gen_rp_here(capsys, "--links", "6", "--out", str(tmp_path))
    assert res.returncode == 0
    assert "common subexpressions" in res.stderr


def test_simulate_writes_csv_and_png(tmp_path, capsys):
    res = gen_rp_here(capsys, "simulate", "--links", "3", "--duration", "0.3", "--csv", str(tmp_path / "s.csv"),
                      "--png", str(tmp_path / "s.png"))
    assert res.returncode == 0, res.stderr
    head = (tmp_path / "s.csv").read_text().splitlines()
    assert head[0].startswith("t,q1,q2,q3,l1,l2,l3,dq1") and len(head) == 302
    row = [float(v) for v in head[1].split(",")]
    assert row[:7] == pytest.approx([0, 0, 0, 1.5707963267949, 0.4, 0.25, 0.25])
    assert (tmp_path / "s.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "C loop:" in res.stdout


@pytest.mark.slow
def test_twists_reach_the_c_only_as_parsed_numbers(tmp_path, capsys):
    res = gen_rp_here(capsys, "--links", "3", "--alpha", " 0.3, pi/2 ,-2*pi/3", "--out", str(tmp_path))
    assert res.returncode == 0, res.stderr
    head = (tmp_path / "rp3.h").read_text()
    assert "twists alpha = (0.3, pi/2, -2*pi/3)" in head
    assert "--alpha 0.3,pi/2,-2*pi/3" in head
    bad = gen_rp_here(capsys, "--links", "2", "--alpha", "2*/3,0", "--out", str(tmp_path / "x"))
    assert bad.returncode == 2 and not (tmp_path / "x").exists()


def test_functions_option_emits_only_those(tmp_path, capsys):
    res = gen_rp_here(capsys, "--links", "3", "--functions", "forward_dynamics,inverse_dynamics", "--out",
                      str(tmp_path), "-q")
    assert res.returncode == 0, res.stderr
    h = (tmp_path / "rp3.h").read_text()
    assert "rp3_forward_dynamics(" in h and "rp3_inverse_dynamics(" in h
    assert "rp3_mass_matrix(" not in h and "rp3_dynamics(" not in h
    res = subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-c", str(tmp_path / "rp3.c"),
                          "-o", str(tmp_path / "rp3.o")], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    bad = gen_rp_here(capsys, "--links", "3", "--functions", "forward,rhs", "--out", str(tmp_path / "x"))
    assert bad.returncode == 2 and "unknown function 'forward'" in bad.stderr and not (tmp_path / "x").exists()


# --- values that start with '-' -----------------------------------------------------------

@pytest.mark.slow
def test_negative_twists_in_both_spellings(tmp_path, capsys):
    spellings = [["--alpha", "-pi/2,0,-0.3"], ["--alpha=-pi/2,0,-0.3"], ["--alph", "-pi/2,0,-0.3"]]
    for k, spelling in enumerate(spellings):
        assert run_cli(["--links", "3", *spelling, "--functions", "mass_matrix", "--out", str(tmp_path / str(k)),
                        "-q"]) == 0, \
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


def test_help_lists_subcommands_negative_values_and_exit_statuses(capsys):
    res = gen_rp_here(capsys, "--help")
    assert res.returncode == 0
    text = res.stdout
    assert "gen-rp simulate" in text and "subcommands:" in text
    assert "--alpha -pi/2,0,0" in text and "--alpha=-pi/2,0,0" in text
    assert "exit status" in text and "2 bad input" in text
    sim = gen_rp_here(capsys, "simulate", "--help")
    assert sim.returncode == 0 and "--theta0 -0.5" in " ".join(sim.stdout.split())


@pytest.mark.slow
def test_python_m_gen_rp_and_the_script(tmp_path):
    res = gen_rp("--links", "1", "--out", str(tmp_path / "m"), "-q", module="gen_rp")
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


@pytest.mark.slow
def test_ctrl_c_while_generating(tmp_path):
    status, first, rest = _interrupt(["--links", "9", "--out", "big"], tmp_path)
    assert "forward recursion" in first or "s]" in first, first
    assert status == 130 and rest.strip().splitlines() == ["gen-rp: error: interrupted"], rest
    assert not (tmp_path / "big").exists()


@pytest.mark.slow
def test_ctrl_c_while_simulating(tmp_path):
    # the adaptive runner is slow enough to show progress (once a second) before it ends
    status, first, rest = _interrupt(["simulate", "--links", "3", "--method", "adaptive", "--duration", "500",
                                      "--dt", "0.01", "--csv", "s.csv", "--no-plot"], tmp_path)
    assert "t = " in first, first
    assert status == 130 and "Traceback" not in rest, rest
    assert rest.strip().splitlines()[-1] == "gen-rp simulate: error: interrupted"
    assert not (tmp_path / "s.csv").exists()


def test_batch_route_option(tmp_path, capsys):
    """--batch-route loop: the batch functions call the single ones, and the files say how
    they were made; auto (the default) is the vector route at 4 coordinates."""
    assert run_cli(["--links", "2", "--functions", "forward_dynamics_batch", "--batch-route", "loop",
                    "--out", str(tmp_path / "loop"), "-q"]) == 0, capsys.readouterr().err
    text = (tmp_path / "loop" / "rp2.c").read_text()
    assert "status[k] = rp2_forward_dynamics(p, theta + k * (rp2_NDOF)" in text and "rp2_SINCOS_V" not in text
    assert "--batch-route loop" in (tmp_path / "loop" / "rp2.h").read_text()
    assert run_cli(["--links", "2", "--functions", "forward_dynamics_batch", "--out", str(tmp_path / "auto"),
                    "-q"]) == 0
    text = (tmp_path / "auto" / "rp2.c").read_text()
    assert "rp2_SINCOS_V(ang, sn, cs" in text and "--batch-route" not in (tmp_path / "auto" / "rp2.h").read_text()
