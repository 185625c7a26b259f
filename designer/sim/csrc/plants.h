/* Plants of the simulation core: the vertical-plane vehicle of eqs. (1), (2b)
   and (18) with a vertical current, and the 6-DOF vehicle of designer/sim/sixdof.py.
   The truth models the controllers are tested against (independent of the
   design model on purpose). */
#ifndef SIM_PLANTS_H
#define SIM_PLANTS_H

#define NCOMP 3                  /* sinusoids per disturbance signal */
#define DSTRIDE (1 + 3 * NCOMP)  /* offset + (amplitude, omega, phase) per sinusoid */
#define NS6 15                   /* 6-DOF state [x y z phi theta psi u v w p q r d_s d_r T] */

typedef struct {
    double mu, mw, Zw, Zww, lu, lq;  /* m_u, m_w (kg), Z_w (kg/s), Z_ww (kg/m), lambda_u, lambda_q (1/s) */
    const double *dist;              /* (3, DSTRIDE): b_u, b_q, w_c */
    int has_dist;
} plant_t;

typedef struct {
    int kind;                          /* 0 sampled, 1 the paper's sinusoid */
    double mean, amp, k, phase, dx;    /* sinusoid (m, m, rad/m, rad); sample spacing (m) */
    const double *d;
    long n;
} seabed_t;

/* Disturbances b_u, b_q, w_c at time t (zero when the run has none). */
void plant_dist_all(const plant_t *p, double t, double *d);
/* One RK4 step of the vertical plant from t to t + h; f0 = (t - tk) / dtc, fh = h / dtc. */
void plant_rk4(const plant_t *p, double h, double *s, double ur, double qr,
               const double *lo, const double *hi, double f0, double fh);
/* Seabed depth (m, down) at along-track x (m): linear interpolation, ends held. */
double seabed_depth(const seabed_t *sb, double x);

/* 6-DOF: initial state, one RK4 step, vertical-plane view [x, z, w, theta, u, q]. */
void sixdof_init(const double *sp, const double *P, double *s6);
void sixdof_rk4(const double *sp, double h, double *s, double ur, double qr,
                const double *lo, const double *hi, double f0, double fh);
int sixdof_view(const double *s6, double *s);
/* Test hook: ds = rhs of the 6-DOF plant (sp: the packed vector of sixdof.pack). */
void sim_sixdof_rhs(const double *sp, const double *s, double ur, double qr, const double *d,
                    double *ds);

#endif /* SIM_PLANTS_H */
