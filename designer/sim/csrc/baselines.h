/* The baseline controllers of the simulation core: `simple` (the paper's
   Section 5 controller without the exo-system) and `pid` (a successive-loop
   altitude hold). Python twins: designer/controller/baselines.py. */
#ifndef SIM_BASELINES_H
#define SIM_BASELINES_H

/* simple: tilt the beam's angle from the vertical (rad, NaN: unknown, no tilt
   compensation), set by the caller before each step */
typedef struct { double eta[3], zs, q_prev, tilt; } simple_state_t;
/* pid: theta the AHRS pitch and tilt the beam's angle from the vertical (rad, NaN:
   unknown), set by the caller before each step; zs, v, P the AGL filter (P00, P01,
   P11); since: periods since a range was fused */
typedef struct {
    double theta, tilt, zs, v, P[3], zf, integ, e_prev, de, since;
} pid_state_t;

void simple_init(simple_state_t *c, const double *p, double depth, double alt);
int simple_step(simple_state_t *c, const double *p, double depth, double alt, int fresh,
                double *u_out, double *q_out);
void pid_init(pid_state_t *c, const double *p, double depth, double alt);
int pid_step(pid_state_t *c, const double *p, double depth, double alt, int fresh,
             double *u_out, double *q_out);

#endif /* SIM_BASELINES_H */
