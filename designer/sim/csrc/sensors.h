/* The echo-sounder model of the simulation core (designer/sim/sensors.py is the
   Python twin and documents the model: geometry, ray casting, gating, side
   lobes, errors and latency). Parameters: the sn_* fields of the run vector P. */
#ifndef SIM_SENSORS_H
#define SIM_SENSORS_H

#include "plants.h"

#define SENS_RING 64          /* pings in flight at once (sensors.RING) */
#define SENS_MARCH_MIN 1e-3   /* smallest marching step on the sinusoid (m) */
#define SENS_N_BISECT 50
#define SENS_MARCH_MAX 200000L

/* First range (m) at which the ray from (x, z) at a rad from the vertical
   (positive forward) meets the seabed, and the slope dz_s/dx there;
   INFINITY (slope 0) when not within r_max. */
double sounder_ray(const seabed_t *sb, double x, double z, double a, double r_max,
                   double *slope);
/* The range heard at pitch th: first echo over the rays and side lobes, gated
   to [min_range, max_range]; INFINITY for no return. */
double sounder_cast(const double *P, const seabed_t *sb, double x, double z, double th);
/* One ping: the reported range; *travel = the range that sets the travel time.
   rnd: the ping's 4 random numbers; add: the scenario's additive error. */
double sounder_measure(const double *P, const seabed_t *sb, double x, double z, double th,
                       const double *rnd, double add, double *travel);
/* Control steps from a ping to its delivery. */
long sounder_delay_steps(const double *P, double travel);

/* Test hook: sounder_cast on the run's seabed (P, seabed array as for sim_run). */
double sim_sounder_cast(const double *P, const double *sbarr, long sb_n, double x, double z,
                        double th);

#endif /* SIM_SENSORS_H */
