/* A firmware main that links the generated library through add_subdirectory. */
#include "bf_controller.h"
int main(void) { bf_controller c; bf_real u, q;
  bf_init(&c, BF_R(30.0), BF_R(18.0));
  (void)bf_step(&c, BF_R(30.0), BF_R(18.0), 1, &u, &q);
  return (u > BF_R(0.0) && u <= BF_U_MAX) ? 0 : 1; }
