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
