"""gen-rp compare: the figures of its table against the files it wrote and the C it compiled."""
import csv
import datetime
import math
import re
import struct
import subprocess
import sys

import pytest

from gen_rp.cli import main
from gen_rp.compare.report import BEGIN, END, cpu_model

# the CSV's contract
COLUMNS = ["n", "method", "status", "derive_s", "to_inputs_s", "cse_s", "compile_s",
           "I_adds", "I_muls", "I_divs", "I_calls", "Re_adds", "Re_muls", "Re_divs", "Re_calls",
           "ops", "seed_ops", "ops_per_seed", "ns_per_eval", "max_rel_diff", "exact"]
METHODS = ["gibbs-appell", "lagrange", "kane"]
TWIST = "pi/2"  # a spatial chain whose exact twist keeps the symbolic check exact
PAGE = "# Compare\n\nText before, kept.\n\n{block}\n\nText after, kept.\n"
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("compare")]  # one compare run



def gen_rp(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "gen_rp.cli", *args], capture_output=True, text=True, cwd=cwd)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    page = out.parent / f"{out.name}-page.md"
    page.write_text(PAGE.format(block=f"{BEGIN}\nold table\n{END}"))
    res = gen_rp("compare", "--links", "1..2", "--twist", TWIST, "--budget", "300", "--states", "40", "--repeat", "1",
                 "--out", str(out), "--markdown", str(page))
    assert res.returncode == 0, res.stderr
    with open(out / "compare.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    return res, out, rows


def _preamble_ops(c_file, fn):
    """'rp2_mass_matrix: 14 adds, 24 muls, 0 divs, 2 calls' from the generated file."""
    m = re.search(rf"\* {fn}: (\d+) adds, (\d+) muls, (\d+) divs, (\d+) calls", c_file.read_text())
    return [int(v) for v in m.groups()]


def test_csv_columns_and_rows(run):
    _, out, rows = run
    with open(out / "compare.csv", newline="") as fh:
        assert next(csv.reader(fh)) == COLUMNS
    assert [(int(r["n"]), r["method"]) for r in rows] == [(n, m) for n in (1, 2) for m in METHODS]
    assert all(r["status"] == "ok" for r in rows)


def test_figures_are_those_of_the_generated_files(run):
    _, out, rows = run
    for r in rows:
        n = int(r["n"])
        c_file = out / r["method"] / f"rp{n}" / f"rp{n}.c"
        total = 0
        for tag, fn in (("I", "mass_matrix"), ("Re", "rhs")):
            counts = _preamble_ops(c_file, f"rp{n}_{fn}")
            assert [int(r[f"{tag}_{k}"]) for k in ("adds", "muls", "divs", "calls")] == counts
            total += sum(counts[:3])
        assert int(r["ops"]) == total
        seed = (157 * n * n - 168 * n + 92) + (197 * n * n - 265 * n + 109)
        assert int(r["seed_ops"]) == seed and math.isclose(float(r["ops_per_seed"]), total / seed)
        ns = float(r["ns_per_eval"])
        assert math.isfinite(ns) and ns > 0
        for key in ("derive_s", "to_inputs_s", "cse_s", "compile_s"):
            assert float(r[key]) >= 0


def test_agreement_of_the_compiled_c(run):
    """max_rel_diff is measured on the compiled C of each method against the Gibbs-Appell C
    at random states (twisted chains, n = 1, 2); exact: the symbolic difference."""
    _, out, rows = run
    for r in rows:
        if r["method"] == "gibbs-appell":
            assert r["max_rel_diff"] == "" and r["exact"] == ""
        else:
            assert 0 <= float(r["max_rel_diff"]) <= 1e-12
            assert r["exact"] == "yes"


def test_c_is_what_gen_rp_method_writes(run, tmp_path):
    _, out, _ = run
    assert main(["--links", "1", "--alpha", TWIST, "--method", "lagrange", "--functions",
                 "mass_matrix,rhs,dynamics,forward_dynamics_ldlt", "--out", str(tmp_path), "-q"]) == 0
    for name in ("rp1.h", "rp1.c"):
        assert (tmp_path / name).read_bytes() == (out / "lagrange" / "rp1" / name).read_bytes()


def test_table_text_markdown_and_png(run):
    res, out, rows = run
    for r in rows:
        assert re.search(rf"^{r['n']}\s+{r['method']}\s", res.stdout, re.M)
    assert (out / "compare.txt").read_text() in res.stdout
    md = (out / "compare.md").read_text()
    assert md.startswith("| n | method |") and md.count("\n| ") == len(rows)
    assert "n=2 kane" in res.stderr  # progress as it goes
    png = (out / "compare.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and png[12:16] == b"IHDR"
    width, height = struct.unpack(">II", png[16:24])
    assert 600 <= width <= 2000 and 300 <= height <= 1200
    assert 10_000 < len(png) < 2_000_000


def test_tiny_budget_shows_over_budget_and_exits_0(tmp_path, capsys):
    assert main(["compare", "--links", "1..3", "--methods", "kane", "--budget", "0.2", "--out", str(tmp_path)]) == 0
    res = capsys.readouterr()
    assert "over budget" in res.out and "over budget" in res.err
    with open(tmp_path / "compare.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [(int(r["n"]), r["method"]) for r in rows] == [(n, m) for n in (1, 2, 3) for m in ("gibbs-appell", "kane")]
    assert all(r["status"] == "over budget" and r["ops"] == "" for r in rows)
    assert not list(tmp_path.glob("*/rp*/rp*.c"))
    assert (tmp_path / "compare.png").stat().st_size > 0


def test_markdown_block_is_rewritten_by_the_run(run):
    """--markdown FILE: the block between the markers is this run's table, with the command,
    date and CPU; the rest of FILE is kept byte for byte."""
    res, out, rows = run
    page = out.parent / f"{out.name}-page.md"
    text = page.read_text()
    head, rest = text.split(BEGIN)
    block, tail = rest.split(END)
    assert PAGE.format(block="@").split("@") == [head, tail]
    assert "old table" not in block
    assert f"--twist {TWIST} --budget 300 --states 40 --repeat 1" in block and "`gen-rp compare --links 1..2" in block
    assert datetime.date.today().isoformat() in block and cpu_model() in block
    assert "covers n = 1..2" in block and "gen-rp compare --links 1..8" in block
    assert (out / "compare.md").read_text() in block  # the same table and notes as compare.md
    assert block.count("\n| ") == 1 + len(rows)  # the head, then one line per row
    assert f"wrote {page}" in res.stdout
