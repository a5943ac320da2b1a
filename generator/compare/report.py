"""gen-rp compare's outputs: the terminal table, the CSV, the PNG, the Markdown table and
the block of a Markdown page (docs/compare.md) that the command itself rewrites."""
from __future__ import annotations

import csv
import io
import os
import platform
import re
import subprocess
from pathlib import Path

from ..derive.methods import METHODS

GOAL_FRACTION = 0.1  # issue 9: Gibbs-Appell under 0.1 of the seed's count
BEGIN, END = "<!-- compare:begin -->", "<!-- compare:end -->"

COLUMNS = ("n", "method", "status", "derive_s", "to_inputs_s", "cse_s", "compile_s",
           "I_adds", "I_muls", "I_divs", "I_calls", "Re_adds", "Re_muls", "Re_divs", "Re_calls",
           "ops", "seed_ops", "ops_per_seed", "ns_per_eval", "max_rel_diff", "exact")
COLUMN_MEANING = {
    "derive_s": "the method's own derivation, s",
    "to_inputs_s": "methods.for_generator (sin/cos -> s/c, SymEngine -> SymPy), s",
    "cse_s": "pipeline.generate: CSE, lowering and printing of the C, s",
    "compile_s": "gcc of the generated C with the timing harness, s",
    "ops": "adds + muls + divs of P_mass_matrix + P_rhs after CSE",
    "seed_ops": "the seed's formula 157n^2-168n+92 + 197n^2-265n+109",
    "ns_per_eval": "one P_mass_matrix + P_rhs call in a C loop, CPU ns (best of --repeat x 21 runs of >= 10 ms)",
    "max_rel_diff": "max over random states of |X - X_GA| / max |X_GA| for X = I, Re (compiled C)",
    "exact": "whether the difference from Gibbs-Appell reduces to 0 mod s^2 + c^2 = 1 "
             "(n <= --exact-up-to; '-': not checked)",
}
TABLE = (("n", "n"), ("method", "method"), ("derive s", "derive_s"), ("to inputs s", "to_inputs_s"),
         ("CSE s", "cse_s"), ("I ops a/m/d/c", "I"), ("Re ops a/m/d/c", "Re"), ("ops I+Re", "ops"),
         ("seed", "seed_ops"), ("/seed", "ops_per_seed"), ("ns/eval", "ns_per_eval"),
         ("max rel diff", "max_rel_diff"), ("exact", "exact"))


def _fmt(row, key):
    v = row.get(key)
    if v is None:
        return "-"
    if key.endswith("_s"):
        return f"{v:.2f}"
    if key == "ops_per_seed":
        return f"{v:.3f}"
    if key == "ns_per_eval":
        return f"{v:.1f}"
    if key == "max_rel_diff":
        return f"{v:.1e}"
    return str(v)


def _cells(row) -> list:
    out = []
    for _, key in TABLE:
        if key in ("I", "Re"):
            out.append("-" if row.get(f"{key}_adds") is None else
                       "/".join(str(row[f"{key}_{k}"]) for k in ("adds", "muls", "divs", "calls")))
        elif row["status"] != "ok" and key not in ("n", "method", "seed_ops"):
            out.append(row["status"] if key == "derive_s" else "")
        else:
            out.append(_fmt(row, key))
    return out


def table_text(rows) -> str:
    head = [h for h, _ in TABLE]
    body = [_cells(r) for r in rows]
    width = [max(len(x) for x in col) for col in zip(head, *body)]
    line = lambda cells: "  ".join(c.rjust(w) if k != 1 else c.ljust(w)  # noqa: E731
                                   for k, (c, w) in enumerate(zip(cells, width))).rstrip()
    return "\n".join([line(head), line(["-" * w for w in width])] + [line(c) for c in body]) + "\n"


def table_markdown(rows) -> str:
    head = [h for h, _ in TABLE]
    out = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    out += ["| " + " | ".join(_cells(r)) + " |" for r in rows]
    return "\n".join(out) + "\n"


def csv_text(rows) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=COLUMNS, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else repr(r[k]) if isinstance(r[k], float) else r[k])
                    for k in COLUMNS})
    return buf.getvalue()


def goal_lines(rows) -> list:
    """Issue 9's performance goal, for the n that were compared."""
    ok = {(r["n"], r["method"]): r for r in rows if r["status"] == "ok"}
    out = []
    ga = sorted((n, r) for (n, m), r in ok.items() if m == "gibbs-appell")
    if ga:
        bad = [n for n, r in ga if r["ops_per_seed"] >= GOAL_FRACTION]
        out.append(f"Gibbs-Appell under {GOAL_FRACTION} of the seed's count: "
                   + ("every n" if not bad else f"not for n = {', '.join(map(str, bad))}")
                   + " (ratios " + ", ".join(f"{r['ops_per_seed']:.3f}" for _, r in ga) + ")")
    for m in ("lagrange", "kane"):
        pairs = [(n, r["ops"], ok[n, m]["ops"]) for n, r in ga if n >= 2 and (n, m) in ok]
        if pairs:
            bad = [n for n, a, b in pairs if a >= b]
            out.append(f"Gibbs-Appell under {m} for n >= 2: "
                       + ("every n compared" if not bad else f"not for n = {', '.join(map(str, bad))}"))
    return out


