/* Memory-safety driver for the generated kinematics and dynamics kernels, run under
 * ASan+UBSan and valgrind (make sanitize). Every buffer is heap-allocated at exactly the
 * documented size. For every kernel: single-state calls (finite, NaN/inf in each argument:
 * refused with the output untouched; overflowing inputs: status 2), batches equal to the
 * single-state results bit for bit, a NaN in the last row of each argument (reported as that
 * row, later rows untouched), empty batches with NULL buffers, and the irbf_model table;
 * forward_dynamics_batch_theta with a theta per row. Kernels run on the description's theta
 * (irb140_theta0). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "irb140.h"

#define N IRB140_NDOF
#define ROWS 257

#define TH irb140_theta0

typedef int (*single1)(const double*, const double*, double*);
typedef int (*single2)(const double*, const double*, const double*, double*);
typedef int (*single3)(const double*, const double*, const double*, const double*, double*);
typedef long (*batch1)(long, const double*, const double*, double*);
typedef long (*batch2)(long, const double*, const double*, const double*, double*);
typedef long (*batch3)(long, const double*, const double*, const double*, const double*,
                       double*);

typedef struct kernel {
    const char* name;
    int arity;        /* array inputs, each (N) per state */
    long out;         /* output doubles per state */
    single1 s1;
    single2 s2;
    single3 s3;
    batch1 b1;
    batch2 b2;
    batch3 b3;
    int dynamic;      /* 1: quadratic in qd, so qd ~ 1e200 overflows (status 2) */
} kernel;

static const kernel KERNELS[] = {
    {"fk", 1, 16, irb140_fk, NULL, NULL, irb140_fk_batch, NULL, NULL, 0},
    {"fk_all", 1, (N + 1) * 16, irb140_fk_all, NULL, NULL, irb140_fk_all_batch, NULL, NULL, 0},
    {"jacobian", 1, 6 * N, irb140_jacobian, NULL, NULL, irb140_jacobian_batch, NULL, NULL, 0},
    {"jdot_qdot", 2, 6, NULL, irb140_jdot_qdot, NULL, NULL, irb140_jdot_qdot_batch, NULL, 1},
    {"rnea", 3, N, NULL, NULL, irb140_rnea, NULL, NULL, irb140_rnea_batch, 1},
    {"mass_matrix", 1, N * N, irb140_mass_matrix, NULL, NULL, irb140_mass_matrix_batch, NULL,
     NULL, 0},
    {"coriolis", 2, N * N, NULL, irb140_coriolis, NULL, NULL, irb140_coriolis_batch, NULL, 0},
    {"gravity", 1, N, irb140_gravity, NULL, NULL, irb140_gravity_batch, NULL, NULL, 0},
    {"nle", 2, N, NULL, irb140_nle, NULL, NULL, irb140_nle_batch, NULL, 1},
    {"forward_dynamics", 3, N, NULL, NULL, irb140_forward_dynamics, NULL, NULL,
     irb140_forward_dynamics_batch, 1},
    {"regressor", 3, N * 13 * N, NULL, NULL, irb140_regressor, NULL, NULL,
     irb140_regressor_batch, 1},
    {"rnea_derivatives", 3, 2 * N * N, NULL, NULL, irb140_rnea_derivatives, NULL, NULL,
     irb140_rnea_derivatives_batch, 1},
    {"forward_dynamics_derivatives", 3, 3 * N * N, NULL, NULL,
     irb140_forward_dynamics_derivatives, NULL, NULL, irb140_forward_dynamics_derivatives_batch,
     1},
};

static int single(const kernel* k, double* const* in, double* out)
{
    check_called(k->name, 1);
    if (k->arity == 1) return k->s1(TH, in[0], out);
    if (k->arity == 2) return k->s2(TH, in[0], in[1], out);
    return k->s3(TH, in[0], in[1], in[2], out);
}

static long batch(const kernel* k, long count, double* const* in, double* out)
{
    check_called(k->name, count);
    if (k->arity == 1) return k->b1(count, TH, in[0], out);
    if (k->arity == 2) return k->b2(count, TH, in[0], in[1], out);
    return k->b3(count, TH, in[0], in[1], in[2], out);
}

