/* Baseline controllers (see baselines.h). */
#include <math.h>

#include "baselines.h"
#include "sim_common.h"
#include "sim_layout.h"
#include "sim_model.h"

/* A usable range (m), the regulator's bf_range_ok: finite, in (0, altitude_max] and
   below the instrument's maximum range (the Imagenex 852's no-return value is its
   range scale). Python twin range_valid. */
static int range_valid(double r, double amax, double rmax)
{
    return alt_valid(r, amax) && r < rmax;
}

/* ------------------------------------------------------------ simple */
/* Tilt compensation of a range along a body-fixed beam (ArduSub's rangefinder:
   range x max(0.707, cos tilt)); tilt = AHRS pitch + mount angle (rad); NaN: none. */
static double tilt_factor(double tilt)
{
    double c;
    if (!isfinite(tilt)) return 1.0;
    c = cos(tilt);
    return c > 0.707 ? c : 0.707;
}

void simple_init(simple_state_t *c, const double *p, double depth, double alt)
{
    int ok = range_valid(alt, p[S_altitude_max], p[S_range_max]) && isfinite(depth);
    double d0 = isfinite(depth) ? depth : 0.0;
    c->eta[0] = d0 + p[S_h_d];
    c->eta[1] = 0.0;
    c->eta[2] = 0.0;
    c->zs = ok ? d0 + alt * tilt_factor(c->tilt) : d0 + p[S_h_d];
    c->q_prev = 0.0;
}

