"""The one validation of a robot's numbers (params.check_params, check_numbers): the same
rules for robot files, simulate's options and the Python API; every number fits the real
type it is written in; the magnitudes the C forms from them fit too, checked against the C."""
import math
import re

import numpy as np
import pytest

from conftest import DYNAMICS
from gen_rp import cli
from gen_rp.description import DescriptionError, Link, Robot
from gen_rp.ffi import load
from gen_rp.options import Options
from gen_rp.params import PARAMETERS, REAL_RANGE, Params, check_numbers, check_params
from gen_rp.pipeline import generate
from gen_rp.robot_file import load_robot

# Numbers that do not fit, per real type: (value, a word of the message).  A double holds
# any finite Python float, so its overflow is a magnitude (below) or not finite at all.
MISFITS = {"float": [(1e39, "overflows a float"), (-1e39, "overflows a float"),
                     (1e-39, "smallest normal float"), (-1e-300, "smallest normal float")],
           "double": [(1e-310, "smallest normal double"), (-5e-324, "smallest normal double")]}
ENTRIES = [(prm, idx) for prm in PARAMETERS for idx in prm.indices()]


def payload_robot(n=2):
    return Robot(links=[Link(tip_mass=0.5)] * n, name="arm", payload=True, source="arm.toml")


def _with(p: Params, name, link, idx, value) -> Params:
    a = np.array(getattr(p, name), float)
    a[((link,) if link is not None else ()) + idx] = value
    setattr(p, name, a)
    return p


@pytest.mark.parametrize("real", ["double", "float"])
@pytest.mark.parametrize("prm,idx", ENTRIES, ids=[f"{p.name}{i}" for p, i in ENTRIES])
def test_every_entry_of_every_parameter_is_checked_against_the_real_type(real, prm, idx):
    """Set one entry (of link 2, or of gravity) to a number that does not fit: refused in
    the style of each entry point, naming the entry; the same number in the other type fits
    or is refused for its own reason."""
    robot = payload_robot()
    link = 1 if prm.per_link else None
    for value, word in MISFITS[real]:
        p = _with(robot.params(), prm.name, link, idx, value)
        for where, name in (("arm.toml", f"arm.toml: {'link 2: ' if link is not None else ''}{prm.name}"),
                            ("options", f"--{prm.name.replace('_', '-')}"),
                            ("params", f"params.{prm.name}")):
            with pytest.raises(DescriptionError) as info:
                check_params(p, robot, real=real, where=where)
            message = str(info.value)
            assert message.startswith(name) and word in message and "\n" not in message, message
        if real == "float" and abs(value) > 1:  # stored in a float struct: inf
            with pytest.raises(DescriptionError, match="overflows a float"):
                check_params(p, robot, real=real, where="params", stored=True)


@pytest.mark.parametrize("real", ["double", "float"])
def test_every_parameter_of_a_robot_file_is_named_by_file_link_and_key(tmp_path, capsys, real):
    """Through gen-rp --robot: exit 2, one line with the file, the link and the key, nothing written."""
    base = {"L": "1.0", "mu": "2.0", "J": "8e-4", "tip_mass": "0.5"}
    cases = [(key, v, word) for key in base for v, word in MISFITS[real] if v > 0]  # signs: their own rules
    cases += [("gravity", v, word) for v, word in MISFITS[real]]
    for key, value, word in cases:
        numbers = dict(base)
        if key != "gravity":
            numbers[key] = repr(value)
        gravity = f"[0.0, {value!r}, -9.81]" if key == "gravity" else "[0.0, 0.0, -9.81]"
        text = f'name = "arm"\ngravity = {gravity}\n[[link]]\nL = 1.0\nmu = 2.0\n[[link]]\n' + \
            "".join(f"{k} = {v}\n" for k, v in numbers.items())
        f = tmp_path / "arm.toml"
        f.write_text(text)
        try:
            status = cli.main(["--robot", str(f), "--real", real, "--out", str(tmp_path / "out")])
        except SystemExit as exc:
            status = exc.code
        err = capsys.readouterr().err.strip()
        where = f"{f}: gravity" if key == "gravity" else f"{f}: link 2: {key}"
        assert status == 2 and len(err.splitlines()) == 1 and where in err and word in err, (key, value, err)
        assert not (tmp_path / "out").exists()


def test_stored_numbers_keep_what_the_struct_holds():
    """The API stores numbers, it writes no literal: subnormals of the type are kept, NaN and
    inf go to the C, whose own check answers P_ERR_NONFINITE; 1e-50 in a float would be 0."""
    robot = payload_robot()
    for real, value in (("double", 1e-310), ("float", 1e-40), ("double", math.nan), ("float", math.inf)):
        check_params(_with(robot.params(), "gravity", None, (0,), value), robot, real=real,
                     where="params", stored=True)
    with pytest.raises(DescriptionError, match=r"params.J\[1\]\[0\]\[1\] = 1e-50 would be stored as 0"):
        check_params(_with(robot.params(), "J", 1, (0, 1), 1e-50), robot, real="float", where="params", stored=True)


