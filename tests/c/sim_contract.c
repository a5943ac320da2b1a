/*
 * The contract of P_simulate over random and extreme arguments, for builds of the generated
 * C with -O2 and with -O2 -ffast-math (tests/test_simulate_contract.py builds and runs it;
 * this driver itself is built without -ffast-math, so its own tests of NaN mean what they say).
 *
 * Built against `gen-rp ... --prefix san --sim [--real float]`; SAN_FLOAT selects float.
 * The contract (P_sim.h): the status is a known one; lock entries stay -1/0/+1; a refused
 * call (P_SIM_ERR_ARGS, or a non-finite x or u on entry) leaves x, lock and stats as they
 * were; otherwise x and lock are the last good state whatever the status: the caller's, or
 * a new one with x finite (by its bits), |x| within P_SIM_STATE_LIMIT and within the stops,
 * every held coordinate on its stop at rest (a call with 0 steps takes them back with
 * P_OK); the trace rows up to
 * stats.steps are finite and within the stops; P_OK means every step was made; ordinary
 * arguments give P_OK.  Prints "<n> runs (<ok> OK, ...): <f> failures"; exit 1 on any failure.
 */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "san_sim.h"

typedef san_real real;
#define N san_NDOF
#define STEPS_MAX 8
#define FUZZ_SEED 0x2545F4914F6CDD1DULL
#include "fuzz.h"

#ifdef SAN_FLOAT
#define HUGE_RATE 1e19F
#define BIG_R FLT_MAX
#define TINY_R (FLT_MIN / 1024.0F)
#else
#define HUGE_RATE 1e160
#define BIG_R DBL_MAX
#define TINY_R (DBL_MIN / 1048576.0)
#endif

static const real extremes[] = {
    (real)0, -(real)0, (real)1e-30, (real)1e30, HUGE_RATE, -HUGE_RATE, BIG_R, -BIG_R, TINY_R, -TINY_R,
    (real)1e12, (real)-1e12, (real)INFINITY, -(real)INFINITY, (real)NAN};
#define NEXTREMES ((int)(sizeof extremes / sizeof extremes[0]))

static long failures = 0;

static void fail(const char *what, long run, int status)
{
    if (failures++ < 12) printf("FAIL %s (run %ld, status %d)\n", what, run, status);
}

static int known(int s)
{
    return s == san_OK || s == san_ERR_NONFINITE || s == san_ERR_NOT_SPD || s == san_SIM_ERR_ARGS
        || s == san_SIM_ERR_STALL || s == san_SIM_ERR_BLOWUP;
}

static int inside(const real *theta, const san_sim_stops *s)
{
    int k;
    for (k = 0; k < N; ++k) {
        if (!(theta[k] >= s->lower[k] && theta[k] <= s->upper[k])) return 0;
    }
    return 1;
}

