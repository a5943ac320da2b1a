"""The derivative functions of ffi.Model (issue 17): P_inverse_dynamics_derivatives,
P_forward_dynamics_derivatives and P_rk4_step over numpy arrays, one state or a batch.

Matrices are row-major as in C, [i][j] = d out_i / d in_j.  Each method returns the status
first (Status.OK, or an array of them for a batch), then the outputs; where a state fails,
its outputs are left as they were (zeros, or the contents of out=)."""
from __future__ import annotations

import numpy as np


class DerivativesMixin:
    """Needs Model's _real, _out, _ptr, _status, ffi, lib, prefix, N, dtype and _p."""

    def inverse_dynamics_derivatives(self, theta, dtheta, ddtheta, out=None):
        """(status, du/dtheta, du/ddtheta): (N, N) each, (B, N, N) for a batch.

        out: None or a tuple of two writable arrays of those shapes and the model's dtype."""
        N = self.N
        return self._derivative_call("inverse_dynamics_derivatives",
                                     [("theta", theta, N), ("dtheta", dtheta, N), ("ddtheta", ddtheta, N)],
                                     [("du_dtheta", (N, N)), ("du_ddtheta", (N, N))], out)

    def forward_dynamics_derivatives(self, theta, dtheta, u, out=None):
        """(status, ddtheta, dFD/dtheta, dFD/ddtheta, dFD/du = I^-1): (N,) and (N, N) each,
        with a leading B for a batch; out: None or a tuple of four such arrays."""
        N = self.N
        return self._derivative_call("forward_dynamics_derivatives",
                                     [("theta", theta, N), ("dtheta", dtheta, N), ("u", u, N)],
                                     [("ddtheta", (N,)), ("dfd_dtheta", (N, N)), ("dfd_ddtheta", (N, N)),
                                      ("dfd_du", (N, N))], out)

    def rk4_step(self, x, u, dt, jacobians: bool = True, out=None):
        """(status, x_next, A, B) of one RK4 step of dt seconds without stops (P_rk4_step):
        x = [theta, dtheta] (2N,) or (B, 2N), u (N,) or (B, N); A = dx_next/dx (2N, 2N),
        B = dx_next/du (2N, N).  jacobians=False passes NULL for both: (status, x_next,
        None, None).  out: None or a tuple of the arrays returned (x_next[, A, B])."""
        N = self.N
        if isinstance(dt, (bool, np.bool_)) or not isinstance(dt, (int, float, np.integer, np.floating)):
            raise ValueError(f"dt must be a number of seconds, got {dt!r}")
        outputs = [("x_next", (2 * N,))] + ([("A", (2 * N, 2 * N)), ("B", (2 * N, N))] if jacobians else [])
        dt_c = self.ffi.cast(f"{self.prefix}_real", float(dt))
        status, *results = self._derivative_call("rk4_step", [("x", x, 2 * N), ("u", u, N)], outputs, out,
                                                 extra=(dt_c,), tail=() if jacobians else (self.ffi.NULL,) * 2)
        if not jacobians:
            results += [None, None]
        return (status, *results)

    # --- shared --------------------------------------------------------------------------
    def _batched(self, inputs):
        """[(name, array, width)] -> (private C-contiguous (B, width) copies, batch shape)."""
        first, batch, arrays = None, None, []
        for name, x, width in inputs:
            a = self._real(name, x)
            if not (a.ndim in (1, 2) and a.shape[-1] == width):
                raise ValueError(f"{name} has shape {_shape(a.shape)}; expected ({width},) or (B, {width})")
            if first is None:
                first, batch = name, a.shape[:-1]
            elif a.shape[:-1] != batch:
                raise ValueError(f"{name} has shape {_shape(a.shape)}; expected {_shape(batch + (width,))} "
                                 f"like {first}")
            arrays.append(np.array(np.atleast_2d(a), dtype=self.dtype, order="C", copy=True))
        return arrays, batch

    def _derivative_call(self, fn_name, inputs, outputs, out, extra=(), tail=()):
        """fn(p, inputs.., extra.., outputs.., tail..) per state; see the class docstring."""
        fn = getattr(self.lib, f"{self.prefix}_{fn_name}", None)
        if fn is None:
            raise ValueError(f"{self.prefix}_{fn_name} was not generated (see --functions)")
        arrays, batch = self._batched(inputs)
        count = arrays[0].shape[0]
        if out is not None:
            if not isinstance(out, (tuple, list)) or len(out) != len(outputs):
                raise ValueError(f"out must be a tuple of {len(outputs)} arrays "
                                 f"({', '.join(name for name, _ in outputs)})")
            for o, (_, shape) in zip(out, outputs):
                self._out(o, batch + shape)
        res = [np.zeros((count,) + shape, self.dtype) if out is None
               else np.array(np.reshape(o, (count,) + shape), order="C", copy=True)
               for o, (_, shape) in zip(out or [None] * len(outputs), outputs)]
        status = np.zeros(count, int)
        n_in = len(arrays)
        for k in range(count):
            args = [self._ptr(a[k]) for a in arrays]
            status[k] = fn(self._p, *args[:n_in], *extra, *[self._ptr(r[k]) for r in res], *tail)
        if out is not None:
            for o, r in zip(out, res):
                o[...] = r.reshape(o.shape)
            res = list(out)
        elif not batch:
            res = [r[0] for r in res]
        return (self._status(status[0]) if not batch else status, *res)


def _shape(shape) -> str:
    return "(" + ", ".join(map(str, shape)) + ("," if len(shape) == 1 else "") + ")"
