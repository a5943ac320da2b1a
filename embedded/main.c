/*
 * Firmware: evaluates the generated functions at the states of cases.h (written by run.py)
 * and prints every result as the hex of its bits, so the host compares exact values.
 * Also measures each function's stack by painting and, by SysTick under QEMU -icount,
 * how many instructions a call takes.  Build: -DPREFIX=rp3 -DROBOT_H='"rp3.h"'
 * -DROBOT_SIM_H='"rp3_sim.h"' [-DHAVE_INVERSE_DYNAMICS] [-DHAVE_KINEMATICS] [-DTASK_SPACE]
 * (the example task_space.c, rp3 only, linked in).
 */
#include <stdint.h>
#include <string.h>

#include ROBOT_H
#include ROBOT_SIM_H
#include "semihost.h"
#ifdef TASK_SPACE
#include "task_space.h"
#endif

#define CAT_(a, b) a##_##b
#define CAT(a, b) CAT_(a, b)
#define F(name) CAT(PREFIX, name)

typedef F(real) real;
#define NDOF F(NDOF)
#define NLINKS F(NLINKS)

#include "cases.h"

/* ---- output: one line per result, words in hex ---- */
static char line[2048];
static size_t pos;

static void put_str(const char *s)
{
    while (*s) line[pos++] = *s++;
}

static void put_hex(uint32_t w)
{
    int shift;
    for (shift = 28; shift >= 0; shift -= 4) line[pos++] = "0123456789abcdef"[(w >> shift) & 0xFu];
}

static void put_int(uint32_t v)
{
    line[pos++] = ' ';
    put_hex(v);
}

/* The bits of each real: 8 hex digits for float, 16 for double (high word first). */
static void put_reals(const real *v, int count)
{
    int i;
    for (i = 0; i < count; ++i) {
        uint32_t w[2] = {0u, 0u};
        memcpy(w, &v[i], sizeof(real));
        line[pos++] = ' ';
        if (sizeof(real) > sizeof(uint32_t)) put_hex(w[1]);
        put_hex(w[0]);
    }
}

static void end_line(void)
{
    line[pos++] = '\n';
    line[pos] = '\0';
    sh_write0(line);
    pos = 0;
}

/* ---- stack painting: fill the stack below main's frame, call, find the deepest change ---- */
#define PAINT_BYTES 16384u
#define PAINT_WORD 0xC0FFEE55u

static uintptr_t sp_base;

#define READ_SP(v) __asm__ volatile ("mov %0, sp" : "=r"(v))

/* Macros, not functions: a called helper's own frame would lie below sp_base. */
#define PAINT() do { \
        volatile uint32_t *w_ = (volatile uint32_t *)(sp_base - PAINT_BYTES); \
        while ((uintptr_t)w_ < sp_base) *w_++ = PAINT_WORD; \
    } while (0)

#define DEEPEST(used) do { \
        const volatile uint32_t *w_ = (const volatile uint32_t *)(sp_base - PAINT_BYTES); \
        while ((uintptr_t)w_ < sp_base && *w_ == PAINT_WORD) ++w_; \
        (used) = (uint32_t)(sp_base - (uintptr_t)w_);  /* bytes below main's frame */ \
    } while (0)

/* ---- SysTick as a counter of QEMU's virtual time; run.py turns ticks into instructions ---- */
#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)

static uint32_t t_start;

static void tick_start(void)
{
    t_start = SYST_CVR;
}

static uint32_t tick_stop(void)
{
    return (t_start - SYST_CVR) & 0xFFFFFFu;  /* a 24-bit down counter */
}

/* Exactly 2 instructions per round: the calibration of ticks against instructions. */
static void spin(uint32_t rounds)
{
    __asm__ volatile ("1: subs %0, %0, #1\n\tbne 1b" : "+r"(rounds) : : "cc");
}

static F(params) prm;
static real mm[NDOF * NDOF], vec[NDOF], xs[2 * NDOF];
static int status;
#ifdef HAVE_KINEMATICS
static real kin[6 * NDOF];  /* the largest kinematic result: the Jacobian */
#endif

#define MEASURE(tag, call) do { \
        uint32_t r_, t_, used_; \
        PAINT(); \
        call; \
        DEEPEST(used_); \
        put_str("stack " tag); put_int(used_); end_line(); \
        tick_start(); \
        for (r_ = 0; r_ < TICK_REPS; ++r_) { call; } \
        t_ = tick_stop(); \
        put_str("ticks " tag); put_int(TICK_REPS); put_int(t_); end_line(); \
    } while (0)

#ifdef HAVE_KINEMATICS
/* One line per function: "kin <name> <case> <status> <reals>"; the outputs are zeroed first,
 * so an error status shows the untouched zeros. */
#define KIN_LINE(name, count, call) do { \
        memset(kin, 0, sizeof kin); \
        status = call; \
        put_str("kin " name); put_int(k); put_int((uint32_t)status); put_reals(kin, count); \
        end_line(); \
    } while (0)

static void kinematics(uint32_t k)
{
    const real *th = case_theta[k], *dth = case_dtheta[k];
    KIN_LINE("tip_pose", 12, F(tip_pose)(&prm, th, kin, kin + 3));
    KIN_LINE("frame_origins", 3 * (NLINKS + 1), F(frame_origins)(&prm, th, kin));
    KIN_LINE("tip_jacobian", 6 * NDOF, F(tip_jacobian)(&prm, th, kin));
    KIN_LINE("tip_bias", 6, F(tip_bias)(&prm, th, dth, kin));
    KIN_LINE("energy", 2, F(energy)(&prm, th, dth, kin, kin + 1));
    KIN_LINE("gravity", NDOF, F(gravity)(&prm, th, kin));
}
#endif

