/* Times the generated functions of any gen-rp robot: ns per call, best of several runs.
 *
 * Built by bench/harness.py with -DP=<prefix> -DHEADER='"<prefix>.h"' and, where the
 * header declares them, -DHAVE_FD_LDLT (P_forward_dynamics_ldlt), -DHAVE_ID
 * (P_inverse_dynamics), -DHAVE_KIN (P_tip_pose, P_tip_jacobian, P_gravity), -DHAVE_KIN_FUSED
 * (P_tip_pose_jacobian) and -DHAVE_DERIV (P_inverse_dynamics_derivatives,
 * P_forward_dynamics_derivatives, issue 17).  BENCH_SINCOS is the sine/cosine pair timed alone, the same
 * binding as the P_SINCOS of the build (libm's by default); with -DBENCH_TRIG_TABLE the
 * driver owns the lookup table of trig_table.h and fills it before timing.
 * Usage: bench_rp STATES [RUNS TARGET_MS | check [STATE]] */
#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 199309L  /* clock_gettime */
#endif
#include <math.h>

#include "timing.h"
#include HEADER

#define CAT_(a, b) a##_##b
#define CAT(a, b) CAT_(a, b)
#define F(name) CAT(P, name)

#ifndef BENCH_SINCOS
#define BENCH_SINCOS(x, s, c) ((s) = sin(x), (c) = cos(x))
#endif

#ifdef BENCH_TRIG_TABLE
bench_trig_slot bench_trig_table[BENCH_TRIG_SLOTS];
#endif

typedef char real_is_double[sizeof(F(real)) == sizeof(double) ? 1 : -1];

