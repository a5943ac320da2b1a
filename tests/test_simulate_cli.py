"""gen-rp simulate on bad runs: one line, the right exit status, nothing replaced; and the
outputs of good ones (the time grid, the stops following --L)."""
import subprocess
import sys

import numpy as np
import pytest

from gen_rp import simulate

OLD_CSV, OLD_PNG = b"old csv\n", b"old png\n"


def _sim(*args):
    return subprocess.run([sys.executable, "-m", "gen_rp.cli", "simulate", *args],
                          capture_output=True, text=True)


@pytest.fixture
def outputs(tmp_path):
    """An earlier run's CSV and PNG, which a bad run must leave as they are."""
    csv, png = tmp_path / "s.csv", tmp_path / "s.png"
    csv.write_bytes(OLD_CSV)
    png.write_bytes(OLD_PNG)
    return csv, png


def _untouched(csv, png):
    assert csv.read_bytes() == OLD_CSV and png.read_bytes() == OLD_PNG
    assert sorted(p.name for p in csv.parent.iterdir()) == ["s.csv", "s.png"]  # no temporaries


def _one_line(stderr, *words):
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and all(w in lines[0] for w in words), stderr
    assert "Traceback" not in stderr


@pytest.mark.parametrize("args,words", [
    (["--dt", "4"], ["--dt", "longer than --duration"]),                  # was an IndexError
    (["--duration", "1e-9"], ["--dt", "longer than --duration"]),         # zero steps
    (["--dt", "2", "--duration", "1.5"], ["longer than --duration"]),     # said "simulated 2 s"
    (["--duration", "1e9"], ["1000000 steps"]),                           # planned 1e12 steps
    (["--duration", "-1"], ["--duration"]),
    (["--dt", "inf"], ["--dt"]),
    (["--J", "1,0,0,-1,0,1"], ["--J", "positive semi-definite"]),
    (["--J", "-0.1"], ["--J", "positive semi-definite"]),
])
def test_bad_options_exit_2(outputs, args, words):
    csv, png = outputs
    res = _sim(*args, "--csv", str(csv), "--png", str(png))
    assert res.returncode == 2
    _one_line(res.stderr, *words)
    _untouched(csv, png)


def test_unwritable_png_is_refused_before_the_run(outputs):
    csv, png = outputs
    res = _sim("--csv", str(csv), "--png", str(csv / "x.png"))  # its parent is a file
    assert res.returncode == 2
    _one_line(res.stderr, "--png", "cannot write")
    _untouched(csv, png)


def test_blow_up_fails_naming_t(outputs):
    """A near-massless link: RK4 at 1 ms blows up; it used to return OK at |x| = 2e224."""
    csv, png = outputs
    res = _sim("--mu", "2,2,1e-9", "--J", "1e-12", "--csv", str(csv), "--png", str(png))
    assert res.returncode == 1
    _one_line(res.stderr, "the run failed at t = ", "smaller --dt")
    t = float(res.stderr.split("t = ")[1].split(" s")[0])
    assert 0 < t < 1.5
    _untouched(csv, png)


def test_stall_status_fails_naming_t(outputs, monkeypatch, capsys):
    """P_SIM_ERR_STALL from the C (forced here) ends the run with its time, nothing written."""
    from gen_rp import ffi

    real = ffi.Model.simulate

    def stalls(self, x, u, dt, steps, lock=None, trace=True, lower=None, upper=None):
        status, out, x, lock, stats = real(self, x, u, dt, min(steps, 7), lock, trace, lower, upper)
        stats.update(t=stats["t"] + dt / 2)
        return 11, out, x, lock, stats

    monkeypatch.setattr(ffi.Model, "simulate", stalls)
    csv, png = outputs
    with pytest.raises(SystemExit) as exc:
        simulate.main(["--csv", str(csv), "--png", str(png)])
    assert exc.value.code == 1
    _one_line(capsys.readouterr().err, "t = 0.0075 s", "chatter", "smaller --dt")
    _untouched(csv, png)


def test_png_failing_late_replaces_nothing(outputs, monkeypatch, capsys):
    """Both files are staged before either is renamed into place."""
    def broken(path, t, X, n, dt):
        raise OSError(28, "No space left on device", str(path))

    monkeypatch.setattr(simulate, "plot", broken)
    csv, png = outputs
    with pytest.raises(SystemExit) as exc:
        simulate.main(["--duration", "0.01", "--csv", str(csv), "--png", str(png)])
    assert exc.value.code == 1
    _one_line(capsys.readouterr().err, "cannot write", "No space left")
    _untouched(csv, png)


def test_duration_not_a_multiple_of_dt(tmp_path):
    res = _sim("--duration", "0.25", "--dt", "0.1", "--csv", str(tmp_path / "s.csv"), "--no-plot")
    assert res.returncode == 0, res.stderr
    t = np.loadtxt(tmp_path / "s.csv", delimiter=",", skiprows=1)[:, 0]
    np.testing.assert_allclose(t, [0, 0.1, 0.2, 0.25])
    assert "simulated 0.25 s" in res.stdout and "smallest" in res.stdout


def test_extension_stops_follow_L(tmp_path):
    res = _sim("--L", "0.6", "--theta0", "0,0,0,0.3,0.3,0.3", "--u", "0,0,0,20,20,20",
               "--duration", "0.5", "--csv", str(tmp_path / "s.csv"), "--no-plot")
    assert res.returncode == 0, res.stderr
    X = np.loadtxt(tmp_path / "s.csv", delimiter=",", skiprows=1)
    l = X[:, 4:7]
    assert l.max() == 0.6 and (l >= 0).all() and (l[-1] == 0.6).all()


def test_adaptive_writes_the_same_grid(tmp_path):
    res = _sim("--method", "adaptive", "--duration", "0.05", "--csv", str(tmp_path / "s.csv"),
               "--no-plot")
    assert res.returncode == 0, res.stderr
    X = np.loadtxt(tmp_path / "s.csv", delimiter=",", skiprows=1)
    assert X.shape == (51, 13)
