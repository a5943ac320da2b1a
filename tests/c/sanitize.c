/*
 * Every generated function over random and extreme inputs, for -fsanitize=address,undefined
 * -fno-sanitize-recover=all (tests/test_static.py builds and runs it).
 *
 * Built against `gen-rp --links N --prefix san --sim [--real float]`; SAN_FLOAT selects the
 * float build. Inputs: random states and parameters, and entries replaced by extremes (huge,
 * tiny, denormal, zero, negative lengths and masses, NaN, inf). Outputs live on the heap at
 * their exact sizes so that ASan sees one element too far. Checked here, beyond what the
 * sanitizers see: the status codes are known ones, a failed int function leaves its
 * outputs untouched, and on ordinary inputs everything is finite and I is symmetric.
 * The derivatives (P_inverse_dynamics_derivatives, P_forward_dynamics_derivatives,
 * P_rk4_step with and without A, B) run on a quarter of the states, with the same checks.
 */
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "san_sim.h"

typedef san_real real;
#define N san_NDOF
#define NL san_NLINKS
#define FUZZ_SEED 0x9E3779B97F4A7C15ULL
#include "fuzz.h"

#ifdef SAN_FLOAT
#define HUGE_R 1e19F           /* the square of a 1e19 rate overflows a float */
#define BIG_R FLT_MAX
#define TINY_R FLT_MIN
#define DENORMAL_R (FLT_MIN / 1024.0F)
#else
#define HUGE_R 1e154           /* the square of a 1e154 rate overflows a double */
#define BIG_R DBL_MAX
#define TINY_R DBL_MIN
#define DENORMAL_R (DBL_MIN / 1048576.0)
#endif

static const real extremes[] = {
    (real)0, -(real)0, (real)1, -(real)1, HUGE_R, -HUGE_R, BIG_R, -BIG_R, TINY_R, -TINY_R,
    DENORMAL_R, -DENORMAL_R, (real)INFINITY, -(real)INFINITY, (real)NAN, (real)1e-30, (real)1e30};
#define NEXTREMES ((int)(sizeof extremes / sizeof extremes[0]))

/* An ordinary value in [lo, hi], or with probability 1/odds an extreme one. */
static real draw(double lo, double hi, unsigned odds)
{
    if (odds && next() % odds == 0) return extremes[next() % NEXTREMES];
    return uniform(lo, hi);
}

static void *exact_alloc(size_t count)  /* count reals, poisoned by ASan one past the end */
{
    void *mem = malloc(count ? count * sizeof(real) : 1);
    if (!mem) {
        puts("FAIL out of memory");
        exit(1);
    }
    return mem;
}

static void random_params(san_params *p, unsigned odds)
{
    int i, a, b;
    san_default_params(p);
    for (a = 0; a < 3; ++a) p->gravity[a] = draw(-20, 20, odds);
    for (i = 0; i < NL; ++i) {
        p->L[i] = odds && next() % 8 == 0 ? -draw(0.1, 3, odds) : draw(0.1, 3, odds);
        p->mu[i] = odds && next() % 8 == 0 ? -draw(0.1, 5, odds) : draw(0.1, 5, odds);
        for (a = 0; a < 3; ++a) {
            for (b = a; b < 3; ++b) {
                p->J[i][a][b] = a == b ? draw(1e-3, 1e-2, odds) : draw(-1e-4, 1e-4, odds);
                p->J[i][b][a] = p->J[i][a][b];
            }
        }
    }
}

static void random_state(real *theta, real *dtheta, real *u, unsigned odds)
{
    int k;
    for (k = 0; k < N; ++k) {
        theta[k] = k < NL ? draw(-4, 4, odds) : draw(0, 1, odds);
        dtheta[k] = draw(-5, 5, odds);
        u[k] = draw(-10, 10, odds);
    }
}

static int failures = 0;

static void fail(const char *what, long trial)
{
    if (failures++ < 10) printf("FAIL %s (trial %ld)\n", what, trial);
}

static int known(int status)
{
    return status == san_OK || status == san_ERR_NONFINITE || status == san_ERR_NOT_SPD;
}

static int known_sim(int status)
{
    return known(status) || status == san_SIM_ERR_ARGS || status == san_SIM_ERR_STALL
        || status == san_SIM_ERR_BLOWUP;
}

static void fill(real *v, int count)
{
    int k;
    for (k = 0; k < count; ++k) v[k] = (real)(k + 7);
}

static int untouched(const real *v, int count)
{
    int k;
    for (k = 0; k < count; ++k) {
        if (memcmp(&v[k], &(real){(real)(k + 7)}, sizeof(real)) != 0) return 0;
    }
    return 1;
}

