/* The echo-sounder model of the simulation core (see sensors.h; the model is
   documented in designer/sim/sensors.py, which this mirrors operation by operation). */
#include <math.h>

#include "plants.h"
#include "sensors.h"
#include "sim_layout.h"

static double seabed_slope(const seabed_t *sb, double x)
{
    double r;
    long i;
    if (sb->kind == 1) return sb->amp * sb->k * cos(sb->k * x + sb->phase);
    r = x / sb->dx;
    if (r < 0.0 || r >= (double)(sb->n - 1)) return 0.0;
    i = (long)r;
    return (sb->d[i + 1] - sb->d[i]) / sb->dx;
}

double sounder_ray(const seabed_t *sb, double x, double z, double a, double r_max,
                   double *slope)
{
    double s = sin(a), c = cos(a), g0 = seabed_depth(sb, x) - z, ra, ga, rb, gb, rh;
    long j, it, n = sb->n;
    int dir;
    *slope = 0.0;
    if (g0 <= 0.0) {
        *slope = seabed_slope(sb, x);
        return 0.0;
    }
    if (sb->kind == 1) {
        double lip = fabs(sb->amp * sb->k * s) + fabs(c), r = 0.0, g = g0;
        for (it = 0; it < SENS_MARCH_MAX; ++it) {
            double step = g / lip, rn, gn;
            if (step < SENS_MARCH_MIN) step = SENS_MARCH_MIN;
            rn = r + step;
            if (rn > r_max) rn = r_max;
            gn = seabed_depth(sb, x + rn * s) - z - rn * c;
            if (gn <= 0.0) {
                double lo = r, hi = rn, mid;
                int b;
                for (b = 0; b < SENS_N_BISECT; ++b) {
                    mid = 0.5 * (lo + hi);
                    if (seabed_depth(sb, x + mid * s) - z - mid * c > 0.0) lo = mid;
                    else hi = mid;
                }
                rh = 0.5 * (lo + hi);
                *slope = seabed_slope(sb, x + rh * s);
                return rh;
            }
            if (rn >= r_max) break;
            r = rn;
            g = gn;
        }
        return INFINITY;
    }
    dir = s > 1e-12 ? 1 : (s < -1e-12 ? -1 : 0);
    if (dir > 0) {
        j = (long)floor(x / sb->dx) + 1;
        if (j < 0) j = 0;
    } else if (dir < 0) {
        j = (long)ceil(x / sb->dx) - 1;
        if (j > n - 1) j = n - 1;
    } else {
        j = 0;
    }
    ra = 0.0;
    ga = g0;
    for (it = 0; it < n + 2; ++it) {
        if (dir == 0 || j < 0 || j > n - 1) {
            rb = r_max;
        } else {
            rb = ((double)j * sb->dx - x) / s;
            if (rb > r_max) rb = r_max;
        }
        gb = seabed_depth(sb, x + rb * s) - z - rb * c;
        if (gb <= 0.0) {
            rh = ra + (rb - ra) * (ga / (ga - gb));
            *slope = seabed_slope(sb, x + (0.5 * (ra + rb)) * s);
            return rh;
        }
        if (rb >= r_max) break;
        ra = rb;
        ga = gb;
        j += dir;
    }
    return INFINITY;
}

double sounder_cast(const double *P, const seabed_t *sb, double x, double z, double th)
{
    double rmin = P[P_sn_rmin], rmax = P[P_sn_rmax], axis = th + P[P_sn_mount];
    double half = P[P_sn_half], sl = P[P_sn_sl], best = INFINITY, r, m;
    long n = (long)P[P_sn_n_rays], i;
    for (i = 0; i < n; ++i) {
        double a = n == 1 ? axis
                          : axis + half * (2.0 * (double)i / (double)(n - 1) - 1.0);
        r = sounder_ray(sb, x, z, a, rmax, &m);
        if (rmin <= r && r <= rmax && r < best) best = r;
    }
    if (sl > 0.0) {
        double cos_lim = P[P_sn_sl_cos];
        int side;
        for (side = 0; side < 2; ++side) {
            double a = side == 0 ? axis - sl : axis + sl, cos_inc;
            r = sounder_ray(sb, x, z, a, rmax, &m);
            if (!(rmin <= r && r <= rmax && r < best)) continue;
            cos_inc = (cos(a) - sin(a) * m) / sqrt(1.0 + m * m);
            if (cos_inc >= cos_lim) best = r;
        }
    }
    return best;
}

double sounder_measure(const double *P, const seabed_t *sb, double x, double z, double th,
                       const double *rnd, double add, double *travel)
{
    int vertical = P[P_sn_vertical] != 0.0, hit;
    double rmax = P[P_sn_rmax], r;
    if (vertical) {
        r = seabed_depth(sb, x) - z;
        hit = 1;
        *travel = r > 0.0 ? r : 0.0;
        if (*travel > rmax) *travel = rmax;
    } else {
        r = sounder_cast(P, sb, x, z, th);
        hit = isfinite(r);
        *travel = hit ? r : rmax;
    }
    if (hit) {
        double noise = P[P_sn_noise], rel = P[P_sn_noise_rel];
        if (noise > 0.0 || rel > 0.0) r = r + (noise + rel * fabs(r)) * rnd[0];
        if (rnd[2] < P[P_sn_out_p]) {
            r = r - rnd[3] * P[P_sn_out_m];
            if (!vertical && r < P[P_sn_rmin]) r = P[P_sn_rmin];
        }
        if (rnd[1] < P[P_sn_drop]) hit = 0;
    }
    return hit ? r + add : P[P_sn_noret];
}

long sounder_delay_steps(const double *P, double travel)
{
    double dtc = P[P_dt_plant] * P[P_n_sub];
    double lat = 2.0 * travel / P[P_sn_c] + P[P_sn_delay];
    return (long)ceil(lat / dtc - 1e-9);
}

double sim_sounder_cast(const double *P, const double *sbarr, long sb_n, double x, double z,
                        double th)
{
    seabed_t sb;
    sb.kind = (int)P[P_seabed_kind]; sb.mean = P[P_sb_mean]; sb.amp = P[P_sb_amp];
    sb.k = P[P_sb_k]; sb.phase = P[P_sb_phase]; sb.dx = P[P_sb_dx]; sb.d = sbarr; sb.n = sb_n;
    return sounder_cast(P, &sb, x, z, th);
}
