"""gen-rp simulate --batch FILE.csv (issue 19): every run of a batch is the single
`gen-rp simulate` run with the same start and numbers, row for row (the same text); the
per-run files, the summary, a failing run among good ones, the stops following a row's L.
Bad batch files are in tests/test_bad_input.py's SIMULATE table."""
import csv
import re
from pathlib import Path

import numpy as np

from conftest import gen_rp_here

ROOT = Path(__file__).resolve().parents[1]


def _rows(path: Path):
    return path.read_text().splitlines()


def _table(path: Path):
    """label -> the run's lines of the long table, without the label; and the header."""
    lines = _rows(path)
    out = {}
    for line in lines[1:]:
        label, rest = line.split(",", 1)
        out.setdefault(label, []).append(rest)
    return lines[0], out


def _summary(path: Path):
    with open(path, newline="") as fh:
        return {r["run"]: r for r in csv.DictReader(fh)}


def _single(capsys, tmp_path, name, *args):
    """The single run's CSV lines and its contacts, releases (from its printout)."""
    out = tmp_path / f"single_{name}.csv"
    res = gen_rp_here(capsys, "simulate", *args, "--no-plot", "--csv", str(out))
    assert res.returncode == 0, res.stderr
    contacts, releases = re.search(r"(\d+) contacts with a stop, (\d+) releases", res.stdout).groups()
    return _rows(out), int(contacts), int(releases)


def test_each_run_is_the_single_run(tmp_path, capsys):
    """States, rates and numbers (L, mu, J, gravity) per row: each run's rows are the
    single command's rows with --theta0/--dtheta0/--L/--mu/--J/--gravity, the same text."""
    batch = tmp_path / "runs.csv"
    batch.write_text("run,q1,l2,dq2,L1,mu2,J2zz,gy\n"
                     "a,0.3,0.5,-0.2,1,2,0.0008,-10\n"
                     "b,-0.2,0.6,0.4,0.8,3,0.002,-9.81\n")
    common = ["--links", "2", "--duration", "0.3", "--u", "1,0.5,-2,30"]
    table = tmp_path / "t.csv"
    res = gen_rp_here(capsys, "simulate", *common, "--batch", str(batch), "--csv", str(table))
    assert res.returncode == 0, res.stderr
    header, runs = _table(table)
    summary = _summary(tmp_path / "t_summary.csv")
    singles = {
        "a": ["--theta0", "0.3,0,0.25,0.5", "--dtheta0", "0,-0.2,0,0"],
        "b": ["--theta0", "-0.2,0,0.25,0.6", "--dtheta0", "0,0.4,0,0", "--L", "0.8,1", "--mu", "2,3",
              "--J", "0.0008,0,0,0.0008,0,0.0008,0.0008,0,0,0.0008,0,0.002", "--gravity", "0,-9.81,0"],
    }
    for label, extra in singles.items():
        lines, contacts, releases = _single(capsys, tmp_path, label, *common, *extra)
        assert header == "run," + lines[0]
        assert runs[label] == lines[1:], label  # bit for bit: the same C, the same numbers
        s = summary[label]
        assert s["status"] == "ok" and float(s["t"]) == 0.3 and s["message"] == ""
        assert (int(s["contacts"]), int(s["releases"])) == (contacts, releases)
        assert s["hit_stop"] == ("yes" if contacts else "no")
        last = np.array(lines[-1].split(","), float)
        state = [float(s[c]) for c in header.split(",")[2:10]]  # q1,q2,l1,l2 and their rates
        assert np.array_equal(state, last[1:9])
    assert runs["a"] != runs["b"]


def test_split_files_and_the_example(tmp_path, capsys):
    """--split writes <stem>_<run>.csv, each the long table's rows of that run under the
    single run's header; examples/batch_rp3.csv runs, its seed row the command's default run."""
    example = ROOT / "examples" / "batch_rp3.csv"
    common = ["--links", "3", "--duration", "0.2", "--batch", str(example)]
    res = gen_rp_here(capsys, "simulate", *common, "--csv", str(tmp_path / "long.csv"))
    assert res.returncode == 0, res.stderr
    assert "simulated 4 runs of rp3" in res.stdout
    header, runs = _table(tmp_path / "long.csv")
    res = gen_rp_here(capsys, "simulate", *common, "--split", "--csv", str(tmp_path / "mc.csv"))
    assert res.returncode == 0, res.stderr
    assert not (tmp_path / "mc.csv").exists()
    assert sorted(p.name for p in tmp_path.glob("mc_*.csv")) == sorted(
        [f"mc_{k}.csv" for k in runs] + ["mc_summary.csv"])
    for label, lines in runs.items():
        each = _rows(tmp_path / f"mc_{label}.csv")
        assert each[0] == header[len("run,"):] and each[1:] == lines
    assert (tmp_path / "mc_summary.csv").read_text() == (tmp_path / "long_summary.csv").read_text()
    lines, _, _ = _single(capsys, tmp_path, "seed", "--links", "3", "--duration", "0.2")
    assert runs["seed"] == lines[1:]


