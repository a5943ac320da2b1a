"""The tables of the benchmark as markdown: printed, and the same text written between the
<!-- bench:begin --> and <!-- bench:end --> markers of docs/benchmarks.md (issue 15: tables of
measured figures are written by the command that measures them).

Every ratio is theirs / ours from one run (above 1: gen-rp faster).
"""
from __future__ import annotations

from pathlib import Path

BEGIN, END = "<!-- bench:begin -->", "<!-- bench:end -->"

# Our function(s) -> Pinocchio's counterpart and CasADi's (one or more SX models of the same).
GROUPS = [
    dict(title="I and Re at one state", ours=["mass_matrix+rhs", "dynamics"], pin="crba+nonLinearEffects",
         cas=["crba+rnea"]),
    dict(title="Forward dynamics (ours: the O(n) recursion and the LDL^T route)",
         ours=["forward_dynamics", "forward_dynamics_ldlt"], pin="aba", cas=["aba"]),
    dict(title="Inverse dynamics", ours=["inverse_dynamics"], pin="rnea", cas=["rnea"]),
    dict(title="Tip pose and Jacobian (ours: P_tip_pose then P_tip_jacobian, and the fused P_tip_pose_jacobian; "
               "Pinocchio at the tip frame, LOCAL_WORLD_ALIGNED; CasADi: its tip_pose then its tip_jacobian)",
         ours=["tip_pose+tip_jacobian", "tip_pose_jacobian"], pin="framesForwardKinematics+computeFrameJacobian",
         cas=["tip_pose+tip_jacobian"]),
    dict(title="Gravity (CasADi two ways: the RNEA at zero velocity and acceleration, and casadi.gradient of V)",
         ours=["gravity"], pin="computeGeneralizedGravity", cas=["gravity_rnea", "gravity_dV"]),
    # issue 17: each pair computes the same outputs (agreement, above)
    dict(title="Inverse-dynamics derivatives du/dtheta, du/ddtheta (CasADi: casadi.jacobian of its RNEA)",
         ours=["inverse_dynamics_derivatives"], pin=None, cas=["rnea_derivatives"], short="ID derivatives"),
    dict(title="The same and I = du/dddtheta, the outputs of Pinocchio's computeRNEADerivatives "
               "(ours: P_inverse_dynamics_derivatives then P_mass_matrix)",
         ours=["inverse_dynamics_derivatives+mass_matrix"], pin="computeRNEADerivatives", cas=[],
         short="ID derivatives and I"),
    dict(title="Forward-dynamics derivatives: ddtheta, dFD/dtheta, dFD/ddtheta, I^-1 (Pinocchio: "
               "computeABADerivatives; CasADi: its ABA and casadi.jacobian of it)",
         ours=["forward_dynamics_derivatives"], pin="computeABADerivatives", cas=["aba_derivatives"],
         short="FD derivatives and I^-1"),
]
DYNAMICS = ["mass_matrix+rhs", "dynamics", "forward_dynamics", "forward_dynamics_ldlt", "inverse_dynamics"]
KINEMATICS = ["tip_pose+tip_jacobian", "tip_pose_jacobian", "gravity"]
DERIVATIVES = ["inverse_dynamics_derivatives", "inverse_dynamics_derivatives+mass_matrix", "forward_dynamics_derivatives"]
PIN_OF = {f: g["pin"] for g in GROUPS for f in g["ours"]}
CAS_OF = {f: g["cas"] for g in GROUPS for f in g["ours"]}

# issue -> n -> our function -> Pinocchio's ns / ours at least; CasADi's at least CASADI_GOAL
PIN_GOALS = {8: {3: dict(dynamics=20, forward_dynamics=20, inverse_dynamics=20),
                 10: dict(dynamics=10, forward_dynamics=10, inverse_dynamics=10),
                 20: dict(dynamics=8, forward_dynamics=10, inverse_dynamics=8)},
             16: {3: {"tip_pose+tip_jacobian": 10, "tip_pose_jacobian": 10, "gravity": 10},
                  20: {"tip_pose+tip_jacobian": 5, "tip_pose_jacobian": 5, "gravity": 5}},
             17: {n: {"inverse_dynamics_derivatives+mass_matrix": g, "forward_dynamics_derivatives": g}
                  for n, g in ((3, 10), (10, 5), (20, 5))}}