/* One call and the check of its contract; want >= 0: the status it must give. */
static int check(long run, const san_params *p, const san_sim_stops *stops, const real *u, real dt,
                 long steps, const real *x0, const int *lock0, int want, int ordinary)
{
    real x[2 * N], trace[STEPS_MAX * 2 * N], again[2 * N];
    int lock[N], lock2[N], k, status;
    san_sim_stats stats, zero;
    memset(&stats, 0, sizeof stats);
    memset(&zero, 0, sizeof zero);
    memcpy(x, x0, sizeof x);
    memcpy(lock, lock0, sizeof lock);
    status = san_simulate(p, stops, u, dt, steps, x, lock, trace, &stats);
    if (!known(status)) fail("unknown status", run, status);
    if (want >= 0 && status != want) fail("not the status wanted", run, status);
    if (ordinary && status != san_OK) fail("ordinary arguments failed", run, status);
    if (status == san_SIM_ERR_ARGS || (status == san_ERR_NONFINITE && !(all_finite(x0, 2 * N) && all_finite(u, N)))) {
        if (memcmp(x, x0, sizeof x) || memcmp(lock, lock0, sizeof lock) || memcmp(&stats, &zero, sizeof stats))
            fail("a refused call changed x, lock or stats", run, status);
        return status;
    }
    if (memcmp(x, x0, sizeof x) || memcmp(lock, lock0, sizeof lock)) {  /* a new state: a good one */
        for (k = 0; k < N; ++k) {
            if (lock[k] < -1 || lock[k] > 1) fail("lock out of -1..1", run, status);
        }
        if (!all_finite(x, 2 * N)) fail("x not finite", run, status);
        for (k = 0; k < 2 * N && memcmp(x, x0, sizeof x); ++k) {  /* (a caller's x may be beyond) */
            if (!(fabs((double)x[k]) <= (double)san_SIM_STATE_LIMIT)) fail("x beyond the state limit", run, status);
        }
        if (!inside(x, stops)) fail("x outside its stops", run, status);
        memcpy(again, x, sizeof again);
        memcpy(lock2, lock, sizeof lock2);
        if (san_simulate(p, stops, u, (real)1e-3, 0, again, lock2, NULL, NULL) != san_OK)
            fail("the state returned is not a valid state to go on from", run, status);
    }
    if (stats.steps < 0 || stats.steps > steps) fail("stats.steps out of range", run, status);
    for (k = 0; k < stats.steps && k < STEPS_MAX; ++k) {
        if (!all_finite(trace + k * 2 * N, 2 * N) || !inside(trace + k * 2 * N, stops))
            fail("a trace row not finite or outside the stops", run, status);
    }
    if (status == san_OK && stats.steps != steps) fail("P_OK before every step", run, status);
    return status;
}

static long counts[13];

static void tally(int status)
{
    ++counts[status >= 0 && status <= 12 ? status : 0];
}

static void random_params(san_params *p, int wild)
{
    int i, a;
    san_default_params(p);
    if (!wild) return;
    for (i = 0; i < san_NLINKS; ++i) {
        if (next() % 3 == 0) p->mu[i] = next() % 4 ? uniform(1e-9, 5) : extremes[next() % NEXTREMES];
        if (next() % 3 == 0) p->L[i] = uniform(0.1, 3);
        for (a = 0; a < 3; ++a) {
            if (next() % 6 == 0) p->J[i][a][a] = next() % 4 ? uniform(1e-12, 1e-2) : extremes[next() % NEXTREMES];
        }
    }
    for (a = 0; a < 3; ++a) {
        if (next() % 4 == 0) p->gravity[a] = next() % 4 ? uniform(-50, 50) : extremes[next() % NEXTREMES];
    }
}

