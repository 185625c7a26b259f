/* Reports sizeof(bf_controller) to the ctypes harness (tests/c_harness.py). */
#include "bf_controller.h"
size_t bf_test_sizeof(void);
size_t bf_test_sizeof(void) { return sizeof(bf_controller); }