CASADI_GOAL = 1.5
CASADI_FNS = {8: ["dynamics", "forward_dynamics", "inverse_dynamics"], 16: KINEMATICS,
              17: ["inverse_dynamics_derivatives", "forward_dynamics_derivatives"]}


def pin_goal(n: int, fn: str):
    if fn == "mass_matrix+rhs":
        return None
    fn = fn.replace("_ldlt", "")
    return next((g[n][fn] for g in PIN_GOALS.values() if fn in g.get(n, {})), None)


def table(header: list, rows: list) -> str:
    widths = [max(len(str(h)), *(len(str(r[k])) for r in rows)) for k, h in enumerate(header)]
    line = lambda cells: "| " + " | ".join(str(c).rjust(w) for c, w in zip(cells, widths)) + " |"  # noqa: E731
    return "\n".join([line(header), "|" + "|".join("-" * (w + 2) for w in widths) + "|"] +
                     [line(r) for r in rows])


def ns(x) -> str:
    return "-" if x is None else (f"{x:.0f}" if x >= 100 else f"{x:.1f}")


def ratio(theirs, ours, goal=None) -> str:
    if theirs is None or ours is None:
        return "-"
    r = theirs / ours
    return f"{r:.2f}x" + ("" if goal is None or r >= goal else " (<goal)")


def present(results: dict, names: list) -> list:
    """Our functions timed at every n, in table order."""
    return [f for f in names if results and all(f in r["ours"] for r in results.values())]


def best_casadi(r: dict, fn: str):
    """CasADi's fastest model of our function fn at one n: (name, ns)."""
    got = [(c, r["casadi"][c]) for c in CAS_OF[fn] if c in r["casadi"]]
    return min(got, key=lambda x: x[1]) if got else (None, None)


# --- speed ------------------------------------------------------------------------------------
def speed_tables(results: dict, has_pin: bool) -> str:
    fns = present(results, DYNAMICS + KINEMATICS + DERIVATIVES)
    out = ["### C speed, ns per call (same robot, same states, same run)",
           f"Ratios are their ns / ours: above 1 gen-rp is faster; `(<goal)` marks a ratio under its "
           f"goal (issue 8 for the dynamics, issue 16 for pose, Jacobian and gravity, issue 17 for the "
           f"derivatives; CasADi >= {CASADI_GOAL}x).\n"]
    for g in GROUPS:
        mine = [f for f in g["ours"] if f in fns]
        if not mine:
            continue
        with_pin = has_pin and g["pin"] is not None
        header = ["n"] + [f"ours {f}" for f in mine] + ([f"Pinocchio {g['pin']}"] if with_pin else []) + \
            [f"CasADi {c}" for c in g["cas"]]
        for f in mine:
            header += ([f"Pin/{f}"] if with_pin else []) + [f"CasADi {c}/{f}" if len(g["cas"]) > 1 else
                                                              f"CasADi/{f}" for c in g["cas"]]
        rows = []
        for n, r in results.items():
            pin = r.get("pinocchio", {}).get(g["pin"])
            cas = [r["casadi"].get(c) for c in g["cas"]]
            row = [n] + [ns(r["ours"][f]) for f in mine] + ([ns(pin)] if with_pin else []) + [ns(c) for c in cas]
            for f in mine:
                row += ([ratio(pin, r["ours"][f], pin_goal(n, f))] if with_pin else []) + \
                    [ratio(c, r["ours"][f], CASADI_GOAL) for c in cas]
            rows.append(row)
        out.append(f"#### {g['title']}\n\n" + table(header, rows) + "\n")
    return "\n".join(out)


