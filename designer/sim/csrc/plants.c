/* Plants of the simulation core (see plants.h). */
#include <math.h>

#include "plants.h"
#include "sim_common.h"
#include "sim_layout.h"

static double dist_eval(const double *d, double t)
{
    double v = d[0];
    int k;
    for (k = 0; k < NCOMP; ++k)
        v += d[1 + 3 * k] * sin(d[2 + 3 * k] * t + d[3 + 3 * k]);
    return v;
}

/* Disturbances b_u, b_q, w_c at time t (zero when the run has none). */
void plant_dist_all(const plant_t *p, double t, double *d)
{
    if (p->has_dist) {
        d[0] = dist_eval(p->dist, t);
        d[1] = dist_eval(p->dist + DSTRIDE, t);
        d[2] = dist_eval(p->dist + 2 * DSTRIDE, t);
    } else {
        d[0] = 0.0; d[1] = 0.0; d[2] = 0.0;
    }
}

/* Disturbances at t inside the control period [tk, tk + dtc]: evaluated
   exactly at both ends of the period (lo, hi) and interpolated linearly in
   between (relative error below (omega dtc)^2 / 8 = 1.3e-5 at 1 rad/s). */
static void dist_at(const double *lo, const double *hi, double f, double *d)
{
    int i;
    for (i = 0; i < 3; ++i) d[i] = lo[i] + f * (hi[i] - lo[i]);
}

static void rhs(const plant_t *p, const double *d, const double *s, double ur, double qr,
                double *ds)
{
    double w = s[2], th = s[3], u = s[4], q = s[5];
    double c = cos(th), sn = sin(th);
    ds[0] = u * c + w * sn;
    ds[1] = -u * sn + w * c + d[2];
    ds[2] = (p->mu * u * q + p->Zw * w + p->Zww * w * fabs(w)) / p->mw;
    ds[3] = q;
    ds[4] = p->lu * (ur - u) + d[0];
    ds[5] = p->lq * (qr - q) + d[1];
}

