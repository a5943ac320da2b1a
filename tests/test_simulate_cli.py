"""gen-rp simulate on bad runs: one line, the right exit status, nothing replaced; and the
outputs of good ones (the time grid, the stops following --L)."""
import subprocess
import sys

import numpy as np
import pytest

from conftest import SIMULATED
from gen_rp import simulate
from gen_rp.simulate import plots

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
    csv, png = outputs

    def broken(summary, robot, dt):
        raise OSError(28, "No space left on device", str(png))

    monkeypatch.setattr(plots, "png", broken)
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


@pytest.mark.slow
def test_adaptive_writes_the_same_grid(tmp_path):
    res = _sim("--method", "adaptive", "--duration", "0.05", "--csv", str(tmp_path / "s.csv"),
               "--no-plot")
    assert res.returncode == 0, res.stderr
    X = np.loadtxt(tmp_path / "s.csv", delimiter=",", skiprows=1)
    assert X.shape == (51, 13 + 7)  # t, Theta, Theta', then tip_x..W (issue 16)
    header = (tmp_path / "s.csv").read_text().splitlines()[0].split(",")
    assert header[:13] == ["t", "q1", "q2", "q3", "l1", "l2", "l3", "dq1", "dq2", "dq3", "dl1", "dl2", "dl3"]


# --- stops and numbers: one rule for robot files, options and the Python API (issue 18) ------

ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_massless_rod_the_same_rule_everywhere(tmp_path):
    """mu = 0 on link 1 (its J, the mass of link 2 and q2 = 1 keep I positive definite): the robot file, the option and the Python API all take it (it used
    to say "--L and --mu must be positive" for a file that gave neither), and all refuse
    mu < 0 by the same words."""
    from gen_rp.description import DescriptionError, Link, Robot

    robot = tmp_path / "light.toml"
    robot.write_text('name = "light2"\n[[link]]\nL = 1.0\nmu = 0.0\nJ = 0.0008\n[[link]]\nL = 1.0\nmu = 2.0\n')
    for args in (["--robot", str(robot)], ["--links", "2", "--mu", "0,2"]):
        res = _sim(*args, "--theta0", "0,1,0.25,0.25", "--duration", "0.05", "--csv", str(tmp_path / "s.csv"),
                   "--no-plot", "-q")
        assert res.returncode == 0 and res.stderr == "", res.stderr
    light = Robot(links=[Link(mu=0.0), Link(mu=2.0)])
    t, X, _, _ = simulate.run(light, np.r_[0, 1, 0.25, 0.25, 0, 0, 0, 0], 1.0, 1e-3, 0.05)
    assert len(t) == 51 and np.isfinite(X).all()
    robot.write_text('name = "light2"\n[[link]]\nL = 1.0\nmu = -1.0\n')
    res = _sim("--robot", str(robot), "--csv", str(tmp_path / "s.csv"), "--no-plot")
    assert res.returncode == 2 and "mu must not be negative" in res.stderr
    res = _sim("--links", "2", "--mu", "-1,2", "--csv", str(tmp_path / "s.csv"), "--no-plot")
    assert res.returncode == 2 and "--mu: link 1: mu must not be negative" in res.stderr
    with pytest.raises(DescriptionError, match="mu must not be negative"):
        Link(mu=-1.0)


# --- exit statuses, as --help says them (issue 18, item 7) ----------------------------------

def test_help_says_which_failures_are_1_and_which_2():
    res = _sim("--help")
    text = " ".join(res.stdout.split())
    assert res.returncode == 0
    assert "2 bad input that the command line can fix" in text and "an output path that cannot name a file" in text
    assert "1 the environment" in text and "an output folder that may not be written" in text


# --- long runs: streamed CSV, bounded memory, a quiet plot (issue 18, items 7 and 8) ----------