/* The derivatives: known codes, every output untouched on error, finite on ordinary input. */
static void check_derivatives(const san_params *p, const real *theta, const real *dtheta, const real *u,
        const real *dd, const unsigned odds, const long t)
{
    real *jq = exact_alloc(N * N), *jv = exact_alloc(N * N), *fu = exact_alloc(N * N), *f0 = exact_alloc(N);
    real *x = exact_alloc(2 * N), *xn = exact_alloc(2 * N), *A = exact_alloc(4 * N * N), *B = exact_alloc(2 * N * N);
    int s[4], k;
    fill(jq, N * N); fill(jv, N * N);
    s[0] = san_inverse_dynamics_derivatives(p, theta, dtheta, dd, jq, jv);
    if (s[0] != san_OK && !(untouched(jq, N * N) && untouched(jv, N * N))) fail("ID derivatives touched on error", t);
    if (s[0] == san_OK && odds == 0 && !(all_finite(jq, N * N) && all_finite(jv, N * N))) fail("ID derivatives not finite", t);
    fill(jq, N * N); fill(jv, N * N); fill(fu, N * N); fill(f0, N);
    s[1] = san_forward_dynamics_derivatives(p, theta, dtheta, u, f0, jq, jv, fu);
    if (s[1] != san_OK && !(untouched(jq, N * N) && untouched(jv, N * N) && untouched(fu, N * N) && untouched(f0, N)))
        fail("FD derivatives touched on error", t);
    if (s[1] == san_OK && odds == 0 && !(all_finite(jq, N * N) && all_finite(jv, N * N) && all_finite(fu, N * N)))
        fail("FD derivatives not finite", t);
    for (k = 0; k < N; ++k) {
        x[k] = theta[k];
        x[N + k] = dtheta[k];
    }
    fill(xn, 2 * N); fill(A, 4 * N * N); fill(B, 2 * N * N);
    s[2] = san_rk4_step(p, x, u, (real)1e-3, xn, A, B);
    if (s[2] != san_OK && !(untouched(xn, 2 * N) && untouched(A, 4 * N * N) && untouched(B, 2 * N * N)))
        fail("rk4 step touched on error", t);
    if (s[2] == san_OK && !(all_finite(xn, 2 * N) && all_finite(A, 4 * N * N) && all_finite(B, 2 * N * N)))
        fail("rk4 step OK but not finite", t);
    fill(xn, 2 * N);
    s[3] = san_rk4_step(p, x, u, (real)1e-3, xn, NULL, NULL);
    if (s[3] != san_OK && !untouched(xn, 2 * N)) fail("rk4 step touched on error", t);
    for (k = 0; k < 4; ++k) {
        if (!known(s[k])) fail("unknown status (derivatives)", t);
        if (odds == 0 && s[k] != san_OK) fail("derivatives failed on ordinary input", t);
    }
    free(jq); free(jv); free(fu); free(f0); free(x); free(xn); free(A); free(B);
}

/* The kinematic functions: P_OK, or P_ERR_NONFINITE with the outputs untouched; on
 * success every output finite; on ordinary input a success. */
static void kinematics(const san_params *p, const real *theta, const real *dtheta, int ordinary, long t)
{
    enum { NOUT = 11, NFN = 7 };
    const int size[NOUT] = {3, 9, 3 * (NL + 1), 6 * N, 6, 1, 1, N, 3, 9, 6 * N};
    const int first[NFN] = {0, 2, 3, 4, 5, 7, 8}, count[NFN] = {2, 1, 1, 1, 2, 1, 3};
    real *o[NOUT];
    int status[NFN], k, j, a;
    for (k = 0; k < NOUT; ++k) {
        o[k] = exact_alloc((size_t)size[k]);
        for (a = 0; a < size[k]; ++a) o[k][a] = (real)(a + 7);
    }
    status[0] = san_tip_pose(p, theta, o[0], o[1]);
    status[1] = san_frame_origins(p, theta, o[2]);
    status[2] = san_tip_jacobian(p, theta, o[3]);
    status[3] = san_tip_bias(p, theta, dtheta, o[4]);
    status[4] = san_energy(p, theta, dtheta, o[5], o[6]);
    status[5] = san_gravity(p, theta, o[7]);
    status[6] = san_tip_pose_jacobian(p, theta, o[8], o[9], o[10]);
    for (k = 0; k < NFN; ++k) {
        if (status[k] != san_OK && status[k] != san_ERR_NONFINITE) fail("unknown status (kinematics)", t);
        if (ordinary && status[k] != san_OK) fail("kinematics failed on ordinary input", t);
        for (j = first[k]; j < first[k] + count[k]; ++j) {
            for (a = 0; a < size[j]; ++a) {
                if (status[k] != san_OK && memcmp(&o[j][a], &(real){(real)(a + 7)}, sizeof(real)) != 0)
                    fail("kinematic output touched on error", t);
                if (status[k] == san_OK && !isfinite(o[j][a])) fail("kinematic output not finite on success", t);
            }
        }
    }
    for (k = 0; k < NOUT; ++k) free(o[k]);
}

