"""The finiteness contract after issue 19's cheaper checks: a NaN, +inf or -inf in any
input slot a function reads (theta, dtheta, u or ddtheta, every P_params entry) gives
P_ERR_NONFINITE with the outputs untouched; one in a slot it does not read changes nothing.

tests/c/nonfinite.c plants each value in each slot, one at a time, for every function that
returns a status and the three batch functions; it is built with -O2, -O2 -ffast-math and
-O3 -march=native -ffast-math, since the test of the results stands in for most input
tests only if the compiler keeps NaN and inf flowing (propagation.py's proof).
"""
import subprocess
from pathlib import Path

import numpy as np
import pytest

from conftest import random_robot, slow_except
from gen_rp.description import Robot
from gen_rp.files import write_files
from gen_rp.options import Options
from gen_rp.pipeline import generate
from gen_rp.propagation import unchecked_by_results
from gen_rp.robot_file import load_robot

ROOT = Path(__file__).resolve().parents[1]
DRIVER = ROOT / "tests" / "c" / "nonfinite.c"
FUNCTIONS = ("forward_dynamics", "inverse_dynamics", "tip_pose", "frame_origins", "tip_jacobian",
             "tip_bias", "energy", "gravity", "tip_pose_jacobian")
BATCH = {"forward_dynamics_batch": "forward_dynamics", "inverse_dynamics_batch": "inverse_dynamics",
         "dynamics_batch": "dynamics"}
FLAGS = {"O2": ["-O2"], "fast-math": ["-O2", "-ffast-math"],
         "O3-native-fast-math": ["-O3", "-march=native", "-ffast-math"]}
CASES = {
    "rp3": lambda: (Robot(3), Options(prefix="nf")),
    "twisted-float": lambda: (Robot(3, ("0", "pi/2", "3/4")), Options(prefix="nf", real="float")),
    "mixed": lambda: (load_robot(ROOT / "examples" / "mixed.toml"), Options(prefix="nf")),
    "random-payload-baked": lambda: (random_robot(np.random.default_rng(19), 3), Options(prefix="nf", bake=True)),
}


def param_offsets(robot):
    """P_params as one array of reals: (name, link, *index) -> position, in declared order."""
    out, at = {}, 0
    for prm in robot.param_table:
        shape = ((robot.n,) if prm.per_link else ()) + tuple(prm.shape)
        for flat, idx in enumerate(np.ndindex(*shape)):
            key = (prm.name, *idx) if prm.per_link else (prm.name, None, *idx)
            out[key] = at + flat
        at += int(np.prod(shape))
    return out, at


def read_slots(robot, fn):
    """The driver's slot numbers of the inputs fn reads."""
    N, (offsets, _) = robot.ndof, param_offsets(robot)
    third = {"u": 2 * N, "ddtheta": 2 * N}
    slots = set()
    for _, src in fn.reads:
        if src.arg == "p":
            slots.add(3 * N + offsets[src.index])
        else:
            slots.add({"theta": 0, "dtheta": N}.get(src.arg, third.get(src.arg)) + src.index[0])
    return slots


@pytest.mark.parametrize("case, flags", slow_except(
    [(c, f) for c in CASES for f in FLAGS],
    [("rp3", "O3-native-fast-math"), ("mixed", "O2"), ("random-payload-baked", "fast-math")]))
def test_every_planted_nan_or_inf_is_refused(tmp_path, case, flags):
    robot, options = CASES[case]()
    gen = generate(robot, options)
    write_files(gen.files, tmp_path)
    exe = tmp_path / "nonfinite"
    extra = ["-DNF_FLOAT"] if options.real == "float" else []
    res = subprocess.run(["gcc", "-std=c99", *FLAGS[flags], *extra, f"-I{tmp_path}", str(DRIVER),
                          str(tmp_path / "nf.c"), "-lm", "-o", str(exe)], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.splitlines()
    N, (_, n_params) = robot.ndof, param_offsets(robot)
    assert len(out) == (len(FUNCTIONS) + len(BATCH)) * (3 * N + n_params) * 3
    reads = {name: read_slots(robot, gen.functions[BATCH.get(name, name)]) for name in (*FUNCTIONS, *BATCH)}
    assert all(reads.values())
    wrong = []
    for line in out:
        name, slot, kind, status, untouched, others = line.split()
        read = int(slot) in reads[name]
        want = ("1", "1", "1") if read else ("0",)
        have = (status, untouched, others) if read else (status,)
        if have != want or others != "1":
            wrong.append(line)
    assert not wrong, f"{len(wrong)} of {len(out)} wrong, e.g. {wrong[:5]}"


def test_the_results_cover_most_inputs():
    """The saving is real: inverse dynamics tests no input apart, and an input that enters
    only through a division (J of an R joint in forward dynamics) keeps its own test."""
    gen = generate(Robot(3), Options())
    for name in ("inverse_dynamics", "forward_dynamics", "tip_jacobian", "energy"):
        assert unchecked_by_results(gen.functions[name]) == [], name
    text = gen.files["rp3.c"]
    body = text[text.index("int rp3_inverse_dynamics("):]
    body = body[:body.index("\n}\n")]
    tests = [line for line in body.splitlines() if "rp3_expbits(" in line]
    assert len(tests) == 1 and "theta[" not in tests[0] and "chiA1_z" in tests[0], tests  # the results only
    mixed = generate(load_robot(ROOT / "examples" / "mixed.toml"), Options()).functions["forward_dynamics"]
    kept = [(s.arg, s.index) for s in unchecked_by_results(mixed)]
    assert kept and all(arg == "p" and index[0] == "J" for arg, index in kept), kept


def test_bounded_results_need_no_test_unless_they_alone_catch_an_input():
    """A rotation entry (a polynomial in sines and cosines) cannot overflow: rp3's pose
    tests its position only.  With the last joint an R at zero extension, q2 reaches the
    position no more, so one rotation entry keeps its test (and catches q2)."""
    from gen_rp.description import Link
    from gen_rp.propagation import results_to_test

    fns = ("tip_pose", "tip_jacobian", "tip_pose_jacobian")
    gen = generate(Robot(3), Options(prefix="bd", functions=fns))
    pose = gen.functions["tip_pose"]
    assert [pose.outputs[k][0].arg for k in results_to_test(pose)] == ["position", "position"]
    for name in fns:  # the same inputs caught as by every result
        fn = gen.functions[name]
        assert unchecked_by_results(fn) == [] and len(results_to_test(fn)) < len(fn.outputs)
    text = gen.files["bd.c"]
    body = text[text.index("int bd_tip_pose("):]
    test = next(line for line in body.splitlines() if "bd_expbits(" in line)
    assert test.count("bd_expbits(") == 2 and "R3_" not in test, test
    short = generate(Robot(links=[Link(), Link(joint="R", extension=0.0)]), Options(prefix="bz", functions=fns))
    pose = short.functions["tip_pose"]
    kept = [pose.outputs[k][0].arg for k in results_to_test(pose)]
    assert kept.count("rotation") == 1 and kept.count("position") == 2, kept
