/*
 * A NaN, +inf and -inf planted in every input slot, one at a time, of every function that
 * returns a status (tests/test_batch_checks.py builds it with -O2 and with -ffast-math).
 *
 * Built against `gen-rp ... --prefix nf`.  Slots 0 .. 3N-1 are theta, dtheta and the third
 * input (u or ddtheta), then every P_real of nf_params in its declared order.  One line per
 * function, slot and value: "name slot value status untouched others", where untouched is
 * 1 if no output changed (a sentinel everywhere), and for the batch functions, called over
 * three states with the planted one in the middle, others is 1 if the two clean states got
 * P_OK and (within round-off) the single call's results.  The test knows which slots each
 * function reads (the IR) and expects P_ERR_NONFINITE for those, P_OK for the others.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "nf.h"

typedef nf_real real;
#define N nf_NDOF
#define NL nf_NLINKS
#define NP ((int)(sizeof(nf_params) / sizeof(real)))
#define OUT (16 * N * N + 64)
#define SENTINEL ((real)12345.0)

#ifdef NF_FLOAT
#define TOL 1e-4
#else
#define TOL 1e-10
#endif

static const char *names[] = {"forward_dynamics", "inverse_dynamics", "tip_pose", "frame_origins",
                              "tip_jacobian", "tip_bias", "energy", "gravity", "tip_pose_jacobian",
                              "forward_dynamics_batch", "inverse_dynamics_batch", "dynamics_batch"};
enum { NSINGLE = 9, NFN = 12 };

static int single(int f, const nf_params *p, const real *th, const real *dth, const real *x, real *o)
{
    switch (f) {
    case 0: return nf_forward_dynamics(p, th, dth, x, o);
    case 1: return nf_inverse_dynamics(p, th, dth, x, o);
    case 2: return nf_tip_pose(p, th, o, o + 3);
    case 3: return nf_frame_origins(p, th, o);
    case 4: return nf_tip_jacobian(p, th, o);
    case 5: return nf_tip_bias(p, th, dth, o);
    case 6: return nf_energy(p, th, dth, o, o + 1);
    case 7: return nf_gravity(p, th, o);
    default: return nf_tip_pose_jacobian(p, th, o, o + 3, o + 12);
    }
}

static void fill(real *a, int count)
{
    int k;
    for (k = 0; k < count; ++k) a[k] = SENTINEL;
}

static int untouched(const real *a, int count)
{
    int k;
    for (k = 0; k < count; ++k) {
        if (memcmp(&a[k], &(real){SENTINEL}, sizeof(real)) != 0) return 0;
    }
    return 1;
}

static int close_to(const real *a, const real *b, int count)  /* NaN where NaN, inf where inf */
{
    int k;
    for (k = 0; k < count; ++k) {
        const double x = (double)a[k], y = (double)b[k];
        if (isnan(x) || isnan(y) || isinf(x) || isinf(y)) {
            if (!(isnan(x) && isnan(y)) && x != y) return 0;
        } else if (!(fabs(x - y) <= TOL * (1.0 + fabs(y)))) {
            return 0;
        }
    }
    return 1;
}

/* the batch function f over states (clean, planted, clean): prints status untouched others */
static void batch(int f, const nf_params *p, const real *th, const real *dth, const real *x,
                  const real *th1, const real *dth1, const real *x1, int shared)
{
    real T[3 * N], D[3 * N], X[3 * N], o[3 * N], I[3 * N * N], one[N * N + N];
    int st[3] = {7, 7, 7}, k, others = 1, mid;
    for (k = 0; k < 3; ++k) {
        memcpy(T + k * N, k == 1 ? th1 : th, sizeof(real) * N);
        memcpy(D + k * N, k == 1 ? dth1 : dth, sizeof(real) * N);
        memcpy(X + k * N, k == 1 ? x1 : x, sizeof(real) * N);
    }
    fill(o, 3 * N);
    fill(I, 3 * N * N);
    if (f == NSINGLE) nf_forward_dynamics_batch(p, 3, T, D, X, o, st);
    else if (f == NSINGLE + 1) nf_inverse_dynamics_batch(p, 3, T, D, X, o, st);
    else nf_dynamics_batch(p, 3, T, D, X, I, o, st);
    for (k = 0; k < 3; k += 2) {  /* the clean states: the single call's results */
        if (f == NSINGLE + 2) {
            nf_dynamics(p, th, dth, x, one, one + N * N);
            others &= st[k] == (shared ? st[1] : nf_OK) && (st[k] != nf_OK
                || (close_to(I + k * N * N, one, N * N) && close_to(o + k * N, one + N * N, N)));
        } else {
            others &= single(f - NSINGLE, p, th, dth, x, one) == st[k] && (st[k] != nf_OK || close_to(o + k * N, one, N));
        }
    }
    mid = f == NSINGLE + 2 ? 1 : untouched(o + N, N);  /* P_dynamics_batch writes every state */
    printf(" %d %d %d\n", st[1], mid, others);
}

int main(void)
{
    static const char *kinds[] = {"nan", "inf", "-inf"};
    const real values[3] = {(real)NAN, (real)INFINITY, -(real)INFINITY};
    nf_params base, p;
    real th[N], dth[N], x[N], th1[N], dth1[N], x1[N], o[OUT];
    int f, slot, v, k;
    nf_default_params(&base);
    for (k = 0; k < N; ++k) {
        th[k] = (real)(k < NL ? 0.3 + 0.2 * k : 0.4 + 0.05 * k);
        dth[k] = (real)(0.5 - 0.1 * k);
        x[k] = (real)(0.2 * k - 0.4);
    }
    for (f = 0; f < NFN; ++f) {
        for (slot = 0; slot < 3 * N + NP; ++slot) {
            for (v = 0; v < 3; ++v) {
                p = base;
                memcpy(th1, th, sizeof th);
                memcpy(dth1, dth, sizeof dth);
                memcpy(x1, x, sizeof x);
                if (slot < N) th1[slot] = values[v];
                else if (slot < 2 * N) dth1[slot - N] = values[v];
                else if (slot < 3 * N) x1[slot - 2 * N] = values[v];
                else ((real *)&p)[slot - 3 * N] = values[v];
                printf("%s %d %s", names[f], slot, kinds[v]);
                if (f < NSINGLE) {
                    fill(o, OUT);
                    k = single(f, &p, th1, dth1, x1, o);
                    printf(" %d %d 1\n", k, untouched(o, OUT));
                } else if (slot < 3 * N) {
                    batch(f, &p, th, dth, x, th1, dth1, x1, 0);
                } else {  /* a parameter is shared by every state of the batch */
                    batch(f, &p, th1, dth1, x1, th1, dth1, x1, 1);
                }
            }
        }
    }
    return 0;
}
