/* A broken controller whose q_ref is NaN: the fuzz driver must catch it. */
#include "bf_controller.h"
#include <math.h>
void bf_init(bf_controller *c, bf_real d, bf_real a) { (void)c; (void)d; (void)a; }
int bf_step(bf_controller *c, bf_real d, bf_real a, int f, bf_real *u, bf_real *q)
{ (void)c; (void)a; (void)f; *u = d; *q = (bf_real)NAN; return 0; }
