"""What embedded/run.py prints, and the measured block it writes into docs/embedded.md."""
from __future__ import annotations

import datetime
from pathlib import Path

from emb_goals import CONTROLLER, GOAL_FRAME_BYTES, GOAL_TEXT_BYTES, GOAL_TS_SHRINK, controller_text
from emb_host import KINEMATICS, TS_CHUNK, TS_CHUNKS
from emb_toolchain import versions

BEGIN, END = "<!-- embedded:begin -->", "<!-- embedded:end -->"
DYNAMICS = ("mass_matrix", "rhs", "dynamics", "forward_dynamics", "forward_dynamics_ldlt", "inverse_dynamics")
# function -> the name of its entry in the errors (task_space_run's trajectory is the example's)
ERROR_OF = {"task_space_run": "task_space", "task_space_tick": "task_space"}


def _functions(r):
    funcs = {}
    for _, f in r["files"].values():
        funcs.update(f)
    return funcs


def _row(r, short):
    """(.text, frame, path, outside, painted, instructions, error) of one function; None where
    not measured."""
    P = r["prefix"]
    full = short if short.startswith("task_space") else f"{P}_{short}"
    frame, path, ext = r["stack"].get(full, (None, None, set()))
    return (_functions(r).get(full), frame, path, bool(ext - {full}), r["measured_stack"].get(short),
            r["instructions"].get(short), r["errors"].get(ERROR_OF.get(short, short)))


def _task_space_line(r):
    e = r["tip_errors"]
    return (f"task space (task_space.c, Jacobian transpose + gravity): tip error {e[0]:.4f} m -> "
            f"{e[-1]:.2e} m after {TS_CHUNK * TS_CHUNKS} steps ({e[-1] / e[0]:.2%} of the first; "
            f"goal < {GOAL_TS_SHRINK:.0%}; host double: {r['host_tip_errors'][-1]:.2e} m); "
            f"trajectory against the host {r['errors']['task_space']:.1e}")


def table(results):
    lines = []
    add = lines.append
    for name, r in results.items():
        if name == "float cost":
            continue
        P = r["prefix"]
        add(f"\n{name}  ({r['target'].machine}; relative tolerance {r['tol']:g}; "
            f"{r['sim_steps']} RK4 steps compared)")
        for fname, ((text, data, bss), _) in r["files"].items():
            add(f"  {fname:<16} .text {text:6d}  .data {data:3d}  .bss {bss:3d}")
        add(f"  undefined: {' '.join(r['undefined'])}"
            + (f"   double precision: {r['forbidden'] + r['elf_double_helpers'] or 'none'}"
               if r["target"].real == "float" else ""))
        add(f"  {'function':<22}{'.text':>6}{'frame':>7}{'path':>7}{'painted':>9}{'instr/call':>12}"
            f"{'rel.err':>10}")
        for f in sorted(r["stack"], key=lambda s: (not s.startswith(P + "_") or "_sim_" in s, s)):
            short = f[len(P) + 1:] if f.startswith(P + "_") else f
            text, frame, path, ext, painted, instr, e = _row(r, short)
            add(f"  {short:<22}{text or 0:6d}{frame:7d}{path:6d}{'+' if ext else ' '}"
                + (f"{painted:9d}" if painted is not None else " " * 9)
                + (f"{instr:12.0f}" if instr is not None else " " * 12)
                + (f"{e:10.1e}" if e is not None else ""))
        if r["tip_errors"] is not None:
            add("  " + _task_space_line(r))
    fc = results.get("float cost")
    add("\n  frame: own stack frame (-fstack-usage); path: worst down the call graph "
        "(-fcallgraph-info), '+' = plus libm/libc; painted: measured under QEMU, libm included")
    add("  instr/call: guest instructions counted by QEMU -icount (SysTick calibrated by a "
        "2-instruction loop), loop and call overhead included; not cycles")
    if fc:
        add("\n" + _float_cost(fc))
    r = _build(results, "rp3 m4f float -Os")
    if r:
        add(_goals(r))
    return "\n".join(lines)


def _build(results, name):
    return next((v for k, v in results.items() if k == name), None)


def _float_cost(fc):
    return (f"float vs double forward_dynamics, host builds, {fc['states']} random states of the "
            f"seed's robot: median {fc['median']:.1e}, 99% {fc['p99']:.1e}, worst {fc['worst']:.1e} "
            f"(cond(I) {fc['worst_cond']:.0f} there); {fc['failed']} not solved;\n  cond(I) up to "
            f"{fc['max_cond']:.0f}, error / (cond(I) 2^-24) up to {fc['max_over_cond']:.2f}")


def _goals(r):
    text = controller_text(r)
    frame = max(v[0] for v in r["stack"].values())
    return (f"goals, rp3 float M4F -Os: .text {text} B of what a controller links ({', '.join(CONTROLLER)}; "
            f"<= {GOAL_TEXT_BYTES}; the whole rp3.o: {r['files']['rp3.o'][0][0]} B), worst frame {frame} B "
            f"(<= {GOAL_FRAME_BYTES}), forward_dynamics {r['instructions']['forward_dynamics']:.0f} "
            "instructions per call")


