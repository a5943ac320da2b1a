"""The operation counts the pipeline reports (P.c's preamble, `gen-rp` output) equal an
independent count of the printed C: a small C tokenizer over each function's body.

The counting model, stated once (the one cse.count_ops and ldlt.py follow):
  - binary + and -, += and -= are adds; * and *= muls; / divs; sin, cos, sqrt, fabs calls;
  - a literal is free: 2.0, 1e-15F, (1.0/3.0), -(1.0/2.0) are constants of the compiler;
  - a unary minus that begins a sum continuing with + or - is folded into it (-a + b is
    b - a); any other unary minus is a negation, one add;
  - P_SINCOS(x, s, c) is one call per result read (s_unused/c_unused are discarded);
  - a call of another generated function (P_dynamics), or of a static helper of P.c (the
    blocks of P_inverse_dynamics_derivatives, the LDL^T of the derivatives), costs that
    function's count;
  - an early return into a cheaper path, `if (...) return P_f(...);` (P_rk4_step without
    A and B), is not counted: the count is of the full path;
  - index arithmetic inside [...] and loop control are integer work, not counted; a loop
    body counts once per trip (the trips found by running the loop headers);
  - the finiteness tests (lines with P_expbits) are integer bit tests of values the stores
    compute anyway, not counted; so are P_batch_notpos (the bits of a pivot) and
    P_<name>_refused (the input test of a refused pivot, after the work is given up);
  - a batch function (P_<name>_batch) is counted per state: its loop over the lanes once,
    and a sine and a cosine for each angle its vector hook is given.
"""
import re
from pathlib import Path

import pytest

from conftest import slow_except
from gen_rp.cse import OpCount
from gen_rp.description import Link, Robot
from gen_rp.options import FUNCTIONS, Options
from gen_rp.backends.c.derivatives import FD_RECURSION_MAX
from gen_rp.pipeline import generate
from gen_rp.robot_file import load_robot
from gen_rp.backends.c.ldlt import LDLT_UNROLL_MAX

ROOT = Path(__file__).resolve().parents[1]
MATH = {"sin", "cos", "sqrt", "fabs"}
TOKEN = re.compile(r"\s*(?:(?P<num>(?:\d+\.\d*|\.\d+|\d+)(?:[eE][+-]?\d+)?[fF]?)|(?P<id>[A-Za-z_]\w*)"
                   r"|(?P<op>->|>>|<<|[-+*/]=|==|!=|<=|>=|\+\+|--|[-+*/()<>=!,;|&{}]))")


def tokens(text):
    text = _drop_brackets(text)
    out, pos = [], 0
    while pos < len(text):
        m = TOKEN.match(text, pos)
        if not m or m.end() == pos:
            if text[pos:].strip() == "":
                break
            raise AssertionError(f"cannot tokenize {text[pos:]!r}")
        pos = m.end()
        kind = m.lastgroup
        out.append(("num", None) if kind == "num" else (kind, m.group(kind)))
    return _fold_literals(out)


def _drop_brackets(text):
    """a[i * 13 + k] -> a: index arithmetic is integer work."""
    out, depth = [], 0
    for ch in text:
        if ch == "[":
            depth += 1
            pass
        elif ch == "]":
            depth -= 1
        elif depth == 0:
            out.append(ch)
    return "".join(out)


def _fold_literals(toks):
    """(num / num) and (num) are literals; so is a unary minus right before one."""
    changed = True
    while changed:
        changed = False
        for i in range(len(toks)):
            win = [t[1] if t[0] == "op" else t[0] for t in toks[i:i + 5]]
            if win[:5] == ["(", "num", "/", "num", ")"]:
                toks[i:i + 5] = [("num", None)]
                changed = True
                break
            if win[:3] == ["(", "num", ")"] and not (i and toks[i - 1][0] == "id"):
                toks[i:i + 3] = [("num", None)]
                changed = True
                break
            if win[:2] == ["-", "num"] and _unary(toks, i):
                toks[i:i + 2] = [("num", None)]
                changed = True
                break
    return toks


def _unary(toks, i):
    """Is the +/- at i unary: nothing that ends an operand right before it?"""
    if i == 0:
        return True
    kind, val = toks[i - 1]
    return not (kind in ("num", "id") or val == ")")


