/*
 * Benchmark driver for the control-step implementations (see benchmarks/c_step.py).
 *
 * Built with -DBENCH_OURS (the generated controller: bf_controller.h/.c,
 * bf_init/bf_step) and/or -DBENCH_CASADI (the CasADi-generated baseline:
 * bf_casadi_step.h/.c, bf_casadi_init/bf_casadi_step; needs -DBENCH_NS, the
 * length of its state vector). Both use the same real type (double, or float
 * with -DBF_REAL_FLOAT -Dcasadi_real=float). The measurement sequence is read
 * from a file of little-endian doubles, three per control period: depth (m),
 * altitude (m), altitude_fresh (0 or 1); it is converted to the real type
 * once, before anything is measured.
 *
 *   driver sizeof IMPL              bytes of the controller state
 *   driver dump IMPL FILE K         init, K steps, print "u q" per step (%.17g)
 *   driver run IMPL FILE M          init, M steps, print a checksum (for callgrind)
 *   driver time FILE M R IMPL...    after a warm-up, R rounds; in each round every
 *                                   IMPL in turn runs (init, M steps); print
 *                                   "IMPL ns_per_step" per run
 *
 * IMPL is "ours" or "casadi". Every run starts with init(depth[0],
 * altitude[0]) and feeds step k with measurement k, so the callgrind
 * difference of "run M" and "run 2M" is the cost of steps M .. 2M-1.
 * Interleaving the implementations run by run in one process puts them
 * under the same machine load.
 */
#define _POSIX_C_SOURCE 199309L

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#ifdef BENCH_OURS
#include "bf_controller.h"
typedef bf_real real_t;
#endif

#ifdef BENCH_CASADI
#include "bf_casadi_step.h"
#ifndef BENCH_OURS
typedef casadi_real real_t;
#endif
#ifndef BENCH_NS
#error "BENCH_NS (length of the CasADi state vector) must be defined"
#endif
#endif

#if !defined(BENCH_OURS) && !defined(BENCH_CASADI)
#error "define BENCH_OURS and/or BENCH_CASADI"
#endif

typedef struct impl {
    const char *name;
    void (*setup)(void);
    size_t (*state_bytes)(void);
    void (*init)(real_t depth, real_t altitude);
    void (*step)(real_t depth, real_t altitude, int fresh, real_t *u, real_t *q);
} impl;

#ifdef BENCH_OURS
static bf_controller ctl;

static void ours_setup(void) {}

static size_t ours_state_bytes(void) { return sizeof(bf_controller); }

static void ours_init(real_t depth, real_t altitude) { bf_init(&ctl, depth, altitude); }

static void ours_step(real_t depth, real_t altitude, int fresh, real_t *u, real_t *q)
{
    (void)bf_step(&ctl, depth, altitude, fresh, u, q);
}

/* The echo-sounder path: the same samples as a range along a beam at a fixed AHRS
   pitch (the cost does not depend on the numbers). */
#define BENCH_PITCH ((real_t)0.05)

static void range_init(real_t depth, real_t altitude)
{
    bf_init_range(&ctl, depth, altitude, BENCH_PITCH);
}

static void range_step(real_t depth, real_t altitude, int fresh, real_t *u, real_t *q)
{
    (void)bf_step_range(&ctl, depth, altitude, fresh, BENCH_PITCH, u, q);
}
#endif

#ifdef BENCH_CASADI
static casadi_real st_a[BENCH_NS];
static casadi_real st_b[BENCH_NS];
static casadi_real *st_in = st_a;
static casadi_real *st_out = st_b;
static const casadi_real *args[8];
static casadi_real *ress[8];
static casadi_int *iw;
static casadi_real *wk;

static void cas_setup(void)
{
    casadi_int n_arg, n_res, n_iw, n_w, n_iw2, n_w2;
    bf_casadi_step_work(&n_arg, &n_res, &n_iw, &n_w);
    bf_casadi_init_work(&n_arg, &n_res, &n_iw2, &n_w2);
    if (n_iw2 > n_iw) {
        n_iw = n_iw2;
    }
    if (n_w2 > n_w) {
        n_w = n_w2;
    }
    iw = (casadi_int *)malloc(sizeof(casadi_int) * (size_t)(n_iw + 1));
    wk = (casadi_real *)malloc(sizeof(casadi_real) * (size_t)(n_w + 1));
    if (iw == NULL || wk == NULL) {
        exit(3);
    }
}

static size_t cas_state_bytes(void)
{
    casadi_int n_arg, n_res, n_iw, n_w;
    bf_casadi_step_work(&n_arg, &n_res, &n_iw, &n_w);
    /* the state is kept twice (input and output of the Function), plus the work arrays */
    return 2u * sizeof(casadi_real) * BENCH_NS + sizeof(casadi_real) * (size_t)n_w
           + sizeof(casadi_int) * (size_t)n_iw;
}

static void cas_init(real_t depth, real_t altitude)
{
    casadi_real m[3];
    m[0] = (casadi_real)depth;
    m[1] = (casadi_real)altitude;
    m[2] = (casadi_real)1;
    args[0] = m;
    ress[0] = st_in;
    bf_casadi_init(args, ress, iw, wk, 0);
}

