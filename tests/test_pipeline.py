"""The pipeline's contract: one way in, (robot, options), for every generate, cdef, build
and load; Options validated in one place; deterministic files; what --sim needs is
emitted (issue 18 item 2); the status table and the headers agree; product apart from
the checks."""
import ast
import inspect
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import gen_rp
from conftest import SIMULATED, gen_rp_here
from gen_rp import ffi, status
from gen_rp.backends.c.cdef import cdef
from gen_rp.description import Robot
from gen_rp.options import FUNCTIONS, SIM_NEEDS, Options
from gen_rp.params import Params
from gen_rp.pipeline import generate
from gen_rp.robot_file import load_robot

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = Path(gen_rp.__file__).parent
MIXED = ROOT / "examples" / "mixed.toml"


# --- determinism ----------------------------------------------------------------------------

@pytest.mark.parametrize("options", [pytest.param(Options(sim=True), marks=pytest.mark.slow),
                                     pytest.param(Options(bake=True, real="float"), marks=pytest.mark.slow),
                                     Options(functions=("rhs", "forward_dynamics_ldlt"))],
                         ids=["sim", "baked-float", "subset"])
def test_generate_twice_gives_identical_text(options):
    for robot in (Robot(2, ("0", "pi/3")), load_robot(MIXED)):
        one, two = generate(robot, options), generate(robot, options)
        assert one.files == two.files and list(one.files) == list(two.files)
        assert {k: str(v) for k, v in one.ops.items()} == {k: str(v) for k, v in two.ops.items()}


@pytest.mark.slow
def test_sim_and_baked_files_do_not_depend_on_the_hash_seed(tmp_path):
    texts = set()
    for seed in ("0", "4242"):
        out = tmp_path / seed
        res = subprocess.run([sys.executable, "-m", "gen_rp.cli", "--robot", str(MIXED), "--sim", "--bake",
                              "--out", str(out), "-q"], env=dict(os.environ, PYTHONHASHSEED=seed),
                             capture_output=True, text=True)
        assert res.returncode == 0, res.stderr
        texts.add(tuple((p.name, p.read_text()) for p in sorted(out.iterdir())))
    assert len(texts) == 1 and len(next(iter(texts))) == 4


# --- one way in -----------------------------------------------------------------------------

def test_every_entry_takes_robot_and_options():
    """No loose prefix/real/sim/functions beside options, no **legacy."""
    entries = {"pipeline.generate": generate, "cdef": cdef, "ffi.build": ffi.build, "ffi.load": ffi.load,
               "ffi.Model": ffi.Model.__init__}
    for name, fn in entries.items():
        params = inspect.signature(fn).parameters
        assert "options" in params, name
        assert not {"prefix", "real", "sim", "functions", "alpha", "directory"} & set(params), name
        assert not any(p.kind is p.VAR_KEYWORD for p in params.values()), name
    assert list(inspect.signature(generate).parameters)[:2] == ["robot", "options"]
    assert list(inspect.signature(cdef).parameters) == ["robot", "options"]
    assert list(inspect.signature(ffi.build).parameters) == ["c_dir", "robot", "options"]


def test_cdef_follows_the_options():
    robot = Robot(2)
    text = cdef(robot, Options(prefix="arm", real="float", functions=("inverse_dynamics",), sim=True))
    assert "typedef float arm_real;" in text and "arm_simulate(" in text
    for fn in ("inverse_dynamics",) + SIM_NEEDS:
        assert f"arm_{fn}(" in text
    assert "arm_rhs(" not in text and "arm_forward_dynamics_ldlt(" not in text


# --- options --------------------------------------------------------------------------------

def test_wanted_adds_what_the_simulator_calls():
    """Every public function that sim.c.jinja calls (through sim_config.h's model_<f> names)
    is in SIM_NEEDS, and sim brings them."""
    templates = PACKAGE / "backends" / "c" / "templates"
    source = (templates / "sim.c.jinja").read_text()
    config = (templates / "sim_config.h.jinja").read_text()
    aliases = dict(re.findall(r"#define (model_\w+) \{\{ P \}\}_(\w+)", config))
    called = {aliases[m] for m in re.findall(r"\b(model_\w+)\(", source) if m in aliases}
    called |= {f for f in re.findall(r"\{\{ P \}\}_(\w+)\(", source)}
    called &= set(FUNCTIONS)
    assert called and called <= set(SIM_NEEDS)
    for f in called:
        assert f"#define model_{f} {{{{ P }}}}_{f}\n" in config, f
    for fns in [(f,) for f in FUNCTIONS] + [FUNCTIONS]:
        want = Options(functions=fns, sim=True).wanted()
        assert set(SIM_NEEDS) <= set(want) and set(fns) <= set(want)
        assert list(want) == [f for f in FUNCTIONS if f in want]
    assert Options(functions=("forward_dynamics_ldlt",)).wanted() == ("dynamics", "forward_dynamics_ldlt")
    assert Options(functions=("inverse_dynamics",)).wanted() == ("inverse_dynamics",)


def test_sim_with_only_inverse_dynamics_links_and_runs():
    """issue 18 item 2: `--functions inverse_dynamics --sim` once left rp3_mass_matrix out."""
    model = ffi.load(3, Options(prefix="rp3idsim", functions=("inverse_dynamics",), sim=True))
    full = ffi.load(3, Options(sim=True))
    x = np.r_[0.1, 0.2, 0.3, 0.2, 0.3, 0.4, np.zeros(6)]
    u = np.ones(6)
    s1, tr1, x1, *_ = model.simulate(x, u, 1e-3, 200)
    s2, tr2, x2, *_ = full.simulate(x, u, 1e-3, 200)
    assert s1 == model.Status.OK == s2
    np.testing.assert_array_equal(tr1, tr2)
    status_code, tau = model.inverse_dynamics(x[:6], np.zeros(6), np.zeros(6))
    assert status_code == 0 and np.isfinite(tau).all()