def test_streamed_csv_is_the_text_of_savetxt(tmp_path, monkeypatch):
    """Blocks of 7 steps, a shorter last step: the same bytes as np.savetxt of the whole run."""
    import io

    from gen_rp.description import Robot
    from gen_rp.simulate import engine

    from gen_rp.ffi import load
    from gen_rp.options import Options

    monkeypatch.setattr(engine, "BLOCK_ROWS", 7)
    csv = tmp_path / "s.csv"
    simulate.main(["--duration", "0.1005", "--csv", str(csv), "--no-plot", "-q"])
    t, X, _, _ = simulate.run(Robot(3), np.r_[0, 0, np.pi / 2, 0.4, 0.25, 0.25, np.zeros(6)], 1.0,
                              1e-3, 0.1005)
    # the columns of issue 16 from the Model's own batched calls: tip, T, V, T + V, W = u.(Theta - Theta_0)
    model = load(Robot(3), Options(sim=True, functions=SIMULATED))
    tip, _ = model.tip_pose(X[:, :6])
    T, V = model.energy(X[:, :6], X[:, 6:])
    W = (X[:, :6] - X[0, :6]) @ np.ones(6)
    whole = io.StringIO()
    np.savetxt(whole, np.column_stack([t, X, tip, T, V, T + V, W]), delimiter=",", fmt="%.12g",
               header=",".join(simulate.columns(Robot(3))), comments="")
    assert csv.read_text() == whole.getvalue() and len(t) == 102


@pytest.mark.slow
def test_memory_does_not_grow_with_the_run(tmp_path):
    """Python's peak allocation (tracemalloc) of 2e4 and of 1e5 steps: the same few MB (the
    whole trace of 1e5 steps alone is 3.2 MB; the old run held it, and savetxt's copies)."""
    script = ("import sys, tracemalloc\nfrom gen_rp.simulate import main\n"
              "main(['--links', '1', '--duration', '0.01', '--csv', sys.argv[1], '--no-plot', '-q'])\n"
              "for d in ('20', '100'):\n"
              "    tracemalloc.start()\n"
              "    main(['--links', '1', '--duration', d, '--csv', sys.argv[1], '--no-plot', '-q'])\n"
              "    print(tracemalloc.get_traced_memory()[1])\n"
              "    tracemalloc.stop()\n")
    res = subprocess.run([sys.executable, "-c", script, str(tmp_path / "s.csv")], capture_output=True, text=True)
    assert res.returncode == 0 and res.stderr == "", res.stderr
    short, long = (int(v) for v in res.stdout.split())
    assert long < 1.3 * short and long < 8e6, (short, long)
    assert len((tmp_path / "s.csv").read_text().splitlines()) == 100002


