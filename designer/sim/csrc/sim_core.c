/* bottomfollow closed-loop simulation core (designer/sim/csrc/sim_core.c).
   Plant RK4 at dt_plant, controller at dt_control (ZOH), altimeter every
   n_alt control steps. Mirrors run_python() operation by operation. */
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "baselines.h"
#include "plants.h"
#include "sensors.h"
#include "sim_common.h"
#if BF_HAVE_REGULATOR
#include "bf_controller.h"
#endif

#include "sim_layout.h"

/* ----------------------------------------------------------- metrics */
static void acc(double *M, const double *P, double t, double e, double alt, double th,
                double z)
{
    double dtp = P[P_dt_plant], ath = fabs(th);
    if (t >= P[P_t_ss] - 1e-9) {
        if (M[M_in_win] > 0.0) {
            double ep = M[M_e_prev];
            M[M_sum_e2] += 0.5 * dtp * (ep * ep + e * e);
            M[M_sum_e] += 0.5 * dtp * (ep + e);
        } else {
            M[M_in_win] = 1.0;
            M[M_t_win0] = t;
        }
        M[M_e_prev] = e;
        M[M_n_win] += 1.0;
        M[M_sum_th2] += th * th;
        if (fabs(e) > M[M_max_e]) M[M_max_e] = fabs(e);
        if (alt < M[M_alt_min_ss]) M[M_alt_min_ss] = alt;
        if (ath > M[M_th_max_ss]) M[M_th_max_ss] = ath;
        if (t >= P[P_t_end] - 1e-9 && fabs(e) > M[M_e_end_max]) M[M_e_end_max] = fabs(e);
    }
    if (alt < M[M_alt_min]) M[M_alt_min] = alt;
    if (ath > M[M_th_max]) M[M_th_max] = ath;
    if (z < M[M_z_min]) M[M_z_min] = z;
    if (alt <= 0.0 && M[M_contact] == 0.0) {
        M[M_contact] = 1.0;
        M[M_t_contact] = t;
    }
}

int sim_abi_version(void) { return SIM_ABI; }
int sim_has_regulator(void) { return BF_HAVE_REGULATOR; }

/* Run one simulation. Returns the log rows written, or -1 for an unknown
   controller kind. ping: (pings, 4) random numbers of the echo sounder;
   pitch_add: the AHRS error per control step (designer/sim/sensors.py). */
