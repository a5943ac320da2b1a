"""The batch functions' default vector sine/cosine (templates/c/sincos.jinja): fdlibm's
kernels after a branch-free reduction by pi/2, vectorised by the compiler.  Checked against
mpmath (the true values, to 1 ulp), against libm over many random arguments (at most 1 ulp
apart), at the hard arguments (the doubles next to multiples of pi/2), and at the edges:
signed zeros, subnormals, the 1e6 bound, huge values, NaN and inf; compiled as cffi and
users do (-O2) and vectorised for AVX2.  With -D..._SINCOS_V_LIBM, -ffast-math or a scalar
hook of the user's it is libm per entry, the single calls' numbers to the bit."""
import ctypes
import math
import platform
import subprocess

import mpmath
import numpy as np
import pytest

from conftest import shared_library

from gen_rp.description import Robot
from gen_rp.files import write_files
from gen_rp.options import Options
from gen_rp.pipeline import generate

X86 = platform.machine() in ("x86_64", "AMD64")
WRAP = """#include "sv.c"
void sv_test(const double *x, double *s, double *c, int n) { sv_SINCOS_V(x, s, c, n); }
int sv_builtin(void)
{
#ifdef sv_SINCOS_MAX
    return 1;
#else
    return 0;
#endif
}
"""


@pytest.fixture(scope="module")
def source(tmp_path_factory):
    folder = tmp_path_factory.mktemp("sincos")
    write_files(generate(Robot(1), Options(prefix="sv", functions=("inverse_dynamics_batch",))).files, folder)
    (folder / "wrap.c").write_text(WRAP)
    return folder


def _lib(folder, flags, tag):
    so = shared_library(folder / "wrap.c", folder / f"sv_{tag}.so", ["-O2", *flags])
    lib = ctypes.CDLL(str(so))
    P = ctypes.POINTER(ctypes.c_double)

    def sincos(x):
        x = np.ascontiguousarray(x, dtype=float)
        s, c = np.empty_like(x), np.empty_like(x)
        lib.sv_test(x.ctypes.data_as(P), s.ctypes.data_as(P), c.ctypes.data_as(P), len(x))
        return s, c
    return sincos, lib.sv_builtin()


def _ordered(a):
    """Doubles as integers in the order of the reals (so a difference counts ulps)."""
    i = np.asarray(a, float).view(np.int64)
    return np.where(i < 0, np.int64(-2**63) - i, i)


def _ulps_apart(a, b):
    return np.abs(_ordered(a) - _ordered(b))


def _hard_arguments():
    """The doubles nearest to k pi/2 and their neighbours, up to the bound."""
    rng = np.random.default_rng(7)
    out = []
    with mpmath.workprec(300):
        for k in [*range(1, 400), *rng.integers(400, 636000, 600)]:
            b = float(mpmath.mpf(int(k)) * mpmath.pi / 2)
            out += [b, math.nextafter(b, 0.0), math.nextafter(b, math.inf), -b]
    return np.array(out)


def _random_arguments(rng):
    return np.concatenate([rng.uniform(-4, 4, 100000), rng.uniform(-100, 100, 100000),
                           rng.uniform(-1e6, 1e6, 100000), rng.normal(scale=1e-5, size=2000)])


AVX2 = pytest.mark.skipif(not X86, reason="x86-64 only")
FLAGS = [pytest.param([], id="O2"),
         pytest.param(["-march=haswell"], id="avx2", marks=AVX2),
         # GNU C contracts a * b + c into an FMA where ISO C (-std=c99) does not
         pytest.param(["-std=gnu99", "-march=haswell"], id="avx2-fma-contracted", marks=AVX2)]


@pytest.mark.parametrize("flags", FLAGS)
def test_within_one_ulp_of_the_true_values(source, flags):
    sincos, builtin = _lib(source, flags, "t" + str(len(flags)))
    assert builtin == 1
    rng = np.random.default_rng(3)
    x = np.concatenate([_hard_arguments(), _random_arguments(rng)[::100]])  # ~8000 through mpmath
    s, c = sincos(x)
    worst = 0.0
    with mpmath.workprec(200):
        for k, xk in enumerate(x):
            for got, f in ((s[k], mpmath.sin), (c[k], mpmath.cos)):
                true = f(mpmath.mpf(float(xk)))
                spacing = 2.0 ** (math.frexp(float(true))[1] - 53)  # the ulp of the binade holding |true|
                worst = max(worst, float(abs(mpmath.mpf(float(got)) - true)) / spacing)
    assert worst < 0.7, worst  # within fdlibm's bound (1 ulp); 0.68 measured (docs/c-api.md)