def test_sim_with_only_inverse_dynamics_links_as_plain_c(tmp_path, capsys):
    res = gen_rp_here(capsys, "--links", "2", "--functions", "inverse_dynamics", "--sim", "--out", str(tmp_path), "-q")
    assert res.returncode == 0, res.stderr
    (tmp_path / "main.c").write_text(
        '#include "rp2_sim.h"\nint main(void)\n{\n    rp2_params p;\n    rp2_real x[8] = {0.1, 0.2, 0.5, 0.5, 0, 0, 0, 0};\n'
        "    rp2_real u[4] = {0, 0, 0, 0};\n    int lock[4] = {0, 0, 0, 0};\n    rp2_default_params(&p);\n"
        "    return rp2_simulate(&p, 0, u, (rp2_real)1e-3, 100, x, lock, 0, 0);\n}\n")
    exe = tmp_path / "main"
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Werror", f"-I{tmp_path}", str(tmp_path / "main.c"),
                    str(tmp_path / "rp2.c"), str(tmp_path / "rp2_sim.c"), "-lm", "-o", str(exe)], check=True)
    assert subprocess.run([str(exe)]).returncode == 0


# --- the status table -----------------------------------------------------------------------

def test_status_table_and_headers_agree():
    files = generate(Robot(1), Options(prefix="st", sim=True)).files
    header = files["st.h"]
    assert status.from_header(header, "st") == {c.name: c.value for c in status.STATUS}
    assert status.from_header(header + files["st_sim.h"], "st") == \
        {c.name: c.value for c in status.codes(sim=True)}
    for c in status.STATUS:
        assert c.define("st") in header  # rendered from the table
    assert (ROOT / "generated" / "rp3" / "rp3.h").read_text().count("#define rp3_ERR_") == 2
    values = [c.value for c in status.codes(sim=True)]
    assert len(set(values)) == len(values) and status.STATUS[0].value == 0
    assert status.describe(2, "rp3") == "rp3_ERR_NOT_SPD (2): I(Theta) is not (numerically) positive definite"
    assert "rp3_SIM_STATE_LIMIT" in status.describe(12, "rp3")


def test_model_status_is_the_table_and_refuses_a_header_that_differs(tmp_path):
    robot = Robot(1)
    files = generate(robot, Options()).files
    (tmp_path / "rp1.c").write_text(files["rp1.c"])
    (tmp_path / "rp1.h").write_text(files["rp1.h"].replace("rp1_ERR_NOT_SPD     2", "rp1_ERR_NOT_SPD     5"))
    with pytest.raises(ValueError, match="return codes"):
        ffi.load(robot, out_dir=tmp_path)
    model = ffi.load(1, Options(sim=True, functions=SIMULATED))
    assert {s.name: int(s) for s in model.Status} == {c.name: c.value for c in status.codes(sim=True)}
    model.params = Params.seed(1)
    assert model.simulate(np.zeros(4), 0.0, -1.0, 1)[0] is model.Status.SIM_ERR_ARGS


def test_status_codes_come_from_the_header():
    model = ffi.load(3)
    header = (ROOT / "generated" / "rp3" / "rp3.h").read_text()
    assert {s.name: int(s) for s in model.Status} == {"OK": 0, "ERR_NONFINITE": 1, "ERR_NOT_SPD": 2}
    for s in model.Status:
        assert f"#define rp3_{s.name}" in header
    other = ffi.status_codes(header.replace("rp3_ERR_NOT_SPD     2", "rp3_ERR_NOT_SPD     7")
                         + "#define rp3_ERR_NEW 9\n", "rp3")
    assert other.ERR_NOT_SPD == 7 and other.ERR_NEW == 9  # read, not re-spelled
    status, _ = model.forward_dynamics(np.full(6, np.nan), np.zeros(6), np.ones(6))
    assert status is model.Status.ERR_NONFINITE


# --- include guards -------------------------------------------------------------------------

@pytest.mark.slow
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


# --- layout ---------------------------------------------------------------------------------

def test_no_product_module_imports_the_checks():
    for path in PACKAGE.rglob("*.py"):
        rel = path.relative_to(PACKAGE)
        if rel.parts[0] == "checks":
            continue
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = ("." * node.level) + (node.module or "")
                names = [base] + [f"{base}.{a.name}" for a in node.names]
            for name in names:
                assert not re.search(r"(^|\.)checks(\.|$)", name.lstrip(".")) and "gen_rp.checks" not in name, \
                    f"{rel} imports {name}"


def test_pipeline_is_orchestration_only():
    lines = (PACKAGE / "pipeline.py").read_text().splitlines()
    assert len(lines) < 250
    text = "\n".join(lines)
    assert "jinja" not in text and "_real" not in text and "#define" not in text  # no C spellings
    for rel in ("pipeline.py", "options.py", "status.py", "ffi.py", "cli.py", "ir.py", "cse.py",
                "backends/c/backend.py", "backends/c/printer.py", "backends/c/ldlt.py", "backends/c/cdef.py",
                "ffi_build.py"):
        assert len((PACKAGE / rel).read_text().splitlines()) <= 400, rel
