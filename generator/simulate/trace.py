"""The trace of a run, streamed: the CSV text block by block, and a bounded summary of it
for the plot (Decimated), so that neither holds the whole run."""
from __future__ import annotations

import numpy as np

from ..description import Robot

PLOT_POINTS = 4000     # points per curve at most: min and max of each of 2000 buckets
FORMAT_ROWS = 2000     # CSV rows formatted at a time (the text of one call is held at once)


def columns(robot: Robot) -> list:
    """CSV columns: t, Theta, Theta' by the description's coordinate names."""
    return ["t"] + [c.name for c in robot.coords] + [f"d{c.name}" for c in robot.coords]


def csv_text(robot: Robot, blocks, keep=None):
    """The CSV of t, Theta, Theta' (the header, then one row per output time, "%.12g"
    numbers: np.savetxt's text), as an iterator of text chunks over the blocks (t, X) of a
    run.  keep, if given, is fed every block (a Decimated for the plot)."""
    yield ",".join(columns(robot)) + "\n"
    for t, X in blocks:
        rows = np.column_stack([t, X])
        if keep is not None:
            keep.add(rows)
        row = ",".join(["%.12g"] * rows.shape[1]) + "\n"
        for k in range(0, len(rows), FORMAT_ROWS):
            part = rows[k:k + FORMAT_ROWS]
            yield (row * len(part)) % tuple(part.ravel().tolist())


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
            self._v.append(rows[:, 1:])
            return
        if self._pending is not None:
            rows = np.vstack([self._pending, rows])
        whole = len(rows) // self.bucket * self.bucket
        self._reduce(rows[:whole], self.bucket)
        self._pending = rows[whole:] if whole < len(rows) else None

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