int simple_step(simple_state_t *c, const double *p, double depth, double alt, int fresh,
                double *u_out, double *q_out)
{
    int flags = 0, i, depth_ok = isfinite(depth);
    double zc = depth_ok ? depth + p[S_h_d] : 0.0;
    double l[3], eta[3];
    double qr, q, qs, hi, lo, th, ur, u;
    l[0] = p[S_l0]; l[1] = p[S_l1]; l[2] = p[S_l2];
    if (!depth_ok) flags |= SIM_FLAG_DEPTH_INVALID;
    if (fresh) {
        /* a lost echo (no return, NaN, at or beyond the maximum range) holds z_s */
        if (range_valid(alt, p[S_altitude_max], p[S_range_max]) && depth_ok)
            c->zs = depth + alt * tilt_factor(c->tilt);
        else
            flags |= SIM_FLAG_ALT_INVALID;
    }
    /* the vehicle observer (11a) of the generated controller, open loop without a
       depth; p + S_V_d is f_p's [V_d, c_w, c_ww, c_q] */
    bf_observer1_step(c->eta, c->q_prev, zc, depth_ok ? 1.0 : 0.0, l, p + S_V_d, p[S_dt],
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
/* The altitude-over-ground Kalman filter of the pid baseline (ArduSub's
   AP_AglKalmanFilter design, the depth sensor in place of the accelerometer):
   x = [zs, v], seabed depth and its rate; Python twin PIDController. */
void pid_init(pid_state_t *c, const double *p, double depth, double alt)
{
    int ok = range_valid(alt, p[D_altitude_max], p[D_kf_range_max]) && isfinite(depth);
    double cs = isfinite(c->tilt) ? cos(c->tilt) : 1.0;
    double d0 = isfinite(depth) ? depth : 0.0;
    c->zs = ok ? d0 + alt * cs : d0 + p[D_h_d];
    c->v = 0.0;
    c->P[0] = p[D_kf_r];
    c->P[1] = 0.0;
    c->P[2] = p[D_kf_p_v0];
    c->zf = d0;
    c->integ = 0.0;
    c->e_prev = d0 - (c->zs - p[D_h_d]);
    c->de = 0.0;
    /* no range yet: the first valid one resets the filter (as after an outage) */
    c->since = ok ? 0.0 : p[D_kf_reset];
}

/* the measurement update with the seabed depth y (m); returns flags */
static int pid_fuse(pid_state_t *c, const double *p, double y)
{
    double P00 = c->P[0], P01 = c->P[1], P11 = c->P[2], r = p[D_kf_r];
    double nu, s, k0, k1, om, n00, n01, n11;
    if (c->since > p[D_kf_reset]) {
        c->zs = y;
        c->v = 0.0;
        c->P[0] = r;
        c->P[1] = 0.0;
        c->P[2] = p[D_kf_p_v0];
        c->since = 0.0;
        return SIM_FLAG_REINIT;
    }
    nu = y - c->zs;
    s = P00 + r;
    if (nu * nu > p[D_kf_gate] * p[D_kf_gate] * s) {
        c->P[0] = fmin(2.0 * P00, p[D_kf_p_max]);
        c->P[2] = fmin(2.0 * P11, p[D_kf_p_max]);
        return SIM_FLAG_ALT_OUTLIER;
    }
    k0 = P00 / s;
    k1 = P01 / s;
    c->zs += k0 * nu;
    c->v += k1 * nu;
    om = 1.0 - k0;
    n00 = om * om * P00 + k0 * k0 * r;
    n01 = om * (P01 - k1 * P00) + k0 * k1 * r;
    n11 = P11 - 2.0 * k1 * P01 + k1 * k1 * s;
    c->P[0] = fmax(n00, 0.0);
    c->P[1] = n01;
    c->P[2] = fmax(n11, 0.0);
    c->since = 0.0;
    return 0;
}

int pid_step(pid_state_t *c, const double *p, double depth, double alt, int fresh,
             double *u_out, double *q_out)
{
    int flags = 0, depth_ok = isfinite(depth);
    double dt = p[D_dt], e, b, th_max, unsat, th_c, qr, q, ff, th;
    double P00 = c->P[0], P01 = c->P[1], P11 = c->P[2];
    c->since += 1.0;
    c->zs += c->v * dt;
    P00 = P00 + dt * (P01 + P01) + dt * dt * P11 + p[D_kf_q_z];
    P01 = P01 + dt * P11;
    P11 = P11 + p[D_kf_q_v];
    c->P[0] = fmin(P00, p[D_kf_p_max]);
    c->P[1] = P01;
    c->P[2] = fmin(P11, p[D_kf_p_max]);
    if (!depth_ok) flags |= SIM_FLAG_DEPTH_INVALID;
    if (fresh) {
        double cs = isfinite(c->tilt) ? cos(c->tilt) : 1.0;
        if (range_valid(alt, p[D_altitude_max], p[D_kf_range_max]) && depth_ok
            && cs >= p[D_kf_cos_min])
            flags |= pid_fuse(c, p, depth + alt * cs);
        else
            flags |= SIM_FLAG_ALT_INVALID;
    }
    if (c->since > p[D_kf_stale]) c->v *= p[D_kf_decay];
    c->v = sat(c->v, p[D_kf_v_max]);
    if (depth_ok) c->zf += dt / (p[D_tau_depth] + dt) * (depth - c->zf);
    e = c->zf - (c->zs - p[D_h_d]);
    b = dt / (p[D_tau_d] + dt);
    c->de += b * ((e - c->e_prev) / dt - c->de);
    c->e_prev = e;
    th_max = p[D_theta_max];
    ff = p[D_K_ff] * atan(-c->v / p[D_V_d]);
    unsat = p[D_Kp] * e + c->integ + p[D_Kd] * c->de + ff;
    if (!((unsat >= th_max && e > 0.0) || (unsat <= -th_max && e < 0.0)))
        c->integ = sat(c->integ + p[D_Ki] * e * dt, p[D_int_max]);
    th_c = sat(p[D_Kp] * e + c->integ + p[D_Kd] * c->de + ff, th_max);
    th = isfinite(c->theta) ? c->theta : 0.0;
    qr = p[D_K_theta] * (th_c - th);
    q = sat(qr, p[D_q_max]);
    if (q != qr) flags |= SIM_FLAG_Q_SATURATED;
    *u_out = sat(p[D_V_d], p[D_u_max]);
    *q_out = q;
    return flags;
}