def floor_tables(results: dict, floors: list) -> str:
    has_sleef = "sleef" in floors
    cols = "libm / SLEEF / lookup" if has_sleef else "libm / lookup"
    out = ["### The floors: the P_SINCOS hook bound to other sine/cosine pairs, and the C without its checks",
           "libm: the default (gcc fuses sin+cos into one glibc sincos call); SLEEF: Sleef_sincos_u10, "
           "one scalar call per angle; lookup: values computed before timing, looked up per angle "
           "(about a hash and a load), so 'lookup' is the figure with trigonometry nearly free.  "
           f"'sincos' is one pair timed alone.  Each cell: {cols} ns (trig share = 1 - lookup / libm).\n"]
    for names in (DYNAMICS, KINEMATICS, DERIVATIVES):
        fns = present(results, names)
        if not fns:
            continue
        rows = []
        for n, r in results.items():
            def cell(f, share=True):
                vals = [r["ours"][f]] + ([r["ours_sleef"][f]] if has_sleef else []) + [r["ours_table"][f]]
                text = " / ".join(ns(v) for v in vals)
                return text + (f" ({max(0.0, 1 - vals[-1] / vals[0]):.0%})" if share else "")
            rows.append([n, cell("sincos", share=False)] + [cell(f) for f in fns])
        out.append(table(["n", "sincos"] + fns, rows) + "\n")
    fns = [f for f in present(results, DYNAMICS + KINEMATICS + DERIVATIVES) if all(f in r.get("ours_unchecked", {})
                                                                      for r in results.values())]
    if fns:
        rows = [[n] + [f"{ns(r['ours'][f])} / {ns(r['ours_unchecked'][f])} "
                       f"({max(0.0, 1 - r['ours_unchecked'][f] / r['ours'][f]):.0%})" for f in fns]
                for n, r in results.items()]
        out.append("The NaN/inf checks (every input read and every output, before anything is written): "
                   "ns with them / without them (a copy of our C with the check lines stripped; the "
                   "same outputs on every bench state), and their share.\n\n" + table(["n"] + fns, rows) + "\n")
    return "\n".join(out)


def _ir(d) -> tuple:
    return ("-", "-") if d is None else (f"{d['ir']:.0f}", f"{d['libm']:.0f}")


def instruction_table(results: dict) -> str:
    counted = {n: r for n, r in results.items() if r.get("instructions")}
    if not counted:
        return ""
    rows = []
    for n, r in counted.items():
        ir, ops = r["instructions"], r.get("ops", {})
        for f in present(results, DYNAMICS + KINEMATICS + DERIVATIVES):
            for c in CAS_OF[f] or [None]:
                rows.append([n, f, *_ir(ir["ours"].get(f)), _ir(ir.get("ours_unchecked", {}).get(f))[0],
                             ops.get("ours", {}).get(f, "-"),
                             *_ir(ir.get("pinocchio", {}).get(PIN_OF[f])), c or "-", *_ir(ir["casadi"].get(c)),
                             ops.get("casadi", {}).get(c, "-")])
        rows.append([n, "sincos (one pair)", *_ir(ir["ours"].get("sincos"))] + ["-"] * 8)
    return ("### Instructions per call (callgrind, the same drivers and states)\n"
            "Ir: instructions per call, the mean over calls cycling through the 16 states (a count the "
            "load on the machine does not move); libm: those of them inside libm (sine and cosine); "
            "unchecked: ours without the NaN/inf checks; "
            "ops: the arithmetic of the C (adds, muls, divs; section Operations).\n\n" +
            table(["n", "ours", "gen-rp Ir", "libm", "unchecked", "ops", "Pinocchio Ir", "libm", "CasADi model", "Ir", "libm",
                   "ops"], rows) + "\n")


# --- goals ------------------------------------------------------------------------------------
def _bounds(r: dict, fn: str, who: str, theirs: str) -> list:
    """The measured bound of a ratio: theirs over ours with our trig nearly free (the lookup
    hook), and callgrind's counts: instruction ratio, theirs over our libm instructions alone."""
    out = [f"{r[who][theirs] / r[v][fn]:.1f}x" if r.get(v, {}).get(fn) else "-" for v in ("ours_table", "ours_unchecked")]
    ir = r.get("instructions") or {}
    mine, other = ir.get("ours", {}).get(fn), ir.get(who, {}).get(theirs)
    if mine and other:
        count = r.get("ops", {}).get("ours_sincos_pairs", {}).get(fn)
        pairs = f", {count} sincos" if count is not None else ""
        out += [f"{mine['ir']:.0f} ({mine['libm']:.0f} libm{pairs})", f"{other['ir']:.0f} ({other['libm']:.0f} libm)",
                f"{other['ir'] / mine['ir']:.1f}x", f"{other['ir'] / max(mine['libm'], 1):.1f}x"]
    else:
        out += ["-"] * 4
    return out