static void cas_step(real_t depth, real_t altitude, int fresh, real_t *u, real_t *q)
{
    casadi_real m[3];
    casadi_real out[2];
    casadi_real *tmp;
    m[0] = (casadi_real)depth;
    m[1] = (casadi_real)altitude;
    m[2] = (casadi_real)fresh;
    args[0] = st_in;
    args[1] = m;
    ress[0] = st_out;
    ress[1] = out;
    bf_casadi_step(args, ress, iw, wk, 0);
    tmp = st_in;
    st_in = st_out;
    st_out = tmp;
    *u = (real_t)out[0];
    *q = (real_t)out[1];
}
#endif

static const impl impls[] = {
#ifdef BENCH_OURS
    {"ours", ours_setup, ours_state_bytes, ours_init, ours_step},
    {"range", ours_setup, ours_state_bytes, range_init, range_step},
#endif
#ifdef BENCH_CASADI
    {"casadi", cas_setup, cas_state_bytes, cas_init, cas_step},
#endif
};
#define N_IMPLS (sizeof(impls) / sizeof(impls[0]))

static const impl *find(const char *name)
{
    size_t i;
    for (i = 0; i < N_IMPLS; ++i) {
        if (strcmp(impls[i].name, name) == 0) {
            return &impls[i];
        }
    }
    fprintf(stderr, "implementation %s not built in\n", name);
    exit(2);
}

static real_t *m_depth;
static real_t *m_alt;
static int *m_fresh;

static void load(const char *path, long need)
{
    FILE *fh = fopen(path, "rb");
    long n, k;
    double row[3];
    if (fh == NULL) {
        fprintf(stderr, "cannot open %s\n", path);
        exit(2);
    }
    fseek(fh, 0, SEEK_END);
    n = ftell(fh) / (long)(3 * sizeof(double));
    fseek(fh, 0, SEEK_SET);
    if (need < 1 || n < need) {
        fprintf(stderr, "%s holds %ld steps, %ld needed\n", path, n, need);
        exit(2);
    }
    m_depth = (real_t *)malloc(sizeof(real_t) * (size_t)need);
    m_alt = (real_t *)malloc(sizeof(real_t) * (size_t)need);
    m_fresh = (int *)malloc(sizeof(int) * (size_t)need);
    if (m_depth == NULL || m_alt == NULL || m_fresh == NULL) {
        exit(3);
    }
    for (k = 0; k < need; ++k) {
        if (fread(row, sizeof(double), 3, fh) != 3) {
            exit(2);
        }
        m_depth[k] = (real_t)row[0];
        m_alt[k] = (real_t)row[1];
        m_fresh[k] = row[2] != 0.0;
    }
    fclose(fh);
}

static double now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

static double run_steps(const impl *im, long m)
{
    long k;
    real_t u = 0, q = 0;
    double sum = 0.0;
    im->init(m_depth[0], m_alt[0]);
    for (k = 0; k < m; ++k) {
        im->step(m_depth[k], m_alt[k], m_fresh[k], &u, &q);
        sum += (double)u + (double)q;
    }
    return sum;
}

int main(int argc, char **argv)
{
    long m, k;
    int r, reps, i;
    real_t u = 0, q = 0;
    volatile double sink = 0.0;
    const impl *im;
    size_t j;
    for (j = 0; j < N_IMPLS; ++j) {
        impls[j].setup();
    }
    if (argc >= 3 && strcmp(argv[1], "sizeof") == 0) {
        printf("%lu\n", (unsigned long)find(argv[2])->state_bytes());
        return 0;
    }
    if (argc >= 5 && strcmp(argv[1], "dump") == 0) {
        im = find(argv[2]);
        m = atol(argv[4]);
        load(argv[3], m);
        im->init(m_depth[0], m_alt[0]);
        for (k = 0; k < m; ++k) {
            im->step(m_depth[k], m_alt[k], m_fresh[k], &u, &q);
            printf("%.17g %.17g\n", (double)u, (double)q);
        }
        return 0;
    }
    if (argc >= 5 && strcmp(argv[1], "run") == 0) {
        im = find(argv[2]);
        m = atol(argv[4]);
        load(argv[3], m);
        printf("%.17g\n", run_steps(im, m));
        return 0;
    }
    if (argc >= 6 && strcmp(argv[1], "time") == 0) {
        m = atol(argv[3]);
        reps = atoi(argv[4]);
        load(argv[2], m);
        for (i = 5; i < argc; ++i) { /* warm-up: caches, branch predictors, lazy binding */
            sink += run_steps(find(argv[i]), m);
        }
        for (r = 0; r < reps; ++r) {
            for (i = 5; i < argc; ++i) {
                double t0;
                im = find(argv[i]);
                t0 = now_ns();
                sink += run_steps(im, m);
                printf("%s %.3f\n", im->name, (now_ns() - t0) / (double)m);
            }
        }
        return sink == sink ? 0 : 1;
    }
    fprintf(stderr, "usage: %s sizeof IMPL | dump IMPL FILE K | run IMPL FILE M | "
                    "time FILE M R IMPL...\n", argv[0]);
    return 2;
}