def _folded(toks, i):
    """A unary minus at i that begins a sum which continues with + or - at its level."""
    depth = 0
    for kind, val in toks[i + 1:]:
        if kind != "op":
            continue
        if val == "(":
            depth += 1
        elif val == ")":
            depth -= 1
            if depth < 0:
                return False
        elif depth == 0 and val in (",", ";", "=", ">", "<", ">=", "<=", "==", "!="):
            return False
        elif depth == 0 and val in ("+", "-"):
            return True
    return False


def count_statement(text, P, known):
    """Operations of one C statement (no loop header)."""
    toks = tokens(text)
    c = OpCount()
    early = re.match(rf"if (\(.*\)) return {P}_\w+\(", text)
    if early:  # the test is work on the full path; the cheaper path it returns into is not
        return count_statement(early.group(1) + ";", P, known)
    if toks and toks[0] == ("id", f"{P}_SINCOS"):
        names = [v for k, v in toks if k == "id"][2:]  # SINCOS, theta, s, c
        return OpCount(calls=sum(1 for v in names if "_unused" not in v))
    for i, (kind, val) in enumerate(toks):
        nxt = toks[i + 1][1] if i + 1 < len(toks) else None
        if kind == "id" and nxt == "(":
            if val in MATH or val.rstrip("f") in MATH:
                c += OpCount(calls=1)
            elif val in known:
                c += known[val]
            elif val not in ("if", "return"):
                raise AssertionError(f"unknown call {val} in {text!r}")
        elif kind == "op":
            if val in ("+", "-"):
                if not _unary(toks, i):
                    c += OpCount(adds=1)
                elif val == "-" and not _folded(toks, i):
                    c += OpCount(adds=1)
            elif val in ("+=", "-="):
                c += OpCount(adds=1)
            elif val in ("*", "*="):
                c += OpCount(muls=1)
            elif val in ("/", "/="):
                c += OpCount(divs=1)
    return c


LOOP = re.compile(r"for \((\w+) = ([^;]+); ([^;]+); (\+\+|--)\1\)\s*(\{|.*;)\s*(?:/\*.*\*/)?$")


def count_body(lines, P, known, env=None):
    """Operations of a function body: statements, and loops run for their trips."""
    env = dict(env or {})
    total, i = OpCount(), 0
    while i < len(lines):
        line = re.sub(r"/\*.*?\*/", "", lines[i]).strip()
        i += 1
        if not line or line == "}" or "_expbits" in line or line.startswith("(void)"):
            continue
        m = LOOP.match(line)
        if not m:
            total += count_statement(line, P, known)
            continue
        var, start, cond, step, rest = m.groups()
        if rest == "{":  # the body: up to the matching brace
            depth, j = 1, i
            while depth:
                depth += lines[j].count("{") - lines[j].count("}")
                j += 1
            body, i = lines[i:j - 1], j
        else:
            body = [rest]
        env[var] = eval(start, {}, env)
        while eval(cond, {}, env):
            total += count_body(body, P, known, env)
            env[var] += 1 if step == "++" else -1
    return total


def bodies(c_text, P, static=False):
    """name -> the lines of each function body of P.c (with static=True, of its static
    helpers, which return void or int)."""
    out = {}
    head = r"static (?:void|int|long)" if static else r"(?:void|int|long)"
    for m in re.finditer(rf"^{head} {P}_(\w+)\(.*?\n\{{\n(.*?)\n\}}\n", c_text, re.S | re.M):
        out[m.group(1)] = m.group(2).splitlines()
    return out


def printed_counts(gen, P):
    """The independent count of every generated function of P.c (helpers counted as
    they are called, in file order, before their callers; a batch function per state)."""
    text = gen.files[f"{P}.c"]
    found, helpers = bodies(text, P), bodies(text, P, static=True)
    known, out = {f"{P}_batch_notpos": OpCount(), f"{P}_forward_dynamics_refused": OpCount()}, {}
    batches = {name: found.pop(name) for name in [f for f in found if f.endswith("_batch")]}
    helpers = {f: b for f, b in helpers.items() if not f.startswith("batch_") and f != "sincos_v"}  # count_batch's
    order = sorted(found.keys() | helpers.keys(), key=lambda f: text.index(f" {P}_{f}("))
    callers = ("forward_dynamics_ldlt",)  # after their callees
    for name in [f for f in order if f not in callers + ("default_params",)] + [f for f in callers if f in found]:
        count = known[f"{P}_{name}"] = count_body(found.get(name) or helpers[name], P, known)
        if name in found:
            out[name] = count
    for name, lines in batches.items():
        out[name] = count_batch(lines, P, known)
    return out


