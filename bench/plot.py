"""ns per call against n, one panel per group of the speed tables (bench/report.py GROUPS),
and a last panel of the ratios Pinocchio / gen-rp with the goals of issues 8, 16 and 17."""
from __future__ import annotations

import io

from report import GROUPS, pin_goal

STYLE = {"ours": "-o", "pinocchio": "--s", "casadi": ":^"}
# one colour per implementation in every panel; a second route of the same one lighter
COLOUR = {"ours": ["tab:blue", "tab:cyan"], "pinocchio": ["tab:orange"], "casadi": ["tab:green", "tab:olive"]}
NAME = {"ours": "gen-rp", "pinocchio": "Pinocchio", "casadi": "CasADi"}


def png(results: dict, title: str) -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ns_ = sorted(results)
    rows = (len(GROUPS) + 1 + 2) // 3   # a panel per group and the ratios
    fig, axes = plt.subplots(rows, 3, figsize=(15, 4.5 * rows))
    timed = [v for r in results.values() for who in STYLE for v in r.get(who, {}).values()]
    for ax, g in zip(axes.flat, GROUPS):
        lines = [("ours", f) for f in g["ours"]] + [("pinocchio", g["pin"])] + [("casadi", c) for c in g["cas"]]
        used = {}
        for who, fn in lines:
            ys = [results[n].get(who, {}).get(fn) for n in ns_]
            if any(y is None for y in ys):
                continue
            c = COLOUR[who][min(used.get(who, 0), len(COLOUR[who]) - 1)]
            used[who] = used.get(who, 0) + 1
            ax.loglog(ns_, ys, STYLE[who], color=c, label=f"{NAME[who]} {fn}", markersize=4)
        ax.set_title(g.get("short") or g["title"].split(" (")[0])
        ax.set_ylim(min(timed) / 1.3, max(timed) * 1.3)
        ax.set_xticks(ns_)
        ax.set_xticklabels([str(n) for n in ns_])
        ax.set_xlabel("links n (2n coordinates)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    ax = axes.flat[len(GROUPS)]
    for k, g in enumerate(GROUPS):
        fn = g["ours"][-1] if g["ours"][0] == "mass_matrix+rhs" else g["ours"][0]
        pts = [(n, r["pinocchio"][g["pin"]] / r["ours"][fn]) for n, r in results.items()
               if g["pin"] in r.get("pinocchio", {}) and fn in r.get("ours", {})]
        if not pts:
            continue
        line, = ax.semilogx(*zip(*pts), "-o", markersize=4, label=fn)
        goals = [(n, pin_goal(n, fn)) for n in ns_ if pin_goal(n, fn)]
        if goals:
            ax.semilogx(*zip(*goals), "_", markersize=14, markeredgewidth=2, color=line.get_color())
    ax.set_title("Pinocchio ns / gen-rp ns (bars: the goals)")
    ax.set_xticks(ns_)
    ax.set_xticklabels([str(n) for n in ns_])
    ax.set_xlabel("links n (2n coordinates)")
    ax.set_ylim(bottom=0)
    ax.grid(True, which="both", alpha=0.3)
    if ax.lines:
        ax.legend(fontsize=7)
    else:                      # no Pinocchio in this run
        ax.set_visible(False)
    for ax in axes.flat[len(GROUPS) + 1:]:
        ax.set_visible(False)
    for ax in axes[:, 0]:
        ax.set_ylabel("ns per call")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    return buf.getvalue()
