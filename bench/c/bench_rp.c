/* Times the generated rp3 functions: ns per call, best of 7 runs. */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>

#include "rp3.h"

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

int main(void)
{
    rp3_params p;
    rp3_real theta[6] = {0.1, 0.2, 1.5707963, 0.4, 0.25, 0.25};
    rp3_real dtheta[6] = {0.5, -0.3, 0.8, 0.1, -0.2, 0.3};
    rp3_real u[6] = {1, 1, 1, 1, 1, 1};
    rp3_real inertia[36], Re[6], dd[6];
    volatile rp3_real sink = 0;
    const long reps = 2000000;
    double best_mr = 1e9, best_fd = 1e9, best_dy = 1e9;
    int run;
    long k;
    rp3_default_params(&p);
    for (run = 0; run < 7; ++run) {
        double t0 = now(), t1;
        for (k = 0; k < reps; ++k) {
            theta[0] += 1e-9;
            rp3_mass_matrix(&p, theta, inertia);
            rp3_rhs(&p, theta, dtheta, u, Re);
            sink += inertia[7] + Re[3];
        }
        t1 = now();
        if (t1 - t0 < best_mr) best_mr = t1 - t0;
        t0 = now();
        for (k = 0; k < reps; ++k) {
            theta[0] += 1e-9;
            rp3_forward_dynamics(&p, theta, dtheta, u, dd);
            sink += dd[2];
        }
        t1 = now();
        if (t1 - t0 < best_fd) best_fd = t1 - t0;
        t0 = now();
        for (k = 0; k < reps; ++k) {
            theta[0] += 1e-9;
            rp3_dynamics(&p, theta, dtheta, u, inertia, Re);
            sink += inertia[7] + Re[3];
        }
        t1 = now();
        if (t1 - t0 < best_dy) best_dy = t1 - t0;
    }
    printf("mass_matrix+rhs %.1f ns\ndynamics %.1f ns\nforward_dynamics %.1f ns\n",
           1e9 * best_mr / (double)reps, 1e9 * best_dy / (double)reps, 1e9 * best_fd / (double)reps);
    return sink == 12345.0;
}