# ---- docs/embedded.md -------------------------------------------------------------------

def split_docs(text):
    """(before, after) the measured block; ValueError if the markers are not there once each."""
    if text.count(BEGIN) != 1 or text.count(END) != 1 or text.index(BEGIN) > text.index(END):
        raise ValueError(f"no block between {BEGIN} and {END} to rewrite")
    return text[:text.index(BEGIN) + len(BEGIN)], text[text.index(END):]


def _cell(v, fmt):
    return "" if v is None else format(v, fmt)


def docs_block(results, date, tools):
    """The markdown of the measured block (without the markers)."""
    m4, m3 = _build(results, "rp3 m4f float -Os"), _build(results, "rp3 m3 double -Os")
    out = [f"Measured {date} by `make embedded` (`embedded/run.py`, {tools}); this block is "
           "written by that command. Per function of rp3: .text in bytes (`nm`), own frame and "
           "painted stack in bytes, instructions per call (QEMU), relative error against the "
           "host's double build (the worst over the 12 states; for task_space the trajectory):", "",
           "| rp3 | M4F float -Os .text | frame / painted | instructions | error "
           "| M3 double -Os .text | instructions | error |", "|---|---:|---:|---:|---:|---:|---:|---:|"]
    names = [*DYNAMICS, *KINEMATICS, "simulate", "task_space_tick", "task_space_run"]
    for short in names:
        t4, frame, _, _, painted, i4, e4 = _row(m4, short)
        t3, _, _, _, _, i3, e3 = _row(m3, short)
        if short == "task_space_tick":  # the trajectory's error is task_space_run's row
            e4 = e3 = None
        stack = "" if frame is None else f"{frame} / {painted}" if painted is not None else f"{frame}"
        label = {"simulate": "simulate (one RK4 step, rp3_sim.c)",
                 "task_space_tick": "task_space_tick (task_space.c)",
                 "task_space_run": "task_space_run (the closed loop)"}.get(short, short)
        if short == "task_space_run":  # measured as the tick; a step adds forward_dynamics
            i4 = i3 = None
        out.append(f"| {label} | {_cell(t4, 'd')} | {stack} | {_cell(i4, '.0f')} | {_cell(e4, '.1e')} "
                   f"| {_cell(t3, 'd')} | {_cell(i3, '.0f')} | {_cell(e3, '.1e')} |")
    out += ["", "Every build: the generated objects' .text, instructions per call, the worst "
            "relative error over every function compared:", "",
            "| build | .text of P.o + P_sim.o | forward_dynamics | tip_pose | tip_jacobian "
            "| tip_bias | gravity | energy | worst error |", "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for name, r in results.items():
        if name == "float cost":
            continue
        P = r["prefix"]
        text = sum(r["files"][f][0][0] for f in (f"{P}.o", f"{P}_sim.o"))
        ins = [_cell(r["instructions"].get(f), ".0f")
               for f in ("forward_dynamics", "tip_pose", "tip_jacobian", "tip_bias", "gravity", "energy")]
        out.append(f"| {name} | {text} | " + " | ".join(ins) + f" | {max(r['errors'].values()):.1e} |")
    out += ["", _goals(m4).replace("goals, rp3 float M4F -Os:", "Goals, rp3 float M4F -Os:") + ".",
            "", _task_space_line(m4).replace("task space", "Task space", 1) + f"; on the M3 in double: "
            f"{m3['tip_errors'][-1]:.2e} m, {m3['errors']['task_space']:.1e} against the host.",
            "", _float_cost(results["float cost"]).replace("float vs double", "Float against double")
            .replace("\n ", "") + "."]
    hooked = _build(results, "rp3 m4f float -Os +sincos hook")
    if hooked:
        out += ["", f"With the P_SINCOS hook (fw_sincos.c, M4F float -Os): forward_dynamics "
                f"{hooked['instructions']['forward_dynamics']:.0f} instructions instead of "
                f"{m4['instructions']['forward_dynamics']:.0f}, tip_jacobian "
                f"{hooked['instructions']['tip_jacobian']:.0f} instead of {m4['instructions']['tip_jacobian']:.0f}; "
                f"worst error {max(hooked['errors'].values()):.1e}; no sinf/cosf left."]
    return "\n".join(out)


def write_docs(path, results, date=None):
    """Rewrite the block between the markers of path, the rest byte for byte (write_files)."""
    from gen_rp.files import write_files

    path = Path(path)
    before, after = split_docs(path.read_text())
    date = date or datetime.date.today().isoformat()
    text = f"{before}\n{docs_block(results, date, versions())}\n{after}"
    write_files({path.name: text}, path.parent)
    return text
