"""What `gen-rp simulate` derives from each row of the trace, block by block as the CSV is
streamed: the tip O_{n+1} (P_tip_pose), T and V (P_energy), T + V and the work W of u; which
coordinates a stop holds, the contacts, and the energy balance between contacts.

W is the work of the constant u since t = 0: the integral of u . Theta' dt is exactly
u . (Theta(t) - Theta(0)), so the balance T + V - W is RK4's alone (a trapezoid over the
trace would add an O(dt^2) error of its own, larger than RK4's O(dt^4)).  Without contacts
d/dt (T + V) = u . Theta' makes T + V - W constant; a stop's reaction does no work (a held
coordinate has rate 0), and an inelastic contact dissipates: T + V - W drops there.

A coordinate is held by a stop where it sits on the stop with rate 0 (P_simulate sets
both exactly, P_sim.h).  The contacts of each step come with the block (contacts.py); a
contact is put on the coordinate that became held, or, for one released again within its
step, on the coordinate nearest its stop at the step's end.
"""
from __future__ import annotations

import numpy as np

from ..description import Robot
from .contacts import bounds, caught
from .contacts import held as held_at
from .trace import PLOT_POINTS, Decimated, Strided

MAX_MARKED = 1000  # contacts marked on the plot at most (the count is reported whole)


class Derived:
    """Fed the blocks (t, X) of a run in order (columns()); keeps what the plot and the
    animation need: the state's envelope (Decimated, add()), the tip's path and the
    balance (at most PLOT_POINTS rows each), the first MAX_MARKED contacts, and with
    frame_stride the frames (Strided rows t, Theta, Theta', held (N), contacts so far (N))."""

    def __init__(self, model, robot: Robot, x0, u, lower, upper, total: int, plot=True,
                 frame_stride=None):
        self.model, self.robot, self.N = model, robot, robot.ndof
        self.theta0 = np.asarray(x0, float)[:self.N].copy()
        self.u = np.broadcast_to(np.asarray(u, float), (self.N,)).copy()  # or one for all
        self.lower, self.upper = bounds(lower, upper, model.dtype)
        span = self.upper - self.lower
        self._span = np.where(np.isfinite(span), span, 1.0)
        self.state = Decimated(total) if plot else None
        self.path = Strided(-(-total // PLOT_POINTS)) if plot else None
        self.balance = Decimated(total) if plot else None
        self.frames = Strided(frame_stride) if frame_stride else None
        self.contacts = []               # (t, coordinate index), the first MAX_MARKED
        self.seen = 0                    # contacts seen in the trace
        self.drift = 0.0                 # max |H - H at the segment's start|, H = T + V - W
        self.dissipated = 0.0            # sum of the drops of H at the contacts
        self.scale = 0.0                 # max |T| + max |V|
        self._maxT = self._maxV = 0.0
        self._last = self._H = self._ref = None
        self._count = np.zeros(self.N)

    # --- the C, row by row, without numpy per row --------------------------------------
    def _call(self, name, inputs, sizes):
        m = self.model
        fn = getattr(m.lib, f"{m.prefix}_{name}")
        real = f"{m.prefix}_real *"
        ins = [np.ascontiguousarray(a, dtype=m.dtype) for a in inputs]
        k = len(ins[0])
        outs = [np.full((k, s), np.nan, m.dtype) for s in sizes]
        pin = [m.ffi.cast(real, a.ctypes.data) for a in ins]
        pout = [m.ffi.cast(real, o.ctypes.data) for o in outs]
        N = self.N
        for r in range(k):  # P_ERR_NONFINITE leaves a row untouched: NaN
            fn(m._p, *[p + r * N for p in pin], *[p + r * s for p, s in zip(pout, sizes)])
        return [o.astype(float) for o in outs]

    def columns(self, t, X, contacts=None) -> np.ndarray:
        """The DERIVED columns of one block (k, 7): tip_x, tip_y, tip_z, T, V, T+V, W.
        contacts: the contacts within the step to each row (contacts.Block), or None: the
        rows where a coordinate becomes held."""
        N = self.N
        theta, dtheta = X[:, :N], X[:, N:]
        tip, _ = self._call("tip_pose", [theta], [3, 9])
        T, V = (c[:, 0] for c in self._call("energy", [theta, dtheta], [1, 1]))
        W = (theta - self.theta0) @ self.u
        H = T + V - W
        self._maxT = max(self._maxT, float(np.max(np.abs(T))))
        self._maxV = max(self._maxV, float(np.max(np.abs(V))))
        self.scale = self._maxT + self._maxV
        held = held_at(X, self.lower, self.upper)
        if self._last is None:  # the first row: nothing before it
            self._last, self._H, self._ref = X[0].copy(), H[0], H[0]
        new = caught(X, self._last, self.lower, self.upper).astype(int)
        if contacts is not None:  # those released within their step: the nearest stop's
            for r in np.nonzero(np.asarray(contacts) > new.sum(axis=1))[0]:
                gap = np.fmin(np.abs(theta[r] - self.lower), np.abs(theta[r] - self.upper))
                new[r, np.nanargmin(np.where(np.isnan(gap), np.inf, gap / self._span))] += \
                    contacts[r] - new[r].sum()
        self._balance(t, H, new)
        self._last = X[-1].copy()
        cum = self._count + np.cumsum(new, axis=0)
        self._count = cum[-1]
        if self.path is not None:
            self.path.add(np.column_stack([t, tip]))
            self.balance.add(np.column_stack([t, H]))
        if self.frames is not None:
            self.frames.add(np.column_stack([t, X, held, cum]))
        return np.column_stack([tip, T, V, T + V, W])

    def _balance(self, t, H, new):
        hit = new.any(axis=1)
        rows = np.arange(len(H))
        start = np.maximum.accumulate(np.where(hit, rows, -1))  # the row of the last contact
        ref = np.where(start >= 0, H[np.maximum(start, 0)], self._ref)
        if len(H):
            self.drift = max(self.drift, float(np.max(np.abs(H - ref))))
        before = np.r_[self._H, H[:-1]]
        self.dissipated += float(np.sum(before[hit] - H[hit]))
        self.seen += int(new.sum())
        for r, k in zip(*np.nonzero(new)):
            if len(self.contacts) < MAX_MARKED:
                self.contacts.append((float(t[r]), int(k)))
        self._ref, self._H = float(ref[-1]), float(H[-1])

    # --- for plots.png: the state's envelope -------------------------------------------
    def add(self, rows):
        if self.state is not None:
            self.state.add(rows)

    def series(self, column: int):
        return self.state.series(column)

    def report(self, contacts: int) -> str:
        """One line on the balance; contacts: the run's count (its stats)."""
        rel = (f" ({self.drift / self.scale:.2g} of max|T| + max|V| = {self.scale:.4g} J)"
               if self.scale else "")
        if not (contacts or self.seen):
            return f"energy: T + V - W drifts by at most {self.drift:.3g} J over the run{rel}, no contacts"
        seen = "" if self.seen == contacts else f" ({self.seen} of them found in the trace)"
        return (f"energy: T + V - W drifts by at most {self.drift:.3g} J between contacts{rel}; "
                f"{contacts} contacts{seen} dissipated {self.dissipated:.4g} J")