static void single_states(const kernel* k, unsigned* seed)
{
    double* in[3];
    for (int a = 0; a < k->arity; ++a) in[a] = check_doubles(N, 2.0, seed);
    double* out = check_fill(k->out, -7.0);
    double* keep = check_fill(k->out, -7.0);
    check(single(k, in, out) == IRBF_OK, k->name);
    for (long i = 0; i < k->out; ++i) check(isfinite(out[i]), "finite output");
    {   /* in place: the output over the last input (the eval's pointers are restrict) */
        double* alias = check_fill(k->out > N ? k->out : N, 0.0);
        double* in2[3] = {in[0], k->arity > 1 ? in[1] : NULL, k->arity > 2 ? in[2] : NULL};
        memcpy(alias, in[k->arity - 1], sizeof(double) * N);
        in2[k->arity - 1] = alias;
        check(single(k, in2, alias) == IRBF_OK && check_same(alias, out, k->out),
              "in place: the output over an input gives the same bits");
        free(alias);
    }
    for (int a = 0; a < k->arity; ++a)
        for (int j = 0; j < N; ++j) {
            static const double BAD[3] = {NAN, INFINITY, -INFINITY};
            double saved = in[a][j];
            for (int b = 0; b < 3; ++b) {
                double* fresh = check_fill(k->out, -7.0);
                in[a][j] = BAD[b];
                check(single(k, in, fresh) == IRBF_ERR_INPUT, "non-finite input refused");
                check(check_same(fresh, keep, k->out), "output untouched on refused input");
                free(fresh);
            }
            in[a][j] = saved;
        }
    if (k->dynamic) {  /* qd ~ 1e200: products of velocities overflow */
        for (int j = 0; j < N; ++j) in[1][j] = 1e200;
        check(single(k, in, out) == IRBF_ERR_OUTPUT, "overflow reported as status 2");
    }
    for (int a = 0; a < k->arity; ++a) free(in[a]);
    free(out);
    free(keep);
}

static void batches(const kernel* k, unsigned* seed)
{
    double* in[3];
    double* row_in[3];
    for (int a = 0; a < k->arity; ++a) in[a] = check_doubles(ROWS * N, 2.0, seed);
    double* out = check_fill(ROWS * k->out, -7.0);
    double* one = check_fill(k->out, 0.0);
    check(batch(k, ROWS, in, out) == 0, k->name);
    for (long r = 0; r < ROWS; ++r) {  /* a batch row is the single-state result */
        for (int a = 0; a < k->arity; ++a) row_in[a] = in[a] + r * N;
        single(k, row_in, one);
        check(check_same(one, out + r * k->out, k->out), "batch row == single state");
    }
    double* none[3] = {NULL, NULL, NULL};
    check(batch(k, 0, none, NULL) == 0, "empty batch, NULL buffers");
    for (int a = 0; a < k->arity; ++a) {  /* NaN in the last row of argument a */
        double* fresh = check_fill(ROWS * k->out, -7.0);
        in[a][(ROWS - 1) * N + (a + 2) % N] = NAN;
        check(batch(k, ROWS, in, fresh) == ROWS, "failing row reported as row + 1");
        check(check_same(fresh, out, (ROWS - 1) * k->out), "rows before it computed");
        in[a][(ROWS - 1) * N + (a + 2) % N] = 0.5;
        /* and in row 7: rows after it are left alone */
        double* later = check_fill(ROWS * k->out, -7.0);
        double saved = in[a][7 * N];
        in[a][7 * N] = INFINITY;
        check(batch(k, ROWS, in, later) == 8, "row 7 reported as 8");
        check(later[8 * k->out] == -7.0 && later[ROWS * k->out - 1] == -7.0,
              "rows after the failure untouched");
        in[a][7 * N] = saved;
        free(fresh);
        free(later);
    }
    for (int a = 0; a < k->arity; ++a) free(in[a]);
    free(out);
    free(one);
}

static void model_table(unsigned* seed)
{
    const irbf_model* m = irb140_model();
    check(m->n == N && m->n_theta == IRB140_NTHETA && m->theta0 == irb140_theta0,
          "model table size and theta0");
    double* q = check_doubles(N, 2.0, seed);
    double* qd = check_doubles(N, 2.0, seed);
    double* qdd = check_doubles(N, 2.0, seed);
    double* tau = check_fill(N, 0.0);
    double* back = check_fill(N, 0.0);
    double* direct = check_fill(N, 0.0);
    check(m->rnea(TH, q, qd, qdd, tau) == IRBF_OK, "table rnea");
    check(irb140_rnea(TH, q, qd, qdd, direct) == IRBF_OK && check_same(tau, direct, N),
          "table rnea == irb140_rnea");
    check(m->forward_dynamics(TH, q, qd, tau, back) == IRBF_OK, "table forward_dynamics");
    for (int i = 0; i < N; ++i)  /* FD(ID(qdd)) = qdd */
        check(fabs(back[i] - qdd[i]) < 1e-8 * (1 + fabs(qdd[i])), "FD(ID(qdd)) == qdd");
    check_called("model->rnea", 1);
    check_called("model->forward_dynamics", 1);
    free(q);
    free(qd);
    free(qdd);
    free(tau);
    free(back);
    free(direct);
}