@pytest.mark.parametrize("flags", FLAGS)
def test_within_one_ulp_of_libm_and_the_edges(source, flags):
    sincos, _ = _lib(source, flags, "e" + str(len(flags)))
    rng = np.random.default_rng(5)
    x = _random_arguments(rng)
    s, c = sincos(x)
    libm_s = np.array([math.sin(v) for v in x])
    libm_c = np.array([math.cos(v) for v in x])
    assert _ulps_apart(s, libm_s).max() <= 1 and _ulps_apart(c, libm_c).max() <= 1
    tiny = 5e-324
    edges = np.array([0.0, -0.0, tiny, -tiny, 1e-310, 2.2e-308, 1e-20, 1e6, -1e6, math.nextafter(1e6, 2e6),
                      -math.nextafter(1e6, 2e6), 3e6, 1e22, -1e300, 1.7e308, math.inf, -math.inf, math.nan])
    # counts off the vector width, edges in every position
    for shift in range(5):
        xe = np.roll(np.concatenate([edges, rng.uniform(-3, 3, 7)]), shift)
        s, c = sincos(xe)
        for k, v in enumerate(xe):
            if not math.isfinite(v):
                assert math.isnan(s[k]) and math.isnan(c[k]), v
            elif abs(v) > 1e6:  # libm's own numbers
                assert (s[k], c[k]) == (math.sin(v), math.cos(v)), v
            else:
                assert _ulps_apart([s[k], c[k]], [math.sin(v), math.cos(v)]).max() <= 1, v
        assert np.array_equal(np.signbit(s[xe == 0]), np.signbit(xe[xe == 0]))  # sin(-0) = -0


@pytest.mark.parametrize("flags", [["-Dsv_SINCOS_V_LIBM"], ["-ffast-math"], ["-funsafe-math-optimizations"],
                                   ["-fassociative-math", "-fno-signed-zeros", "-fno-trapping-math"],
                                   ["-Dsv_SINCOS(x,s,c)=((s)=sin(x),(c)=cos(x))"]],
                         ids=["libm-macro", "fast-math", "unsafe-math", "associative-math", "own-scalar-hook"])
def test_libm_per_entry_where_the_kernel_does_not_apply(source, flags, request):
    sincos, builtin = _lib(source, flags, request.node.callspec.id)
    assert builtin == 0
    x = np.random.default_rng(9).uniform(-10, 10, 999)
    s, c = sincos(x)
    assert np.array_equal(s, [math.sin(v) for v in x]) and np.array_equal(c, [math.cos(v) for v in x])


SANITIZED_MAIN = """#include <fenv.h>
#include <stdio.h>
#include <string.h>
int main(void)
{
    double huge[5] = {1e300, -1e300, 1.7e308, 3e6, 1e22}, hs[5], hc[5];
    enum { M = 4099 };  /* off every vector width */
    static double x[M], s[M], c[M];
    const double edges[] = {0.0, -0.0, 5e-324, 1e-310, 1e6, -1e6, 1.0000000000000002e6, 3e6, 1e300,
                            1.0 / 0.0, -1.0 / 0.0, 0.0 / 0.0};
    unsigned long long st = 1;
    int k, bad = 0;
    for (k = 0; k < M; ++k) {
        st = st * 6364136223846793005ULL + 1442695040888963407ULL;
        x[k] = ((double)(st >> 11) / 9007199254740992.0 - 0.5) * (k % 3 ? 20.0 : 2e6);
    }
    for (k = 0; k < 12; ++k) x[k * 97] = edges[k];
    feclearexcept(FE_ALL_EXCEPT);
    sv_test(huge, hs, hc, 5);  /* libm's numbers, and no overflow flag the single calls lack */
    bad += fetestexcept(FE_OVERFLOW) != 0;
    for (k = 0; k < 5; ++k) bad += memcmp(&hs[k], &(double){sin(huge[k])}, sizeof(double)) != 0;
    sv_test(x, s, c, M);
    for (k = 0; k < M; ++k) {
        const double ws = sin(x[k]), wc = cos(x[k]);
        if (x[k] != x[k] || fabs(x[k]) > 1e300) bad += !(s[k] != s[k] && c[k] != c[k]);
        else bad += fabs(s[k] - ws) > 2.3e-16 * fabs(ws) + 1e-300 || fabs(c[k] - wc) > 2.3e-16 * fabs(wc) + 1e-300;
    }
    printf("%d\\n", bad);
    return 0;
}
"""


def test_sanitized_kernel_over_random_and_edge_arguments(source):
    """ASan and UBSan over the kernel: no read or write past an array, no undefined shift or
    conversion, on counts off the vector width, huge, NaN and inf arguments among them."""
    (source / "san.c").write_text(WRAP + SANITIZED_MAIN)
    exe = source / "san"
    res = subprocess.run(["gcc", "-std=c99", "-O1", "-g", "-fsanitize=address,undefined", "-fno-sanitize-recover=all",
                          "-Wall", "-Wextra", "-Werror", str(source / "san.c"), "-o", str(exe), "-lm"],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    res = subprocess.run([str(exe)], capture_output=True, text=True)
    assert res.returncode == 0 and res.stdout.split() == ["0"], res.stdout + res.stderr[-2000:]