int main(int argc, char **argv)
{
    const long runs = argc > 1 ? atol(argv[1]) : 4000;
    long r;
    san_params p;
    san_sim_stops stops, defaults;
    real x[2 * N], u[N];
    int lock[N], k, held = -1;

    san_sim_default_stops(&defaults);
    /* The repros: one coordinate held at its stop, dq1 = 1e160 (P_OK with NaN under
     * -ffast-math); rates of 1e308 on coordinates at their upper stops (status 1 with NaN
     * in x); NaN and wrong-side infinite stops (accepted under -ffast-math). */
    san_default_params(&p);
    for (k = 0; k < N; ++k) {
        x[k] = isfinite((double)defaults.lower[k]) ? defaults.lower[k] : 0;
        x[N + k] = 0;
        u[k] = 1;
        lock[k] = 0;
        if (held < 0 && isfinite((double)defaults.lower[k])) held = k;
    }
    if (held >= 0) lock[held] = -1;
    x[N] = HUGE_RATE;
    tally(check(-1, &p, &defaults, u, (real)1e-3, 5, x, lock, -1, 0));
    for (k = 0; k < N; ++k) {
        lock[k] = 0;
        x[k] = isfinite((double)defaults.upper[k]) ? defaults.upper[k] : 0;
        x[N + k] = isfinite((double)defaults.upper[k]) ? BIG_R : 0;
    }
    tally(check(-2, &p, &defaults, u, (real)1e-3, 5, x, lock, -1, 0));
    for (k = 0; k < N; ++k) x[N + k] = 0;
    stops = defaults;
    stops.lower[N - 1] = (real)NAN;
    tally(check(-3, &p, &stops, u, (real)1e-3, 5, x, lock, san_SIM_ERR_ARGS, 0));
    stops = defaults;
    stops.upper[0] = (real)NAN;
    tally(check(-4, &p, &stops, u, (real)1e-3, 5, x, lock, san_SIM_ERR_ARGS, 0));
    stops = defaults;
    stops.lower[0] = (real)INFINITY;
    tally(check(-5, &p, &stops, u, (real)1e-3, 5, x, lock, san_SIM_ERR_ARGS, 0));
    stops = defaults;
    stops.upper[N - 1] = -(real)INFINITY;
    tally(check(-6, &p, &stops, u, (real)1e-3, 5, x, lock, san_SIM_ERR_ARGS, 0));
    tally(check(-7, &p, &defaults, u, (real)NAN, 5, x, lock, san_SIM_ERR_ARGS, 0));

    for (r = 0; r < runs; ++r) {
        const int ordinary = r % 4 == 0, wild = !ordinary && next() % 2;
        const long steps = (long)(next() % (STEPS_MAX + 1));
        real dt = ordinary || next() % 6 ? (real)(next() % 2 ? 1e-3 : 1e-2) : extremes[next() % NEXTREMES];
        random_params(&p, wild);
        stops = defaults;
        if (!ordinary && next() % 3 == 0) {  /* stops of its own: one-sided, narrow, odd */
            for (k = 0; k < N; ++k) {
                const int pick = (int)(next() % 6);
                if (pick == 0) stops.lower[k] = uniform(-2, 0);
                if (pick == 1) stops.upper[k] = uniform(0.1, 2);
                if (pick == 2) stops.lower[k] = -(real)INFINITY;
                if (pick == 3) stops.lower[k] = next() % 8 ? stops.upper[k] : (real)NAN;
            }
        }
        for (k = 0; k < N; ++k) {
            const double lo = (double)stops.lower[k], hi = (double)stops.upper[k];
            const int pick = (int)(next() % 5);
            const int bounded = isfinite(lo) && isfinite(hi) && lo < hi;
            x[k] = bounded ? (real)(pick == 0 ? lo : pick == 1 ? hi : lo + (hi - lo) * (double)uniform(0.2, 0.8))
                           : (isfinite(lo) ? (real)lo : isfinite(hi) ? (real)hi : uniform(-3, 3));
            x[N + k] = ordinary ? uniform(-1, 1) : next() % 3 == 0 ? 0 : next() % 4 ? uniform(-20, 20)
                                                                                  : extremes[next() % NEXTREMES];
            u[k] = ordinary ? uniform(-2, 2) : next() % 6 ? uniform(-60, 60) : extremes[next() % NEXTREMES];
            lock[k] = 0;
            if (!ordinary && x[N + k] == 0 && next() % 2) {  /* held where it rests on a stop */
                if (bounded && x[k] == (real)lo) lock[k] = -1;
                if (bounded && x[k] == (real)hi) lock[k] = 1;
            }
            if (!ordinary && next() % 40 == 0) lock[k] = (int)(next() % 5) - 2;  /* maybe a bad one */
            if (!ordinary && next() % 60 == 0) x[k] = extremes[next() % NEXTREMES];
        }
        if (ordinary) {  /* well inside the default stops, free */
            for (k = 0; k < N; ++k) {
                const double lo = (double)stops.lower[k], hi = (double)stops.upper[k];
                if (isfinite(lo) && isfinite(hi)) x[k] = (real)(lo + (hi - lo) * (double)uniform(0.3, 0.7));
            }
        }
        tally(check(r, &p, &stops, u, dt, steps, x, lock, -1, ordinary));
    }
    printf("%ld runs (%ld OK, %ld NONFINITE, %ld NOT_SPD, %ld ARGS, %ld STALL, %ld BLOWUP): %ld failures\n",
           runs + 7, counts[0], counts[1], counts[2], counts[10], counts[11], counts[12], failures);
    return failures ? 1 : 0;
}
