/* NaN/Inf/huge/denormal inputs for the generated controller; exits 1 on an output
   out of its limits (tests/test_codegen.py, built with UBSan). */
#include "bf_controller.h"
#include <math.h>
int main(void)
{
    const bf_real v[] = { (bf_real)NAN, (bf_real)INFINITY, -(bf_real)INFINITY,
                          BF_R(1e30), BF_R(-1e30), BF_R(1e-40), BF_R(0.0), BF_R(-0.0),
                          BF_R(-5.0), BF_R(30.0), BF_R(5.0), BF_R(100.0), BF_R(1e4),
                          BF_R(-1e4) };
    const size_t n = sizeof v / sizeof v[0];
    size_t i, j, k;
    int bad = 0;
    bf_controller c;
    bf_real u, q;
    for (i = 0; i < n; ++i) {
        for (j = 0; j < n; ++j) {
            bf_init(&c, v[i], v[j]);
            for (k = 0; k < 2 * n * n; ++k) {
                (void)bf_step(&c, v[(k + i) % n], v[(k / n + j) % n], (int)(k % 3 == 0), &u, &q);
                if (!(u >= -BF_U_MAX && u <= BF_U_MAX && q >= -BF_Q_MAX && q <= BF_Q_MAX)) {
                    bad = 1;
                }
            }
        }
    }
    if (bf_step(NULL, BF_R(1.0), BF_R(1.0), 1, &u, &q) != BF_FLAG_BAD_ARGUMENT) {
        bad = 1;
    }
    bf_init(NULL, BF_R(1.0), BF_R(1.0));
    (void)bf_step(&c, BF_R(1.0), BF_R(1.0), 1, NULL, NULL);
    return bad;
}
