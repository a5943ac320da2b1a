"""The CSE (cse.py): the same numbers with and without it on random expression DAGs,
deterministic output (also across hash seeds), no temporary that nothing reads, unbound
symbols refused, and count_ops on hand-counted expressions."""
import os
import subprocess
import sys

import numpy as np
import pytest
import sympy as sp

from gen_rp.cse import OpCount, count_ops, optimize

INPUTS = sp.symbols("a0:6", real=True)


def random_dag(rng, n_defs=25, n_out=6):
    """Named intermediates d_k built from the inputs and earlier d's (sums, products,
    differences, sin, cos, small powers, rationals, reciprocals), and outputs over them."""
    pool, defs = list(INPUTS), []
    for k in range(n_defs):
        p, q = (pool[int(i)] for i in rng.integers(0, len(pool), 2))
        kind = int(rng.integers(0, 8))
        e = [p + q, p * q, p - q, sp.sin(p) * q, sp.cos(p) + sp.Rational(int(rng.integers(1, 5)), 3) * q,
             p**2 - q, p * q * (p + q), 1 / (2 + p**2)][kind]
        d = sp.Symbol(f"d{k}", real=True)
        defs.append((d, e))
        pool.append(d)
    outs = []
    for _ in range(n_out):
        p, q, r = (pool[int(i)] for i in rng.integers(len(INPUTS), len(pool), 3))
        outs.append(p * q + r - p)
    return defs, outs


def direct(defs, outs, values):
    """The outputs with every definition substituted: no CSE at all."""
    env = dict(zip(INPUTS, values))
    for s, e in defs:
        env[s] = float(e.xreplace(env))
    return [float(sp.sympify(o).xreplace(env)) for o in outs]


def run_block(block, values):
    env = dict(zip(INPUTS, values))
    for s, e in block.assignments:
        env[s] = float(e.xreplace(env))
    return [float(sp.sympify(o).xreplace(env)) for o in block.outputs]


@pytest.mark.parametrize("seed", range(8))
def test_same_numbers_with_and_without_cse(seed):
    rng = np.random.default_rng(seed)
    defs, outs = random_dag(rng)
    block = optimize(defs, outs, list(INPUTS))
    for _ in range(5):
        values = rng.uniform(-2, 2, len(INPUTS))
        np.testing.assert_allclose(run_block(block, values), direct(defs, outs, values), rtol=1e-12, atol=1e-12)


def test_output_is_deterministic():
    rng = np.random.default_rng(11)
    defs, outs = random_dag(rng, 40, 8)
    one, two = optimize(defs, outs, list(INPUTS)), optimize(defs, outs, list(INPUTS))
    assert [(s.name, sp.srepr(e)) for s, e in one.assignments] == [(s.name, sp.srepr(e)) for s, e in two.assignments]
    assert [sp.srepr(o) for o in one.outputs] == [sp.srepr(o) for o in two.outputs] and one.ops == two.ops


SCRIPT = """
import numpy as np, sympy as sp, sys
sys.path.insert(0, {tests!r})
from test_cse import INPUTS, random_dag
from gen_rp.cse import optimize
block = optimize(*random_dag(np.random.default_rng(5), 30, 6), list(INPUTS))
for s, e in block.assignments: print(s, '=', e)
for o in block.outputs: print(o)
"""


@pytest.mark.slow
def test_output_does_not_depend_on_the_hash_seed():
    """Sets of symbols are iterated somewhere: the order must not follow Python's hashes."""
    here = os.path.dirname(os.path.abspath(__file__))
    texts = set()
    for seed in ("0", "1", "12345"):
        env = dict(os.environ, PYTHONHASHSEED=seed)
        texts.add(subprocess.run([sys.executable, "-c", SCRIPT.format(tests=here)], env=env,
                                 capture_output=True, text=True, check=True).stdout)
    assert len(texts) == 1


def test_temporaries_nothing_reads_are_removed():
    x, y, t = sp.symbols("x y t", real=True)
    u, v, w = sp.symbols("u v w", real=True)
    # w is never needed; u = -t cancels x*t + x*u to 0, so t and u are read by nothing
    defs = [(t, sp.sin(x) * y), (u, -t), (w, sp.cos(y) * x), (v, x * t + x * u + y**2)]
    block = optimize(defs, [v + 1], [x, y])
    names = [s.name for s, _ in block.assignments]
    assert "w" not in names and "t" not in names and "u" not in names
    read = set().union(*(sp.sympify(o).free_symbols for o in block.outputs),
                       *(e.free_symbols for _, e in block.assignments))
    assert all(s in read for s, _ in block.assignments)
    assert run_block_xy(block, 0.3, 0.7) == pytest.approx(0.7**2 + 1)


def run_block_xy(block, xv, yv):
    x, y = sp.symbols("x y", real=True)
    env = {x: xv, y: yv}
    for s, e in block.assignments:
        env[s] = float(e.xreplace(env))
    return float(block.outputs[0].xreplace(env))


def test_every_temporary_is_read_in_random_dags():
    for seed in range(4):
        defs, outs = random_dag(np.random.default_rng(100 + seed))
        block = optimize(defs, outs[:2], list(INPUTS))  # most definitions unused
        read = set().union(*(sp.sympify(o).free_symbols for o in block.outputs),
                           *(e.free_symbols for _, e in block.assignments))
        assert all(s in read for s, _ in block.assignments)
        done = set(INPUTS)
        for s, e in block.assignments:  # assigned before read
            assert e.free_symbols <= done
            done.add(s)


def test_unbound_symbols_are_refused():
    x, y, z = sp.symbols("x y z", real=True)
    with pytest.raises(ValueError, match="bound to no input: z"):
        optimize([(y, x * z)], [y], [x])
    with pytest.raises(ValueError, match="an output uses symbols bound to no input: z"):
        optimize([], [x + z], [x])


def test_count_ops_as_printed():
    x, y, z = sp.symbols("x y z", real=True)
    assert count_ops(x - y) == OpCount(adds=1)
    assert count_ops(x**3) == OpCount(muls=2)
    assert count_ops(-x) == OpCount(adds=1)                       # a negation
    assert count_ops(z - x * y) == OpCount(adds=1, muls=1)         # folded into the subtraction
    assert count_ops(x / (y * z)) == OpCount(muls=1, divs=1)
    assert count_ops(sp.Rational(1, 3) * x) == OpCount(muls=1)     # one literal
    assert count_ops(sp.sin(x) + sp.sqrt(y)) == OpCount(adds=1, calls=2)
    assert count_ops(sp.Mul(-1, sp.Float(0.4), x, evaluate=False)) == OpCount(muls=1)  # -0.4*x
    assert OpCount(1, 2, 3, 4) * 3 == OpCount(3, 6, 9, 12) == 3 * OpCount(1, 2, 3, 4)
