/* The P_SINCOS hook bound to SLEEF (Debian libsleef-dev), for the trigonometry floor:
 * -include sleef_sincos.h -D'P_SINCOS(x,s,c)=bench_sleef_sincos((x),&(s),&(c))' -lsleef.
 * Sleef_sincos_u10: both values in one call, within 1.0 ulp (libm's are within 1 ulp too). */
#ifndef BENCH_SLEEF_SINCOS_H
#define BENCH_SLEEF_SINCOS_H
#include <sleef.h>

static inline void bench_sleef_sincos(double x, double *s, double *c)
{
    Sleef_double2 r = Sleef_sincos_u10(x);
    *s = r.x;
    *c = r.y;
}
#endif
