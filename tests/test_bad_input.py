"""Bad input to gen-rp, gen-rp simulate and the Python API: one line, the documented status
(2 bad input, 1 environment failure) or exception, and nothing written or replaced.

The command lines run in-process (gen_rp.cli.main, as the `gen-rp` script calls it) so that
the suite stays quick; the failures that need a fresh interpreter (no C compiler, an
unwritable cache) run as subprocesses. Every case snapshots the whole temporary folder
(names, bytes, modification times, hidden temporary files included) before and after.
"""
import os
import socket
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gen_rp import cli
from gen_rp.description import DescriptionError, Link, Robot
from gen_rp.ffi import load
from gen_rp.options import Options
from gen_rp.params import Params

ROOT = Path(__file__).resolve().parents[1]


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
    special_outputs(tmp_path)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def run_cli(argv):
    try:
        return cli.main(argv)
    except SystemExit as exc:  # argparse's own exits (parser.error, parser.exit)
        return exc.code


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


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
    before = snapshot(place)
    assert run_cli(argv) == status
    out, err = capsys.readouterr()
    line = one_line(err)
    assert line.startswith("gen-rp: error: ") and word in line, line
    assert snapshot(place) == before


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
]


@pytest.mark.parametrize("argv,status,word", SIMULATE,
                         ids=[" ".join((r.values[0] if hasattr(r, "values") else r[0]))[:40] for r in SIMULATE])
def test_simulate_bad_input(place, capsys, argv, status, word):
    files = [] if "--csv" in argv or "--png" in argv else SIM_FILES
    before = snapshot(place)
    assert run_cli(["simulate", *argv, *files]) == status
    out, err = capsys.readouterr()
    line = one_line(err)
    assert line.startswith("gen-rp simulate: error: ") and word in line, line
    assert snapshot(place) == before


def _subprocess(args, env, cwd):
    return subprocess.run([sys.executable, "-m", "gen_rp", *args], capture_output=True, text=True,
                          env=dict(os.environ, **env), cwd=cwd)


@pytest.mark.parametrize("env,word", [
    (dict(GEN_RP_CACHE="/proc/gen-rp-nope"), "GEN_RP_CACHE"),
    (dict(CC="false"), "C compiler"),
    (dict(CC="/nonexistent/cc"), "C compiler"),
], ids=["unwritable-cache", "CC=false", "CC-missing"])
def test_environment_failures_one_line_exit_1(place, env, word):
    """A fresh interpreter and a fresh cache, so that the C really is compiled."""
    env = dict(dict(GEN_RP_CACHE=str(place / "cache")), **env)
    before = {k: v for k, v in snapshot(place).items()}
    res = _subprocess(["simulate", "--links", "2", "--duration", "0.01", *SIM_FILES], env, place)
    assert res.returncode == 1
    line = one_line(res.stderr)
    assert line.startswith("gen-rp simulate: error: ") and word in line, line
    after = snapshot(place)
    assert not (place / "s.csv").exists() and not (place / "s.png").exists()
    assert {k: v for k, v in after.items() if not k.startswith("cache")} == before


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


def test_the_suite_is_large_enough():
    assert len(GEN_RP) + len(FAILED_WRITES) + len(SIMULATE) + 3 + len(API) + 1 + len(PARAMS_RULES) + len(LOADS) >= 60