int main(int argc, char **argv)
{
    bench_cfg cfg;
    bench_states st;
    F(params) p;
    double *inertia, *out;
#ifdef HAVE_KIN
    double position[3], rotation[9], *jacobian;
#endif
#ifdef HAVE_DERIV
    double *d1, *d2, *d3, *dd;
#endif
    int N, status = 0;
    bench_args(argc, argv, &cfg, &st);
    N = st.N;
    if (N != F(NDOF)) bench_die("the state file is for another robot");
    inertia = bench_alloc(N * N);
    out = bench_alloc(N);
#ifdef HAVE_KIN
    jacobian = bench_alloc(6 * N);
#endif
#ifdef HAVE_DERIV
    d1 = bench_alloc(N * N);
    d2 = bench_alloc(N * N);
    d3 = bench_alloc(N * N);
    dd = bench_alloc(N);
#endif
    F(default_params)(&p);
#ifdef BENCH_TRIG_TABLE
    {
        int k;
        if (st.S * N > BENCH_TRIG_SLOTS / 2) bench_die("too many states for the trig table");
        for (k = 0; k < st.S * N; ++k) bench_trig_insert(st.theta[k]);
    }
#endif
#define TH (st.theta + s_ * N)
#define DTH (st.dtheta + s_ * N)
#define U (st.u + s_ * N)
#define DDTH (st.ddtheta + s_ * N)
    if (cfg.check) {
        const int s_ = cfg.state;
        F(mass_matrix)(&p, TH, inertia);
        bench_print("mass_matrix", inertia, N * N);
        F(rhs)(&p, TH, DTH, U, out);
        bench_print("rhs", out, N);
        F(dynamics)(&p, TH, DTH, U, inertia, out);
        bench_print("dynamics_M", inertia, N * N);
        bench_print("dynamics_Re", out, N);
        status |= F(forward_dynamics)(&p, TH, DTH, U, out);
        bench_print("forward_dynamics", out, N);
#ifdef HAVE_FD_LDLT
        status |= F(forward_dynamics_ldlt)(&p, TH, DTH, U, out);
        bench_print("forward_dynamics_ldlt", out, N);
#endif
#ifdef HAVE_ID
        status |= F(inverse_dynamics)(&p, TH, DTH, DDTH, out);
        bench_print("inverse_dynamics", out, N);
#endif
#ifdef HAVE_KIN
        status |= F(tip_pose)(&p, TH, position, rotation);
        bench_print("tip_position", position, 3);
        bench_print("tip_rotation", rotation, 9);
        status |= F(tip_jacobian)(&p, TH, jacobian);
        bench_print("tip_jacobian", jacobian, 6 * N);
        status |= F(gravity)(&p, TH, out);
        bench_print("gravity", out, N);
#endif
#ifdef HAVE_DERIV
        status |= F(inverse_dynamics_derivatives)(&p, TH, DTH, DDTH, d1, d2);
        bench_print("du_dtheta", d1, N * N);
        bench_print("du_ddtheta", d2, N * N);
        status |= F(forward_dynamics_derivatives)(&p, TH, DTH, U, dd, d1, d2, d3);
        bench_print("fdd_ddtheta", dd, N);
        bench_print("dfd_dtheta", d1, N * N);
        bench_print("dfd_ddtheta", d2, N * N);
        bench_print("dfd_du", d3, N * N);
#endif
        printf("status %d\n", status);
        return 0;
    }
    {
        /* every state must succeed, or the timing would measure an early return */
        int s_;
        for (s_ = 0; s_ < st.S; ++s_) {
            status |= F(forward_dynamics)(&p, TH, DTH, U, out);
#ifdef HAVE_FD_LDLT
            status |= F(forward_dynamics_ldlt)(&p, TH, DTH, U, out);
#endif
#ifdef HAVE_ID
            status |= F(inverse_dynamics)(&p, TH, DTH, DDTH, out);
#endif
#ifdef HAVE_KIN
            status |= F(tip_pose)(&p, TH, position, rotation);
            status |= F(tip_jacobian)(&p, TH, jacobian);
            status |= F(gravity)(&p, TH, out);
#endif
#ifdef HAVE_DERIV
            status |= F(inverse_dynamics_derivatives)(&p, TH, DTH, DDTH, d1, d2);
            status |= F(forward_dynamics_derivatives)(&p, TH, DTH, U, dd, d1, d2, d3);
#endif
        }
        if (status) bench_die("a function failed at a benchmark state");
    }
    BENCH_TIME(cfg, st, "mass_matrix+rhs",
               (F(mass_matrix)(&p, TH, inertia), F(rhs)(&p, TH, DTH, U, out)));
    BENCH_TIME(cfg, st, "dynamics", F(dynamics)(&p, TH, DTH, U, inertia, out));
    BENCH_TIME(cfg, st, "forward_dynamics", (void)F(forward_dynamics)(&p, TH, DTH, U, out));
#ifdef HAVE_FD_LDLT
    BENCH_TIME(cfg, st, "forward_dynamics_ldlt", (void)F(forward_dynamics_ldlt)(&p, TH, DTH, U, out));
#endif
#ifdef HAVE_ID
    BENCH_TIME(cfg, st, "inverse_dynamics", (void)F(inverse_dynamics)(&p, TH, DTH, DDTH, out));
#endif
#ifdef HAVE_KIN
    BENCH_TIME(cfg, st, "tip_pose+tip_jacobian",
               ((void)F(tip_pose)(&p, TH, position, rotation), (void)F(tip_jacobian)(&p, TH, jacobian)));
#ifdef HAVE_KIN_FUSED
    BENCH_TIME(cfg, st, "tip_pose_jacobian", (void)F(tip_pose_jacobian)(&p, TH, position, rotation, jacobian));
#endif
    BENCH_TIME(cfg, st, "gravity", (void)F(gravity)(&p, TH, out));
#endif
#ifdef HAVE_DERIV
    BENCH_TIME(cfg, st, "inverse_dynamics_derivatives",
               (void)F(inverse_dynamics_derivatives)(&p, TH, DTH, DDTH, d1, d2));
    /* Pinocchio's computeRNEADerivatives gives M (du/dddtheta) too */
    BENCH_TIME(cfg, st, "inverse_dynamics_derivatives+mass_matrix",
               ((void)F(inverse_dynamics_derivatives)(&p, TH, DTH, DDTH, d1, d2), F(mass_matrix)(&p, TH, d3)));
    BENCH_TIME(cfg, st, "forward_dynamics_derivatives",
               (void)F(forward_dynamics_derivatives)(&p, TH, DTH, U, dd, d1, d2, d3));
#endif
    {
        double acc = 0;
        volatile double sink;
        BENCH_TIME(cfg, st, "sincos", {
            double sv, cv;
            BENCH_SINCOS(st.theta[s_ * N], sv, cv);
            acc += sv + cv;
        });
        sink = acc;
        (void)sink;
    }
    return 0;
}
