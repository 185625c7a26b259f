/*
 * Seeded random fuzz driver for the generated controller (C99).
 *
 * Feeds bf_init/bf_step with hostile inputs drawn from a mix of regimes:
 * plausible measurements, NaN, +/-Inf, huge, denormal, zero, negative and
 * random bit patterns, and random altitude_fresh values; aborts on the first
 * output that is not finite or not within its saturation limit. Built with
 * -fsanitize=address,undefined -fno-sanitize-recover=all so that any
 * undefined behaviour aborts too.
 *
 * usage: fuzz_driver STEPS SEED
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bf_controller.h"

static uint64_t rng_state;

static uint64_t next_u64(void)
{
    /* splitmix64 */
    uint64_t z = (rng_state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

static double uniform(void)
{
    return (double)(next_u64() >> 11) * (1.0 / 9007199254740992.0);
}

static bf_real hostile(double plausible)
{
    double u = uniform();
    if (u < 0.70) {
        return (bf_real)(plausible + (uniform() - 0.5) * 2.0);
    }
    if (u < 0.74) {
        return (bf_real)NAN;
    }
    if (u < 0.76) {
        return (bf_real)INFINITY;
    }
    if (u < 0.78) {
        return (bf_real)-INFINITY;
    }
    if (u < 0.81) {
        return (bf_real)((uniform() < 0.5 ? -1.0 : 1.0) * pow(10.0, uniform() * 300.0));
    }
    if (u < 0.84) {
        return (bf_real)((uniform() - 0.5) * 1e-310);
    }
    if (u < 0.86) {
        return (bf_real)0.0;
    }
    if (u < 0.90) {
        return (bf_real)(-plausible);
    }
    {
        bf_real r;
        uint64_t bits = next_u64();
        memcpy(&r, &bits, sizeof r); /* random bit pattern: any finite or not */
        return r;
    }
}

int main(int argc, char **argv)
{
    long steps, k;
    const double u_max = (double)BF_U_MAX, q_max = (double)BF_Q_MAX;
    bf_controller c;
    double depth = 30.0, seabed = 50.0;
    if (argc != 3) {
        fprintf(stderr, "usage: %s STEPS SEED\n", argv[0]);
        return 2;
    }
    steps = atol(argv[1]);
    rng_state = (uint64_t)strtoull(argv[2], NULL, 10);
    bf_init(&c, hostile(depth), hostile(seabed - depth));
    for (k = 0; k < steps; ++k) {
        bf_real u = (bf_real)-1e9, q = (bf_real)-1e9;
        int fresh = (int)(next_u64() % 4u) - 1; /* -1, 0, 1, 2: any int is allowed */
        if (uniform() < 0.001) {
            bf_init(&c, hostile(depth), hostile(seabed - depth));
        }
        depth += (uniform() - 0.5) * 0.1;
        seabed += (uniform() - 0.5) * 0.2;
        (void)bf_step(&c, hostile(depth), hostile(seabed - depth), fresh, &u, &q);
        if (!isfinite((double)u) || !isfinite((double)q) || fabs((double)u) > u_max
            || fabs((double)q) > q_max) {
            fprintf(stderr, "step %ld: bad output u=%g q=%g\n", k, (double)u, (double)q);
            return 1;
        }
    }
    printf("fuzz: %ld steps, all outputs finite and within limits\n", steps);
    return 0;
}
