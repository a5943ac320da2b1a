"""Bad input, one table per entry point: gen-rp, gen-rp in a fresh interpreter, robot files,
gen-rp simulate, gen-rp compare and the Python API (load, the model's calls, its params,
options, generate, descriptions, twists, prefixes, stops).  Each gives one line, the
documented status (2 bad input, 1 environment failure) or exception, and nothing written or
replaced.

The command lines run in-process (gen_rp.cli.main, as the `gen-rp` script calls it) so that
the suite stays quick; the fresh-interpreter tables and the failures that need one (no C
compiler, an unwritable cache) run as subprocesses.  The in-process cases snapshot the whole
temporary folder (names, bytes, modification times, hidden temporary files included) before
and after.
"""
import math
import os
import socket
import stat
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from conftest import gen_rp, one_line, run_cli
from gen_rp import angles
from gen_rp import ffi
from gen_rp.backends.c.cdef import cdef
from gen_rp.backends.c.sim import generate_sim
from gen_rp.cli import main
from gen_rp.compare.report import BEGIN, END
from gen_rp.derive.methods import deriver
from gen_rp.description import DescriptionError, Link, Robot, parse_angle
from gen_rp.ffi import load
from gen_rp.options import Options, check_prefix
from gen_rp.params import Params
from gen_rp.pipeline import generate
from gen_rp.robot_file import load_robot

ROOT = Path(__file__).resolve().parents[1]
C99_HEADERS = ("assert complex ctype errno fenv float inttypes iso646 limits locale math setjmp "
               "signal stdarg stdbool stddef stdint stdio stdlib string tgmath time wchar wctype").split()


def snapshot(root: Path) -> dict:
    """Every entry: its type, the bytes of a file or the text of a link, its mtime (lstat:
    links are not followed, FIFOs and sockets never opened)."""
    out = {}
    for p in sorted(root.rglob("*")):
        st = os.lstat(p)
        body = (p.read_bytes() if stat.S_ISREG(st.st_mode) else os.readlink(p) if stat.S_ISLNK(st.st_mode)
                else None)
        out[str(p.relative_to(root))] = (stat.S_IFMT(st.st_mode), body, st.st_mtime_ns)
    return out


ROBOT_FILES = {  # the bad numbers of issue 18 item 3, as robot files
    "huge.toml": "[[link]]\nL = 1e300\nmu = 1e300\nJ = 1e300\n",      # --bake wrote inf.0
    "big_J.toml": "[[link]]\nL = 1.0\nmu = 2.0\nJ = 1e300\n",         # --real float: 1e+300F
    "small_J.toml": "[[link]]\nL = 1.0\nmu = 2.0\nJ = 1e-300\n",      # --real float: 1e-300F
    "subnormal.toml": "gravity = [0.0, 1e-310, -9.81]\n[[link]]\nL = 1.0\nmu = 2.0\n",
    "heavy.toml": "[[link]]\nL = 1.0\nmu = 2.0\n[[link]]\nL = 1.0\nmu = 1e20\n",
}

HEAD3 = "run,q1,q2,q3,l1,l2,l3\n"
BATCH_FILES = {  # gen-rp simulate --batch (issue 19): each refused before anything runs
    "b_empty.csv": "",
    "b_head.csv": HEAD3,
    "b_unknown.csv": "run,q1,x1\n1,0,0\n",
    "b_twice.csv": "q1,q1\n0,0\n",
    "b_count.csv": HEAD3 + "a,0,0,0,0.5,0.5,0.5\nb,0,0,0,0.5\n",
    "b_word.csv": "# a comment line\nq1,dq1\nabc,0\n",
    "b_nan.csv": "q1,dq1\n0,nan\n",
    "b_blank.csv": "q1,dq1\n0,\n",
    "b_label.csv": "run,q1\na/b,0\n",
    "b_label2.csv": "run,q1\na,0\na,1\n",
    "b_stops.csv": HEAD3 + "a,0,0,0,1.5,0.5,0.5\n",
    "b_mu.csv": "q1,mu2\n0,2\n0,-1\n",
    "b_L.csv": "q1,L3\n0,0.1\n",
    "b_J.csv": "J1xx,J1xy\n1,2\n",
    "b_heavy.csv": "mu1\n1e300\n",
    "b_g.csv": "gy\n1e-310\n",
    "b_tip.csv": "mt1\n1\n",
    "b_summary.csv": "run,q1\nsummary,0\n",
    "b_bytes.csv": b"q1\n\xff\n",
    "b_ok.csv": "q1\n0\n",
}

def special_outputs(root: Path):
    """Folders whose rp2.c (next to an earlier rp2.h) is a FIFO, a socket, a folder, a link
    loop or a link to /dev/full; and simulate outputs of those kinds."""
    for name in ("fifo", "sock", "dir", "loop", "full"):
        d = root / name
        d.mkdir()
        (d / "rp2.h").write_text("earlier header\n")
    os.mkfifo(root / "fifo" / "rp2.c")
    socket.socket(socket.AF_UNIX).bind(str(root / "sock" / "rp2.c"))  # the node outlives the socket
    (root / "dir" / "rp2.c").mkdir()
    os.symlink("rp2.c", root / "loop" / "rp2.c")
    os.symlink("/dev/full", root / "full" / "rp2.c")
    os.mkfifo(root / "pipe.csv")
    socket.socket(socket.AF_UNIX).bind(str(root / "sock.csv"))
    os.symlink("/dev/full", root / "full.csv")


@pytest.fixture
def place(tmp_path, monkeypatch):
    """A working folder: out/ with an earlier rp2.h and rp2.c, a plain file, an empty folder."""
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "rp2.h").write_text("earlier header\n")
    (tmp_path / "out" / "rp2.c").write_text("earlier source\n")
    (tmp_path / "file.txt").write_text("not a folder\n")
    (tmp_path / "folder").mkdir()
    (tmp_path / "bad.toml").write_text("x = [\n")
    (tmp_path / "math.toml").write_text('name = "math"\n[[link]]\nL = 1.0\nmu = 2.0\n')
    for name, text in ROBOT_FILES.items():
        (tmp_path / name).write_text(text)
    for name, text in BATCH_FILES.items():
        (tmp_path / name).write_bytes(text if isinstance(text, bytes) else text.encode())
    special_outputs(tmp_path)
    monkeypatch.chdir(tmp_path)
    return tmp_path



def refused(place, capsys, argv, status, words, head="gen-rp: error: "):
    """gen-rp argv in-process: the status, one line starting with head and holding every
    word, and the folder as it was."""
    before = snapshot(place)
    assert run_cli(argv) == status
    line = one_line(capsys.readouterr().err)
    assert line.startswith(head) and all(w in line for w in words), line
    assert snapshot(place) == before


# --- gen-rp ------------------------------------------------------------------------------------


