/* The baseline controllers of the simulation core: `simple` (the paper's
   Section 5 controller without the exo-system) and `pid` (a successive-loop
   altitude hold). Python twins: designer/controller/baselines.py. */
#ifndef SIM_BASELINES_H
#define SIM_BASELINES_H

typedef struct { double eta[3], zs, q_prev; } simple_state_t;
typedef struct { double theta, zs, zf, integ, e_prev, de, since; int glitches; } pid_state_t;

void simple_init(simple_state_t *c, const double *p, double depth, double alt);
int simple_step(simple_state_t *c, const double *p, double depth, double alt, int fresh,
                double *u_out, double *q_out);
void pid_init(pid_state_t *c, const double *p, double depth, double alt);
int pid_step(pid_state_t *c, const double *p, double depth, double alt, int fresh,
             double *u_out, double *q_out);

#endif /* SIM_BASELINES_H */
