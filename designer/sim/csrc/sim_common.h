/* Helpers shared by the simulation core's C files (designer/sim/csrc). */
#ifndef SIM_COMMON_H
#define SIM_COMMON_H

#include <math.h>

static inline double sat(double v, double lim)
{
    return v > lim ? lim : (v < -lim ? -lim : v);
}

static inline int alt_valid(double a, double amax)
{
    return isfinite(a) && a > 0.0 && a <= amax;
}

#endif /* SIM_COMMON_H */
