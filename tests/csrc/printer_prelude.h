/* Prelude of the printer tests: bf_real and the math macros the printed code uses. */
#include <math.h>
#ifdef BF_REAL_FLOAT
typedef float bf_real;
#define BF_SIN(x) sinf(x)
#define BF_COS(x) cosf(x)
#define BF_TAN(x) tanf(x)
#define BF_FABS(x) fabsf(x)
#define BF_SQRT(x) sqrtf(x)
#define BF_ATAN2(y, x) atan2f((y), (x))
#define BF_EXP(x) expf(x)
#define BF_LOG(x) logf(x)
#define BF_FMIN(x, y) fminf((x), (y))
#define BF_FMAX(x, y) fmaxf((x), (y))
#define BF_POW(x, y) powf((x), (y))
#else
typedef double bf_real;
#define BF_SIN(x) sin(x)
#define BF_COS(x) cos(x)
#define BF_TAN(x) tan(x)
#define BF_FABS(x) fabs(x)
#define BF_SQRT(x) sqrt(x)
#define BF_ATAN2(y, x) atan2((y), (x))
#define BF_EXP(x) exp(x)
#define BF_LOG(x) log(x)
#define BF_FMIN(x, y) fmin((x), (y))
#define BF_FMAX(x, y) fmax((x), (y))
#define BF_POW(x, y) pow((x), (y))
#endif
#define BF_R(x) ((bf_real)(x))
