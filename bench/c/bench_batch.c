/* The batch functions against a loop of single calls (issue 19; bench/batch.py runs it).
 *
 * Built against one gen-rp output: -DBP=<prefix> -include <prefix>.h.  COUNT states, random
 * and fixed (angles in [-pi, pi], extensions in [0.1, 0.9] L, rates, torques, accelerations
 * in [-1, 1]), each function timed both ways over the same states; ns per state, the best
 * of RUNS runs of about 20 ms of CPU time each.  `bench_batch check` compares the two ways
 * instead (statuses equal, results equal to the bit) and prints the number of differences.
 * `bench_batch RUNS [function [single|batch]]` times only that function, or that way.
 * With -DBENCH_SLEEF both hooks are bound to SLEEF (libsleef-dev, -lsleef): the scalar
 * Sleef_sincos_u10 for the single calls, 4 or 2 lanes at a time for the batch. */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define XCAT(a, b) a##b
#define CAT(a, b) XCAT(a, b)
#define FN(name) CAT(BP, CAT(_, name))
#define N CAT(BP, _NDOF)
typedef FN(real) real;
typedef FN(params) params;

#ifndef COUNT
#define COUNT 1024
#endif

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);  /* CPU time: a descheduled run does not count */
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static unsigned long long rng = 0x2545F4914F6CDD1DULL;

static double uniform(double lo, double hi)
{
    rng ^= rng >> 12;
    rng ^= rng << 25;
    rng ^= rng >> 27;
    return lo + (hi - lo) * (double)((rng * 2685821657736338717ULL) >> 11) / 9007199254740992.0;
}

static real theta[COUNT * N], dtheta[COUNT * N], u[COUNT * N], dd[COUNT * N];
static real out1[COUNT * N], out2[COUNT * N], I1[COUNT * N * N], I2[COUNT * N * N];
static int status1[COUNT], status2[COUNT];
static volatile double sink;

enum { FD, ID, DYN };
static const char *names[] = {"forward_dynamics", "inverse_dynamics", "dynamics"};

static void single(const params *p, int which, real *out, real *inertia, int *status)
{
    int k;
    for (k = 0; k < COUNT; ++k) {
        const long at = (long)k * N;
        if (which == FD) status[k] = FN(forward_dynamics)(p, theta + at, dtheta + at, u + at, out + at);
        else if (which == ID) status[k] = FN(inverse_dynamics)(p, theta + at, dtheta + at, dd + at, out + at);
        else {
            FN(dynamics)(p, theta + at, dtheta + at, u + at, inertia + at * N, out + at);
            status[k] = 0;
        }
    }
}

static void batch(const params *p, int which, real *out, real *inertia, int *status)
{
    if (which == FD) FN(forward_dynamics_batch)(p, COUNT, theta, dtheta, u, out, status);
    else if (which == ID) FN(inverse_dynamics_batch)(p, COUNT, theta, dtheta, dd, out, status);
    else FN(dynamics_batch)(p, COUNT, theta, dtheta, u, inertia, out, status);
}

static double best_ns(const params *p, int which, int batched, int runs)
{
    long reps = 1, r;
    double best = 1e300, t;
    int run;
    for (;;) {
        t = now();
        for (r = 0; r < reps; ++r) {
            theta[0] += (real)1e-9;  /* a new input every call: nothing is hoisted */
            (batched ? batch : single)(p, which, out1, I1, status1);
            sink += (double)out1[N - 1];
        }
        t = now() - t;
        if (t > 0.02 || reps > (1L << 30)) break;
        reps *= 2;
    }
    for (run = 0; run < runs; ++run) {
        t = now();
        for (r = 0; r < reps; ++r) {
            theta[0] += (real)1e-9;
            (batched ? batch : single)(p, which, out1, I1, status1);
            sink += (double)out1[N - 1];
        }
        t = now() - t;
        if (t < best) best = t;
    }
    return 1e9 * best / ((double)reps * COUNT);
}

static int differences(const params *p, int which)
{
    int k, bad = 0;
    const long size = which == DYN ? (long)COUNT * N * N : 0;
    memset(out1, 0, sizeof out1);
    memset(out2, 0, sizeof out2);
    single(p, which, out1, I1, status1);
    batch(p, which, out2, I2, status2);
    for (k = 0; k < COUNT; ++k) bad += status1[k] != status2[k];
    bad += memcmp(out1, out2, sizeof out1) != 0;
    if (size) bad += memcmp(I1, I2, (size_t)size * sizeof(real)) != 0;
    return bad;
}

int main(int argc, char **argv)
{
    const int check = argc > 1 && strcmp(argv[1], "check") == 0;
    const int runs = argc > 1 && !check ? atoi(argv[1]) : 15;
    params p;
    int k, i, which;
    FN(default_params)(&p);
    for (k = 0; k < COUNT; ++k) {
        for (i = 0; i < N; ++i) {
            const long at = (long)k * N + i;
            theta[at] = (real)(i < CAT(BP, _NLINKS) ? uniform(-3.14159, 3.14159) : uniform(0.1, 0.9));
            dtheta[at] = (real)uniform(-1, 1);
            u[at] = (real)uniform(-1, 1);
            dd[at] = (real)uniform(-1, 1);
        }
    }
    for (which = FD; which <= DYN; ++which) {
        if (argc > 2 && strcmp(argv[2], names[which]) != 0) continue;
        if (check) {
            printf("%s differences %d\n", names[which], differences(&p, which));
            continue;
        }
        if (argc <= 3 || strcmp(argv[3], "single") == 0)
            printf("%s single %.3f\n", names[which], best_ns(&p, which, 0, runs));
        if (argc <= 3 || strcmp(argv[3], "batch") == 0)
            printf("%s batch %.3f\n", names[which], best_ns(&p, which, 1, runs));
    }
    return 0;
}
