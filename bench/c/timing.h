/* Shared by the three benchmark drivers (gen-rp, CasADi, Pinocchio): the state file,
 * the clock and the timing loop, so that every figure is measured the same way.
 *
 * State file (written by bench/harness.py): "S N K", then S lines of
 * theta[N] dtheta[N] u[N] ddtheta[N], then one line of K parameters (CasADi's p).
 * Each timed call takes the next of the S states (S a power of two), so that no call
 * repeats its predecessor's input and nothing can be hoisted out of the loop.
 *
 * "check [STATE]" prints the outputs at that state (0 by default) instead of timing;
 * "count REPS" runs each call REPS times with callgrind's instrumentation on and dumps a
 * profile per label (run under valgrind --tool=callgrind --instr-atstart=no: instructions
 * per call, bench/instructions.py), where <valgrind/callgrind.h> is present.
 *
 * BENCH_TIME(cfg, st, label, call...): doubles the repetitions until one run lasts cfg.target_s,
 * then prints "label <ns per call>", the best of cfg.runs runs. */
#ifndef BENCH_TIMING_H
#define BENCH_TIMING_H

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#if defined(__has_include)
#if __has_include(<valgrind/callgrind.h>)
#include <valgrind/callgrind.h>
#define BENCH_HAVE_CALLGRIND 1
#endif
#endif
#ifndef BENCH_HAVE_CALLGRIND
#define CALLGRIND_ZERO_STATS
#define CALLGRIND_START_INSTRUMENTATION
#define CALLGRIND_STOP_INSTRUMENTATION
#define CALLGRIND_DUMP_STATS_AT(label) ((void)(label))
#endif

typedef struct bench_states {
    int S, N, K;
    double *theta, *dtheta, *u, *ddtheta, *params;   /* S x N each; K params */
} bench_states;

typedef struct bench_cfg {
    int runs;
    double target_s;
    int check;          /* print the outputs at state `state` instead of timing */
    int state;
    long count;         /* > 0: the callgrind mode, this many calls per label */
} bench_cfg;

static double bench_now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static void bench_die(const char *what)
{
    fprintf(stderr, "bench: %s\n", what);
    exit(2);
}

static double *bench_alloc(int count)
{
    double *x = (double *)calloc((size_t)(count > 0 ? count : 1), sizeof(double));
    if (!x) bench_die("out of memory");
    return x;
}

static void bench_read_states(const char *path, bench_states *st)
{
    FILE *f = fopen(path, "r");
    int s, k;
    if (!f) bench_die("cannot open the state file");
    if (fscanf(f, "%d %d %d", &st->S, &st->N, &st->K) != 3 || st->S < 1 || (st->S & (st->S - 1)) ||
        st->N < 1 || st->K < 0)
        bench_die("bad state file header");
    st->theta = bench_alloc(st->S * st->N);
    st->dtheta = bench_alloc(st->S * st->N);
    st->u = bench_alloc(st->S * st->N);
    st->ddtheta = bench_alloc(st->S * st->N);
    st->params = bench_alloc(st->K);
    for (s = 0; s < st->S; ++s) {
        double *rows[4];
        int r;
        rows[0] = st->theta; rows[1] = st->dtheta; rows[2] = st->u; rows[3] = st->ddtheta;
        for (r = 0; r < 4; ++r)
            for (k = 0; k < st->N; ++k)
                if (fscanf(f, "%lf", &rows[r][s * st->N + k]) != 1) bench_die("short state file");
    }
    for (k = 0; k < st->K; ++k)
        if (fscanf(f, "%lf", &st->params[k]) != 1) bench_die("short parameter line");
    fclose(f);
}

/* argv: state-file [runs target_ms | check [state] | count reps] */
static void bench_args(int argc, char **argv, bench_cfg *cfg, bench_states *st)
{
    if (argc < 2) bench_die("usage: bench STATES [RUNS TARGET_MS | check [STATE] | count REPS]");
    bench_read_states(argv[1], st);
    cfg->runs = 7;
    cfg->target_s = 0.02;
    cfg->check = argc > 2 && strcmp(argv[2], "check") == 0;
    cfg->state = cfg->check && argc > 3 ? atoi(argv[3]) : 0;
    if (cfg->state < 0 || cfg->state >= st->S) bench_die("no such state");
    cfg->count = 0;
    if (argc > 2 && strcmp(argv[2], "count") == 0) {
#ifndef BENCH_HAVE_CALLGRIND
        bench_die("built without <valgrind/callgrind.h>: no count mode");
#endif
        cfg->count = argc > 3 ? atol(argv[3]) : 256;
        if (cfg->count < 1) bench_die("bad count");
        return;
    }
    if (!cfg->check && argc > 2) cfg->runs = atoi(argv[2]);
    if (!cfg->check && argc > 3) cfg->target_s = 1e-3 * atof(argv[3]);
    if (cfg->runs < 1 || cfg->target_s <= 0) bench_die("bad runs or target");
}

static void bench_print(const char *label, const double *x, int count)
{
    int k;
    printf("%s", label);
    for (k = 0; k < count; ++k) printf(" %.17g", x[k]);
    printf("\n");
}

/* The call (the variadic argument) sees `s_`, the index of its state, and `k_`. */
#define BENCH_TIME(cfg, st, label, ...)                                               \
    do {                                                                             \
        long reps_ = 16, k_;                                                         \
        double best_ = 1e30;                                                         \
        int r_;                                                                      \
        const int mask_ = (st).S - 1;                                                \
        if ((cfg).count) {                                                           \
            for (k_ = 0; k_ < (st).S; ++k_) { /* warm: first calls resolve symbols */ \
                const int s_ = (int)k_;                                              \
                __VA_ARGS__;                                                         \
            }                                                                        \
            CALLGRIND_ZERO_STATS;                                                    \
            CALLGRIND_START_INSTRUMENTATION;                                         \
            for (k_ = 0; k_ < (cfg).count; ++k_) {                                   \
                const int s_ = (int)(k_ & mask_);                                    \
                __VA_ARGS__;                                                         \
            }                                                                        \
            CALLGRIND_STOP_INSTRUMENTATION;                                          \
            CALLGRIND_DUMP_STATS_AT(label);                                          \
            break;                                                                   \
        }                                                                            \
        for (;;) {                                                                   \
            double t0_ = bench_now();                                                \
            for (k_ = 0; k_ < reps_; ++k_) {                                         \
                const int s_ = (int)(k_ & mask_);                                    \
                __VA_ARGS__;                                                              \
            }                                                                        \
            if (bench_now() - t0_ >= (cfg).target_s || reps_ > (1L << 40)) break;    \
            reps_ *= 2;                                                              \
        }                                                                            \
        for (r_ = 0; r_ < (cfg).runs; ++r_) {                                        \
            double t0_ = bench_now(), t_;                                            \
            for (k_ = 0; k_ < reps_; ++k_) {                                         \
                const int s_ = (int)(k_ & mask_);                                    \
                __VA_ARGS__;                                                              \
            }                                                                        \
            t_ = bench_now() - t0_;                                                  \
            if (t_ < best_) best_ = t_;                                              \
        }                                                                            \
        printf("%s %.3f\n", (label), 1e9 * best_ / (double)reps_);                   \
        fflush(stdout);                                                              \
    } while (0)

#endif /* BENCH_TIMING_H */