int sim_run(const double *P, const double *dist, const double *sbarr, long sb_n,
            const double *noise_depth, const double *alt_add, const double *cp,
            const double *ping, const double *pitch_add,
            double *M, double *log, long log_rows)
{
    plant_t pl;
    seabed_t sb;
    long n_ctrl = (long)P[P_n_ctrl], n_sub = (long)P[P_n_sub], n_alt = (long)P[P_n_alt];
    long log_every = (long)P[P_log_every], k, j, n_plant = 0, row = 0;
    double dtp = P[P_dt_plant], h_d = P[P_h_d], z_abort = P[P_z_abort];
    double q_sat = P[P_q_max] * (1.0 - 1e-12);
    double s[6], alt = NAN, u_ref = 0.0, q_ref = 0.0, zs, dlo[3], dhi[3], depth = NAN;
    long n_depth = (long)P[P_n_depth], ring_due[SENS_RING], ring_head = 0, ring_n = 0;
    double ring_val[SENS_RING];
    int has_ahrs = P[P_sn_ahrs] != 0.0;
    int no_ahrs = P[P_sn_no_ahrs] != 0.0;
    int tilt = P[P_sn_vertical] == 0.0 && !no_ahrs;  /* a body-fixed beam, an AHRS */
#if BF_HAVE_REGULATOR
    int reg_range = P[P_reg_range] != 0.0;
#endif
    double fh = 1.0 / (double)P[P_n_sub];
    int kind = (int)P[P_ctrl], diverged = 0, i;
    int plant6 = P[P_plant] != 0.0;
    const double *sp = P + P_sd_M00;
    double s6[NS6];
    simple_state_t cs;
    pid_state_t cpid;
#if BF_HAVE_REGULATOR
    bf_controller creg;
#endif
    pl.mu = P[P_m_u]; pl.mw = P[P_m_w]; pl.Zw = P[P_Z_w]; pl.Zww = P[P_Z_ww];
    pl.lu = P[P_lambda_u]; pl.lq = P[P_lambda_q]; pl.dist = dist;
    pl.has_dist = P[P_has_dist] != 0.0;
    sb.kind = (int)P[P_seabed_kind]; sb.mean = P[P_sb_mean]; sb.amp = P[P_sb_amp];
    sb.k = P[P_sb_k]; sb.phase = P[P_sb_phase]; sb.dx = P[P_sb_dx]; sb.d = sbarr; sb.n = sb_n;
    s[0] = P[P_x0]; s[1] = P[P_z0]; s[2] = P[P_w0]; s[3] = P[P_th0]; s[4] = P[P_u0];
    s[5] = P[P_q0];
    if (plant6) {
        sixdof_init(sp, P, s6);
        (void)sixdof_view(s6, s);
    }
    memset(&cs, 0, sizeof cs);
    memset(&cpid, 0, sizeof cpid);
#if BF_HAVE_REGULATOR
    memset(&creg, 0, sizeof creg);
#endif
    if (kind < 0 || kind > 2) return -1;
#if !BF_HAVE_REGULATOR
    if (kind == 0) return -1;
#endif
    for (i = 0; i < M_COUNT; ++i) M[i] = 0.0;
    M[M_alt_min] = INFINITY; M[M_alt_min_ss] = INFINITY; M[M_t_contact] = -1.0;
    M[M_z_min] = INFINITY;
    zs = seabed_depth(&sb, s[0]);
    acc(M, P, 0.0, zs - h_d - s[1], zs - s[1], s[3], s[1]);
    plant_dist_all(&pl, 0.0, dhi);
    for (k = 0; k < n_ctrl; ++k) {
        double tk = (double)(k * n_sub) * dtp;
        int fresh = 0, flags = 0;
        double q_last = q_ref;
        for (i = 0; i < 3; ++i) dlo[i] = dhi[i];
        plant_dist_all(&pl, (double)((k + 1) * n_sub) * dtp, dhi);
        if (k % n_depth == 0) depth = s[1] + noise_depth[k];
        if (k % n_alt == 0) {  /* a ping, delivered after its latency */
            double travel, val = sounder_measure(P, &sb, s[0], s[1], s[3],
                                                 ping + 4 * (k / n_alt), alt_add[k / n_alt],
                                                 &travel);
            long slot = (ring_head + ring_n) % SENS_RING;
            if (ring_n == SENS_RING) {  /* cannot happen (sensors.pack checks); drop oldest */
                ring_head = (ring_head + 1) % SENS_RING;
                --ring_n;
                slot = (ring_head + ring_n) % SENS_RING;
            }
            ring_due[slot] = k + sounder_delay_steps(P, travel);
            ring_val[slot] = val;
            ++ring_n;
            if (k == 0) alt = val;  /* the controller starts from the first ping, undelayed */
        }
        while (ring_n > 0 && ring_due[ring_head] <= k) {
            alt = ring_val[ring_head];
            ring_head = (ring_head + 1) % SENS_RING;
            --ring_n;
            fresh = 1;
        }
        cpid.theta = has_ahrs ? s[3] + pitch_add[k] : s[3];
        if (kind == 1 || kind == 2) {
            /* both baselines take the raw range and the beam's tilt (NaN: no AHRS; 0:
               the vertical altimeter) and check the range as the regulator does;
               simple compensates it as firmware does (ArduSub: range x max(0.707,
               cos tilt)), pid's AGL filter gates and compensates it itself */
            double tilt_b = tilt ? cpid.theta + P[P_sn_mount]
                                 : (P[P_sn_vertical] != 0.0 ? 0.0 : (double)NAN);
            if (kind == 1) {
                cs.tilt = tilt_b;
                if (k == 0) simple_init(&cs, cp, depth, alt);
                flags = simple_step(&cs, cp, depth, alt, fresh, &u_ref, &q_ref);
            } else {
                cpid.tilt = tilt_b;
                if (k == 0) pid_init(&cpid, cp, depth, alt);
                flags = pid_step(&cpid, cp, depth, alt, fresh, &u_ref, &q_ref);
            }
        }
#if BF_HAVE_REGULATOR
        else {
            bf_real ur_ = 0, qr_ = 0;
            if (reg_range) {  /* the raw range and the AHRS pitch (NaN: none) */
                bf_real pitch_ = no_ahrs ? (bf_real)NAN : (bf_real)cpid.theta;
                if (k == 0) bf_init_range(&creg, (bf_real)depth, (bf_real)alt, pitch_);
                flags = bf_step_range(&creg, (bf_real)depth, (bf_real)alt, fresh, pitch_,
                                      &ur_, &qr_);
            } else {
                if (k == 0) bf_init(&creg, (bf_real)depth, (bf_real)alt);
                flags = bf_step(&creg, (bf_real)depth, (bf_real)alt, fresh, &ur_, &qr_);
            }
            u_ref = (double)ur_;
            q_ref = (double)qr_;
        }
#endif
        if (k > 0 && tk >= P[P_t_ss] - 1e-9) {
            M[M_sum_dq] += fabs(q_ref - q_last);
            M[M_n_dq] += 1.0;
        }
        if (tk >= P[P_t_ss] - 1e-9) {
            M[M_sum_q2] += q_ref * q_ref;
            M[M_n_q2] += 1.0;
        }
        M[M_flags_or] = (double)((long)M[M_flags_or] | (long)flags);
        if (fabs(q_ref) >= q_sat) M[M_n_qsat] += 1.0;
        if (log_every > 0 && k % log_every == 0 && row < log_rows) {
            double *r = log + row * LOG_NCOL;
            zs = seabed_depth(&sb, s[0]);
            r[0] = tk; for (i = 0; i < 6; ++i) r[1 + i] = s[i];
            r[7] = u_ref; r[8] = q_ref; r[9] = zs; r[10] = zs - h_d - s[1];
            r[11] = depth; r[12] = fresh ? alt : NAN; r[13] = (double)flags;
            r[14] = kind == 1 ? cs.zs : (kind == 2 ? cpid.zs : NAN);
#if BF_HAVE_REGULATOR
            if (kind == 0) r[14] = (double)bf_seabed_estimate(&creg);
#endif
            ++row;
        }
        for (j = 0; j < n_sub; ++j) {
            double t;
            int ok6 = 1;
            if (plant6) {
                sixdof_rk4(sp, dtp, s6, u_ref, q_ref, dlo, dhi, (double)j * fh, fh);
                ok6 = sixdof_view(s6, s);
            } else {
                plant_rk4(&pl, dtp, s, u_ref, q_ref, dlo, dhi, (double)j * fh, fh);
            }
            ++n_plant;
            t = (double)n_plant * dtp;
            if (!ok6 || !(isfinite(s[0]) && isfinite(s[1]) && isfinite(s[2]) && isfinite(s[3])
                  && isfinite(s[4]) && isfinite(s[5])) || fabs(s[1]) > z_abort) {
                diverged = 1;
                break;
            }
            zs = seabed_depth(&sb, s[0]);
            acc(M, P, t, zs - h_d - s[1], zs - s[1], s[3], s[1]);
        }
        if (diverged) { M[M_diverged] = 1.0; break; }
    }
    M[M_t_reached] = (double)n_plant * dtp;
    M[M_x_final] = s[0];
    M[M_n_steps] = (double)n_plant;
    return (int)row;
}
