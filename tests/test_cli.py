"""gen-rp on the command line: goldens, determinism, options and bad input."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def gen_rp(*args, cwd=None, env=None):
    cmd = [sys.executable, "-m", "gen_rp.cli", *args]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=cwd, env=env)


@pytest.mark.parametrize("n", [1, 2, 3])
def test_goldens_are_byte_identical(tmp_path, n):
    """generated/ is what gen-rp writes now (`make goldens` rewrites it)."""
    res = gen_rp("--links", str(n), "--out", str(tmp_path), "--quiet")
    assert res.returncode == 0, res.stderr
    for name in (f"rp{n}.h", f"rp{n}.c"):
        assert (tmp_path / name).read_bytes() == (ROOT / "generated" / f"rp{n}" / name).read_bytes(), \
            f"{name} differs from the golden: run `make goldens` if the change is intended"


def test_robot_file_golden_is_byte_identical(tmp_path):
    res = gen_rp("--robot", str(ROOT / "examples" / "mixed.toml"), "--out", str(tmp_path), "--quiet")
    assert res.returncode == 0, res.stderr
    for name in ("mixed3.h", "mixed3.c"):
        assert (tmp_path / name).read_bytes() == (ROOT / "generated" / "mixed3" / name).read_bytes(), \
            f"{name} differs from the golden: run `make goldens` if the change is intended"


@pytest.mark.parametrize("seed", ["0", "1", "12345"])
def test_deterministic_under_hash_seeds(tmp_path, seed):
    env = dict(os.environ, PYTHONHASHSEED=seed)
    res = gen_rp("--links", "4", "--alpha", "0,pi/2,0.3,0", "--out", str(tmp_path / seed), "-q", env=env)
    assert res.returncode == 0, res.stderr
    ref = tmp_path / "ref"
    if not ref.exists():
        assert gen_rp("--links", "4", "--alpha", "0,pi/2,0.3,0", "--out", str(ref), "-q",
                      env=dict(os.environ, PYTHONHASHSEED="777")).returncode == 0
    for name in ("rp4.h", "rp4.c"):
        assert (tmp_path / seed / name).read_bytes() == (ref / name).read_bytes()


def test_default_output_and_report(tmp_path):
    res = gen_rp("--links", "2", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "generated" / "rp2" / "rp2.c").exists()
    assert "rp2_mass_matrix:" in res.stdout and "the seed's algorithm: 751" in res.stdout


def test_prefix_and_float(tmp_path):
    res = gen_rp("--links", "2", "--prefix", "arm", "--real", "float", "--out", str(tmp_path))
    assert res.returncode == 0, res.stderr
    h = (tmp_path / "arm.h").read_text()
    assert "typedef float arm_real;" in h and "int arm_forward_dynamics(" in h
    assert "#define arm_NDOF   4" in h


def test_sim_files_on_request(tmp_path):
    res = gen_rp("--links", "2", "--sim", "--out", str(tmp_path))
    assert res.returncode == 0, res.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rp2.c", "rp2.h", "rp2_sim.c", "rp2_sim.h"]
    assert "int rp2_simulate(" in (tmp_path / "rp2_sim.h").read_text()


def test_progress_shown_for_large_robots(tmp_path):
    res = gen_rp("--links", "6", "--out", str(tmp_path))
    assert res.returncode == 0
    assert "common subexpressions" in res.stderr


@pytest.mark.parametrize("args,word", [
    (["--links", "0"], "--links"),
    (["--links", "x"], "--links"),
    (["--links", "99"], "--links"),
    ([], "--links"),
    (["--links", "2", "--prefix", "2bad"], "prefix"),
    (["--links", "2", "--prefix", "a;system(1)"], "prefix"),
    (["--links", "2", "--prefix", "int"], "reserved"),
    (["--links", "2", "--real", "half"], "--real"),
    (["--links", "2", "--alpha", "0"], "twists"),
    (["--links", "2", "--alpha", "0,__import__('os')"], "alpha"),
])
def test_bad_input_one_line_exit_2_no_files(tmp_path, args, word):
    res = gen_rp(*args, "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and word in lines[0], res.stderr
    assert not (tmp_path / "out").exists()


def test_simulate_writes_csv_and_png(tmp_path):
    res = gen_rp("simulate", "--links", "3", "--duration", "0.3", "--csv", str(tmp_path / "s.csv"),
                 "--png", str(tmp_path / "s.png"))
    assert res.returncode == 0, res.stderr
    head = (tmp_path / "s.csv").read_text().splitlines()
    assert head[0].startswith("t,q1,q2,q3,l1,l2,l3,dq1") and len(head) == 302
    row = [float(v) for v in head[1].split(",")]
    assert row[:7] == pytest.approx([0, 0, 0, 1.5707963267949, 0.4, 0.25, 0.25])
    assert (tmp_path / "s.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "C loop:" in res.stdout


@pytest.mark.parametrize("args,word", [
    (["--dt", "0"], "--dt"),
    (["--dt", "nan"], "--dt"),
    (["--u", "1,2"], "--u"),
    (["--theta0", "0,0,0,2,0,0"], "--theta0"),
    (["--L", "1,-1,1"], "--L"),
    (["--J", "1,2"], "--J"),
    (["--gravity", "0,x,0"], "--gravity"),
])
def test_simulate_bad_input(tmp_path, args, word):
    res = gen_rp("simulate", "--links", "3", *args, "--csv", str(tmp_path / "s.csv"),
                 "--png", str(tmp_path / "s.png"))
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and word in lines[0], res.stderr
    assert not (tmp_path / "s.csv").exists()


def test_twists_reach_the_c_only_as_parsed_numbers(tmp_path):
    res = gen_rp("--links", "3", "--alpha", " 0.3, pi/2 ,-2*pi/3", "--out", str(tmp_path))
    assert res.returncode == 0, res.stderr
    head = (tmp_path / "rp3.h").read_text()
    assert "twists alpha = (0.3, pi/2, -2*pi/3)" in head
    assert "--alpha 0.3,pi/2,-2*pi/3" in head
    bad = gen_rp("--links", "2", "--alpha", "2*/3,0", "--out", str(tmp_path / "x"))
    assert bad.returncode == 2 and not (tmp_path / "x").exists()


def test_functions_option_emits_only_those(tmp_path):
    res = gen_rp("--links", "3", "--functions", "forward_dynamics,inverse_dynamics", "--out", str(tmp_path), "-q")
    assert res.returncode == 0, res.stderr
    h = (tmp_path / "rp3.h").read_text()
    assert "rp3_forward_dynamics(" in h and "rp3_inverse_dynamics(" in h
    assert "rp3_mass_matrix(" not in h and "rp3_dynamics(" not in h
    res = subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-c", str(tmp_path / "rp3.c"),
                          "-o", str(tmp_path / "rp3.o")], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    bad = gen_rp("--links", "3", "--functions", "forward,rhs", "--out", str(tmp_path / "x"))
    assert bad.returncode == 2 and "unknown function 'forward'" in bad.stderr and not (tmp_path / "x").exists()
