"""The trace of a run, streamed: the CSV text block by block, and bounded summaries of it
for the plot and the animation (Decimated: the envelope of each column; Strided: every
k-th row), so that none holds the whole run."""
from __future__ import annotations

import numpy as np

from ..description import Robot

PLOT_POINTS = 4000     # points per curve at most: min and max of each of 2000 buckets
FORMAT_ROWS = 2000     # CSV rows formatted at a time (the text of one call is held at once)


# after the state: the tip O_{n+1} (base frame, m), T, V, T + V and the work W of u (J)
DERIVED = ("tip_x", "tip_y", "tip_z", "T", "V", "T+V", "W")


def columns(robot: Robot) -> list:
    """CSV columns: t, Theta, Theta' by the description's coordinate names, then DERIVED."""
    return (["t"] + [c.name for c in robot.coords] + [f"d{c.name}" for c in robot.coords]
            + list(DERIVED))


def csv_text(robot: Robot, blocks, keep=None, derived=None, run=None, header=True):
    """The CSV (the header, then one row per output time, "%.12g" numbers: np.savetxt's
    text), as an iterator of text chunks over the blocks (t, X) of a run.  derived(t, X,
    contacts), if given, makes the DERIVED columns of a block (derived.Derived.columns;
    contacts: the block's .contacts, engine.py); keep, if given, is fed every block's rows
    (a Decimated for the plot).  run: a label (no %) put first on every row, under a
    column "run" (a batch's long table); header False: the rows alone."""
    names = columns(robot) if derived else columns(robot)[:1 + 2 * robot.ndof]
    lead = "" if run is None else f"{run},"
    if header:
        yield ",".join((["run"] if run is not None else []) + names) + "\n"
    for block in blocks:
        t, X = block
        more = [derived(t, X, getattr(block, "contacts", None))] if derived else []
        rows = np.column_stack([t, X] + more)
        del block, t, X, more  # one block at a time: none held while the next is made
        if keep is not None:
            keep.add(rows)
        row = lead + ",".join(["%.12g"] * rows.shape[1]) + "\n"
        for k in range(0, len(rows), FORMAT_ROWS):
            part = rows[k:k + FORMAT_ROWS]
            yield (row * len(part)) % tuple(part.ravel().tolist())
        del rows, part


class Decimated:
    """Rows (t, values...) of a run of `total` rows, reduced as they come to at most
    PLOT_POINTS per column: every row if there are no more, else per bucket of rows the
    minimum and the maximum of each column at their times (the envelope of the curve, so
    that a short spike still shows)."""

    def __init__(self, total: int, points: int = PLOT_POINTS):
        self.bucket = max(1, -(-total // (points // 2))) if total > points else 1
        self._pending = None
        self._t, self._v = [], []  # per bucket: (2, columns) times and values

    def add(self, rows):
        rows = np.asarray(rows, float)
        if self.bucket == 1:
            self._t.append(np.repeat(rows[:, :1], rows.shape[1] - 1, axis=1))
            self._v.append(rows[:, 1:].copy())
            return
        if self._pending is not None:
            rows = np.vstack([self._pending, rows])
        whole = len(rows) // self.bucket * self.bucket
        self._reduce(rows[:whole], self.bucket)
        self._pending = rows[whole:].copy() if whole < len(rows) else None

    def _reduce(self, rows, bucket):
        if not len(rows):
            return
        b = rows.reshape(-1, bucket, rows.shape[1])
        t, v = b[:, :, 0], b[:, :, 1:]
        lo, hi = v.argmin(axis=1), v.argmax(axis=1)  # (buckets, columns)
        first = np.minimum(lo, hi)
        second = np.maximum(lo, hi)
        pick = lambda i: (np.take_along_axis(t[:, :, None].repeat(v.shape[2], 2), i[:, None, :], 1)[:, 0],
                          np.take_along_axis(v, i[:, None, :], 1)[:, 0])  # noqa: E731
        (t1, v1), (t2, v2) = pick(first), pick(second)
        self._t.append(np.stack([t1, t2], 1).reshape(-1, v.shape[2]))
        self._v.append(np.stack([v1, v2], 1).reshape(-1, v.shape[2]))

    def series(self, column: int):
        """(t, values) of one column of the state (0-based, after t), in time order."""
        if self._pending is not None:  # the last, partial bucket
            self._reduce(self._pending, len(self._pending))
            self._pending = None
        if not self._t:
            return np.zeros(0), np.zeros(0)
        return (np.concatenate([t[:, column] for t in self._t]),
                np.concatenate([v[:, column] for v in self._v]))


class Strided:
    """Every `stride`-th row of a run (rows 0, stride, 2 stride, ...) and its last row: a
    path or the frames of an animation, sampled as the rows come."""

    def __init__(self, stride: int):
        self.stride = max(1, int(stride))
        self._seen, self._kept, self._last = 0, [], None

    def add(self, rows):
        rows = np.asarray(rows, float)
        first = -self._seen % self.stride  # the first row of this block on the stride
        self._kept.append(rows[first::self.stride].copy())  # not a view: the block goes
        self._seen += len(rows)
        if len(rows):
            self._last = (self._seen - 1, rows[-1:].copy())

    def rows(self) -> np.ndarray:
        """The kept rows in time order, the run's last row included."""
        kept = [r for r in self._kept if len(r)]
        if self._last is not None and self._last[0] % self.stride:
            kept.append(self._last[1])
        return np.vstack(kept) if kept else np.zeros((0, 0))
