"""The C printer (backends/c/printer.py): literals of both real types, exact rationals,
powers as products, refusals (unknown functions and powers, numbers that are not finite
or do not fit the type: `inf.0` is never printed), and the one SPD tolerance."""
import math
import subprocess
from fractions import Fraction

import numpy as np
import pytest
import sympy as sp

from gen_rp.backends.c.printer import EPS, REALS, RpPrinter, spd_tolerance
from gen_rp.description import Robot
from gen_rp.pipeline import generate

x, y, a, b = sp.symbols("x y a b", real=True)


@pytest.mark.parametrize("real,suffix", [("double", ""), ("float", "F")])
def test_literals_of_each_real_type(real, suffix):
    lit = RpPrinter(real).literal
    assert lit(2) == f"2.0{suffix}" and lit(-3) == f"-3.0{suffix}" and lit(0) == f"0.0{suffix}"
    assert lit(0.5) == f"0.5{suffix}" and lit(sp.Float("0.25")) == f"0.25{suffix}"
    assert lit(1e-30) == f"1e-30{suffix}" and lit(1e12) == f"1000000000000.0{suffix}"
    assert float(lit(0.1).rstrip("F")) == 0.1  # the shortest text of the same double


@pytest.mark.parametrize("real,suffix", [("double", ""), ("float", "F")])
def test_rational_literals_are_exact(real, suffix):
    """p/q with p and q exact in the type: one correctly rounded division by the compiler."""
    lit = RpPrinter(real).literal
    assert lit(sp.Rational(1, 3)) == f"(1.0{suffix}/3.0{suffix})"
    assert lit(sp.Rational(-3, 4)) == f"(-3.0{suffix}/4.0{suffix})"
    assert lit(sp.Rational(2**24, 3)) == f"({2**24}.0{suffix}/3.0{suffix})"
    # too many digits for the type: the nearest double, as a decimal
    big = sp.Rational(2**60 + 1, 3)
    text = lit(big).rstrip("F")
    assert "/" not in text and float(text) == float(Fraction(2**60 + 1, 3))


def test_rational_literals_compute_the_correctly_rounded_value(tmp_path):
    """The C compiler's value of each printed rational equals Python's correctly rounded one."""
    pr = RpPrinter("double")
    values = [sp.Rational(p, q) for p, q in ((1, 3), (2, 7), (-5, 11), (1, 10), (22, 7), (2**52 + 1, 3))]
    body = "\n".join(f'    printf("%.17g\\n", {pr.literal(v)});' for v in values)
    src = tmp_path / "r.c"
    src.write_text(f"#include <stdio.h>\nint main(void)\n{{\n{body}\n    return 0;\n}}\n")
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Werror", str(src), "-o", str(tmp_path / "r")], check=True)
    out = subprocess.run([str(tmp_path / "r")], capture_output=True, text=True, check=True).stdout.split()
    assert [float(v) for v in out] == [float(Fraction(int(v.p), int(v.q))) for v in values]


def test_powers_print_as_products():
    pr = RpPrinter("double")
    assert pr.doprint(x**2) == "(x*x)" and pr.doprint(x**3) == "(x*x*x)"
    assert pr.doprint(x**-2) == "(1.0/(x*x))" and pr.doprint(1 / x) == "(1.0/x)"
    assert pr.doprint((a + b)**2) == "((a + b)*(a + b))"
    assert pr.doprint(sp.sqrt(x)) == "sqrt(x)" and RpPrinter("float").doprint(sp.sqrt(x)) == "sqrtf(x)"
    assert RpPrinter("float").doprint(sp.sin(x) * sp.cos(y)) == "sinf(x)*cosf(y)"
    for e in (x**2 * y**-3, (x + 1)**8, x**5 / (y + 2)**2):
        assert "pow" not in pr.doprint(e)


