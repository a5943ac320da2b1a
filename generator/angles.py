"""Angles of a description: the twists alpha_i and the fixed angles of P joints.

Text such as '0.3', '3/4', '-pi/2', '2*pi/3' or '1e-3' is parsed by one strict pattern
(never evaluated as code) into an exact or 30-digit SymPy number; every angle is finite
in a double and either 0 or at least MIN_ANGLE in size, so that its sine and cosine are
normal float literals.
"""
from __future__ import annotations

import math
import re

import sympy as sp

from .params import DescriptionError

_NUMBER = r"(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?"
# Matched on the stripped text, so no two runs of \s* meet: linear time on any input.
_ANGLE = re.compile(rf"([+-])?\s*(?:({_NUMBER})(?:\s*/\s*({_NUMBER}))?"
                    rf"|(?:({_NUMBER})\s*\*?\s*)?pi(?:\s*/\s*({_NUMBER}))?)\Z")
MAX_ANGLE_TEXT = 80  # characters; '-2*pi/3' or a 17-digit float need far fewer
MIN_ANGLE = 1e-30    # rad; sin(alpha) ~ alpha must stay a normal float (FLT_MIN ~ 1.2e-38)


def _show(text) -> str:
    """An angle as quoted in a message: one short line."""
    text = repr(text if isinstance(text, str) else str(text))
    return text if len(text) <= 40 else text[:36] + "...'"


def _finite(v, text, what: str = "twist alpha") -> sp.Expr:
    """v if a double holds it (no overflow to inf) and it is 0 or at least MIN_ANGLE in size."""
    try:
        x = float(v)
    except (TypeError, ValueError, OverflowError):
        x = math.inf
    if not math.isfinite(x):
        raise DescriptionError(f"{what} {_show(text)} is not a finite number (it overflows a double)")
    if abs(x) < MIN_ANGLE and not sp.sympify(v).is_zero:
        raise DescriptionError(f"{what} {_show(text)} is not 0 but below {MIN_ANGLE:g} rad "
                               "(its sine would underflow a float literal); write 0")
    return v


def parse_angle(text: str) -> sp.Expr:
    """'0.3', '3/4', '-pi/2', '2*pi/3', '1e-3' -> an exact or float angle; never evaluates code."""
    if len(text) > MAX_ANGLE_TEXT:
        raise DescriptionError(f"twist alpha is longer than {MAX_ANGLE_TEXT} characters")
    m = _ANGLE.match(text.strip())
    if not m:
        raise DescriptionError(f"twist alpha {_show(text)} is not a number such as 0.3, pi/2 or -2*pi/3")
    sign, num, den, coef, pi_den = m.groups()

    def exact(t, rational=False):
        # Decimals times pi stay exact (0.5*pi is pi/2, cos 0 exactly); a plain 0.3 is a float.
        f = float(sp.Float(t, 30))  # SymPy's exponent is unbounded, a double's is not
        if not math.isfinite(f) or (f == 0 and re.search(r"[1-9]", re.split(r"[eE]", t)[0])):
            where = "" if t == text.strip() else f": {_show(t)}"
            raise DescriptionError(f"twist alpha {_show(text)}{where} is out of the range of a double")
        return sp.Rational(t) if rational or re.fullmatch(r"\d+", t) else sp.Float(t, 30)

    in_pi = num is None
    v = exact(num) if num else (exact(coef, True) if coef else sp.Integer(1)) * sp.pi
    den = den or pi_den
    if den:
        d = exact(den, in_pi)
        if d.is_zero:
            raise DescriptionError(f"twist alpha {_show(text)} divides by zero")
        v = v / d
    return _finite(-v if sign == "-" else v, text)


def angle_value(a, what: str = "twist alpha") -> sp.Expr:
    """A number or the strict angle text as a finite real sympy number."""
    if isinstance(a, bool):
        raise DescriptionError(f"{what} {a!r} is not a number")
    v = parse_angle(a) if isinstance(a, str) else sp.sympify(a)
    if not isinstance(v, sp.Expr) or v.free_symbols or not v.is_real or not v.is_finite:
        raise DescriptionError(f"{what} {_show(a)} is not a finite real number")
    return _finite(v, a, what)


def angle_text(v: sp.Expr) -> str:
    """Short text of an angle: 0, pi/2, 0.3 (floats in their shortest exact form)."""
    return repr(float(v)) if isinstance(v, sp.Float) else str(v)



def trig_number(fn, a):
    """sin/cos of a twist: exact where it is rational (pi/2 -> 1), else a 17-digit float,
    so that no function evaluates cos(3/4) or sqrt(2)/2 at run time."""
    v = fn(a)
    return v if v.is_Rational else sp.Float(v.evalf(20), 17)