#ifdef TASK_SPACE
/* The example of task_space.c from the seed's state at rest towards ts_target, TS_CHUNKS
 * chunks of TS_CHUNK control steps: "ts <chunk> <status> <tip error> <theta> <dtheta>",
 * chunk 0 before the first step. */
static void task_space(void)
{
    static real theta[NDOF], dtheta[NDOF], error[3];
    uint32_t c;
    memcpy(theta, sim_x0, sizeof theta);
    memset(dtheta, 0, sizeof dtheta);
    for (c = 0; c <= TS_CHUNKS; ++c) {
        status = task_space_run(&prm, ts_target, c ? TS_CHUNK : 0, theta, dtheta, error);
        put_str("ts"); put_int(c); put_int((uint32_t)status);
        put_reals(error, 3); put_reals(theta, NDOF); put_reals(dtheta, NDOF); end_line();
    }
}
#endif

int main(void)
{
    int k, c;
    int lock[NDOF];
    F(sim_stats) stats;
    READ_SP(sp_base);
    SYST_RVR = 0xFFFFFFu;
    SYST_CVR = 0u;
    SYST_CSR = 5u;  /* enabled, processor clock, no interrupt */

    F(default_params)(&prm);
    for (k = 0; k < NCASES; ++k) {
        F(mass_matrix)(&prm, case_theta[k], mm);
        put_str("mm"); put_int((uint32_t)k); put_reals(mm, NDOF * NDOF); end_line();
        F(rhs)(&prm, case_theta[k], case_dtheta[k], case_u[k], vec);
        put_str("rhs"); put_int((uint32_t)k); put_reals(vec, NDOF); end_line();
        memset(vec, 0, sizeof vec);
        status = F(forward_dynamics)(&prm, case_theta[k], case_dtheta[k], case_u[k], vec);
        put_str("fd"); put_int((uint32_t)k); put_int((uint32_t)status); put_reals(vec, NDOF); end_line();
#ifdef HAVE_INVERSE_DYNAMICS
        memset(vec, 0, sizeof vec);
        status = F(inverse_dynamics)(&prm, case_theta[k], case_dtheta[k], case_ddtheta[k], vec);
        put_str("id"); put_int((uint32_t)k); put_int((uint32_t)status); put_reals(vec, NDOF); end_line();
#endif
#ifdef HAVE_KINEMATICS
        kinematics((uint32_t)k);
#endif
    }
#ifdef TASK_SPACE
    task_space();
#endif

    /* RK4 from x0, SIM_CHUNKS x SIM_CHUNK steps, all before the first contact (run.py). */
    memcpy(xs, sim_x0, sizeof xs);
    for (k = 0; k < NDOF; ++k) lock[k] = 0;
    memset(&stats, 0, sizeof stats);
    for (c = 0; c < SIM_CHUNKS; ++c) {
        status = F(simulate)(&prm, NULL, sim_u, SIM_DT, SIM_CHUNK, xs, lock, NULL, &stats);
        put_str("sim"); put_int((uint32_t)c); put_int((uint32_t)status); put_int((uint32_t)stats.contacts);
        put_reals(xs, 2 * NDOF); end_line();
    }

    tick_start();
    spin(SPIN_ROUNDS);
    put_str("ticks spin"); put_int(SPIN_ROUNDS); put_int(tick_stop()); end_line();

    MEASURE("mass_matrix", F(mass_matrix)(&prm, case_theta[0], mm));
    MEASURE("rhs", F(rhs)(&prm, case_theta[0], case_dtheta[0], case_u[0], vec));
    MEASURE("dynamics", F(dynamics)(&prm, case_theta[0], case_dtheta[0], case_u[0], mm, vec));
    MEASURE("forward_dynamics",
            status = F(forward_dynamics)(&prm, case_theta[0], case_dtheta[0], case_u[0], vec));
#ifdef HAVE_INVERSE_DYNAMICS
    MEASURE("inverse_dynamics",
            status = F(inverse_dynamics)(&prm, case_theta[0], case_dtheta[0], case_ddtheta[0], vec));
#endif
#ifdef HAVE_KINEMATICS
    MEASURE("tip_pose", status = F(tip_pose)(&prm, case_theta[0], kin, kin + 3));
    MEASURE("frame_origins", status = F(frame_origins)(&prm, case_theta[0], kin));
    MEASURE("tip_jacobian", status = F(tip_jacobian)(&prm, case_theta[0], kin));
    MEASURE("tip_bias", status = F(tip_bias)(&prm, case_theta[0], case_dtheta[0], kin));
    MEASURE("energy", status = F(energy)(&prm, case_theta[0], case_dtheta[0], kin, kin + 1));
    MEASURE("gravity", status = F(gravity)(&prm, case_theta[0], kin));
#endif
#ifdef TASK_SPACE
    MEASURE("task_space_tick",
            status = task_space_tick(&prm, ts_target, case_theta[0], case_dtheta[0], vec, kin));
#endif
    memcpy(xs, sim_x0, sizeof xs);
    for (k = 0; k < NDOF; ++k) lock[k] = 0;
    MEASURE("simulate", status = F(simulate)(&prm, NULL, sim_u, SIM_DT, 1, xs, lock, NULL, NULL));

    put_str("done"); end_line();
    return 0;
}
