/* Memory-safety driver for the generated kernels, run under ASan+UBSan and valgrind
 * (make sanitize). Every buffer is heap-allocated at exactly the documented size, so any
 * read or write past it is reported. Exercises single and batch entry points, NaN/inf
 * inputs (must be refused, not read past), and empty batches. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "irb140.h"

#define N IRB140_NDOF
#define ROWS 257

static double* filled(long count, unsigned* seed)
{
    double* p = malloc(sizeof(double) * (size_t)(count > 0 ? count : 1));
    for (long i = 0; i < count; ++i) {
        *seed = *seed * 1103515245u + 12345u;
        p[i] = ((double)(*seed >> 8) / 16777216.0 - 0.5) * 4.0;
    }
    return p;
}

static int failures = 0;

static void expect(int ok, const char* what)
{
    if (!ok) {
        fprintf(stderr, "FAIL: %s\n", what);
        ++failures;
    }
}

typedef long (*batch1)(long, const double*, double*);
typedef long (*batch2)(long, const double*, const double*, double*);
typedef long (*batch3)(long, const double*, const double*, const double*, double*);

static void run_batch1(const char* name, batch1 f, long out, unsigned* seed)
{
    double* q = filled(ROWS * N, seed);
    double* o = malloc(sizeof(double) * (size_t)(ROWS * out));
    expect(f(ROWS, q, o) == 0, name);
    expect(f(0, q, o) == 0, name);
    q[(ROWS - 1) * N + 2] = NAN;
    expect(f(ROWS, q, o) == ROWS, name);  /* last row refused, reported as row + 1 */
    free(q);
    free(o);
}

static void run_batch2(const char* name, batch2 f, long out, unsigned* seed)
{
    double* q = filled(ROWS * N, seed);
    double* qd = filled(ROWS * N, seed);
    double* o = malloc(sizeof(double) * (size_t)(ROWS * out));
    expect(f(ROWS, q, qd, o) == 0, name);
    expect(f(0, q, qd, o) == 0, name);
    qd[5] = INFINITY;
    expect(f(ROWS, q, qd, o) == 1, name);
    free(q);
    free(qd);
    free(o);
}

static void run_batch3(const char* name, batch3 f, long out, unsigned* seed)
{
    double* a = filled(ROWS * N, seed);
    double* b = filled(ROWS * N, seed);
    double* c = filled(ROWS * N, seed);
    double* o = malloc(sizeof(double) * (size_t)(ROWS * out));
    expect(f(ROWS, a, b, c, o) == 0, name);
    expect(f(0, a, b, c, o) == 0, name);
    c[N * 7] = -INFINITY;
    expect(f(ROWS, a, b, c, o) == 8, name);
    free(a);
    free(b);
    free(c);
    free(o);
}

int main(void)
{
    unsigned seed = 12345u;
    const irbf_model* m = irb140_model();
    expect(m->n == N, "model table size");
    run_batch1("fk", irb140_fk_batch, 16, &seed);
    run_batch1("fk_all", irb140_fk_all_batch, (N + 1) * 16, &seed);
    run_batch1("jacobian", irb140_jacobian_batch, 6 * N, &seed);
    run_batch2("jdot_qdot", irb140_jdot_qdot_batch, 6, &seed);
    run_batch3("rnea", irb140_rnea_batch, N, &seed);
    run_batch1("mass_matrix", irb140_mass_matrix_batch, N * N, &seed);
    run_batch2("coriolis", irb140_coriolis_batch, N * N, &seed);
    run_batch1("gravity", irb140_gravity_batch, N, &seed);
    run_batch2("nle", irb140_nle_batch, N, &seed);
    run_batch3("forward_dynamics", irb140_forward_dynamics_batch, N, &seed);
    /* The table's entries are the single-state kernels. */
    double* q = filled(N, &seed);
    double* qd = filled(N, &seed);
    double* tau = malloc(sizeof(double) * N);
    double* qdd = malloc(sizeof(double) * N);
    expect(m->rnea(q, qd, q, tau) == IRBF_OK, "table rnea");
    expect(m->forward_dynamics(q, qd, tau, qdd) == IRBF_OK, "table forward_dynamics");
    for (int i = 0; i < N; ++i) expect(fabs(qdd[i] - q[i]) < 1e-8 * (1 + fabs(q[i])), "FD(ID)");
    free(q);
    free(qd);
    free(tau);
    free(qdd);
    printf("kernel_driver: %d failures\n", failures);
    return failures != 0;
}