def test_a_failing_run_among_good_ones(tmp_path, capsys):
    """A near-massless link 3 blows RK4 up (test_simulate_cli's case): that run fails and
    says where, the other runs are whole, every file is written, the exit status is 1."""
    batch = tmp_path / "runs.csv"
    batch.write_text("run,mu3\ngood,2\nbad,1e-9\nalso,1\n")
    table = tmp_path / "t.csv"
    res = gen_rp_here(capsys, "simulate", "--J", "1e-12", "--batch", str(batch), "--csv", str(table))
    assert res.returncode == 1
    err = res.stderr.strip().splitlines()
    assert len(err) == 1 and "1 of 3 runs failed (first: run bad: the run failed at t = " in err[0], err
    summary = _summary(tmp_path / "t_summary.csv")
    assert [s["status"] for s in summary.values()] == ["ok", "failed", "ok"]
    assert float(summary["good"]["t"]) == float(summary["also"]["t"]) == 1.5
    bad = summary["bad"]
    t_fail = float(re.search(r"at t = ([0-9.e+-]+) s", bad["message"]).group(1))
    assert float(bad["t"]) <= t_fail < 1.5
    _, runs = _table(table)
    assert float(runs["bad"][-1].split(",")[0]) == float(bad["t"])
    assert len(runs["good"]) == len(runs["also"]) == 1501


def test_stops_follow_a_rows_L(tmp_path, capsys):
    """A row with L3 = 0.5 and a large F3: l3 stops at 0.5 (held there at the end), the
    row beside it at the command's L3 = 1 goes on to 1."""
    batch = tmp_path / "runs.csv"
    batch.write_text("run,L3\nshort,0.5\nlong,1\n")
    table = tmp_path / "t.csv"
    res = gen_rp_here(capsys, "simulate", "--u", "0,0,0,0,0,40", "--duration", "0.5",
                      "--batch", str(batch), "--csv", str(table))
    assert res.returncode == 0, res.stderr
    header, runs = _table(table)
    col = header.split(",").index("l3") - 1
    l3 = {k: np.array([float(r.split(",")[col]) for r in v]) for k, v in runs.items()}
    assert l3["short"].max() == 0.5 and l3["long"].max() == 1.0
    summary = _summary(tmp_path / "t_summary.csv")
    assert "l3" in summary["short"]["held"].split(";") and float(summary["short"]["l3"]) == 0.5
    assert summary["short"]["hit_stop"] == "yes"


def test_adaptive_batch_is_the_single_adaptive_run(tmp_path, capsys):
    batch = tmp_path / "runs.csv"
    batch.write_text("dq1,dl3\n0.5,0\n-1,0.3\n")
    common = ["--links", "3", "--duration", "0.05", "--method", "adaptive"]
    table = tmp_path / "t.csv"
    res = gen_rp_here(capsys, "simulate", *common, "--batch", str(batch), "--csv", str(table))
    assert res.returncode == 0, res.stderr
    _, runs = _table(table)
    lines, _, _ = _single(capsys, tmp_path, "2", *common, "--dtheta0", "-1,0,0,0,0,0.3")
    assert runs["2"] == lines[1:]


def test_contacts_per_step_by_halves_are_those_of_single_steps():
    """contacts.per_step runs halves of a block again (for the batches' speed); its counts
    per step are those of running every step alone (the rule it replaced), on the run of
    test_animate where two of five contacts are released within their step."""
    from gen_rp.description import Robot
    from gen_rp.ffi import load
    from gen_rp.options import Options
    from gen_rp.simulate.contacts import per_step
    from gen_rp.stops import check_stops

    robot = Robot(3)
    lower, upper = check_stops(robot)
    model = load(robot, Options(sim=True, functions=("forward_dynamics", "dynamics")))
    x0 = np.r_[-1.2, 0.3, 0.3, 0.5, 0.5, 0.5, 0, 0, 0, 0.5, -0.5, 0.5]
    u = np.r_[0, 0, 0, -60, -40, -20]
    status, trace, _, _, stats = model.simulate(x0, u, 1e-3, 1500, lower=lower, upper=upper)
    assert status == 0 and stats["contacts"] == 5
    one, x, lock = np.zeros(1500, int), x0, None
    for r in range(1500):
        status, row, x, lock, s = model.simulate(x, u, 1e-3, 1, lock, lower=lower, upper=upper)
        assert status == 0 and np.array_equal(row[0], trace[r])
        one[r] = s["contacts"]
    halves = per_step(model, x0, None, u, 1e-3, trace, 5, lower, upper)
    assert one.sum() == 5 and np.array_equal(halves, one)
    for start in (0, 700, 1499):  # a block that starts mid-run, with its lock
        x, lock = x0, None
        if start:
            _, _, x, lock, _ = model.simulate(x0, u, 1e-3, start, lower=lower, upper=upper)
        part = per_step(model, x, lock, u, 1e-3, trace[start:], int(one[start:].sum()), lower, upper)
        assert np.array_equal(part, one[start:])
