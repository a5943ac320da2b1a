/* Times the CasADi-generated functions of bench/casadi_model.py (cas.c): ns per call,
 * best of several runs, the same loop and states as bench_rp.c.
 * Usage: bench_casadi STATES [RUNS TARGET_MS | check [STATE]] */
#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 199309L  /* clock_gettime */
#endif
#include "timing.h"
#include "cas.h"
#include "cas_deriv.h"   /* casadi.jacobian of its RNEA and ABA (issue 17) */

/* Work vectors sized by CasADi's own *_work(). */
typedef struct cas_fn {
    int (*eval)(const casadi_real **, casadi_real **, casadi_int *, casadi_real *, int);
    int (*work)(casadi_int *, casadi_int *, casadi_int *, casadi_int *);
    const casadi_real **arg;
    casadi_real **res;
    casadi_int *iw;
    casadi_real *w;
} cas_fn;

static void cas_setup(cas_fn *f)
{
    casadi_int n_arg, n_res, n_iw, n_w;
    f->work(&n_arg, &n_res, &n_iw, &n_w);
    f->arg = (const casadi_real **)calloc((size_t)n_arg + 1, sizeof(*f->arg));
    f->res = (casadi_real **)calloc((size_t)n_res + 1, sizeof(*f->res));
    f->iw = (casadi_int *)calloc((size_t)n_iw + 1, sizeof(*f->iw));
    f->w = (casadi_real *)calloc((size_t)n_w + 1, sizeof(*f->w));
    if (!f->arg || !f->res || !f->iw || !f->w) bench_die("out of memory");
}

#define CALL4(f, a0, a1, a2, a3) \
    ((f).arg[0] = (a0), (f).arg[1] = (a1), (f).arg[2] = (a2), (f).arg[3] = (a3), \
     (void)(f).eval((f).arg, (f).res, (f).iw, (f).w, 0))
#define CALL2(f, a0, a1) \
    ((f).arg[0] = (a0), (f).arg[1] = (a1), (void)(f).eval((f).arg, (f).res, (f).iw, (f).w, 0))

int main(int argc, char **argv)
{
    bench_cfg cfg;
    bench_states st;
    cas_fn dyn = {cas_dynamics, cas_dynamics_work, 0, 0, 0, 0};
    cas_fn aba = {cas_aba, cas_aba_work, 0, 0, 0, 0};
    cas_fn rnea = {cas_rnea, cas_rnea_work, 0, 0, 0, 0};
    cas_fn pose = {cas_tip_pose, cas_tip_pose_work, 0, 0, 0, 0};
    cas_fn jac = {cas_tip_jacobian, cas_tip_jacobian_work, 0, 0, 0, 0};
    cas_fn g_rnea = {cas_gravity_rnea, cas_gravity_rnea_work, 0, 0, 0, 0};
    cas_fn g_dV = {cas_gravity_dV, cas_gravity_dV_work, 0, 0, 0, 0};
    cas_fn drnea = {cas_rnea_derivatives, cas_rnea_derivatives_work, 0, 0, 0, 0};
    cas_fn daba = {cas_aba_derivatives, cas_aba_derivatives_work, 0, 0, 0, 0};
    double *M, *out, position[3], rotation[9], *jacobian, *d1, *d2, *d3, *dd;
    int N;
    bench_args(argc, argv, &cfg, &st);
    N = st.N;
    M = bench_alloc(N * N);
    out = bench_alloc(N);
    jacobian = bench_alloc(6 * N);
    d1 = bench_alloc(N * N);
    d2 = bench_alloc(N * N);
    d3 = bench_alloc(N * N);
    dd = bench_alloc(N);
    cas_setup(&dyn);
    cas_setup(&aba);
    cas_setup(&rnea);
    cas_setup(&pose);
    cas_setup(&jac);
    cas_setup(&g_rnea);
    cas_setup(&g_dV);
    cas_setup(&drnea);
    cas_setup(&daba);
    dyn.res[0] = M;
    dyn.res[1] = out;
    aba.res[0] = out;
    rnea.res[0] = out;
    pose.res[0] = position;
    pose.res[1] = rotation;
    jac.res[0] = jacobian;
    g_rnea.res[0] = out;
    g_dV.res[0] = out;
    drnea.res[0] = d1;
    drnea.res[1] = d2;
    daba.res[0] = dd;
    daba.res[1] = d1;
    daba.res[2] = d2;
    daba.res[3] = d3;
#define TH (st.theta + s_ * N)
#define DTH (st.dtheta + s_ * N)
#define U (st.u + s_ * N)
#define DDTH (st.ddtheta + s_ * N)
    if (cfg.check) {
        const int s_ = cfg.state;
        dyn.arg[0] = TH, dyn.arg[1] = DTH, dyn.arg[2] = st.params;
        dyn.eval(dyn.arg, dyn.res, dyn.iw, dyn.w, 0);
        bench_print("M", M, N * N);
        bench_print("bias", out, N);
        CALL4(aba, TH, DTH, U, st.params);
        bench_print("aba", out, N);
        CALL4(rnea, TH, DTH, DDTH, st.params);
        bench_print("rnea", out, N);
        CALL2(pose, TH, st.params);
        bench_print("tip_position", position, 3);
        bench_print("tip_rotation", rotation, 9);
        CALL2(jac, TH, st.params);
        bench_print("tip_jacobian", jacobian, 6 * N);
        CALL2(g_rnea, TH, st.params);
        bench_print("gravity_rnea", out, N);
        CALL2(g_dV, TH, st.params);
        bench_print("gravity_dV", out, N);
        CALL4(drnea, TH, DTH, DDTH, st.params);
        bench_print("du_dtheta", d1, N * N);
        bench_print("du_ddtheta", d2, N * N);
        CALL4(daba, TH, DTH, U, st.params);
        bench_print("fdd_ddtheta", dd, N);
        bench_print("dfd_dtheta", d1, N * N);
        bench_print("dfd_ddtheta", d2, N * N);
        bench_print("dfd_du", d3, N * N);
        return 0;
    }
    BENCH_TIME(cfg, st, "crba+rnea",
               (dyn.arg[0] = TH, dyn.arg[1] = DTH, dyn.arg[2] = st.params,
                (void)dyn.eval(dyn.arg, dyn.res, dyn.iw, dyn.w, 0)));
    BENCH_TIME(cfg, st, "aba", CALL4(aba, TH, DTH, U, st.params));
    BENCH_TIME(cfg, st, "rnea", CALL4(rnea, TH, DTH, DDTH, st.params));
    BENCH_TIME(cfg, st, "tip_pose+tip_jacobian", (CALL2(pose, TH, st.params), CALL2(jac, TH, st.params)));
    BENCH_TIME(cfg, st, "gravity_rnea", CALL2(g_rnea, TH, st.params));
    BENCH_TIME(cfg, st, "gravity_dV", CALL2(g_dV, TH, st.params));
    BENCH_TIME(cfg, st, "rnea_derivatives", CALL4(drnea, TH, DTH, DDTH, st.params));
    BENCH_TIME(cfg, st, "aba_derivatives", CALL4(daba, TH, DTH, U, st.params));
    return 0;
}