/* forward_dynamics_batch_theta: a model vector per row (link 6 heavier by a row's own
 * factor): every row is the single call on its theta, bit for bit; then the empty batch and
 * a NaN row as in `batches`. */
static void theta_batches(unsigned* seed)
{
    const long nt = IRB140_NTHETA;
    double* theta = check_fill(ROWS * nt, 0.0);
    for (long r = 0; r < ROWS; ++r) {
        memcpy(theta + r * nt, TH, (size_t)nt * sizeof(double));
        for (int k = 0; k < 4; ++k) theta[r * nt + 10 * (N - 1) + k] *= 1.0 + 0.01 * (double)r;
        irb140_theta_derive(theta + r * nt); /* the dynamics kernels read the derived block */
    }
    double* q = check_doubles(ROWS * N, 2.0, seed);
    double* qd = check_doubles(ROWS * N, 2.0, seed);
    double* tau = check_doubles(ROWS * N, 20.0, seed);
    double* out = check_fill(ROWS * N, -7.0);
    double* one = check_fill(N, 0.0);
    check(irb140_forward_dynamics_batch_theta(ROWS, theta, q, qd, tau, out) == 0, "theta rows");
    check_called("irb140_forward_dynamics_batch_theta", ROWS);
    for (long r = 0; r < ROWS; ++r) {
        irb140_forward_dynamics(theta + r * nt, q + r * N, qd + r * N, tau + r * N, one);
        check(check_same(one, out + r * N, N), "theta row == single call on its theta");
    }
    /* ROWS - 4 rows: the last group (5 rows) runs padded in lanes; a NaN there is reported */
    const long part = ROWS - 4;
    double* tail = check_fill(ROWS * N, -7.0);
    check(irb140_forward_dynamics_batch_theta(part, theta, q, qd, tau, tail) == 0,
          "part-filled last group");
    check(check_same(tail, out, part * N) && tail[part * N] == -7.0,
          "its rows are the single calls', none written beyond");
    const double kept = qd[(part - 2) * N + 1];
    qd[(part - 2) * N + 1] = NAN;
    double* tail_nan = check_fill(ROWS * N, -7.0);
    check(irb140_forward_dynamics_batch_theta(part, theta, q, qd, tau, tail_nan) == part - 1,
          "NaN in the padded group reported as its row + 1");
    check(check_same(tail_nan, out, (part - 2) * N) && tail_nan[(part - 1) * N] == -7.0,
          "rows before it computed, after it untouched");
    qd[(part - 2) * N + 1] = kept;
    free(tail);
    free(tail_nan);
    check(irb140_forward_dynamics_batch_theta(0, NULL, NULL, NULL, NULL, NULL) == 0,
          "empty batch, NULL buffers");
    double* later = check_fill(ROWS * N, -7.0);
    tau[9 * N + 2] = NAN;
    check(irb140_forward_dynamics_batch_theta(ROWS, theta, q, qd, tau, later) == 10,
          "row 9 reported as 10");
    check(check_same(later, out, 9 * N) && later[10 * N] == -7.0
          && later[ROWS * N - 1] == -7.0, "rows before computed, after untouched");
    const irbf_model* m = irb140_model();
    check(m->rnea_batch == irb140_rnea_batch && m->forward_dynamics_batch
          == irb140_forward_dynamics_batch && m->forward_dynamics_batch_theta
          == irb140_forward_dynamics_batch_theta, "the table's batch entries");
    free(theta);
    free(q);
    free(qd);
    free(tau);
    free(out);
    free(one);
    free(later);
}

int main(void)
{
    unsigned seed = 12345u;
    for (size_t i = 0; i < sizeof KERNELS / sizeof KERNELS[0]; ++i) {
        check_context(KERNELS[i].name);
        single_states(&KERNELS[i], &seed);
        batches(&KERNELS[i], &seed);
    }
    check_context("forward_dynamics_batch_theta");
    theta_batches(&seed);
    check_context("model table");
    model_table(&seed);
    return check_report("kernel_driver");
}