LONG_SPACES = "0" + " " * 40000 + "1,0"  # quadratic in the old parser: 29 s

GEN_RP = [  # (argv, exit status, a word of the message)
    ([], 2, "--links"),
    (["--links", "0"], 2, "1..40"),
    (["--links", "41"], 2, "1..40"),
    (["--links", "x"], 2, "whole number"),
    (["--links", "1.5"], 2, "whole number"),
    (["--links", ""], 2, "whole number"),
    (["--links", "-3"], 2, "1..40"),
    (["--links", "2", "--prefix", "2bad"], 2, "C identifier"),
    (["--links", "2", "--prefix", "a;system(1)"], 2, "C identifier"),
    (["--links", "2", "--prefix", ""], 2, "C identifier"),
    (["--links", "2", "--prefix", "a" * 32], 2, "31 characters"),
    (["--links", "2", "--prefix", "int"], 2, "reserved"),
    (["--links", "2", "--prefix", "math"], 2, "<math.h>"),
    (["--links", "2", "--prefix", "STDIO"], 2, "<stdio.h>"),
    (["--links", "2", "--prefix", "complex"], 2, "<complex.h>"),
    (["--links", "2", "--prefix", "unistd"], 2, "<unistd.h>"),
    (["--links", "2", "--real", "half"], 2, "--real"),
    (["--links", "2", "--batch-route", "simd"], 2, "--batch-route"),
    (["--links", "2", "--fd-route", "fast"], 2, "--fd-route"),
    (["--links", "2", "--alpha", "0"], 2, "twists"),
    (["--links", "3", "--alpha", "-pi/2,0"], 2, "twists"),
    (["--links", "2", "--alpha", "0,__import__('os')"], 2, "alpha"),
    (["--links", "2", "--alpha", "1e400,0"], 2, "range of a double"),
    (["--links", "2", "--alpha", "0,-1e400"], 2, "range of a double"),
    (["--links", "2", "--alpha", "1e300/1e-300,0"], 2, "overflows"),
    (["--links", "2", "--alpha", "inf,0"], 2, "alpha"),
    (["--links", "2", "--alpha", "nan,0"], 2, "alpha"),
    (["--links", "2", "--alpha", "pi/0,0"], 2, "divides by zero"),
    (["--links", "2", "--alpha", "1e-40,0"], 2, "below"),
    (["--links", "2", "--alpha", LONG_SPACES], 2, "longer than"),
    (["--links", "2", "--alpha", "0,"], 2, "alpha"),
    (["--links", "2", "--alpha", "2*/3,0"], 2, "alpha"),
    (["--links", "2", "--alpha", "-q"], 2, "expected one argument"),
    (["--links", "2", "--alpha=-q,0"], 2, "alpha"),
    (["--links", "2", "--out", ""], 2, "empty path"),
    (["--links", "2", "--out", "file.txt"], 2, "not a folder"),
    (["--links", "2", "--out", "file.txt/sub"], 1, "cannot write"),
    (["--links", "2", "--out", "/proc/gen-rp-nope"], 1, "cannot write"),
    (["--robot", "nope.toml"], 2, "cannot read"),
    (["--robot", "bad.toml"], 2, "TOML"),
    (["--robot", "folder"], 2, "cannot read"),
    (["--robot", "math.toml"], 2, "<math.h>"),
    (["--links", "2", "--robot", "bad.toml"], 2, "not allowed"),
    (["--links", "2", "--bogus"], 2, "unrecognized"),
    (["--links", "2", "extra"], 2, "unrecognized"),
    # numbers that do not fit the real type (issue 18 item 3): file, link and key named
    (["--robot", "huge.toml", "--bake"], 2, "huge.toml: link 1: mu = 1e+300: the inertia scale"),
    (["--robot", "huge.toml"], 2, "overflows a double"),
    (["--robot", "big_J.toml", "--real", "float"], 2, "big_J.toml: link 1: J xx = 1e+300 overflows a float"),
    (["--robot", "small_J.toml", "--real", "float"], 2, "small_J.toml: link 1: J xx = 1e-300 is below the smallest normal float"),
    (["--robot", "subnormal.toml"], 2, "subnormal.toml: gravity y = 1e-310 is below the smallest normal double"),
    (["--robot", "heavy.toml", "--real", "float", "--bake"], 2, "heavy.toml: link 2: mu = 1e+20"),
    # outputs that are not regular files (issue 18 item 1): refused (2) or a failed write (1)
    (["--links", "2", "--out", "fifo"], 2, "it is a FIFO"),
    (["--links", "2", "--out", "sock"], 2, "it is a socket"),
    (["--links", "2", "--out", "dir"], 2, "it is a folder"),
    (["--links", "2", "--out", "loop"], 2, "a loop of symbolic links"),
]


@pytest.mark.parametrize("argv,status,word", GEN_RP, ids=[" ".join(a)[:40] or "none" for a, _, _ in GEN_RP])
def test_gen_rp_bad_input(place, capsys, argv, status, word):
    if "--out" not in argv and "--robot" not in argv and argv[:1] == ["--links"]:
        argv = argv + ["--out", "out"]  # a folder that holds earlier files
    refused(place, capsys, argv, status, [word])


# A write that fails after the files are staged: nothing under a final name changes, and no
# temporary file is left, but the folder's own mtime moves (a temporary was made there).
FAILED_WRITES = [
    (["--links", "2", "--out", "full"], 1, "cannot write 'full/rp2.c': No space left on device", "full"),
]


@pytest.mark.parametrize("argv,status,word,folder", FAILED_WRITES, ids=[" ".join(r[0]) for r in FAILED_WRITES])
def test_gen_rp_failed_write(place, capsys, argv, status, word, folder):
    before = snapshot(place)
    assert run_cli(argv) == status
    line = one_line(capsys.readouterr().err)
    assert line.startswith("gen-rp: error: ") and word in line, line
    after = snapshot(place)
    assert after[folder][:2] == before[folder][:2]
    assert {k: v for k, v in after.items() if k != folder} == {k: v for k, v in before.items() if k != folder}



FRESH = [  # (argv, a word of the message): gen-rp in a fresh interpreter, exit 2, no --out made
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
]


