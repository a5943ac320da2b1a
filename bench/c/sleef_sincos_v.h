/* Both sine/cosine hooks bound to SLEEF (libsleef-dev), for bench/batch.py:
 *   -include sleef_sincos_v.h -D'P_SINCOS(x,s,c)=bsleef_sincos((x),&(s),&(c))'
 *   -D'P_SINCOS_V(x,s,c,n)=bsleef_sincos_v((x),(s),(c),(n))' -lsleef   (the f names for float)
 * All within 1.0 ulp (u10), as libm's.  The vector one takes 4 doubles (8 floats) at a time
 * with AVX2, 2 (4) with SSE2, and the scalar function for the rest. */
#ifndef BENCH_SLEEF_SINCOS_V_H
#define BENCH_SLEEF_SINCOS_V_H
#include <immintrin.h>
#include <sleef.h>

static inline void bsleef_sincos(double x, double *s, double *c)
{
    Sleef_double2 r = Sleef_sincos_u10(x);
    *s = r.x;
    *c = r.y;
}

static inline void bsleef_sincosf(float x, float *s, float *c)
{
    Sleef_float2 r = Sleef_sincosf_u10(x);
    *s = r.x;
    *c = r.y;
}

static inline void bsleef_sincos_v(const double *x, double *s, double *c, int n)
{
    int k = 0;
#if defined(__AVX2__)
    for (; k + 4 <= n; k += 4) {
        Sleef___m256d_2 r = Sleef_sincosd4_u10avx2(_mm256_loadu_pd(x + k));
        _mm256_storeu_pd(s + k, r.x);
        _mm256_storeu_pd(c + k, r.y);
    }
#elif defined(__SSE2__)
    for (; k + 2 <= n; k += 2) {
        Sleef___m128d_2 r = Sleef_sincosd2_u10sse2(_mm_loadu_pd(x + k));
        _mm_storeu_pd(s + k, r.x);
        _mm_storeu_pd(c + k, r.y);
    }
#endif
    for (; k < n; ++k) bsleef_sincos(x[k], s + k, c + k);
}

static inline void bsleef_sincosf_v(const float *x, float *s, float *c, int n)
{
    int k = 0;
#if defined(__AVX2__)
    for (; k + 8 <= n; k += 8) {
        Sleef___m256_2 r = Sleef_sincosf8_u10avx2(_mm256_loadu_ps(x + k));
        _mm256_storeu_ps(s + k, r.x);
        _mm256_storeu_ps(c + k, r.y);
    }
#elif defined(__SSE2__)
    for (; k + 4 <= n; k += 4) {
        Sleef___m128_2 r = Sleef_sincosf4_u10sse2(_mm_loadu_ps(x + k));
        _mm_storeu_ps(s + k, r.x);
        _mm_storeu_ps(c + k, r.y);
    }
#endif
    for (; k < n; ++k) bsleef_sincosf(x[k], s + k, c + k);
}
#endif