BOUND_HEAD = ["with lookup sin/cos", "with no checks", "our Ir", "their Ir", "Ir ratio", "their Ir / our libm Ir"]
BOUND_NOTE = ("'with lookup sin/cos': their ns over ours with the P_SINCOS hook bound to the lookup; "
              "'with no checks': over our C with its NaN/inf checks stripped (a copy, the same outputs); "
              "'Ir': callgrind's instructions per call (at the n it counts), with those in libm's sine and cosine "
              "and the sine-cosine pairs our C evaluates; 'their Ir / our libm Ir': the instruction ratio if "
              "nothing but our libm calls were left.")


def goals(results: dict) -> str:
    rows = []
    for issue, by_n in PIN_GOALS.items():
        for n, fns in by_n.items():
            r = results.get(n)
            for fn, goal in fns.items():
                pfn = PIN_OF[fn]
                if not r or "pinocchio" not in r or fn not in r["ours"]:
                    rows.append([issue, n, fn, pfn, f">= {goal}x", "not in this run", "-"] + ["-"] * len(BOUND_HEAD))
                    continue
                got = r["pinocchio"][pfn] / r["ours"][fn]
                verdict = "met" if got >= goal else f"NOT met ({got / goal:.0%} of it)"
                rows.append([issue, n, fn, pfn, f">= {goal}x", f"{got:.1f}x", verdict] + _bounds(r, fn, "pinocchio", pfn))
    out = ["### The goals on this run\n", "#### Against Pinocchio\n",
           table(["issue", "n", "ours", "Pinocchio", "goal", "ratio", "verdict"] + BOUND_HEAD, rows) + "\n",
           f"#### Against CasADi's fastest model of each function, goal >= {CASADI_GOAL}x at every n\n"]
    summary, rows = [], []
    for issue, names in CASADI_FNS.items():
        for fn in present(results, names):
            got = {n: best_casadi(r, fn) for n, r in results.items()}
            ratios = {n: c[1] / results[n]["ours"][fn] for n, c in got.items() if c[1] is not None}
            missed = [n for n, x in ratios.items() if x < CASADI_GOAL]
            summary.append(f"- issue {issue}, {fn}: " + (
                "met at every n" if not missed else
                f"NOT met at n = {', '.join(map(str, missed))} ({min(ratios.values()):.2f}x to "
                f"{max(ratios.values()):.2f}x over all n)"))
            for n in missed:
                if results[n].get("instructions"):
                    c = got[n][0]
                    rows.append([n, fn, c, f"{ratios[n]:.2f}x"] + _bounds(results[n], fn, "casadi", c))
    out.append("\n".join(summary) + "\n")
    if rows:
        out.append("Where it is missed at the n counted by callgrind:\n\n" +
                   table(["n", "ours", "CasADi", "ratio"] + BOUND_HEAD, rows) + "\n")
    out.append(BOUND_NOTE + "\n")
    return "\n".join(out)


# --- the docs block ---------------------------------------------------------------------------
def replace_block(doc: str, block: str) -> str:
    """doc with the text between the markers replaced; refuses a doc without exactly one pair."""
    if doc.count(BEGIN) != 1 or doc.count(END) != 1 or doc.index(BEGIN) > doc.index(END):
        raise ValueError(f"expected one {BEGIN} ... {END} pair")
    head, rest = doc.split(BEGIN)
    _, tail = rest.split(END)
    return f"{head}{BEGIN}\n{block.strip()}\n{END}{tail}"


def write_docs(path: Path, block: str, png: bytes = None, png_name: str = "bench.png"):
    """The block into path between the markers and the plot beside it, both or neither."""
    from gen_rp.files import write_files

    path = Path(path)
    files = {path.name: replace_block(path.read_text(), block)}
    if png is not None:
        files[png_name] = png
    return write_files(files, path.parent)
