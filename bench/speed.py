"""The speed section of the benchmark: build every driver, check that the three
implementations compute the same thing on every bench state, then time them in rounds over
every n (keeping each figure's best), and count instructions per call under callgrind.

    results[n] = dict(agreement=..., ours={label: ns}, casadi=..., pinocchio=...,
                      ours_table=..., ours_sleef=..., ours_unchecked=...,
                      instructions={who: {label: dict(ir, libm)}}, ops={"ours"|"casadi": {label: n}})
ours_table and ours_sleef bind the sine/cosine hook to a lookup and to SLEEF; ours_unchecked is
our C without its NaN/inf checks (what they cost).
"""
from __future__ import annotations

import numpy as np

import instructions
from harness import N_STATES, Harness, build_pinocchio, sleef_available

from gen_rp.description import Robot

TOLERANCE = 1e-9   # relative to max(1, |value|): beyond it the figures compare unlike things
DERIVATIVE_KEYS = ("du_dtheta", "du_ddtheta", "fdd_ddtheta", "dfd_dtheta", "dfd_ddtheta", "dfd_du")


def _rel(a, b) -> float:
    return float(np.abs(np.asarray(a) - np.asarray(b)).max() / max(1.0, np.abs(b).max()))


def _compare(h: Harness, ours: dict, ref: dict, state: int, gravity: list) -> dict:
    u = h.st["u"][state]
    d = {"M": _rel(ref["M"], ours["dynamics_M"]), "Re": _rel(u - ref["bias"], ours["dynamics_Re"]),
         "forward_dynamics": _rel(ref["aba"], ours["forward_dynamics"])}
    if "forward_dynamics_ldlt" in ours:
        d["forward_dynamics_ldlt"] = _rel(ref["aba"], ours["forward_dynamics_ldlt"])
    if "inverse_dynamics" in ours:
        d["inverse_dynamics"] = _rel(ref["rnea"], ours["inverse_dynamics"])
    if "tip_jacobian" in ours:
        for key in ("tip_position", "tip_rotation", "tip_jacobian"):
            d[key] = _rel(ref[key], ours[key])
        for key in gravity:
            d[key] = _rel(ref[key], ours["gravity"])
    for key in DERIVATIVE_KEYS:   # issue 17; Pinocchio's RNEA derivatives give I too
        if key in ours and key in ref:
            d[key] = _rel(ref[key], ours[key])
    if "rnea_M" in ref:
        d["rnea_M"] = _rel(ref["rnea_M"], ours["mass_matrix"])
    return d


def agreement(h: Harness, pin_exe) -> dict:
    """Worst relative difference over the bench states of CasADi's and Pinocchio's outputs
    from ours, per output: the check that the three time the same thing."""
    out = {}
    for state in range(N_STATES):
        ours = h.check_ours(state=state)
        if ours["status"][0] != 0:
            raise RuntimeError(f"{h.P}: a function of ours failed at bench state {state}")
        found = {"casadi": _compare(h, ours, h.check_casadi(state), state, ["gravity_rnea", "gravity_dV"])}
        if pin_exe:
            found["pinocchio"] = _compare(h, ours, h.check_pinocchio(pin_exe, state), state, ["gravity"])
        found["ours (mass_matrix, rhs vs dynamics)"] = {"mass_matrix": _rel(ours["mass_matrix"], ours["dynamics_M"]),
                                                        "rhs": _rel(ours["rhs"], ours["dynamics_Re"])}
        unchecked = h.check_ours("unchecked", state)   # the copy without NaN/inf checks: the same numbers
        found["ours unchecked"] = {k: _rel(unchecked[k], v) for k, v in ours.items() if k != "status"}
        for who, d in found.items():
            for key, v in d.items():
                out.setdefault(who, {})[key] = max(v, out.get(who, {}).get(key, 0.0))
    return out