def plot_png(rows) -> bytes:
    """Operations and derivation time against n, log scale, per method, with the seed's count."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..pipeline import seed_ops

    fig, (ax_ops, ax_t) = plt.subplots(1, 2, figsize=(11, 4.2), dpi=100)
    colors = {"gibbs-appell": "tab:blue", "lagrange": "tab:red", "kane": "tab:green"}
    ns = sorted({r["n"] for r in rows})
    for m in [m for m in METHODS if any(r["method"] == m for r in rows)]:
        ok = [r for r in rows if r["method"] == m and r["status"] == "ok"]
        x = [r["n"] for r in ok]
        ax_ops.plot(x, [r["ops"] for r in ok], "o-", color=colors[m], label=m)
        ax_t.plot(x, [r["derive_s"] + r["to_inputs_s"] for r in ok], "o-", color=colors[m],
                  label=f"{m}: derivation")
        ax_t.plot(x, [r["cse_s"] for r in ok], "s--", color=colors[m], alpha=0.6, label=f"{m}: CSE + C")
    ax_ops.plot(ns, [seed_ops(n) for n in ns], "k--", label="the seed's formula")
    ax_ops.plot(ns, [GOAL_FRACTION * seed_ops(n) for n in ns], ":", color="grey",
                label=f"{GOAL_FRACTION} x the seed's (goal)")
    ax_ops.set(yscale="log", xlabel="links n", ylabel="adds + muls + divs of I and Re after CSE",
               title="Operations")
    ax_t.set(yscale="log", xlabel="links n", ylabel="seconds", title="Derivation and CSE time")
    for ax in (ax_ops, ax_t):
        ax.set_xticks(ns)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", metadata={"Software": None})
    plt.close(fig)
    return buf.getvalue()


def cpu_model() -> str:
    """The CPU's model name (/proc/cpuinfo), or what platform knows."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine() -> str:
    """CPU model, cores, compiler and flags: what the times depend on."""
    import sympy

    from ..ffi import CFLAGS

    try:
        gcc = subprocess.run(["gcc", "-dumpfullversion"], capture_output=True, text=True).stdout.strip()
    except OSError:
        gcc = "?"
    return (f"{cpu_model()}, {os.cpu_count()} cores; gcc {gcc} {' '.join(CFLAGS)}; Python "
            f"{platform.python_version()}, SymPy {sympy.__version__}")


def notes(twist: str, machine_text: str) -> list:
    return [f"The seed's chain (Table 1 numbers), twist alpha_i = {twist} on every joint.",
            f"Machine: {machine_text}."]


def summary_text(rows, twist: str, machine_text: str) -> str:
    """compare.txt and the terminal: the table, the notes, the column meanings, the goals."""
    lines = notes(twist, machine_text) + [f"{k}: {v}" for k, v in COLUMN_MEANING.items()] + goal_lines(rows)
    return table_text(rows) + "\n" + "".join(f"{x}\n" for x in lines)


def markdown_text(rows, twist: str, machine_text: str) -> str:
    """compare.md: the table as Markdown, then the notes, the column meanings, the goals."""
    return (table_markdown(rows) + "\n" + "".join(f"- {x}\n" for x in notes(twist, machine_text))
            + "".join(f"- `{k}`: {v}\n" for k, v in COLUMN_MEANING.items())
            + "".join(f"- {g}\n" for g in goal_lines(rows)))


# --- the block of a Markdown page ---------------------------------------------------------
class BlockError(ValueError):
    """A Markdown file without exactly one compare block."""


_BLOCK = re.compile(re.escape(BEGIN) + r".*?" + re.escape(END), re.S)


def check_block(text: str, name: str) -> None:
    """Exactly one BEGIN ... END, in that order."""
    if text.count(BEGIN) != 1 or text.count(END) != 1 or not _BLOCK.search(text):
        raise BlockError(f"{name} needs one block {BEGIN} ... {END} (in that order) for the table")


def block_text(rows, *, command: str, date: str, cpu: str, load: float, twist: str, machine_text: str,
               full_command: str) -> str:
    """What goes between the markers: how it was made, which n, the table, the notes."""
    ns = sorted({r["n"] for r in rows})
    return (f"{BEGIN}\n<!-- written by gen-rp compare --markdown; edits inside the block are lost -->\n"
            f"Measured {date} by `{command}` on {cpu} (load average {load:.1f} on {os.cpu_count()} "
            f"cores at the start: the ns column is only as steady as the machine; the operation "
            f"counts are exact). It covers n = {_ranges(ns)}; the full table: "
            f"`{full_command}`.\n\n" + markdown_text(rows, twist, machine_text) + END)


def replace_block(text: str, block: str, name: str) -> str:
    check_block(text, name)
    return _BLOCK.sub(lambda _m: block, text, count=1)


def _ranges(ns) -> str:
    """[1, 2, 3, 6] -> '1..3, 6'."""
    out, k = [], 0
    while k < len(ns):
        j = k
        while j + 1 < len(ns) and ns[j + 1] == ns[j] + 1:
            j += 1
        out.append(str(ns[k]) if j == k else f"{ns[k]}..{ns[j]}")
        k = j + 1
    return ", ".join(out)
