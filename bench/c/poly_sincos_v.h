/* A vector sine/cosine hook in plain C (bench/batch.py), that compilers vectorise:
 *   -include poly_sincos_v.h -D'P_SINCOS_V(x,s,c,n)=bpoly_sincos_v((x),(s),(c),(n))'
 * (bpoly_sincosf_v for float, computed in double).  Cody-Waite reduction by pi/2 in three
 * parts and fdlibm's kernels (__kernel_sin, __kernel_cos: minimax polynomials of degree 13
 * and 14 on [-pi/4, pi/4]); |x| above BPOLY_LIMIT, NaN and inf go to libm.  bench/batch.py
 * measures its error against libm (within about 1 ulp for |x| <= 8). */
#ifndef BENCH_POLY_SINCOS_V_H
#define BENCH_POLY_SINCOS_V_H
#include <math.h>
#include <stdint.h>

#define BPOLY_LIMIT 1e5

static inline void bpoly_sincos_v(const double *restrict x, double *restrict s, double *restrict c, int n)
{
    uint64_t big = 0;
    int k;
    for (k = 0; k < n; ++k) {  /* branch-free: vectorised */
        union { double d; uint64_t u; } t, ss, cc, ax;
        const double xk = x[k];
        const double shifted = xk * 6.36619772367581382433e-01 + 6755399441055744.0;  /* 2/pi, 1.5 * 2^52 */
        const double q = shifted - 6755399441055744.0;                                /* round(x * 2/pi) */
        const double r = ((xk - q * 1.57079632673412561417e+00) - q * 6.07710050630396597660e-11)
                         - q * 2.02226624879595063154e-21;
        const double z = r * r, hz = 0.5 * z, w = 1.0 - hz;
        const double sr = r + r * z * (-1.66666666666666324348e-01 + z * (8.33333333332248946124e-03
                          + z * (-1.98412698298579493134e-04 + z * (2.75573137070700676789e-06
                          + z * (-2.50507602534068634195e-08 + z * 1.58969099521155010221e-10)))));
        const double cr = w + (((1.0 - w) - hz) + z * z * (4.16666666666666019037e-02
                          + z * (-1.38888888888741095749e-03 + z * (2.48015872894767294178e-05
                          + z * (-2.75573143513906633035e-07 + z * (2.08757232129817482790e-09
                          + z * -1.13596475577881948265e-11))))));
        uint64_t quadrant, swap;
        ax.d = xk;
        big |= UINT64_C(0x40f86a0000000000) - (ax.u & UINT64_C(0x7fffffffffffffff));  /* top bit: |x| > 1e5 or NaN */
        t.d = shifted;
        quadrant = t.u & 3u;
        swap = quadrant & 1u;
        ss.d = swap ? cr : sr;
        cc.d = swap ? sr : cr;
        ss.u ^= (quadrant & 2u) << 62;          /* sin is negative in quadrants 2 and 3 */
        cc.u ^= ((quadrant + 1u) & 2u) << 62;   /* cos in quadrants 1 and 2 */
        s[k] = ss.d;
        c[k] = cc.d;
    }
    for (k = 0; (big >> 63) && k < n; ++k) {
        if (!(fabs(x[k]) <= BPOLY_LIMIT)) {
            s[k] = sin(x[k]);
            c[k] = cos(x[k]);
        }
    }
}

static inline void bpoly_sincosf_v(const float *x, float *s, float *c, int n)
{
    double xd[64], sd[64], cd[64];
    int k, at, m;
    for (at = 0; at < n; at += 64) {
        m = n - at < 64 ? n - at : 64;
        for (k = 0; k < m; ++k) xd[k] = (double)x[at + k];
        bpoly_sincos_v(xd, sd, cd, m);
        for (k = 0; k < m; ++k) {
            s[at + k] = (float)sd[k];
            c[at + k] = (float)cd[k];
        }
    }
}
#endif
