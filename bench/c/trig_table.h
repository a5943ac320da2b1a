/* The P_SINCOS hook bound to a lookup of values computed before the timing starts, so
 * that trigonometry costs about a hash and a load: what a figure would be if sine and
 * cosine were (nearly) free, the floor under every function.  The values are libm's, so
 * the results are the same as the default build's.  The driver (bench_rp.c with
 * -DBENCH_TRIG_TABLE) defines the table and fills it with every theta of its states.
 * -include trig_table.h -D'P_SINCOS(x,s,c)=bench_trig_lookup((x),&(s),&(c))' */
#ifndef BENCH_TRIG_TABLE_H
#define BENCH_TRIG_TABLE_H
#include <math.h>
#include <stdint.h>
#include <string.h>

#define BENCH_TRIG_SLOTS 4096   /* a power of two, well above S * N */

typedef struct bench_trig_slot {
    uint64_t key;
    double s, c;
    int used;
} bench_trig_slot;

extern bench_trig_slot bench_trig_table[BENCH_TRIG_SLOTS];

static inline unsigned bench_trig_hash(uint64_t key)
{
    return (unsigned)((key * 0x9E3779B97F4A7C15u) >> 52) & (BENCH_TRIG_SLOTS - 1);
}

static inline void bench_trig_lookup(double x, double *s, double *c)
{
    uint64_t key;
    unsigned h;
    memcpy(&key, &x, sizeof key);
    h = bench_trig_hash(key);
    while (bench_trig_table[h].used && bench_trig_table[h].key != key) h = (h + 1) & (BENCH_TRIG_SLOTS - 1);
    if (bench_trig_table[h].used) {
        *s = bench_trig_table[h].s;
        *c = bench_trig_table[h].c;
    } else {  /* not a state of the benchmark: still right */
        *s = sin(x);
        *c = cos(x);
    }
}

static inline void bench_trig_insert(double x)
{
    uint64_t key;
    unsigned h;
    memcpy(&key, &x, sizeof key);
    h = bench_trig_hash(key);
    while (bench_trig_table[h].used && bench_trig_table[h].key != key) h = (h + 1) & (BENCH_TRIG_SLOTS - 1);
    bench_trig_table[h].key = key;
    bench_trig_table[h].s = sin(x);
    bench_trig_table[h].c = cos(x);
    bench_trig_table[h].used = 1;
}
#endif
