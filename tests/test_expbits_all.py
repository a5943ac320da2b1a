"""P_expbits_all, the finiteness test of the derivatives' results (templates/c/util.jinja):
the OR of P_expbits over an array, 32 bytes at a time through the compiler's vector
extension, then the tail one by one.  It must give the scalar loop's bits for every
count and every place of a NaN or inf (the vector part, its last step, the tail), in
double and float, at -O2, with AVX2 and under -ffast-math, and pass every finite value
(huge, subnormal, signed zero)."""
import ctypes
import platform

import numpy as np
import pytest

from conftest import shared_library

from gen_rp.description import Robot
from gen_rp.files import write_files
from gen_rp.options import Options
from gen_rp.pipeline import generate

X86 = platform.machine() in ("x86_64", "AMD64")
WRAP = """#include "ea.c"
unsigned long long ea_all(const ea_real *x, int n) { return ea_expbits_all(x, n); }
unsigned long long ea_loop(const ea_real *x, int n)
{
    unsigned long long bits = 0;
    int i;
    for (i = 0; i < n; ++i) bits |= ea_expbits(x[i]);
    return bits;
}
"""
FLAGS = [("-O2",), ("-O2", "-ffast-math")] + ([("-O2", "-mavx2"), ("-O3", "-mavx2", "-ffast-math")] if X86 else [])


@pytest.fixture(scope="module", params=["double", "float"])
def source(request, tmp_path_factory):
    folder = tmp_path_factory.mktemp(f"expbits_{request.param}")
    files = generate(Robot(1), Options(prefix="ea", real=request.param,
                                       functions=("inverse_dynamics_derivatives",))).files
    write_files(files, folder)
    assert "ea_expbits_all(" in (folder / "ea.c").read_text()
    (folder / "wrap.c").write_text(WRAP)
    return folder, np.float64 if request.param == "double" else np.float32


@pytest.mark.parametrize("flags", FLAGS, ids=" ".join)
def test_the_vector_test_is_the_scalar_loop(source, flags):
    folder, dtype = source
    so = shared_library(folder / "wrap.c", folder / f"ea_{'_'.join(f.strip('-') for f in flags)}.so", flags)
    lib = ctypes.CDLL(str(so))
    for f in (lib.ea_all, lib.ea_loop):
        f.restype = ctypes.c_ulonglong
    top = 63 if dtype == np.float64 else 31
    info = np.finfo(dtype)
    finite = np.array([0.0, -0.0, info.tiny, info.tiny / 4, -info.max, info.max, 1.0, -3.5], dtype)
    bad = np.array([np.nan, -np.nan, np.inf, -np.inf], dtype)
    rng = np.random.default_rng(3)
    cases = 0
    for count in range(0, 41):
        base = finite[rng.integers(0, len(finite), count)].astype(dtype)
        x = np.ascontiguousarray(base)
        ptr = x.ctypes.data_as(ctypes.c_void_p)
        assert lib.ea_all(ptr, count) == lib.ea_loop(ptr, count)
        assert not lib.ea_all(ptr, count) >> top, (count, x)
        for k in range(count):  # one NaN or inf at each place
            y = x.copy()
            y[k] = bad[(k + count) % len(bad)]
            q = y.ctypes.data_as(ctypes.c_void_p)
            got = lib.ea_all(q, count)
            assert got == lib.ea_loop(q, count) and got >> top, (flags, count, k)
            cases += 1
    for _ in range(2000):  # random lengths and places: the same bits as the loop
        count = int(rng.integers(1, 300))
        y = rng.standard_normal(count).astype(dtype) * dtype(10.0) ** rng.integers(-30, 30, count).astype(dtype)
        if rng.random() < 0.5:
            y[rng.integers(0, count)] = bad[rng.integers(0, len(bad))]
        q = y.ctypes.data_as(ctypes.c_void_p)
        assert lib.ea_all(q, count) == lib.ea_loop(q, count), (flags, count)
        cases += 1
    assert cases > 2500
