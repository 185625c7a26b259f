/* Exposes the simulation core's (static) vertical-plane right-hand side
   (designer/sim/csrc/plants.c) to tests/test_plant_model.py, with no
   disturbances: prm = [m_u, m_w, Z_w, Z_ww, lambda_u, lambda_q]. */
#include "plants.c"

void test_plant_rhs(const double *prm, const double *s, double ur, double qr, double *ds);

void test_plant_rhs(const double *prm, const double *s, double ur, double qr, double *ds)
{
    plant_t p;
    double d[3];
    p.mu = prm[0];
    p.mw = prm[1];
    p.Zw = prm[2];
    p.Zww = prm[3];
    p.lu = prm[4];
    p.lq = prm[5];
    p.dist = 0;
    p.has_dist = 0;
    plant_dist_all(&p, 0.0, d);
    rhs(&p, d, s, ur, qr, ds);
}
