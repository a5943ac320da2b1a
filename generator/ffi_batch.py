"""The batch functions of a loaded model (issue 19): a mixin of ffi.Model.

The (B, N) path of model.forward_dynamics, inverse_dynamics and dynamics calls
P_<name>_batch once for the B states when the C has it (Options.functions may leave it
out; then the single function runs B times), with the arrays _inputs made: C-contiguous
(B, N) copies of the model's dtype, which is the layout the batch functions take.
"""
from __future__ import annotations

import numpy as np


class BatchMethods:
    """Needs self.lib, self.ffi, self.prefix, self._p and self._ptr (ffi.Model)."""

    def _batch(self, name: str, batched: bool, inputs, outputs):
        """The statuses (B,) of one P_<name>_batch call over inputs (B, N) arrays writing
        outputs (C-contiguous (B, ...) arrays); None if not batched or not generated."""
        fn = getattr(self.lib, f"{self.prefix}_{name}_batch", None) if batched else None
        if fn is None:
            return None
        count = inputs[0].shape[0]
        for a in (*inputs, *outputs):  # the layout the C reads: state k at k * size
            assert a.flags.c_contiguous and a.shape[0] == count, a.shape
        status = np.zeros(count, np.intc)
        fn(self._p, count, *[self._ptr(a) for a in inputs], *[self._ptr(a) for a in outputs],
           self.ffi.cast("int *", status.ctypes.data))
        return status.astype(int)
