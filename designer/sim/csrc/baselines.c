/* Baseline controllers (see baselines.h). */
#include <math.h>

#include "baselines.h"
#include "sim_common.h"
#include "sim_layout.h"
#include "sim_model.h"

/* ------------------------------------------------------------ simple */
void simple_init(simple_state_t *c, const double *p, double depth, double alt)
{
    c->eta[0] = depth + p[S_h_d];
    c->eta[1] = 0.0;
    c->eta[2] = 0.0;
    c->zs = alt_valid(alt, p[S_altitude_max]) ? depth + alt : depth + p[S_h_d];
    c->q_prev = 0.0;
}

int simple_step(simple_state_t *c, const double *p, double depth, double alt, int fresh,
                double *u_out, double *q_out)
{
    int flags = 0, i;
    double zc = depth + p[S_h_d];
    double l[3], eta[3];
    double qr, q, qs, hi, lo, th, ur, u;
    l[0] = p[S_l0]; l[1] = p[S_l1]; l[2] = p[S_l2];
    if (fresh) {
        if (alt_valid(alt, p[S_altitude_max])) c->zs = depth + alt;
        else flags |= SIM_FLAG_ALT_INVALID;
    }
    /* the vehicle observer (11a) of the generated controller; p + S_V_d is f_p's [V_d,
       c_w, c_ww, c_q] */
    bf_observer1_step(c->eta, c->q_prev, zc, 1.0, l, p + S_V_d, p[S_dt],
                      (int)p[S_newton_steps], p[S_theta_est_max], eta);
    for (i = 0; i < 3; ++i) c->eta[i] = eta[i];
    qr = p[S_K0] * (eta[0] - c->zs) + p[S_K1] * eta[1] + p[S_K2] * eta[2];
    hi = p[S_k_env] * (p[S_theta_max] - eta[2]);
    lo = p[S_k_env] * (-p[S_theta_max] - eta[2]);
    q = qr;
    if (q > hi) { q = hi; flags |= SIM_FLAG_PITCH_ENVELOPE; }
    else if (q < lo) { q = lo; flags |= SIM_FLAG_PITCH_ENVELOPE; }
    qs = sat(q, p[S_q_max]);
    if (qs != q) flags |= SIM_FLAG_Q_SATURATED;
    q = qs;
    th = eta[2];
    ur = (p[S_V_d] - eta[1] * sin(th)) / cos(th);
    u = sat(ur, p[S_u_max]);
    if (u != ur) flags |= SIM_FLAG_U_SATURATED;
    c->q_prev = q;
    *u_out = u;
    *q_out = q;
    return flags;
}

/* --------------------------------------------------------------- pid */
void pid_init(pid_state_t *c, const double *p, double depth, double alt)
{
    c->zs = alt_valid(alt, p[D_altitude_max]) ? depth + alt : depth + p[D_h_d];
    c->zf = depth;
    c->integ = 0.0;
    c->e_prev = depth - (c->zs - p[D_h_d]);
    c->de = 0.0;
    c->glitches = 0;
    c->since = 0.0;
}

int pid_step(pid_state_t *c, const double *p, double depth, double alt, int fresh,
                    double *u_out, double *q_out)
{
    int flags = 0;
    double dt = p[D_dt], e, b, th_max, unsat, th_c, qr, q;
    c->since += dt;
    if (fresh) {
        if (alt_valid(alt, p[D_altitude_max])) {
            double zs = depth + alt;
            if (fabs(zs - c->zs) > p[D_gate] && c->glitches < 3) {
                c->glitches += 1;
                flags |= SIM_FLAG_ALT_OUTLIER;
            } else {
                double a = c->since / (p[D_tau_seabed] + c->since);
                c->glitches = 0;
                c->zs += a * (zs - c->zs);
                c->since = 0.0;
            }
        } else {
            flags |= SIM_FLAG_ALT_INVALID;
        }
    }
    c->zf += dt / (p[D_tau_depth] + dt) * (depth - c->zf);
    e = c->zf - (c->zs - p[D_h_d]);
    b = dt / (p[D_tau_d] + dt);
    c->de += b * ((e - c->e_prev) / dt - c->de);
    c->e_prev = e;
    th_max = p[D_theta_max];
    unsat = p[D_Kp] * e + c->integ + p[D_Kd] * c->de;
    if (!((unsat >= th_max && e > 0.0) || (unsat <= -th_max && e < 0.0)))
        c->integ = sat(c->integ + p[D_Ki] * e * dt, p[D_int_max]);
    th_c = sat(p[D_Kp] * e + c->integ + p[D_Kd] * c->de, th_max);
    qr = p[D_K_theta] * (th_c - c->theta);
    q = sat(qr, p[D_q_max]);
    if (q != qr) flags |= SIM_FLAG_Q_SATURATED;
    *u_out = sat(p[D_V_d], p[D_u_max]);
    *q_out = q;
    return flags;
}
