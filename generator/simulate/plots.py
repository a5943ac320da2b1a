"""The PNG of a run: the four panels of the seed's Figs. 3-6 (angles, angular rates,
extensions, extension rates), drawn from a trace.Decimated (at most a few thousand points
per curve, whatever the run's length)."""
from __future__ import annotations

import io

from ..description import Robot

PANELS = (("Fig. 3: joint angles", "q_i (rad)", "q", False),  # (title, axis, kind, rates)
          ("Fig. 4: angular rates", "q_i' (rad/s)", "q", True),
          ("Fig. 5: extensions", "l_i (m)", "l", False),
          ("Fig. 6: extension rates", "l_i' (m/s)", "l", True))


def png(trace, robot: Robot, dt: float) -> bytes:
    """The PNG (bytes) of the run summarised in `trace` (a trace.Decimated of rows t, Theta,
    Theta'); dt for the title."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    N = robot.ndof
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
    try:
        for ax, (title, ylabel, kind, rate) in zip(axes.flat, PANELS):
            for c in robot.coords:
                if c.kind == kind:
                    ax.plot(*trace.series(c.index + (N if rate else 0)), label=f"link {c.link + 1}")
            ax.set_title(title)
            ax.set_ylabel(ylabel)
            ax.grid(True, alpha=0.3)
            if ax.lines:
                ax.legend(loc="best")
        for ax in axes[1]:
            ax.set_xlabel("t (s)")
        fig.suptitle(f"{robot.name}: {robot.n}-link arm ({', '.join(robot.joints)}), dt = {dt:g} s, "
                     "inelastic stops")
        fig.tight_layout()
        out = io.BytesIO()
        fig.savefig(out, format="png", dpi=110)
        return out.getvalue()
    finally:
        plt.close(fig)
