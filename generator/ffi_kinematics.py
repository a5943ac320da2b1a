"""The kinematic functions of a loaded model over numpy arrays (issue 16): a mixin of ffi.Model.

    position, rotation = model.tip_pose(theta)       # (3,), (3, 3); (B, 3), (B, 3, 3)
    J = model.tip_jacobian(theta)                    # (6, N) or (B, 6, N)
    position, rotation, J = model.tip_pose_jacobian(theta)   # both in one C call
    T, V = model.energy(theta, dtheta)

theta and dtheta are checked as by every Model method ((N,) or (B, N), one shape, real
numbers).  out= takes arrays of the results' shapes and the model's dtype (a tuple for
the functions with two results), written in place and returned.  A state whose C call
returns P_ERR_NONFINITE (a NaN or infinite input, parameter or result) gives NaN in its
rows: the C leaves its outputs untouched, Python marks them.
"""
from __future__ import annotations

import numpy as np


def _shape(shape) -> str:
    return "(" + ", ".join(map(str, shape)) + ("," if len(shape) == 1 else "") + ")"


class KinematicsMethods:
    """Needs self.lib, self.prefix, self.n, self.N, self.dtype, self.real, self._p,
    self._inputs and self._ptr (ffi.Model)."""

    def _kinematic(self, name: str, inputs: dict, shapes: list, out):
        """Call int P_<name>(p, inputs..., outputs...) once per state; shapes: the results'
        shapes for one state.  Returns the list of results."""
        fn = getattr(self.lib, f"{self.prefix}_{name}", None)
        if fn is None:
            raise ValueError(f"{self.prefix}_{name} was not generated (see --functions)")
        arrays = self._inputs(**inputs)  # first: a ragged theta is named there
        single = np.ndim(next(iter(inputs.values()))) == 1
        B = arrays[0].shape[0]
        full = [tuple(s) if single else (B, *s) for s in shapes]
        outs = None
        if out is not None:
            outs = tuple(out) if len(shapes) > 1 and isinstance(out, (tuple, list)) else (out,)
            if len(outs) != len(shapes):
                raise ValueError(f"out must be a tuple of {len(shapes)} arrays for {name}")
            for k, (o, shape) in enumerate(zip(outs, full)):
                self._out(o, shape, f"out[{k}]" if len(shapes) > 1 else "out", like="")
        res = [np.zeros((B, int(np.prod(s))), self.dtype) for s in shapes]
        for b in range(B):
            status = fn(self._p, *[self._ptr(a[b]) for a in arrays], *[self._ptr(r[b]) for r in res])
            if status != 0:
                for r in res:
                    r[b] = np.nan
        res = [r.reshape(shape) for r, shape in zip(res, full)]
        if outs is not None:
            for o, r in zip(outs, res):
                o[...] = r
            return list(outs)
        return [r[()] if r.ndim == 0 else r for r in res]

    def tip_pose(self, theta, out=None):
        """(position, rotation): the tip O_{n+1} in the base frame, m, (3,) or (B, 3), and
        ^0R_n, frame n's axes in the base frame, (3, 3) or (B, 3, 3)."""
        return tuple(self._kinematic("tip_pose", dict(theta=theta), [(3,), (3, 3)], out))

    def frame_origins(self, theta, out=None):
        """O_1 (the base origin) .. O_{n+1} in the base frame, m: (n + 1, 3) or (B, n + 1, 3)."""
        return self._kinematic("frame_origins", dict(theta=theta), [(self.n + 1, 3)], out)[0]

    def tip_jacobian(self, theta, out=None):
        """J (6, N) or (B, 6, N): [v_tip; w_n] = J dtheta in base-frame axes."""
        return self._kinematic("tip_jacobian", dict(theta=theta), [(6, self.N)], out)[0]

    def tip_pose_jacobian(self, theta, out=None):
        """(position, rotation, J): tip_pose and tip_jacobian from one C call (each angle's
        sine and cosine once): (3,), (3, 3), (6, N), or with a leading B."""
        shapes = [(3,), (3, 3), (6, self.N)]
        return tuple(self._kinematic("tip_pose_jacobian", dict(theta=theta), shapes, out))

    def tip_bias(self, theta, dtheta, out=None):
        """dJ/dt dtheta (6,) or (B, 6): the tip's classical acceleration, then frame n's
        angular acceleration, at ddtheta = 0 without gravity, base frame."""
        return self._kinematic("tip_bias", dict(theta=theta, dtheta=dtheta), [(6,)], out)[0]

    def energy(self, theta, dtheta, out=None):
        """(T, V), J: kinetic 1/2 dtheta^T I dtheta and potential -sum m g.r (from O_1);
        scalars, or (B,) each."""
        return tuple(self._kinematic("energy", dict(theta=theta, dtheta=dtheta), [(), ()], out))

    def gravity(self, theta, out=None):
        """u = dV/dtheta (N,) or (B, N): the torques and forces that hold the arm still."""
        return self._kinematic("gravity", dict(theta=theta), [(self.N,)], out)[0]
