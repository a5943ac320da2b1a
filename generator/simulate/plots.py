"""The PNG of a run: the four panels of the seed's Figs. 3-6 (angles, angular rates,
extensions, extension rates), drawn from a trace.Decimated (at most a few thousand points
per curve, whatever the run's length); from a derived.Derived also the tip's path and the
energy balance T + V - W with the contacts marked."""
from __future__ import annotations

import io

import numpy as np

from ..description import Robot

PANELS = (("Fig. 3: joint angles", "q_i (rad)", "q", False),  # (title, axis, kind, rates)
          ("Fig. 4: angular rates", "q_i' (rad/s)", "q", True),
          ("Fig. 5: extensions", "l_i (m)", "l", False),
          ("Fig. 6: extension rates", "l_i' (m/s)", "l", True))


def png(trace, robot: Robot, dt: float) -> bytes:
    """The PNG (bytes) of the run summarised in `trace` (a trace.Decimated of rows t, Theta,
    Theta', or a derived.Derived, which adds two panels); dt for the title."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    N = robot.ndof
    more = getattr(trace, "path", None) is not None
    fig = plt.figure(figsize=(10, 10.5 if more else 7))
    rows = 3 if more else 2
    axes = [fig.add_subplot(rows, 2, 1)]
    axes += [fig.add_subplot(rows, 2, k + 1, sharex=axes[0]) for k in range(1, 4)]
    try:
        for ax, (title, ylabel, kind, rate) in zip(axes, PANELS):
            for c in robot.coords:
                if c.kind == kind:
                    ax.plot(*trace.series(c.index + (N if rate else 0)), label=f"link {c.link + 1}")
            ax.set_title(title)
            ax.set_ylabel(ylabel)
            ax.grid(True, alpha=0.3)
            if ax.lines:
                ax.legend(loc="best")
        for ax in axes[2:]:
            ax.set_xlabel("t (s)")
        if more:
            _path(fig, trace, robot)
            _balance(fig.add_subplot(3, 2, 6, sharex=axes[0]), trace)
        fig.suptitle(f"{robot.name}: {robot.n}-link arm ({', '.join(robot.joints)}), dt = {dt:g} s, "
                     "inelastic stops")
        fig.tight_layout()
        out = io.BytesIO()
        fig.savefig(out, format="png", dpi=110)
        return out.getvalue()
    finally:
        plt.close(fig)


def _path(fig, more, robot):
    """The tip O_{n+1} over the run: in its plane (with O_1) if it stays in one, else in 3-D."""
    from .animate import plane

    rows = more.path.rows()
    P = rows[:, 1:4] if rows.size else np.zeros((0, 3))
    flat = plane(np.vstack([P, np.zeros((1, 3))]), robot.gravity_value)
    if flat is None:
        ax = fig.add_subplot(3, 2, 5, projection="3d")
        ax.plot(P[:, 0], P[:, 1], P[:, 2])
        ax.scatter(*P[:1].T, color="g", label="start")
        ax.scatter(*P[-1:].T, color="k", marker="s", label="end")
        ax.set_xlabel("x_0 (m)"), ax.set_ylabel("y_0 (m)"), ax.set_zlabel("z_0 (m)")
    else:
        ax = fig.add_subplot(3, 2, 5)
        Q = P @ flat[0].T
        ax.plot(Q[:, 0], Q[:, 1])
        ax.plot(*Q[:1].T, "go", label="start")
        ax.plot(*Q[-1:].T, "ks", label="end")
        ax.plot(0, 0, "^", color="0.4", label="O_1")
        ax.set_xlabel(flat[1][0]), ax.set_ylabel(flat[1][1])
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
    ax.set_title("the tip's path O_{n+1}")
    ax.legend(loc="best", fontsize=8)


def _balance(ax, more):
    """T + V - W: constant between contacts (d/dt (T + V) = u . Theta'), lower after each."""
    t, H = more.balance.series(0)
    ax.plot(t, H, color="C3", label="T + V - W")
    for k, (tc, _) in enumerate(more.contacts):
        ax.axvline(tc, color="0.5", lw=0.8, ls=":", label="contact (inelastic)" if k == 0 else None)
    ax.set_title("energy balance: T + V - W, W = work of u")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("J")
    ax.grid(True, alpha=0.3)
    ax.ticklabel_format(useOffset=False, axis="y")
    ax.text(0.02, 0.04, f"drift between contacts <= {more.drift:.2g} J", transform=ax.transAxes,
            fontsize=8)
    ax.legend(loc="best", fontsize=8)