def measure(sizes, args, generated: dict, log=print) -> tuple:
    """(results per n, whether Pinocchio was built, the trig floors measured)."""
    pin_exe = None
    if not args.no_pin:
        log("(building the Pinocchio driver if needed: about 3 minutes the first time)")
        try:
            pin_exe = build_pinocchio()
        except Exception as exc:  # noqa: BLE001 - say why and go on without it
            log(f"Pinocchio's C++ could not be built, no Pinocchio columns: {exc}")
    floors = ["table"] + (["sleef"] if sleef_available() else [])
    variants = floors + ["unchecked"]
    if "sleef" not in floors:
        log("(no sleef.h: `make bench` installs libsleef-dev; the SLEEF column is left out)")
    harnesses, results = {}, {}
    for n in sizes:
        log(f"(n = {n}: building, checking the {N_STATES} states)")
        h = harnesses[n] = Harness(Robot(n), generated.get(n), runs=args.runs, target_ms=args.target_ms)
        results[n] = dict(agreement=agreement(h, pin_exe),
                          functions=dict(ldlt=h.has_ldlt, inverse_dynamics=h.has_id, kinematics=h.has_kin,
                                         derivatives=h.has_deriv))
        for trig in variants:
            h.check_ours(trig)   # builds the variants before any timing starts
    # Rounds over every n and every implementation, keeping each figure's best: a burst of
    # load from elsewhere then spoils one sample, not one implementation's column.
    for rnd in range(args.rounds):
        log(f"(timing, round {rnd + 1} of {args.rounds})")
        for n, h in harnesses.items():
            figures = dict(ours=h.ours, casadi=h.casadi, **{f"ours_{t}": (lambda t=t, h=h: h.ours(t)) for t in variants})
            if pin_exe:
                figures["pinocchio"] = lambda h=h: h.pinocchio(pin_exe)
            for who, timed in figures.items():
                best = results[n].setdefault(who, {})
                for label, value in timed().items():
                    best[label] = min(value, best.get(label, value))
    counted = [n for n in args.count_sizes if n in harnesses]
    if counted and not instructions.available():
        log("(no valgrind or <valgrind/callgrind.h>: no instruction counts)")
        counted = []
    for n in counted:
        log(f"(n = {n}: counting instructions under callgrind)")
        results[n]["instructions"] = {who: instructions.count(cmd)
                                      for who, cmd in harnesses[n].commands(pin_exe).items()}
        results[n]["ops"] = arithmetic(harnesses[n])
    return results, pin_exe is not None, floors


def arithmetic(h: Harness) -> dict:
    """Adds + muls + divs of each timed label: ours from the generator's count, CasADi's SX."""
    from casadi_model import op_count

    P = h.P
    ours = {k[len(P) + 1:]: v.arithmetic for k, v in h.generated.ops.items()}
    cas = {k: sum(op_count(f)[x] for x in ("adds", "muls", "divs")) for k, f in h.casadi_functions.items()}
    for d, a, b in ((ours, "mass_matrix", "rhs"), (ours, "tip_pose", "tip_jacobian"), (cas, "tip_pose", "tip_jacobian"),
                    (ours, "inverse_dynamics_derivatives", "mass_matrix")):
        if a in d and b in d:
            d[f"{a}+{b}"] = d[a] + d[b]
    cas["crba+rnea"] = cas.get("dynamics")
    pairs = {k[len(P) + 1:]: v.calls // 2 for k, v in h.generated.ops.items()}  # sin and cos count 2 calls
    for a, b in (("mass_matrix", "rhs"), ("tip_pose", "tip_jacobian"), ("inverse_dynamics_derivatives", "mass_matrix")):
        if a in pairs and b in pairs:
            pairs[f"{a}+{b}"] = pairs[a] + pairs[b]
    return dict(ours=ours, casadi=cas, ours_sincos_pairs=pairs)


def agreement_line(results: dict) -> str:
    worst = max((v for r in results.values() for d in r["agreement"].values() for v in d.values()), default=0)
    keys = sorted({k for r in results.values() for d in r["agreement"].values() for k in d})
    text = (f"Agreement before timing, over the {N_STATES} bench states of every n ({', '.join(keys)}; CasADi and "
            f"Pinocchio against ours, relative to max(1, |value|)): worst {worst:.1e}.")
    if worst > TOLERANCE:
        text += "\n\n**WARNING: the implementations disagree; the figures below do not compare like with like.**"
    return text + "\n"