def count_batch(lines, P, known):
    """Per state: the body of the loop over the lanes, and sin + cos of each gathered angle."""
    start = next(i for i, line in enumerate(lines) if "straight-line per state" in line) + 1
    depth, end = 1, start
    while depth:
        depth += lines[end].count("{") - lines[end].count("}")
        end += 1
    angles = sum(1 for line in lines if line.strip().startswith("ang["))
    return count_body(lines[start:end - 1], P, known) + OpCount(calls=2 * angles)


def _chain13():
    """13 coordinates: one past LDLT_UNROLL_MAX, so the LDL^T is loops."""
    return Robot(links=[Link()] * 6 + [Link(joint="R", extension=0.5)], name="c13")


def _chain7():
    """7 coordinates: one past FD_RECURSION_MAX, so the forward-dynamics derivatives are the
    composed LDL^T solve (asked for as well: Options.fd_route)."""
    return Robot(links=[Link()] * 3 + [Link(joint="R", extension=0.5)], name="c7")


CASES = {
    "rp3": lambda: (Robot(3), Options()),
    "mixed3": lambda: (load_robot(ROOT / "examples" / "mixed.toml"), Options()),
    "rp3-baked-float": lambda: (Robot(3, (0.3, -1.1, 0.0)), Options(bake=True, real="float")),
    "c13-ldlt": lambda: (_chain13(), Options(functions=("forward_dynamics_ldlt",))),
    "c7-solve": lambda: (_chain7(), Options(functions=("rk4_step",), fd_route="solve")),
}


@pytest.mark.parametrize("case", slow_except(list(CASES), list(CASES)[:2]))
def test_reported_counts_equal_the_printed_c(case):
    robot, options = CASES[case]()
    gen = generate(robot, options)
    P = options.prefix_for(robot)
    printed = printed_counts(gen, P)
    assert set(printed) == set(options.wanted())
    for name, count in printed.items():
        assert gen.ops[f"{P}_{name}"] == count, (name, str(gen.ops[f"{P}_{name}"]), str(count))
    text = gen.files[f"{P}.c"]
    for name in printed:  # the preamble states the same numbers
        assert f" * {P}_{name}: {gen.ops[f'{P}_{name}']} (sin/cos included in calls)" in text
    if case == "c13-ldlt":
        assert robot.ndof == LDLT_UNROLL_MAX + 1 and "for (j = 0; j < 13; ++j)" in text
    if case == "c7-solve":
        assert robot.ndof == FD_RECURSION_MAX + 1 and "static int c7_deriv_ldlt(" in text
    if case in ("rp3", "mixed3"):  # N <= FD_RECURSION_MAX: the lowered recursion
        assert f"static int {P}_deriv_ldlt(" not in text and f"{P}_forward_dynamics_derivatives_0(v, res);" in text


def test_the_tokenizer_counts_what_it_claims():
    """The counter itself, on hand-counted lines (so a wrong rule shows here first)."""
    k = {}
    assert count_statement("const r x = -a*b - c*d;", "P", k) == OpCount(adds=1, muls=2)
    assert count_statement("const r x = -a;", "P", k) == OpCount(adds=1)
    assert count_statement("const r x = -(1.0/2.0)*L2 + l2;", "P", k) == OpCount(adds=1, muls=1)
    assert count_statement("const r x = ((1.0/3.0))*(L1*L1);", "P", k) == OpCount(muls=2)
    assert count_statement("const r x = (1.0/(y*y));", "P", k) == OpCount(divs=1, muls=1)
    assert count_statement("if (!(d0 > 5.33e-15*fabs(a[0]))) return P_ERR_NOT_SPD;", "P", k) \
        == OpCount(muls=1, calls=1)
    assert count_statement("inertia[1] = inertia[3] = p->J[0][1][1] - x2;", "P", k) == OpCount(adds=1)
    assert count_statement("P_SINCOS(theta[1], s2, c_unused1);", "P", k) == OpCount(calls=1)
    assert count_body(["for (j = 0; j < 4; ++j) {", "    for (k = 0; k < j; ++k) s -= a[j * 4 + k] * b[k];",
                       "}"], "P", k) == OpCount(adds=6, muls=6)
    with pytest.raises(AssertionError, match="unknown call"):
        count_statement("x = exp(y);", "P", k)
    assert set(FUNCTIONS) >= {"mass_matrix", "forward_dynamics_ldlt"}
