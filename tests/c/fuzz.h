/*
 * What the drivers of tests/ share (sanitize.c, sim_contract.c): a seeded xorshift64*
 * generator (portable, reproducible) and finiteness by the bits, which -ffast-math cannot
 * fold away.  Include after `typedef ... real;` and `#define FUZZ_SEED ...ULL`; SAN_FLOAT
 * selects float.
 */
#ifndef FUZZ_H
#define FUZZ_H

#include <stdint.h>
#include <string.h>

#ifdef SAN_FLOAT
typedef uint32_t bits_t;
#define EXP_MASK UINT32_C(0x7f800000)
#else
typedef uint64_t bits_t;
#define EXP_MASK UINT64_C(0x7ff0000000000000)
#endif

static unsigned long long rng = FUZZ_SEED;

static unsigned long long next(void)
{
    rng ^= rng >> 12;
    rng ^= rng << 25;
    rng ^= rng >> 27;
    return rng * 2685821657736338717ULL;
}

static real uniform(double lo, double hi)
{
    return (real)(lo + (hi - lo) * (double)(next() >> 11) / 9007199254740992.0);
}

static int finite_bits(real v)  /* not NaN or inf, by the bits */
{
    bits_t b;
    memcpy(&b, &v, sizeof b);
    return (b & EXP_MASK) != EXP_MASK;
}

static int all_finite(const real *v, int count)
{
    int k;
    for (k = 0; k < count; ++k) {
        if (!finite_bits(v[k])) return 0;
    }
    return 1;
}

#endif