BAD_RULES = [  # (field, link, index, value, words): each refused by all three entry points
    ("L", 0, (), 0.0, "must be positive"),
    ("L", 1, (), -1.0, "must be positive"),
    ("mu", 1, (), -2.0, "must not be negative"),
    ("tip_mass", 0, (), -0.1, "must not be negative"),
    ("J", 1, (0, 1), 1.0, "positive semi-definite"),
    ("mu", 0, (), math.nan, "must be a finite number"),
    ("gravity", None, (2,), math.inf, "must be a finite number"),
]


@pytest.mark.parametrize("name,link,idx,value,word", BAD_RULES, ids=[f"{r[0]}={r[3]}" for r in BAD_RULES])
def test_one_rule_for_files_options_and_the_api(tmp_path, name, link, idx, value, word):
    robot = payload_robot()
    p = _with(robot.params(), name, link, idx, value)
    if name == "J":
        p.J[link][idx[::-1]] = value  # symmetric, not semi-definite
    for where in ("arm.toml", "options", "params"):
        with pytest.raises(DescriptionError, match=word):
            check_params(p, robot, where=where)
    if math.isfinite(value):  # the API leaves non-finite numbers to the C
        with pytest.raises(DescriptionError, match=word):
            check_params(p, robot, where="params", stored=True)
        fields = dict(L=p.L[link] if link is not None else 1.0, mu=p.mu[link] if link is not None else 2.0,
                      J=p.J[link].tolist() if link is not None else 8e-4)
        if name == "tip_mass":
            fields["tip_mass"] = value
        with pytest.raises(DescriptionError, match=word):  # a robot file's link: the same rule
            Link(**fields)


def test_an_asymmetric_J_is_refused_everywhere():
    robot = payload_robot()
    p = _with(robot.params(), "J", 0, (0, 1), 1e-4)
    for where, name in (("arm.toml", "arm.toml: link 1: J"), ("options", "--J (link 1)"), ("params", "params.J[0]")):
        with pytest.raises(DescriptionError, match=re.escape(f"{name} must be symmetric")):
            check_params(p, robot, where=where)


# --- a massless rod: allowed everywhere; I(Theta) is checked where it is used ----------------

MASSLESS = '''name = "light"
gravity = [0.0, -9.81, 0.0]
[[link]]
L = 1.0
mu = 2.0
[[link]]
L = 1.0
mu = 0.0
J = 0.0
tip_mass = {tip}
'''


def test_a_massless_rod_passes_every_entry_point_and_the_c_decides(tmp_path, capsys):
    """mu = 0 (with J = 0) is a valid description from a file, an option and the API.  With
    a tip mass the arm has a positive definite I at generic states; without one nothing
    moves with l_2, and the generated code answers P_ERR_NOT_SPD on every call."""
    rng = np.random.default_rng(3)
    theta = np.c_[rng.uniform(-2, 2, (20, 2)), rng.uniform(0.1, 0.9, (20, 2))]
    for tip, status in (("0.5", 0), ("0.0", 2)):
        f = tmp_path / "light.toml"
        f.write_text(MASSLESS.format(tip=tip))
        assert cli.main(["--robot", str(f), "--out", str(tmp_path / tip), "-q"]) == 0, capsys.readouterr().err
        robot = load_robot(f)
        check_numbers(robot, "float")
        p = robot.params()
        for where in ("options", "params"):
            check_params(p, robot, where=where, stored=where == "params")
        model = load(robot, out_dir=tmp_path / tip)  # the files just written
        model.params = p
        codes, _ = model.forward_dynamics(theta, np.zeros_like(theta), np.ones_like(theta))
        assert (codes == status).all(), (tip, codes)


def test_simulate_runs_a_robot_file_with_a_massless_rod(tmp_path, capsys):
    f = tmp_path / "light.toml"
    f.write_text(MASSLESS.format(tip="0.5"))
    status = cli.main(["simulate", "--robot", str(f), "--duration", "0.05", "--csv", str(tmp_path / "s.csv"),
                       "--no-plot", "-q"])
    assert status == 0, capsys.readouterr().err
    assert (tmp_path / "s.csv").read_text().startswith("t,q1,q2,l1,l2")


# --- magnitudes: the bound against the C -------------------------------------------------------

@pytest.mark.parametrize("real,name,value,word", [
    ("float", "mu", 1e20, "inertia scale"), ("double", "mu", 1e300, "inertia scale"),
    ("float", "L", 1e10, "inertia scale"), ("double", "L", 1e100, "inertia scale"),
    ("float", "tip_mass", 1e20, "inertia scale"), ("float", "J", 1e38, "inertia scale"),
    ("float", "gravity", 3e38, "gravity torque scale"), ("double", "gravity", 1e308, "gravity torque scale"),
    ("float", "L", 1e-37, "underflows"),
])
def test_magnitudes_that_overflow_name_the_number_and_the_reason(real, name, value, word):
    robot = payload_robot(3)
    p = robot.params()
    setattr(p, name, np.array([0.0, -value, 0.0]) if name == "gravity"
            else np.tile(np.eye(3) * value, (3, 1, 1)) if name == "J" else np.full(3, value))
    with pytest.raises(DescriptionError) as info:
        check_params(p, robot, real=real, where="options")
    message = str(info.value)
    assert word in message and f"--{name.replace('_', '-')}" in message and real in message, message