/* The batch functions over count states (state 0 the trial's, the others drawn alike), in
 * arrays of exactly count states: each status is the single call's, a failed state's
 * outputs untouched, a good one's the single call's (to round-off); dynamics writes all. */
static void batches(const san_params *p, const real *theta0, const real *dtheta0, const real *u0,
                    unsigned odds, long count, long t)
{
    real *th = exact_alloc((size_t)(count * N)), *dth = exact_alloc((size_t)(count * N));
    real *x = exact_alloc((size_t)(count * N)), *o = exact_alloc((size_t)(count * N));
    real *I = exact_alloc((size_t)(count * N * N)), *one = exact_alloc(N * N + N);
    int *st = malloc((size_t)count * sizeof(int));
    long k, bad, f, a;
    if (!st) exit(1);
    memcpy(th, theta0, N * sizeof(real));
    memcpy(dth, dtheta0, N * sizeof(real));
    memcpy(x, u0, N * sizeof(real));
    for (k = 1; k < count; ++k) random_state(th + k * N, dth + k * N, x + k * N, odds);
    for (f = 0; f < 3; ++f) {
        for (a = 0; a < count * N; ++a) o[a] = (real)(a % 11 + 7);
        if (f == 0) bad = san_forward_dynamics_batch(p, count, th, dth, x, o, st);
        else if (f == 1) bad = san_inverse_dynamics_batch(p, count, th, dth, x, o, st);
        else bad = san_dynamics_batch(p, count, th, dth, x, I, o, st);
        for (k = 0; k < count; ++k) {
            const real *o_k = o + k * N;
            int s1 = san_OK;
            bad -= st[k] != san_OK;
            if (f == 0) s1 = san_forward_dynamics(p, th + k * N, dth + k * N, x + k * N, one);
            else if (f == 1) s1 = san_inverse_dynamics(p, th + k * N, dth + k * N, x + k * N, one);
            else san_dynamics(p, th + k * N, dth + k * N, x + k * N, one + N, one);
            if (f < 2 && st[k] != s1) fail("batch status differs from the single call's", t);
            if (f == 2 && st[k] != san_OK && st[k] != san_ERR_NONFINITE) fail("unknown batch status", t);
            for (a = 0; a < N; ++a) {
                const real want = f < 2 && st[k] != san_OK ? (real)((k * N + a) % 11 + 7) : one[a];
                if (isnan(want) ? !isnan(o_k[a]) : memcmp(&o_k[a], &want, sizeof(real)) != 0
                    && !(fabs((double)(o_k[a] - want)) <= 1e-5 * (1.0 + fabs((double)want))))
                    fail(f < 2 && st[k] != san_OK ? "batch output touched on error" : "batch output differs", t);
            }
        }
        if (bad != 0) fail("batch return is not the number of failed states", t);
    }
    free(th); free(dth); free(x); free(o); free(I); free(one); free(st);
}