/* One RK4 step from t to t + h; f0 = (t - tk) / dtc, fh = h / dtc. */
void plant_rk4(const plant_t *p, double h, double *s, double ur, double qr,
                const double *lo, const double *hi, double f0, double fh)
{
    double k1[6], k2[6], k3[6], k4[6], tmp[6], d[3];
    int i;
    dist_at(lo, hi, f0, d);
    rhs(p, d, s, ur, qr, k1);
    dist_at(lo, hi, f0 + 0.5 * fh, d);
    for (i = 0; i < 6; ++i) tmp[i] = s[i] + 0.5 * h * k1[i];
    rhs(p, d, tmp, ur, qr, k2);
    for (i = 0; i < 6; ++i) tmp[i] = s[i] + 0.5 * h * k2[i];
    rhs(p, d, tmp, ur, qr, k3);
    dist_at(lo, hi, f0 + fh, d);
    for (i = 0; i < 6; ++i) tmp[i] = s[i] + h * k3[i];
    rhs(p, d, tmp, ur, qr, k4);
    for (i = 0; i < 6; ++i)
        s[i] = s[i] + (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
}

double seabed_depth(const seabed_t *sb, double x)
{
    double r, f;
    long i;
    if (sb->kind == 1) return sb->mean + sb->amp * sin(sb->k * x + sb->phase);
    r = x / sb->dx;
    if (r <= 0.0) return sb->d[0];
    if (r >= (double)(sb->n - 1)) return sb->d[sb->n - 1];
    i = (long)r;
    f = r - (double)i;
    return sb->d[i] + f * (sb->d[i + 1] - sb->d[i]);
}

/* ----------------------------------------------------- 6-DOF plant
   designer/sim/sixdof.py: state [x y z phi theta psi u v w p q r delta_s delta_r T],
   inner loops (pitch rate -> stern planes, surge -> thrust, heading -> rudder)
   evaluated inside the right-hand side (plant rate). sp = P + P_sd_M00. */
#define SDM(i, j) sp[SD_M00 + 6 * (i) + (j)]
#define SDMI(i, j) sp[SD_Mi00 + 6 * (i) + (j)]

static double sat2(double v, double lo, double hi)
{
    return v > hi ? hi : (v < lo ? lo : v);
}

static void ap6(const double *sp, const double *s, double ur, double qr, double *cmd)
{
    double phi = s[3], th = s[4], psi = s[5], u = s[6], q = s[10], r = s[11];
    double us = fabs(u) > sp[SD_u_sched_min] ? fabs(u) : sp[SD_u_sched_min];
    double dyn = 0.5 * sp[SD_rho] * us * us, g5, mreq, mdel, epsi, nreq, ndel, drag, tc;
    double wp = sp[SD_w_psi], zp = sp[SD_z_psi];
    g5 = (sp[SD_zg] * sp[SD_W] - sp[SD_zb] * sp[SD_B]) * sin(th)
       + (sp[SD_xg] * sp[SD_W] - sp[SD_xb] * sp[SD_B]) * cos(th) * cos(phi);
    mreq = SDM(4, 4) * sp[SD_lam_q] * (qr - q) + sp[SD_D55] * q + g5;
    mdel = sp[SD_xs] * dyn * sp[SD_As] * sp[SD_CLs];
    cmd[0] = sat(mreq / mdel, sp[SD_delta_max]);
    epsi = remainder(psi, 6.283185307179586);
    nreq = SDM(5, 5) * (-wp * wp * epsi - 2.0 * zp * wp * r) + sp[SD_D66] * r;
    ndel = -sp[SD_xr] * dyn * sp[SD_Ar] * sp[SD_CLr];
    cmd[1] = sat(nreq / ndel, sp[SD_delta_max]);
    drag = sp[SD_D11] * exp(-3.0 * fabs(u)) * u + sp[SD_X_drag] * fabs(u) * u;
    tc = (SDM(0, 0) * sp[SD_lam_s] * (ur - u) + drag) / (1.0 - sp[SD_t_prop]);
    cmd[2] = sat2(tc, sp[SD_T_min], sp[SD_T_max]);
}

static void cross3(const double *a, const double *b, double *c)
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

/* d = (b_u, b_q, w_c). */
static void rhs6(const double *sp, const double *d, const double *s, double ur, double qr,
                 double *ds)
{
    double phi = s[3], th = s[4], psi = s[5];
    double u = s[6], v = s[7], w = s[8], p = s[9], q = s[10], r = s[11];
    double dls = s[12], dlr = s[13], thr = s[14];
    double cph = cos(phi), sph = sin(phi), cth = cos(th), sth = sin(th);
    double cps = cos(psi), sps = sin(psi);
    double a1[3], a2[3], c1[3], c2[3], c3[3], f[6], cmd[3];
    double Ur, ex, L, T, cd, dx, yh = 0.0, nh = 0.0, W, B, xg, yg, zg, xb, yb, zb;
    double ks, kr, zs, yr, rho = sp[SD_rho];
    int i, j;
    /* kinematics */
    ds[0] = cps * cth * u + (-sps * cph + cps * sth * sph) * v
          + (sps * sph + cps * cph * sth) * w;
    ds[1] = sps * cth * u + (cps * cph + sph * sth * sps) * v
          + (-cps * sph + sth * sps * cph) * w;
    ds[2] = -sth * u + cth * sph * v + cth * cph * w + d[2];
    ds[3] = p + sph * sth / cth * q + cph * sth / cth * r;
    ds[4] = cph * q - sph * r;
    ds[5] = sph / cth * q + cph / cth * r;
    /* Coriolis: C(nu) nu = [nu2 x a1; nu1 x a1 + nu2 x a2], a = sym(M) nu */
    for (i = 0; i < 3; ++i) {
        a1[i] = 0.0; a2[i] = 0.0;
        for (j = 0; j < 6; ++j) {
            a1[i] += 0.5 * (SDM(i, j) + SDM(j, i)) * s[6 + j];
            a2[i] += 0.5 * (SDM(3 + i, j) + SDM(j, 3 + i)) * s[6 + j];
        }
    }
    cross3(s + 9, a1, c1);
    cross3(s + 6, a1, c2);
    cross3(s + 9, a2, c3);
    /* cross-flow drag (Fossen crossFlowDrag, 20 midpoint strips) */
    L = sp[SD_cf_L]; T = sp[SD_cf_T]; cd = sp[SD_cf_Cd]; dx = L / 20.0;
    for (i = 0; i < 20; ++i) {
        double xl = -0.5 * L + 0.5 * dx + (double)i * dx, vr = v + xl * r;
        double ucf = fabs(vr) * vr;
        yh -= 0.5 * rho * T * cd * ucf * dx;
        nh -= 0.5 * rho * T * cd * xl * ucf * dx;
    }
    W = sp[SD_W]; B = sp[SD_B]; xg = sp[SD_xg]; yg = sp[SD_yg]; zg = sp[SD_zg];
    xb = sp[SD_xb]; yb = sp[SD_yb]; zb = sp[SD_zb];
    Ur = sqrt(u * u + v * v + w * w);
    ex = exp(-3.0 * Ur);
    ks = 0.5 * rho * (u * u + w * w) * sp[SD_As] * sp[SD_CLs];
    kr = 0.5 * rho * (u * u + v * v) * sp[SD_Ar] * sp[SD_CLr];
    zs = -ks * dls;
    yr = -kr * dlr;
    /* f = tau - C nu - d - g */
    f[0] = (1.0 - sp[SD_t_prop]) * thr - kr * dlr * dlr - ks * dls * dls
         - c1[0] - (sp[SD_D11] * ex * u + sp[SD_X_drag] * Ur * u) - (W - B) * sth;
    f[1] = yr + yh - c1[1] - sp[SD_D22] * ex * v + (W - B) * cth * sph;
    f[2] = sp[SD_fin_heave] * zs - c1[2] - (-sp[SD_Z_w] * w - sp[SD_Z_ww] * w * fabs(w))
         + (W - B) * cth * cph;
    f[3] = sp[SD_k_Q] * thr - (c2[0] + c3[0]) - sp[SD_D44] * p
         - (-(yg * W - yb * B) * cth * cph + (zg * W - zb * B) * cth * sph);
    f[4] = -sp[SD_xs] * zs - (c2[1] + c3[1]) - sp[SD_D55] * q
         - ((zg * W - zb * B) * sth + (xg * W - xb * B) * cth * cph);
    f[5] = sp[SD_xr] * yr + nh - (c2[2] + c3[2]) - sp[SD_D66] * r
         - (-(xg * W - xb * B) * cth * sph - (yg * W - yb * B) * sth);
    for (i = 0; i < 6; ++i) {
        double acc_ = 0.0;
        for (j = 0; j < 6; ++j) acc_ += SDMI(i, j) * f[j];
        ds[6 + i] = acc_;
    }
    ds[6] += d[0];
    ds[10] += d[1];
    ap6(sp, s, ur, qr, cmd);
    ds[12] = (cmd[0] - dls) / sp[SD_T_delta];
    ds[13] = (cmd[1] - dlr) / sp[SD_T_delta];
    ds[14] = (cmd[2] - thr) / sp[SD_T_n];
}

void sixdof_rk4(const double *sp, double h, double *s, double ur, double qr,
                  const double *lo, const double *hi, double f0, double fh)
{
    double k1[NS6], k2[NS6], k3[NS6], k4[NS6], tmp[NS6], d[3];
    int i;
    dist_at(lo, hi, f0, d);
    rhs6(sp, d, s, ur, qr, k1);
    dist_at(lo, hi, f0 + 0.5 * fh, d);
    for (i = 0; i < NS6; ++i) tmp[i] = s[i] + 0.5 * h * k1[i];
    rhs6(sp, d, tmp, ur, qr, k2);
    for (i = 0; i < NS6; ++i) tmp[i] = s[i] + 0.5 * h * k2[i];
    rhs6(sp, d, tmp, ur, qr, k3);
    dist_at(lo, hi, f0 + fh, d);
    for (i = 0; i < NS6; ++i) tmp[i] = s[i] + h * k3[i];
    rhs6(sp, d, tmp, ur, qr, k4);
    for (i = 0; i < NS6; ++i)
        s[i] = s[i] + (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
}

/* The 6-DOF initial state: wings level, psi = 0, actuators at their commands. */
void sixdof_init(const double *sp, const double *P, double *s6)
{
    double cmd[3];
    int i;
    for (i = 0; i < NS6; ++i) s6[i] = 0.0;
    s6[0] = P[P_x0]; s6[2] = P[P_z0]; s6[4] = P[P_th0]; s6[6] = P[P_u0];
    s6[8] = P[P_w0]; s6[10] = P[P_q0];
    ap6(sp, s6, P[P_u0], P[P_q0], cmd);
    s6[12] = cmd[0]; s6[13] = cmd[1]; s6[14] = cmd[2];
}

/* Vertical-plane view [x, z, w, theta, u, q] of the 6-DOF state (log, metrics). */
int sixdof_view(const double *s6, double *s)
{
    int i, ok = 1;
    s[0] = s6[0]; s[1] = s6[2]; s[2] = s6[8]; s[3] = s6[4]; s[4] = s6[6]; s[5] = s6[10];
    for (i = 0; i < NS6; ++i) ok = ok && isfinite(s6[i]);
    return ok;
}

/* Test hook: ds = rhs of the 6-DOF plant (sp: the packed vector of sixdof.pack). */
void sim_sixdof_rhs(const double *sp, const double *s, double ur, double qr, const double *d,
                    double *ds)
{
    rhs6(sp, d, s, ur, qr, ds);
}