def _raw(model, p):
    """Copy p into the C struct without the setter's checks (to run the C where they refuse)."""
    for prm in model.robot.param_table:
        dst = model.ffi.cast(f"{model.prefix}_real *", model.ffi.addressof(getattr(model.c_params, prm.name)))
        for k, v in enumerate(np.asarray(getattr(p, prm.name), float).ravel()):
            dst[k] = float(v)


def _scaled(robot, name, value):
    p = robot.params()
    if name == "gravity":
        p.gravity = np.array([0.0, -value, 0.0])
    elif name == "J":
        p.J = np.tile(np.eye(3) * value, (robot.n, 1, 1))
    else:
        setattr(p, name, np.full(robot.n, value))
    return p


def _c_works(model, p, rng):
    """The O(n) forward dynamics, I, Re and the inverse dynamics at 20 states: finite, OK."""
    L = p.L.min()
    theta = np.c_[rng.uniform(-3, 3, (20, 3)), rng.uniform(0, 1, (20, 3)) * L]
    dtheta, u = rng.normal(size=theta.shape), rng.normal(size=theta.shape)
    with np.errstate(all="ignore"):
        s1, dd = model.forward_dynamics(theta, dtheta, u)
        I, Re = model.dynamics(theta, dtheta, u)
        s2, _ = model.inverse_dynamics(theta, dtheta, dtheta)
        s3, _ = model.forward_dynamics_ldlt(theta, dtheta, u)
    # the LDL^T may refuse a badly conditioned I (status 2: float precision, not range)
    return (s1 == 0).all() and (s2 == 0).all() and (s3 != 1).all() and np.isfinite(I).all() and np.isfinite(Re).all()


@pytest.mark.slow
@pytest.mark.parametrize("real", ["float", "double"])
def test_the_bound_accepts_only_what_the_c_computes_and_refuses_close_to_its_limit(real):
    """Scan each parameter over powers of ten upwards: every value check_params accepts runs
    in the C (finite, status OK), and the first one it refuses is at most 100x below the
    first that fails there.  Downwards (tiny robots), what it refuses for underflow fails."""
    robot = payload_robot(3)
    model, rng = load(robot, Options(real=real, functions=DYNAMICS)), np.random.default_rng(5)
    top = int(math.log10(REAL_RANGE[real][0]))
    for name in ("mu", "L", "J", "tip_mass", "gravity"):
        refused = failed = None
        for e in range(0, top + 1):
            p = _scaled(robot, name, 10.0 ** e)
            try:
                check_params(p, robot, real=real, where="params", stored=True)
                ok = True
            except DescriptionError:
                ok = False
                refused = e if refused is None else refused
            _raw(model, p)
            works = _c_works(model, p, rng)
            assert works or not ok, (name, e, "accepted but fails in the C")
            if not works and failed is None:
                failed = e
        assert refused is not None and failed is not None and failed - refused <= 2, (name, refused, failed)
        for e in range(-1, -top - 1, -1):
            p = _scaled(robot, name, 10.0 ** e)
            try:
                check_params(p, robot, real=real, where="params", stored=True)
            except DescriptionError as exc:
                if "underflows" in str(exc):
                    _raw(model, p)
                    assert not _c_works(model, p, rng), (name, e, "refused but works")


# --- the numbers of a description as code is generated ----------------------------------------

def test_generate_and_load_refuse_what_does_not_fit_the_real_type():
    heavy = Robot(links=[Link(), Link(mu=1e20)], name="heavy")
    generate(heavy)  # a double holds it
    for call in (lambda: generate(heavy, Options(real="float")), lambda: load(heavy, Options(real="float")),
                 lambda: generate(heavy, Options(real="float", bake=True))):
        with pytest.raises(DescriptionError, match="robot heavy: link 2: mu = 1e\\+20: the inertia scale"):
            call()


@pytest.mark.parametrize("link,word", [
    (Link(joint="R", extension=1e-39), "link 1: extension = 1e-39"),
    (Link(angle_stops=(-1e39, 1.0)), "link 1: angle_stops = -1e+39"),
    (Link(extension_stops=(1e-40, 0.5)), "link 1: extension_stops = 1e-40"),
])
def test_fixed_extensions_and_stops_are_literals_too(link, word):
    robot = Robot(links=[link], name="one")
    check_numbers(robot, "double")
    with pytest.raises(DescriptionError, match=re.escape(word)):
        check_numbers(robot, "float")


def test_seed_and_examples_fit_both_types():
    from pathlib import Path
    for f in sorted((Path(__file__).resolve().parents[1] / "examples").glob("*.toml")):
        for real in ("double", "float"):
            check_numbers(load_robot(f), real)
    for n in (1, 3, 40):
        check_numbers(Robot(n), "float")