int main(int argc, char **argv)
{
    const long trials = argc > 1 ? atol(argv[1]) : 100000;
    const long sims = argc > 2 ? atol(argv[2]) : 2000;
    real *theta = exact_alloc(N), *dtheta = exact_alloc(N), *u = exact_alloc(N);
    real *inertia = exact_alloc(N * N), *Re = exact_alloc(N), *inertia2 = exact_alloc(N * N);
    real *Re2 = exact_alloc(N), *dd = exact_alloc(N), *x = exact_alloc(2 * N);
    real *dd2 = exact_alloc(N), *tau = exact_alloc(N);
    int *lock = malloc(N * sizeof(int));
    san_sim_stops *stops = malloc(sizeof *stops);
    long t, counts[3] = {0, 0, 0};
    san_params p;

    if (!lock || !stops) return 1;
    for (t = 0; t < trials; ++t) {
        const unsigned odds = t % 4 == 0 ? 0 : (unsigned)(2 + t % 7);  /* a quarter ordinary */
        int status, a, b;
        random_params(&p, odds ? odds * 4 : 0);
        random_state(theta, dtheta, u, odds);
        san_mass_matrix(&p, theta, inertia);
        san_rhs(&p, theta, dtheta, u, Re);
        san_dynamics(&p, theta, dtheta, u, inertia2, Re2);
        for (a = 0; a < N; ++a) dd[a] = (real)(a + 7);
        status = san_forward_dynamics(&p, theta, dtheta, u, dd);
        if (!known(status)) fail("unknown status", t);
        else ++counts[status];
        if (status != san_OK) {
            for (a = 0; a < N; ++a) {
                if (memcmp(&dd[a], &(real){(real)(a + 7)}, sizeof(real)) != 0) fail("ddtheta touched on error", t);
            }
        }
        {   /* the LDL^T route and inverse dynamics: known codes, output untouched on error */
            int s2, s3;
            for (a = 0; a < N; ++a) dd2[a] = tau[a] = (real)(a + 7);
            s2 = san_forward_dynamics_ldlt(&p, theta, dtheta, u, dd2);
            s3 = san_inverse_dynamics(&p, theta, dtheta, dd, tau);
            if (!known(s2) || !known(s3)) fail("unknown status (ldlt or inverse)", t);
            for (a = 0; a < N; ++a) {
                if (s2 != san_OK && memcmp(&dd2[a], &(real){(real)(a + 7)}, sizeof(real)) != 0) fail("ldlt output touched on error", t);
                if (s3 != san_OK && memcmp(&tau[a], &(real){(real)(a + 7)}, sizeof(real)) != 0) fail("inverse output touched on error", t);
            }
            if (odds == 0 && (s2 != san_OK || s3 != san_OK)) fail("ldlt or inverse failed on ordinary input", t);
        }
        kinematics(&p, theta, dtheta, odds == 0, t);
        if (t % 8 < 2) check_derivatives(&p, theta, dtheta, u, dd, odds, t);
        if (t % 4 == 1) batches(&p, theta, dtheta, u, odds, 1 + t % 19, t);
        if (odds == 0) {  /* ordinary robot and state: finite, symmetric, solvable */
            if (!all_finite(inertia, N * N) || !all_finite(Re, N) || !all_finite(inertia2, N * N)
                || !all_finite(Re2, N)) fail("non-finite output on ordinary input", t);
            for (a = 0; a < N; ++a) {
                for (b = 0; b < N; ++b) {
                    if (memcmp(&inertia[a * N + b], &inertia[b * N + a], sizeof(real)) != 0) fail("I not symmetric", t);
                }
            }
            if (status != san_OK) fail("forward dynamics failed on ordinary input", t);
        }
    }
    for (t = 0; t < sims; ++t) {
        const unsigned odds = t % 3 == 0 ? 0 : (unsigned)(3 + t % 5);
        const long steps = (long)(next() % 6);
        real dt = next() % 4 ? (real)1e-3 : extremes[next() % NEXTREMES];
        real *trace = next() % 3 ? exact_alloc((size_t)steps * 2 * N) : NULL;
        san_sim_stats stats;
        const san_sim_stops *use_stops = NULL;
        int i, status;
        memset(&stats, 0, sizeof stats);
        random_params(&p, odds ? odds * 4 : 0);
        random_state(x, x + N, u, odds);
        san_sim_default_stops(stops);
        if (odds) {  /* odd stops: extreme, inverted, one-sided; any lock; x anywhere */
            for (i = 0; i < N; ++i) {
                if (next() % 4 == 0) stops->lower[i] = draw(-2, 1, odds);
                if (next() % 4 == 0) stops->upper[i] = draw(0, 3, odds);
            }
            use_stops = next() % 2 ? stops : NULL;
        }
        for (i = 0; i < N; ++i) {  /* ordinary: free and well inside the default stops */
            const double lo = (double)stops->lower[i], hi = (double)stops->upper[i];
            lock[i] = odds == 0 ? 0 : (int)(next() % 3) - 1;
            if (odds == 0 && isfinite(lo) && isfinite(hi)) x[i] = uniform(lo + 0.25 * (hi - lo), hi - 0.25 * (hi - lo));
        }
        if (odds == 0) dt = (real)1e-3;
        {
            const int finite_in = all_finite(x, 2 * N) && all_finite(u, N);
            status = san_simulate(&p, use_stops, u, dt, steps, x, lock, trace, next() % 2 ? &stats : NULL);
            /* the last good state on every status (tests/test_simulate_contract.py checks the rest) */
            if (finite_in && !all_finite(x, 2 * N)) fail("simulate left x non-finite", t);
        }
        if (!known_sim(status)) fail("unknown simulate status", t);
        for (i = 0; i < N; ++i) {
            if (lock[i] < -1 || lock[i] > 1) fail("lock out of -1..1", t);
        }
        if (odds == 0 && (status != san_OK || !all_finite(x, 2 * N))) fail("simulate failed on ordinary input", t);
        free(trace);
    }
    printf("%ld states (%ld OK, %ld NONFINITE, %ld NOT_SPD), %ld simulations: %d failures\n",
           trials, counts[0], counts[1], counts[2], sims, failures);
    free(theta); free(dtheta); free(u); free(inertia); free(Re); free(inertia2); free(Re2);
    free(dd); free(x); free(lock); free(stops); free(dd2); free(tau);
    return failures ? 1 : 0;
}
