/* ns per call of the generated functions of one robot, best of RUNS runs: the mass-matrix
 * route (mass_matrix + rhs, dynamics, forward_dynamics_ldlt) against the O(n) routes
 * (forward_dynamics: the articulated-body recursion, inverse_dynamics).  Rough figures: build with
 *   gcc -std=c99 -O2 -DPFX=rp6_ -DHEADER='"rp6.h"' -I<dir> bench_fd.c <dir>/rp6.c -lm
 * and run `./a.out REPS`. */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include HEADER

#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#define F(x) CAT(PFX, x)
#define NDOF F(NDOF)
#define RUNS 7

typedef F(real) real;

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static F(params) p;
static real theta[NDOF], dtheta[NDOF], u[NDOF], dd[NDOF], inertia[NDOF * NDOF], Re[NDOF];
static volatile real sink;

/* Each loop nudges theta so that no call can be hoisted, and reads one output. */
#define TIME(label, call, out)                                        \
    do {                                                              \
        double best = 1e30;                                           \
        int run;                                                      \
        long k;                                                       \
        for (run = 0; run < RUNS; ++run) {                            \
            double t0 = now(), t1;                                    \
            for (k = 0; k < reps; ++k) {                              \
                theta[0] += (real)1e-9;                               \
                call;                                                 \
                sink += out;                                          \
            }                                                         \
            t1 = now();                                               \
            if (t1 - t0 < best) best = t1 - t0;                       \
        }                                                             \
        printf(" %s %.1f", label, 1e9 * best / (double)reps);         \
    } while (0)

int main(int argc, char **argv)
{
    long reps = argc > 1 ? atol(argv[1]) : 100000;
    int i, n = NDOF / 2;
    F(default_params)(&p);
    for (i = 0; i < n; ++i) {
        theta[i] = (real)(0.3 * (i + 1));
        theta[n + i] = (real)(0.25 + 0.05 * i);
        dtheta[i] = (real)(0.5 - 0.1 * i);
        dtheta[n + i] = (real)(0.1 * (i % 3) - 0.1);
        u[i] = u[n + i] = 1;
    }
    printf("n=%d", n);
    TIME("mass_matrix+rhs", (F(mass_matrix)(&p, theta, inertia), F(rhs)(&p, theta, dtheta, u, Re)),
         inertia[1] + Re[0]);
    TIME("dynamics", F(dynamics)(&p, theta, dtheta, u, inertia, Re), inertia[1] + Re[0]);
    TIME("fd_ldlt", F(forward_dynamics_ldlt)(&p, theta, dtheta, u, dd), dd[0]);
    TIME("fd_aba", F(forward_dynamics)(&p, theta, dtheta, u, dd), dd[0]);
    TIME("inverse", F(inverse_dynamics)(&p, theta, dtheta, dd, u), u[0]);
    printf("\n");
    return sink == (real)12345.0;
}