@pytest.mark.slow
def test_plot_of_a_million_steps_is_bounded_and_quiet():
    """The summary keeps at most 4000 points per curve, each curve's minimum and maximum
    among them, and draws without a warning."""
    import warnings

    from gen_rp.description import Robot
    from gen_rp.simulate import plots, trace

    robot = Robot(3)
    rows = 10**6
    summary = trace.Decimated(rows)
    rng = np.random.default_rng(7)
    lows, highs = np.full(12, np.inf), np.full(12, -np.inf)
    for start in range(0, rows, 65536):
        t = np.arange(start, min(rows, start + 65536)) * 1e-3
        X = np.cumsum(rng.normal(size=(len(t), 12)), axis=0)
        X[len(t) // 2, 5] += 100.0  # a spike one sample wide
        lows, highs = np.minimum(lows, X.min(axis=0)), np.maximum(highs, X.max(axis=0))
        summary.add(np.column_stack([t, X]))
    for k in range(12):
        ts, vs = summary.series(k)
        assert len(vs) <= trace.PLOT_POINTS and (np.diff(ts) >= 0).all()
        assert vs.min() == lows[k] and vs.max() == highs[k]
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        png = plots.png(summary, robot, 1e-3)
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and not seen, [str(w.message) for w in seen]


# --- the tip, the energies and the balance (issue 16) ----------------------------------------

def test_the_csvs_tip_and_energies_are_the_models(tmp_path):
    """tip = O_{n+1} of P_frame_origins, T = 1/2 Theta'^T I Theta' (P_mass_matrix),
    V = -sum m g.r by quadrature over the rods, W = u.(Theta - Theta_0)."""
    from gen_rp.ffi import load

    res = _sim("--duration", "0.6", "--csv", str(tmp_path / "s.csv"), "--no-plot", "-q")
    assert res.returncode == 0, res.stderr
    D = np.loadtxt(tmp_path / "s.csv", delimiter=",", skiprows=1)
    theta, dtheta, tip, T, V, E, W = D[:, 1:7], D[:, 7:13], D[:, 13:16], D[:, 16], D[:, 17], D[:, 18], D[:, 19]
    model = load(3)
    O = model.frame_origins(theta)
    np.testing.assert_allclose(tip, O[:, -1], atol=1e-11)
    I = model.mass_matrix(theta)
    np.testing.assert_allclose(T, 0.5 * np.einsum("bi,bij,bj->b", dtheta, I, dtheta), rtol=1e-10, atol=1e-11)
    # each rod (mu = 2, L = 1) from O_i + (l_i - L) x_i to O_{i+1}: its centre is O_{i+1} - (L/2) x_i,
    # x_i = (cos, sin) of q_1 + .. + q_i in the seed's plane; V = -m g.r with g = (0, -10, 0)
    y_of_x = np.sin(np.cumsum(theta[:, :3], axis=1))
    centre_y = O[:, 1:, 1] - 0.5 * y_of_x
    np.testing.assert_allclose(V, 2.0 * 10.0 * centre_y.sum(axis=1), rtol=1e-9, atol=1e-10)
    np.testing.assert_allclose(E, T + V, atol=1e-11)
    np.testing.assert_allclose(W, (theta - theta[0]) @ np.ones(6), atol=1e-11)


def _drift(res):
    line = next(s for s in res.stdout.splitlines() if s.strip().startswith("energy:"))
    return float(line.split("at most ")[1].split(" J")[0]), line


def test_the_power_balance_printout_is_fourth_order():
    """docs/simulation.md's figure: the seed's arm swinging with its rods sliding, no
    contact; the printed drift of T + V - W falls ~16x per halving of dt."""
    free = ["--theta0", "-1.07,0.3,-0.3,0.5,0.5,0.5", "--u", "0,0,0,-60,-40,-20", "--no-plot",
            "--csv", "/dev/null"]
    drifts = []
    for dt in ("0.00390625", "0.001953125", "0.0009765625"):
        res = _sim(*free, "--dt", dt)
        assert res.returncode == 0, res.stderr
        value, line = _drift(res)
        assert "no contacts" in line and "0 contacts with a stop" in res.stdout, res.stdout
        drifts.append(value)
    assert drifts[0] < 1e-7 and drifts[2] < 1e-9, drifts
    assert drifts[0] / drifts[1] > 10 and drifts[1] / drifts[2] > 10, drifts


def test_the_seeds_contacts_dissipate_the_same_by_either_method():
    rk4, ada = _sim("--no-plot", "--csv", "/dev/null"), _sim("--no-plot", "--csv", "/dev/null", "--method", "adaptive")
    assert rk4.returncode == ada.returncode == 0
    (d1, l1), (d2, l2) = _drift(rk4), _drift(ada)
    assert d1 < 1e-6 and d2 < 1e-7, (l1, l2)
    lost = [float(s.split("dissipated ")[1].split(" J")[0]) for s in (l1, l2)]
    assert "5 contacts dissipated" in l1 and "5 contacts dissipated" in l2
    assert abs(lost[0] - lost[1]) < 1e-3 and lost[0] > 10, lost
