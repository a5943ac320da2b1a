"""Where in the trace the contacts are: each block of a run (engine.py) says how many
contacts fell within the step that ends at each of its rows, so that the energy balance
(derived.py) is split at every one of them and the plot and the animation mark them.

A coordinate that a stop holds sits on the stop with rate 0 (P_simulate sets both
exactly, P_sim.h), so most contacts show in the trace as a coordinate becoming held.  A
contact released again within its step does not: for a block where the two counts
differ, its steps are run again one at a time from the block's start (the same C, the
same numbers: the trace must come out the same, bit for bit) and counted step by step.
"""
from __future__ import annotations

import numpy as np


class Block(tuple):
    """(t, X) of a run, unpacked as before; .contacts: the contacts within the step that
    ends at each row (int (k,)), or None where they are not known."""

    def __new__(cls, t, X, contacts=None):
        block = super().__new__(cls, (t, X))
        block.contacts = contacts
        return block


def bounds(lower, upper, dtype):
    """The stops as the run's real type holds them (a held coordinate sits exactly on one),
    NaN where there is none."""
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    return (np.where(np.isfinite(lower), lower.astype(dtype).astype(float), np.nan),
            np.where(np.isfinite(upper), upper.astype(dtype).astype(float), np.nan))


def held(X, lower, upper):
    """(k, N) bool: the coordinate sits on a stop with rate 0 (lower, upper from bounds())."""
    N = X.shape[1] // 2
    theta, dtheta = X[:, :N], X[:, N:]
    return ((theta == lower) | (theta == upper)) & (dtheta == 0)


def caught(X, before, lower, upper):
    """(k, N) bool: held at a row and not at the row before (before: the state before X)."""
    h = held(np.vstack([before, X]), lower, upper)
    return h[1:] & ~h[:-1]


def per_step(model, x, lock, u, h, trace, contacts, lower, upper):
    """The contacts of each of the len(trace) steps of h from (x, lock), which P_simulate
    counted `contacts` in all: from the trace where it shows them all, else by running
    halves of the steps again (the same C from the same state gives the same rows) until
    each stretch shows its count or is one step.  None if a second run differs."""
    lo, hi = bounds(lower, upper, model.dtype)
    seen = caught(trace.astype(float), np.asarray(x, float), lo, hi).sum(axis=1)
    if seen.sum() == contacts:
        return seen
    count = seen.copy()
    todo = [(0, len(trace), x, lock, contacts)]  # steps a..b-1 from (x, lock): c contacts
    while todo:
        a, b, x0, lk, c = todo.pop()
        if c < 0:
            return None
        if seen[a:b].sum() == c:
            continue
        if b - a == 1:
            count[a] = c
            continue
        m = (a + b) // 2
        status, rows, xm, lkm, stats = model.simulate(x0, u, h, m - a, lk, lower=lower, upper=upper)
        if status or not np.array_equal(rows, trace[a:m]):
            return None
        todo += [(m, b, xm, lkm, c - stats["contacts"]), (a, m, x0, lk, stats["contacts"])]
    return count if count.sum() == contacts else None