@pytest.mark.slow
@pytest.mark.parametrize("args,word", FRESH, ids=[" ".join(a)[:40] or "none" for a, _ in FRESH])
def test_gen_rp_bad_input_in_a_fresh_interpreter(tmp_path, args, word):
    res = gen_rp(*args, "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert res.returncode == 2
    assert word in one_line(res.stderr), res.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
@pytest.mark.parametrize("args,word", [(["--bake"], "overflows a double"),
                                       (["--real", "float"], "float")])
def test_numbers_the_real_type_cannot_hold_are_bad_input(tmp_path, args, word):
    """issue 18 item 3, last line of defence: never `inf.0` or `1e+300F` in the C."""
    robot = tmp_path / "big.toml"
    robot.write_text('name = "big"\n[[link]]\njoint = "RP"\nL = 1e300\nmu = 1e300\nJ = 1e300\n')
    res = gen_rp("--robot", str(robot), *args, "--out", str(tmp_path / "out"))
    assert res.returncode == 2 and word in res.stderr and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert "internal error" not in res.stderr and not (tmp_path / "out").exists()


# --- robot files ---------------------------------------------------------------------------------

GOOD = '''name = "arm"
gravity = [0.0, 0.0, -9.81]
[[link]]
L = 1.0
mu = 2.0
'''
BAD_FILES = [
    ("not toml", "name = = 3", "not valid TOML"),
    ("unknown top key", GOOD + "colour = 1\n", "unknown key 'colour'"),
    ("unknown link key", GOOD + "mass = 3\n", "link 1: unknown key 'mass'"),
    ("wrong type", GOOD.replace("L = 1.0", 'L = "long"'), "key 'L' must be a finite number"),
    ("bool", GOOD.replace("mu = 2.0", "mu = true"), "key 'mu' must be a finite number"),
    ("J not symmetric", GOOD + "J = [[1, 2, 0], [0, 1, 0], [0, 0, 1]]\n", "J must be symmetric"),
    ("J not PSD", GOOD + "J = [[1, 0, 0], [0, -1, 0], [0, 0, 1]]\n", "positive semi-definite"),
    ("J wrong shape", GOOD + "J = [1, 2]\n", "key 'J' must be"),
    ("negative mass", GOOD.replace("mu = 2.0", "mu = -2.0"), "must not be negative"),
    ("negative length", GOOD.replace("L = 1.0", "L = -1.0"), "L must be positive"),
    ("negative tip mass", GOOD + "tip_mass = -1\n", "must not be negative"),
    ("keyword name", GOOD.replace('"arm"', '"while"'), "reserved word"),
    ("bad identifier", GOOD.replace('"arm"', '"3arm"'), "not a C identifier"),
    ("no links", 'name = "arm"\n', "at least one link"),
    ("too many links", 'name = "arm"\n' + "[[link]]\nL = 1.0\nmu = 1.0\n" * 41, "at most 40"),
    ("missing L", 'name = "arm"\n[[link]]\nmu = 1.0\n', "missing key 'L'"),
    ("bad joint", GOOD + 'joint = "X"\n', "joint must be one of"),
    ("R without extension", GOOD + 'joint = "R"\n', "needs a finite extension"),
    ("extension beyond L", GOOD + 'joint = "R"\nextension = 2.0\n', "must lie in [0, L"),
    ("P without angle", GOOD + 'joint = "P"\n', "needs its fixed angle"),
    ("angle on RP", GOOD + "angle = 0.3\n", "only for a P joint"),
    ("bad twist", GOOD + 'twist = "import os"\n', "is not a number such as"),
    ("bad stops", GOOD + "extension_stops = [0.5, 0.1]\n", "lower < upper"),
    ("bad gravity", GOOD.replace("[0.0, 0.0, -9.81]", "[0.0, 1.0]"), "gravity' must be 3 finite numbers"),
    # numbers that do not fit the C's double (params.check_numbers): file, link and key
    ("subnormal J", GOOD + "J = 1e-310\n", "link 1: J xx = 1e-310 is below the smallest normal double"),
    ("subnormal tip mass", GOOD + "tip_mass = 4e-320\n", "link 1: tip_mass = 4e-320 is below"),
    ("overflowing inertia", GOOD.replace("mu = 2.0", "mu = 1e200"), "link 1: mu = 1e+200: the inertia scale"),
    ("overflowing torque", GOOD.replace("[0.0, 0.0, -9.81]", "[0.0, 0.0, -1e308]"), "gravity torque scale"),
]


@pytest.mark.parametrize("label,text,message", BAD_FILES, ids=[b[0] for b in BAD_FILES])
def test_bad_robot_files_get_one_line_and_write_nothing(tmp_path, capsys, label, text, message):
    f = tmp_path / "arm.toml"
    f.write_text(text)
    out = tmp_path / "out"
    assert run_cli(["--robot", str(f), "--out", str(out)]) == 2, label
    res = capsys.readouterr()
    assert res.err.count("\n") == 1 and message in res.err and str(f) in res.err, res.err
    assert res.out == "" and not out.exists()


def test_missing_robot_file(tmp_path):
    with pytest.raises(DescriptionError, match="cannot read"):
        load_robot(tmp_path / "nope.toml")


# --- gen-rp simulate -----------------------------------------------------------------------------


SIM_FILES = ["--csv", "s.csv", "--png", "s.png"]
SIMULATE = [
    (["--links", "0"], 2, "--links"),
    (["--links", "x"], 2, "--links"),
    (["--links", "-2"], 2, "--links"),
    (["--links", "41"], 2, "--links"),
    (["--dt", "0"], 2, "--dt"),
    (["--dt", "nan"], 2, "--dt"),
    (["--dt", "-1e-3"], 2, "--dt"),
    (["--dt=-1e-3"], 2, "--dt"),
    (["--dt", "4"], 2, "longer than --duration"),
    (["--dt", "1e-300"], 2, "steps"),
    (["--duration", "0"], 2, "--duration"),
    (["--duration", "inf"], 2, "--duration"),
    (["--duration", "-1"], 2, "--duration"),
    (["--u", "1,2"], 2, "--u"),
    (["--u", "nan"], 2, "finite"),
    (["--u", "-1e400"], 2, "finite"),
    (["--u", ""], 2, "numbers"),
    (["--u", "1,,2"], 2, "numbers"),
    (["--theta0", "0,0,0,2,0,0"], 2, "--theta0"),
    (["--theta0", "-0.5,0,0,0.5,0.5"], 2, "--theta0"),
    (["--dtheta0", "1,-2"], 2, "--dtheta0"),
    (["--L", "1,-1,1"], 2, "--L"),
    (["--L", "0"], 2, "--L"),
    (["--mu", "-2"], 2, "--mu"),
    (["--J", "1,2"], 2, "--J"),
    (["--J", "-1"], 2, "--J"),
    (["--J", "1,2,3,4,5,6"], 2, "semi-definite"),
    (["--gravity", "0,x,0"], 2, "--gravity"),
    (["--gravity", "1,-2"], 2, "--gravity"),
    (["--method", "euler"], 2, "--method"),
    (["--real", "half"], 2, "--real"),
    (["--csv", ""], 2, "empty path"),
    (["--csv", "folder"], 2, "folder"),
    (["--png", "folder"], 2, "folder"),
    (["--csv", "same.out", "--png", "same.out"], 2, "same file"),
    (["--bogus"], 2, "unrecognized"),
    (["--links", "1", "--duration", "0.01", "--csv", "file.txt/x.csv"], 2, "cannot write there"),  # checked before the run
    # issue 18 items 1, 3, 5: params.check_params and files.check_output in simulate
    (["--mu", "1e300"], 2, "--mu (link 1) = 1e+300: the inertia scale"),
    (["--mu", "1e20", "--real", "float"], 2, "overflows a float"),
    (["--gravity", "0,1e-310,0"], 2, "--gravity (entry y) = 1e-310"),
    (["--robot", "heavy.toml", "--real", "float"], 2, "heavy.toml: link 2: mu = 1e+20"),
    (["--csv", "pipe.csv", "--links", "1", "--duration", "0.01", "--no-plot"], 2, "it is a FIFO"),
    (["--csv", "sock.csv", "--links", "1", "--duration", "0.01", "--no-plot"], 2, "it is a socket"),
    (["--csv", "full.csv", "--links", "1", "--duration", "0.01", "--no-plot"], 1, "No space left on device"),
    (["--robot", str(ROOT / "examples" / "spatial.toml"), "--L", "0.3"], 2, "extension_stops"),  # l1 to 0.7 > L
    (["--links", "2", "--mu", "-1,2"], 2, "--mu: link 1"),
    (["--links", "2", "--L", "1,0"], 2, "--L: link 2"),
    # issue 16: --animate
    (["--animate", "a.avi"], 2, "--animate a.avi: the file must end in .gif or .mp4"),
    (["--animate", "a.gif", "--fps", "0"], 2, "--fps must be"),
    (["--animate", "s.png"], 2, "must end in .gif or .mp4"),
    (["--animate", "a.gif", "--csv", "a.gif", "--png", "s.png"], 2, "--csv and --animate name the same file"),
    # issue 19: --batch FILE.csv, one line naming the file, the line and the column
    (["--batch", "nope.csv", "--csv", "b.csv"], 2, "--batch nope.csv: cannot read it"),
    (["--batch", "b_empty.csv", "--csv", "b.csv"], 2, "b_empty.csv: empty"),
    (["--batch", "b_head.csv", "--csv", "b.csv"], 2, "b_head.csv: no runs"),
    (["--batch", "b_unknown.csv", "--csv", "b.csv"], 2, "b_unknown.csv: line 1 (the header), column 3: unknown name 'x1'"),
    (["--batch", "b_twice.csv", "--csv", "b.csv"], 2, "column 2: 'q1' again"),
    (["--batch", "b_count.csv", "--csv", "b.csv"], 2, "b_count.csv: line 3: 5 values, the header names 7"),
    (["--batch", "b_word.csv", "--csv", "b.csv"], 2, "b_word.csv: line 3, column q1: 'abc' is not a number"),
    (["--batch", "b_nan.csv", "--csv", "b.csv"], 2, "b_nan.csv: line 2, column dq1: must be a finite number"),
    (["--batch", "b_blank.csv", "--csv", "b.csv"], 2, "b_blank.csv: line 2, column dq1: empty"),
    (["--batch", "b_label.csv", "--csv", "b.csv"], 2, "line 2, column run: 'a/b' is not a run label"),
    (["--batch", "b_label2.csv", "--csv", "b.csv"], 2, "line 3, column run: 'a' again"),
    (["--batch", "b_stops.csv", "--csv", "b.csv"], 2, "b_stops.csv: line 2, column l1: 1.5 outside its stops [0, 1]"),
    (["--batch", "b_mu.csv", "--csv", "b.csv"], 2, "b_mu.csv: line 3, column mu2 must not be negative"),
    (["--batch", "b_L.csv", "--csv", "b.csv"], 2, "line 2, column l3: 0.25 (the command's) outside its stops [0, 0.1]"),
    (["--batch", "b_J.csv", "--csv", "b.csv"], 2, "line 2, column J1xx..J1zz must be positive semi-definite"),
    (["--batch", "b_heavy.csv", "--csv", "b.csv"], 2, "b_heavy.csv: line 2, column mu1 = 1e+300: the inertia scale"),
    (["--batch", "b_g.csv", "--csv", "b.csv"], 2, "b_g.csv: line 2, column gy = 1e-310 is below the smallest normal"),
    (["--batch", "b_tip.csv", "--csv", "b.csv"], 2, "unknown name 'mt1' (a tip mass needs a robot with payloads)"),
    (["--batch", "b_summary.csv", "--csv", "b.csv", "--split"], 2, "--split (run summary) and --summary name the same file"),
    (["--batch", "b_bytes.csv", "--csv", "b.csv"], 2, "b_bytes.csv: not UTF-8 text"),
    (["--batch", "b_word.csv", "--csv", "b.csv", "--png", "s.png"], 2, "--png is not for --batch"),
    (["--batch", "b_word.csv", "--csv", "b.csv", "--animate", "a.gif"], 2, "--animate is not for --batch"),
    (["--split", "--csv", "b.csv"], 2, "--split and --summary are for --batch"),
    (["--batch", "b_ok.csv", "--csv", "file.txt/x.csv"], 2, "--csv file.txt/x.csv: cannot write there"),
    (["--batch", "b_ok.csv", "--csv", "b.csv", "--summary", "b.csv"], 2, "--csv and --summary name the same file"),
    (["--batch", "b_ok.csv", "--csv", "b.csv", "--summary", "pipe.csv"], 2, "--summary cannot write 'pipe.csv': it is a FIFO"),
]


@pytest.mark.parametrize("argv,status,word", SIMULATE,
                         ids=[" ".join((r.values[0] if hasattr(r, "values") else r[0]))[:40] for r in SIMULATE])
def test_simulate_bad_input(place, capsys, argv, status, word):
    files = [] if "--csv" in argv or "--png" in argv else SIM_FILES
    refused(place, capsys, ["simulate", *argv, *files], status, [word], "gen-rp simulate: error: ")


SIMULATE_FRESH = [  # (argv, exit status, words): a fresh interpreter, an earlier s.csv and s.png kept
    (["--links", "3", "--dt", "0"], 2, ["--dt"]),
    (["--links", "3", "--dt", "nan"], 2, ["--dt"]),
    (["--links", "3", "--u", "1,2"], 2, ["--u"]),
    (["--links", "3", "--theta0", "0,0,0,2,0,0"], 2, ["--theta0"]),
    (["--links", "3", "--L", "1,-1,1"], 2, ["--L"]),
    (["--links", "3", "--J", "1,2"], 2, ["--J"]),
    (["--links", "3", "--gravity", "0,x,0"], 2, ["--gravity"]),
    (["--dt", "4"], 2, ["--dt", "longer than --duration"]),                  # was an IndexError
    (["--duration", "1e-9"], 2, ["--dt", "longer than --duration"]),         # zero steps
    (["--dt", "2", "--duration", "1.5"], 2, ["longer than --duration"]),     # said "simulated 2 s"
    (["--duration", "1e9"], 2, ["1000000 steps"]),                           # planned 1e12 steps
    (["--duration", "-1"], 2, ["--duration"]),
    (["--dt", "inf"], 2, ["--dt"]),
    (["--J", "1,0,0,-1,0,1"], 2, ["--J", "positive semi-definite"]),
    (["--J", "-0.1"], 2, ["--J", "positive semi-definite"]),
    (["--csv", "s.csv", "--png", "s.csv/x.png"], 2, ["--png", "cannot write"]),  # refused before the run
    # spatial.toml has extension_stops [0.1, 0.7] on link 1: --L 0.3 would let l1 reach 0.7
    (["--robot", str(ROOT / "examples" / "spatial.toml"), "--L", "0.3", "--duration", "0.01"], 2,
     ["link 1: extension_stops", "L = 0.3", "--L"]),
    # /proc takes no new folder, even for root: the environment's failure, 1
    (["--duration", "0.01", "--csv", "/proc/gen-rp-nope/s.csv", "--no-plot"], 1,
     ["gen-rp simulate: error:", "/proc/gen-rp-nope"]),
]


@pytest.fixture
def earlier(tmp_path):
    """An earlier run's s.csv and s.png, which a bad run must leave as they are."""
    (tmp_path / "s.csv").write_bytes(b"old csv\n")
    (tmp_path / "s.png").write_bytes(b"old png\n")
    return tmp_path


def simulate_fresh(place, args, status, words):
    files = [] if "--csv" in args else SIM_FILES
    before = snapshot(place)
    res = gen_rp("simulate", *args, *files, cwd=place)
    assert res.returncode == status
    line = one_line(res.stderr)
    assert all(w in line for w in words), line
    assert snapshot(place) == before


@pytest.mark.slow
@pytest.mark.parametrize("args,status,words", SIMULATE_FRESH,
                         ids=[" ".join(a)[-40:] for a, _, _ in SIMULATE_FRESH])
def test_simulate_bad_input_in_a_fresh_interpreter(earlier, args, status, words):
    simulate_fresh(earlier, args, status, words)


@pytest.mark.slow
@pytest.mark.parametrize("link,key", [
    ("extension_stops = [2.0, 3.0]", "extension_stops"),
    ("extension_stops = [0.0, inf]", "extension_stops"),
    ("extension_stops = [-inf, 0.5]", "extension_stops"),
    ("angle_stops = [nan, 1.0]", "angle_stops"),
    ('joint = "R"\nextension = 0.3\nextension_stops = [0.1, 0.5]', "extension_stops"),
    ('joint = "P"\nangle = 0.3\nangle_stops = [0.1, 0.5]', "angle_stops"),
])
def test_robot_file_stops_that_disagree_with_the_model_exit_2(earlier, tmp_path_factory, link, key):
    robot = tmp_path_factory.mktemp("robot") / "stops.toml"
    robot.write_text(f'name = "stops1"\n[[link]]\nL = 1.0\nmu = 2.0\n{link}\n')
    simulate_fresh(earlier, ["--robot", str(robot), "--duration", "0.01"], 2, [key, "link 1"])

@pytest.mark.slow
@pytest.mark.parametrize("env,word", [
    (dict(GEN_RP_CACHE="/proc/gen-rp-nope"), "GEN_RP_CACHE"),
    (dict(CC="false"), "C compiler"),
    (dict(CC="/nonexistent/cc"), "C compiler"),
], ids=["unwritable-cache", "CC=false", "CC-missing"])
def test_environment_failures_one_line_exit_1(place, env, word):
    """A fresh interpreter and a fresh cache, so that the C really is compiled."""
    env = dict(dict(GEN_RP_CACHE=str(place / "cache")), **env)
    before = {k: v for k, v in snapshot(place).items()}
    res = gen_rp("simulate", "--links", "2", "--duration", "0.01", *SIM_FILES, env=dict(os.environ, **env),
                 cwd=place, module="gen_rp")
    assert res.returncode == 1
    line = one_line(res.stderr)
    assert line.startswith("gen-rp simulate: error: ") and word in line, line
    after = snapshot(place)
    assert not (place / "s.csv").exists() and not (place / "s.png").exists()
    assert {k: v for k, v in after.items() if not k.startswith("cache")} == before


# --- gen-rp compare ------------------------------------------------------------------------------

@pytest.mark.parametrize("args,word", [
    (["--links", "0..2"], "--links"),
    (["--links", "3..1"], "--links"),
    (["--links", "x"], "--links"),
    (["--links", "1..99"], "--links"),
    ([], "--links"),
    (["--links", "2", "--budget", "-1"], "--budget"),
    (["--links", "2", "--budget", "nan"], "--budget"),
    (["--links", "2", "--methods", "newton"], "--methods"),
    (["--links", "2", "--twist", "__import__('os')"], "--twist"),
    (["--links", "2", "--states", "0"], "--states"),
])
def test_compare_bad_input_one_line_exit_2_nothing_written(tmp_path, capsys, args, word):
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exc:
        main(["compare", *args, "--out", str(out)])
    assert exc.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and word in lines[0], lines
    assert not out.exists()


@pytest.mark.parametrize("page,word", [
    (None, "does not exist"),
    ("no markers here\n", BEGIN),
    (f"{END}\nx\n{BEGIN}\n", BEGIN),
    (f"{BEGIN}\n{END}\n{BEGIN}\n{END}\n", BEGIN),
    (f"{BEGIN}\nno end\n", END),
])
def test_markdown_without_one_block_exit_2_nothing_written(tmp_path, capsys, page, word):
    md, out = tmp_path / "page.md", tmp_path / "out"
    if page is not None:
        md.write_text(page)
    with pytest.raises(SystemExit) as exc:
        main(["compare", "--links", "1", "--out", str(out), "--markdown", str(md)])
    assert exc.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "--markdown" in lines[0] and word in lines[0], lines
    assert not out.exists() and (page is None or md.read_text() == page)


def test_out_naming_a_file_exit_2_like_gen_rp(tmp_path, capsys):
    """Issue 18 item 7: the same mistake as `gen-rp --out FILE`, the same status, one line."""
    target = tmp_path / "a-file"
    target.write_text("kept\n")
    codes = []
    for args in (["compare", "--links", "1"], ["--links", "1"]):
        with pytest.raises(SystemExit) as exc:
            main([*args, "--out", str(target)])
        codes.append(exc.value.code)
        lines = capsys.readouterr().err.strip().splitlines()
        assert len(lines) == 1 and "--out" in lines[0] and "not a folder" in lines[0], lines
    assert codes == [2, 2] and target.read_text() == "kept\n"


# --- the Python API ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def model():
    return load(3, Options(sim=True))


THETA = np.array([0.1, 0.2, 0.3, 0.4, 0.25, 0.25])
Z, ONE = np.zeros(6), np.ones(6)


def _params(**change):
    p = Params.seed(3)
    for k, v in change.items():
        setattr(p, k, v)
    return p


API = [  # (call on the model, words of the ValueError)
    (lambda m: m.mass_matrix(np.zeros(2)), ["theta", "(2,)", "(6,)"]),
    (lambda m: m.mass_matrix(np.arange(12.0)[:5]), ["theta", "(5,)"]),
    (lambda m: m.mass_matrix(np.zeros((2, 3, 6))), ["theta", "(2, 3, 6)"]),
    (lambda m: m.mass_matrix(np.zeros((2, 5))), ["theta", "(2, 5)", "(B, 6)"]),
    (lambda m: m.mass_matrix(5.0), ["theta", "()"]),
    (lambda m: m.mass_matrix(np.zeros(6, complex)), ["theta", "complex128"]),
    (lambda m: m.mass_matrix(np.zeros(6, bool)), ["theta", "bool"]),
    (lambda m: m.mass_matrix(np.zeros(6, object)), ["theta", "object"]),
    (lambda m: m.mass_matrix(["a"] * 6), ["theta", "dtype"]),
    (lambda m: m.rhs(THETA, np.zeros(5), ONE), ["dtheta", "(5,)", "(6,)"]),
    (lambda m: m.rhs(np.zeros((2, 6)), Z, np.ones((2, 6))), ["dtheta", "(6,)", "(2, 6)"]),
    (lambda m: m.rhs(THETA, Z, [[1, 2], [3]]), ["u", "not an array"]),
    (lambda m: m.dynamics(THETA, Z, None), ["u", "missing"]),
    (lambda m: m.dynamics(THETA, Z, np.ones(7)), ["u", "(7,)"]),
    (lambda m: m.forward_dynamics(np.full(6, 0.3), Z, ONE, out=np.zeros(2)), ["out", "(2,)", "(6,)"]),
    (lambda m: m.forward_dynamics(THETA, Z, ONE, out=np.zeros(6, np.float32)), ["out", "float32"]),
    (lambda m: m.forward_dynamics(THETA, Z, ONE, out=[0.0] * 6), ["out", "numpy array"]),
    (lambda m: m.forward_dynamics(THETA, Z, ONE, out=np.zeros((2, 6))), ["out", "(2, 6)"]),
    (lambda m: m.forward_dynamics(THETA, Z, ONE, out=np.broadcast_to(0.0, (6,))), ["out", "read-only"]),
    (lambda m: m.forward_dynamics(THETA, np.zeros(12)[::3], ONE), ["dtheta", "(4,)"]),
    (lambda m: m.inverse_dynamics(THETA, Z, np.zeros(4)), ["ddtheta", "(4,)", "(6,)"]),
    (lambda m: m.inverse_dynamics(THETA, Z, ONE, out=np.zeros(3)), ["out", "(3,)"]),
    (lambda m: m.forward_dynamics_ldlt(THETA, Z, ONE, out=np.zeros(6, np.int64)), ["out", "int64"]),
    (lambda m: m.forward_dynamics_ldlt(np.zeros(7), Z, ONE), ["theta", "(7,)"]),
    (lambda m: m.simulate(np.zeros(11), ONE, 1e-3, 5), ["x", "(11,)", "(12,)"]),
    (lambda m: m.simulate(np.zeros(12), np.ones(5), 1e-3, 5), ["u", "(5,)", "(6,) or one value"]),
    (lambda m: m.simulate(np.zeros(12), ONE, 1e-3, 5, lock=[0, 0, 0]), ["lock", "(3,)", "(6,)"]),
    (lambda m: m.simulate(np.zeros(12), ONE, 1e-3, 5, lock=[0, 0, 0, 0, 0, 2 ** 40]), ["lock", "integers"]),
    (lambda m: m.simulate(np.zeros(12), ONE, 1e-3, 5, lock=[0.5] + [0] * 5), ["lock", "integers"]),
    (lambda m: m.simulate(np.zeros(12), ONE, 1e-3, 5, lower=np.zeros(3)), ["lower", "(3,)", "(6,)"]),
    (lambda m: m.simulate(np.zeros(12), ONE, 1e-3, 5, upper="x"), ["upper", "dtype"]),
    (lambda m: m.simulate(np.zeros(12), ONE, 1e-3, "5"), ["steps", "'5'"]),
    (lambda m: m.simulate(np.zeros(12), ONE, 1e-3, 1.5), ["steps", "1.5"]),
    (lambda m: m.simulate(np.zeros(12), ONE, 1e-3, 2 ** 70), ["steps", "C long"]),
    (lambda m: m.simulate(np.zeros(12), ONE, "1e-3", 5), ["dt", "'1e-3'"]),
    (lambda m: m.simulate(np.zeros(12), ONE, None, 5), ["dt", "None"]),
    (lambda m: m.simulate(np.zeros(12), ONE, True, 5), ["dt", "True"]),
    (lambda m: setattr(m, "params", _params(L=np.ones(2))), ["L", "(2,)", "(3,)"]),
    (lambda m: setattr(m, "params", _params(J=np.eye(3))), ["J", "(3, 3)", "(3, 3, 3)"]),
    (lambda m: setattr(m, "params", _params(gravity=np.zeros(3, complex))), ["gravity", "complex"]),
    (lambda m: setattr(m, "params", object()), ["gravity", "missing"]),

    # the kinematic functions (issue 16): shapes and dtypes of theta, dtheta and out
    (lambda m: m.tip_pose(np.zeros(7)), ["theta", "(7,)"]),
    (lambda m: m.tip_jacobian(np.zeros((2, 6, 1))), ["theta"]),
    (lambda m: m.gravity(np.zeros(6, complex)), ["theta", "complex"]),
    (lambda m: m.frame_origins([[0.0] * 6, [0.0]]), ["theta", "not an array of numbers"]),
    (lambda m: m.tip_bias(np.zeros(6), np.zeros((1, 6))), ["dtheta"]),
    (lambda m: m.energy(np.zeros(6), None), ["dtheta"]),
    (lambda m: m.gravity(np.zeros(6), out=np.zeros(7)), ["out", "(7,)"]),
    (lambda m: m.gravity(np.zeros(6), out=np.zeros(6, np.float32)), ["out", "float32"]),
    (lambda m: m.gravity(np.zeros(6), out=np.zeros(6).tolist()), ["out"]),
    (lambda m: m.tip_pose(np.zeros(6), out=np.zeros(3)), ["out"]),
    (lambda m: m.tip_pose(np.zeros(6), out=(np.zeros(3),)), ["out"]),
    (lambda m: m.tip_pose(np.zeros((2, 6)), out=(np.zeros((2, 3)), np.zeros((3, 3)))), ["out"]),
    (lambda m: m.energy(np.zeros(6), np.zeros(6), out=(np.zeros(()), np.zeros(1))), ["out"]),
    (lambda m: m.tip_pose_jacobian(np.zeros(5)), ["theta", "(5,)"]),
    (lambda m: m.tip_pose_jacobian(np.zeros(6), out=(np.zeros(3), np.zeros((3, 3)))), ["out", "3 arrays"]),
    (lambda m: m.tip_pose_jacobian(np.zeros(6), out=(np.zeros(3), np.zeros((3, 3)), np.zeros((6, 5)))),
     ["out[2]", "(6, 5)", "(6, 6)"]),
]


@pytest.mark.parametrize("call,words", API, ids=[f"api{k}" for k in range(len(API))])
def test_api_bad_input(model, call, words):
    """ValueError naming the argument and the shapes; no array and no parameter changed."""
    x = np.arange(12.0) / 10
    keep = (x.copy(), model.params, THETA.copy())
    with pytest.raises(ValueError) as info:
        call(model)
    message = str(info.value)
    assert "\n" not in message and all(w in message for w in words), message
    assert np.array_equal(THETA, keep[2]) and np.array_equal(x, keep[0])
    after = model.params
    for name in ("L", "mu", "J", "gravity"):
        assert np.array_equal(getattr(after, name), getattr(keep[1], name)), name


def test_api_out_untouched_when_refused(model):
    out = np.full(2, 7.0)
    with pytest.raises(ValueError):
        model.forward_dynamics(np.full(6, 0.3), Z, ONE, out=out)
    assert (out == 7.0).all()


def test_a_bad_out_writes_nothing(model):
    N = model.N
    keep = np.full((2, 3), 7.0)
    with pytest.raises(ValueError, match=r"out\[1\] has shape"):
        model.tip_pose(np.zeros((2, N)), out=(keep, np.zeros((3, 3))))
    assert (keep == 7).all()
    frozen = np.zeros(N)
    frozen.flags.writeable = False
    with pytest.raises(ValueError, match="read-only"):
        model.gravity(np.zeros(N), out=frozen)


def test_params_of_the_wrong_shape_leave_the_struct_alone(model):
    p = Params.seed(3)
    p.L = np.array([1.0, 2.0, 3.0, 4.0])  # one too many: once silently cut to 3
    before = model.params.L.copy()
    with pytest.raises(ValueError, match=r"L has shape \(4,\); expected \(3,\)"):
        model.params = p
    np.testing.assert_array_equal(model.params.L, before)


PARAMS_RULES = [  # the API refuses what a robot file and an option refuse (params.check_params)
    (dict(mu=np.array([2.0, -2.0, 2.0])), ["params.mu[1]", "must not be negative"]),
    (dict(L=np.array([0.0, 1.0, 1.0])), ["params.L[0]", "must be positive"]),
    (dict(tip_mass=np.array([0.0, 0.0, -1.0])), []),  # no tip_mass in rp3's P_params: not read
    (dict(J=np.array([[[1e-3, 1e-4, 0], [0, 1e-3, 0], [0, 0, 1e-3]]] * 3)), ["params.J[0]", "symmetric"]),
    (dict(J=np.array([np.diag([1e-3, -1e-3, 1e-3])] * 3)), ["params.J[0]", "positive semi-definite"]),
    (dict(mu=np.full(3, 1e300)), ["params.mu", "inertia scale", "overflows a double"]),
]


@pytest.mark.parametrize("change,words", PARAMS_RULES,
                         ids=[f"params{k}" for k in range(len(PARAMS_RULES))])
def test_api_params_follow_the_one_validation(change, words):
    """A ValueError (DescriptionError) naming the field, nothing copied; a field the robot's
    P_params does not have is not judged."""
    model = load(3)
    keep = model.params
    if not words:
        model.params = _params(**change)
        return
    with pytest.raises(ValueError) as info:
        model.params = _params(**change)
    message = str(info.value)
    assert "\n" not in message and all(w in message for w in words), message
    for name in ("L", "mu", "J", "gravity"):
        assert np.array_equal(getattr(model.params, name), getattr(keep, name)), name


LOADS = [
    (lambda d: load(0), DescriptionError, "1..40"),
    (lambda d: load(3, Options(prefix="math")), ValueError, "<math.h>"),
    (lambda d: load(Robot(3, ("1e400", 0, 0))), DescriptionError, "range of a double"),
    (lambda d: load(3, Options(real="half")), ValueError, "half"),
    (lambda d: load(2, Options(prefix="rp3"), out_dir=ROOT / "generated" / "rp3"), ValueError, "3 links"),
    (lambda d: load(3, Options(real="float"), out_dir=ROOT / "generated" / "rp3"), ValueError, "double"),
    (lambda d: load(3, out_dir=d), ValueError, "holds no rp3.h"),
    # one way in: (robot, options); a loose keyword is refused, never ignored (issue 18 item 7)
    (lambda d: load(3, alpha=(0.3, 0.0, 0.0)), TypeError, "alpha"),
    (lambda d: load(3, real="float"), TypeError, "real"),
    (lambda d: load(3, "float"), TypeError, "options must be an options.Options"),
    (lambda d: load("3"), TypeError, "number of links"),
    (lambda d: load(Robot(links=[Link(), Link(mu=1e20)], name="heavy"), Options(real="float")), DescriptionError,
     "robot heavy: link 2: mu = 1e+20: the inertia scale"),
    (lambda d: load(Robot(links=[Link(J=1e-39)], name="tiny"), Options(real="float")), DescriptionError,
     "robot tiny: link 1: J xx = 1e-39 is below the smallest normal float"),
]


@pytest.mark.parametrize("call,error,word", LOADS, ids=[f"load{k}" for k in range(len(LOADS))])
def test_load_bad_input(tmp_path, call, error, word):
    before = snapshot(tmp_path)
    with pytest.raises(error) as info:
        call(tmp_path)
    assert word in str(info.value) and "\n" not in str(info.value), str(info.value)
    assert snapshot(tmp_path) == before


# --- options, generate, cdef, build, load: one way in, (robot, options) ---------------------

@pytest.mark.parametrize("call,error,word", [
    (lambda: generate(Robot(2), prefix="arm"), TypeError, "prefix"),
    (lambda: generate(Robot(2), real="float"), TypeError, "real"),
    (lambda: generate(Robot(2), "float"), TypeError, "options must be an options.Options"),
    (lambda: generate(2), TypeError, "robot must be a description.Robot"),
    (lambda: cdef(Robot(2), "rp2"), TypeError, "options must be"),
    (lambda: ffi.build(ROOT / "generated" / "rp2", Robot(2), "rp2"), TypeError, "options must be"),
    (lambda: ffi.load(2, sim=True), TypeError, "sim"),
    (lambda: ffi.load(2, Options(), directory=ROOT), TypeError, "directory"),
])
def test_loose_arguments_are_refused(call, error, word):
    with pytest.raises(error, match=word):
        call()


@pytest.mark.parametrize("kwargs,word", [
    (dict(prefix="math"), "<math.h>"), (dict(prefix="int"), "reserved"), (dict(prefix="3arm"), "C identifier"),
    (dict(prefix=3), "prefix must be a string"), (dict(real="half"), "half"),
    (dict(functions=("rhs", "jacobian")), "unknown function"), (dict(functions="rhs"), "tuple of names"),
    (dict(functions=()), "empty"), (dict(functions=None), "tuple of names"),
    (dict(bake="yes"), "bake must be True or False"), (dict(sim=1), "sim must be True or False"),
    (dict(command=["gen-rp"]), "command must be a string"),
])
def test_options_validation(kwargs, word):
    with pytest.raises(ValueError, match=word) as info:
        Options(**kwargs)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("stem", C99_HEADERS)
def test_prefixes_that_shadow_a_c99_header_are_refused(stem):
    for prefix in (stem, stem.upper(), stem.capitalize()):  # case-insensitive file systems too
        with pytest.raises(ValueError, match="shadows the standard header|reserved word"):
            check_prefix(prefix)
    check_prefix(stem + "_arm")


def test_unknown_method():
    with pytest.raises(ValueError, match="method must be one of"):
        deriver("newton")


# --- descriptions and twists -----------------------------------------------------------------

@pytest.mark.parametrize("bad", [0, -1, 41, 2.5, "3", True])
def test_bad_link_count(bad):
    with pytest.raises(DescriptionError):
        Robot(bad)


def test_bad_twist():
    with pytest.raises(DescriptionError):
        Robot(2, (0, "x"))
    with pytest.raises(DescriptionError):
        Robot(2, (0,))


def test_twist_overflow_is_refused_as_inf_is():
    for text in ("1e400", "-1e400", "1e300/1e-300", "1e999999999*pi"):
        with pytest.raises(DescriptionError, match="double"):
            parse_angle(text)
    with pytest.raises(DescriptionError):
        Robot(1, (sp.Float("1e400"),))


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


# --- stops: by the description, or stops.check_stops (the model's rules) ----------------------

@pytest.mark.parametrize("lower,upper,word", [
    ([None, 0.0], [None, 0.0], "lower < upper"),
    ([None, 0.0], [None, math.nan], "None for no stop"),
    ([None, 0.0], [None, -math.inf], "None for no stop"),
    ([math.inf, 0.0], [None, 1.0], "None for no stop"),
    ([None], [None], "need 2"),
])
def test_generate_sim_refuses_bad_stops(lower, upper, word):
    with pytest.raises(ValueError, match=word):
        generate_sim(Robot(1), Options(), lower=lower, upper=upper)


BAD_LINK_STOPS = [  # (fields of one link, L = 1; the key the message must name)
    (dict(extension_stops=(2.0, 3.0)), "extension_stops"),        # simulated with l in [2, 3]
    (dict(extension_stops=(0.0, math.inf)), "extension_stops"),   # started at l = inf
    (dict(extension_stops=(-math.inf, 0.5)), "extension_stops"),  # a numpy warning, then --theta0
    (dict(extension_stops=(-0.1, 0.5)), "extension_stops"),
    (dict(extension_stops=(0.2, 1.5)), "extension_stops"),
    (dict(angle_stops=(math.inf, math.inf)), "angle_stops"),
    (dict(angle_stops=(math.nan, 1.0)), "angle_stops"),
    (dict(joint="R", extension=0.3, extension_stops=(0.1, 0.5)), "extension_stops"),  # fixed l
    (dict(joint="P", angle=0.3, angle_stops=(0.1, 0.5)), "angle_stops"),              # fixed q
]


def _one_link(fields):
    """A robot of one link (L = 1) with these fields, or the DescriptionError of the link."""
    from gen_rp.description import DescriptionError

    try:
        return Robot(links=[Link(**dict(dict(L=1.0, mu=2.0), **fields))], name="stop1")
    except DescriptionError as exc:
        return exc


@pytest.mark.parametrize("fields,key", BAD_LINK_STOPS, ids=[str(f) for f, _ in BAD_LINK_STOPS])
def test_bad_stops_of_a_link_are_refused_naming_the_key(fields, key):
    """By the description (a NaN, lower >= upper) or by stops.check_stops (the model's
    rules), in generate_sim and in simulate.run alike."""
    from gen_rp.description import DescriptionError
    from gen_rp.simulate import run
    from gen_rp.stops import check_stops

    robot = _one_link(fields)
    if isinstance(robot, DescriptionError):
        assert key in str(robot)
        return
    for refuse in (lambda: check_stops(robot), lambda: generate_sim(robot, Options()),
                   lambda: run(robot, np.zeros(2 * robot.ndof), 0.0, 1e-3, 0.01)):
        with pytest.raises(DescriptionError, match=key):
            refuse()


@pytest.mark.parametrize("k,lo,hi,word", [
    (1, 0.0, 1.5, "within [0, L = 1]"), (1, -0.1, 0.5, "within [0, L = 1]"),
    (1, 0.0, math.inf, "finite"), (1, -math.inf, 0.5, "finite"),
    (0, math.inf, math.inf, "angle stop"), (0, -1.0, -math.inf, "angle stop"),
    (0, math.nan, 1.0, "not a number"), (1, 0.5, 0.5, "lower < upper"),
])
def test_bad_stops_given_per_coordinate_are_refused(k, lo, hi, word):
    """lower / upper of the Python API (simulate.run, stops.check_stops): the message names
    the coordinate and its index."""
    from gen_rp.description import DescriptionError
    from gen_rp.simulate import run
    from gen_rp.stops import check_stops

    robot = Robot(1)
    lower, upper = np.array([-np.inf, 0.0]), np.array([np.inf, 1.0])
    lower[k], upper[k] = lo, hi
    name = robot.coords[k].name
    with pytest.raises(DescriptionError, match=rf"{name} \(lower\[{k}\]") as exc:
        check_stops(robot, lower, upper)
    assert word in str(exc.value)
    with pytest.raises(DescriptionError, match=name):
        run(robot, np.array([0.0, 0.5, 0.0, 0.0]), 0.0, 1e-3, 0.01, lower=lower, upper=upper)


def test_the_suite_is_large_enough():
    assert len(GEN_RP) + len(FAILED_WRITES) + len(SIMULATE) + 3 + len(API) + 1 + len(PARAMS_RULES) + len(LOADS) >= 60