@pytest.mark.parametrize("expr,word", [
    (x**9, "power"), (x**sp.Rational(1, 3), "power"), (x**y, "power"), (x**-9, "power"),
    (sp.exp(x), "function exp"), (sp.tan(x), "function tan"), (sp.atan2(x, y), "function atan2"),
    (sp.Function("f")(x), "function f"), (sp.Abs(x), "function Abs"), (sp.Max(x, y), "function Max"),
    (sp.Piecewise((x, x > 0), (y, True)), "function Piecewise"),
])
def test_unknown_functions_and_powers_are_refused(expr, word):
    with pytest.raises(ValueError, match=f"refusing to print the {word}"):
        RpPrinter("double").doprint(expr)


NOT_FINITE = [sp.oo, -sp.oo, sp.nan, sp.zoo, sp.Float("1e400"), sp.Float("-1e400"), math.inf,
              -math.inf, math.nan, sp.Integer(10)**400]


@pytest.mark.parametrize("real", REALS)
@pytest.mark.parametrize("value", NOT_FINITE, ids=[str(v)[:12] for v in NOT_FINITE])
def test_non_finite_numbers_are_refused_naming_the_value(real, value):
    """issue 18 item 3: `inf.0` (or HUGE_VAL, NAN) must never reach the C."""
    pr = RpPrinter(real)
    for call in (lambda: pr.literal(value), lambda: pr.doprint(x + sp.sympify(value)),
                 lambda: pr.doprint(x * sp.sympify(value))):
        with pytest.raises(ValueError, match="refusing to print") as info:
            call()
        text = str(info.value)
        assert "\n" not in text
        assert any(w in text for w in ("inf", "nan", "oo", "e+400", "1000000000", "not finite", "real"))


@pytest.mark.parametrize("value,word", [(1e300, "beyond the range of a float"), (-3.5e38, "beyond"),
                                         (1e-300, "0 as a float"), (1e-46, "0 as a float")])
def test_numbers_a_float_cannot_hold_are_refused(value, word):
    with pytest.raises(ValueError, match=word) as info:
        RpPrinter("float").literal(value)
    assert "e+" in str(info.value) or "e-" in str(info.value)  # names the value
    RpPrinter("double").literal(value)  # a double holds them
    assert RpPrinter("float").literal(1e-40) == "1e-40F"  # subnormal, not zero: kept


def test_numbers_a_double_cannot_hold_are_refused():
    with pytest.raises(ValueError, match="0 as a double"):
        RpPrinter("double").literal(sp.Float("1e-400"))
    assert RpPrinter("double").literal(sp.Float(0)) == "0.0"


def test_unknown_real_type_is_refused():
    with pytest.raises(ValueError, match="half"):
        RpPrinter("half")
    with pytest.raises(ValueError, match="half"):
        spd_tolerance("half", 2)


def test_one_spd_tolerance():
    """8 N eps, exact in binary; N = 2 is the articulated-body recursion's 2x2 pivot."""
    assert float(spd_tolerance("double", 2)) == 16 * 2.0**-52 == 16 * EPS["double"]
    assert float(spd_tolerance("float", 2)) == 16 * 2.0**-23
    for N in range(1, 81):
        for real in REALS:
            assert float(spd_tolerance(real, N)) == 8 * N * EPS[real]
    assert RpPrinter("double").literal(spd_tolerance("double", 2)) == "3.552713678800501e-15"
    assert RpPrinter("float").literal(spd_tolerance("float", 2)) == "1.9073486328125e-06F"
    with pytest.raises(ValueError, match="N must be"):
        spd_tolerance("double", 0)


def test_exact_rational_twist_prints_a_literal_in_every_function():
    text = generate(Robot(2, ("0", "3/4"))).files["rp2.c"]
    assert "cos((3" not in text and "sin((3" not in text and "3.0/4.0" not in text
    literal = repr(float(np.cos(0.75)))[:12]
    assert text.count(literal) >= 3, literal  # mass_matrix, rhs, dynamics at least
