/* Memory-safety driver for the numerical IK (ik_numerical.h) on the IRB 140's model table,
 * run under ASan+UBSan and valgrind (make sanitize). Exact-size heap buffers; poses from the
 * FK of random joint positions (a converged answer must reproduce the pose), random and
 * near seeds, a path (track), an unreachable pose, garbage matrices (any answer, no invalid
 * access), refused inputs (NULLs, NaN, bad limits and options: outputs untouched) and empty
 * batches with NULL buffers. */
#include <math.h>
#include <stdlib.h>

#include "check.h"
#include "ik_numerical.h"
#include "irb140.h"

#define N IRB140_NDOF
#define POSES 60

static const double LOWER[N] = {-3.14159265, -1.57079633, -4.01425728, -3.4906585,
                                -2.00712864, -6.98131701};
static const double UPPER[N] = {3.14159265, 1.91986218, 0.87266463, 3.4906585, 2.00712864,
                                6.98131701};

static const irbf_model* M;
static double* TH;
static double* LO;
static double* HI;

static double* joint_rows(long count, unsigned* seed)
{
    double* q = check_doubles(count * N, 1.0, seed);
    for (long i = 0; i < count * N; ++i) {
        int j = (int)(i % N);
        q[i] = 0.5 * (LOWER[j] + UPPER[j]) + 0.45 * (UPPER[j] - LOWER[j]) * q[i];
    }
    return q;
}

static double* poses_of(const double* q, long count)
{
    double* T = check_fill(count * 16, 0.0);
    for (long i = 0; i < count; ++i) check(irb140_fk(TH, q + N * i, T + 16 * i) == IRBF_OK, "fk");
    return T;
}

static double pose_distance(const double* a, const double* b)
{
    double d = 0.0;
    for (int k = 0; k < 16; ++k) d = fmax(d, fabs(a[k] - b[k]));
    return d;
}

static void check_answers(const double* T, const double* q, const int* status,
                          const double* residual, long count, double* solved)
{
    double F[16];
    for (long i = 0; i < count; ++i) {
        if (status[i] != IRBF_IKN_CONVERGED) continue;
        *solved += 1.0;
        check(irb140_fk(TH, q + N * i, F) == IRBF_OK, "fk of the answer");
        check(pose_distance(F, T + 16 * i) < 1e-9, "a converged answer reproduces the pose");
        check(residual[2 * i] <= 1e-10 && residual[2 * i + 1] <= 1e-10, "residual in tol");
        for (int j = 0; j < N; ++j)
            check(q[N * i + j] >= LOWER[j] && q[N * i + j] <= UPPER[j], "inside the limits");
    }
}

static void batches(unsigned* seed)
{
    double* qt = joint_rows(POSES, seed);
    double* T = poses_of(qt, POSES);
    double* seeds = joint_rows(POSES, seed);
    double* q = check_fill(POSES * N, 0.0);
    double* res = check_fill(POSES * 2, 0.0);
    int* st = check_ints(POSES, -1);
    int* it = check_ints(POSES, -1);
    double solved = 0.0;
    check(irbf_ikn_solve_batch(POSES, M, TH, LO, HI, NULL, T, seeds, 0, NULL, q, st, res,
                               it) == 0, "random seeds");
    check_called("irbf_ikn_solve_batch", POSES);
    check_answers(T, q, st, res, POSES, &solved);
    check(solved >= POSES - 1, "random seeds: nearly every pose solved");
    for (long i = 0; i < POSES * N; ++i) seeds[i] = qt[i] + 0.02;  /* near seeds, a rest */
    solved = 0.0;
    check(irbf_ikn_solve_batch(POSES, M, TH, LO, HI, NULL, T, seeds, 0, seeds, q, st, res,
                               NULL) == 0, "near seeds with rest");
    check_called("irbf_ikn_solve_batch", POSES);
    check_answers(T, q, st, res, POSES, &solved);
    check(solved == POSES, "near seeds: every pose solved");
    free(qt);
    free(T);
    free(seeds);
    free(q);
    free(res);
    free(st);
    free(it);
}

static void path(unsigned* seed)
{
    double* qt = joint_rows(1, seed);
    double* qs = check_fill(POSES * N, 0.0);
    for (long i = 0; i < POSES; ++i)
        for (int j = 0; j < N; ++j) qs[N * i + j] = qt[j] + 1e-3 * (double)i;
    double* T = poses_of(qs, POSES);
    double* q = check_fill(POSES * N, 0.0);
    double* res = check_fill(POSES * 2, 0.0);
    int* st = check_ints(POSES, -1);
    double solved = 0.0;
    check(irbf_ikn_solve_batch(POSES, M, TH, LO, HI, NULL, T, qt, 1, NULL, q, st, res,
                               NULL) == 0, "track");
    check_called("irbf_ikn_solve_batch", POSES);
    check_answers(T, q, st, res, POSES, &solved);
    check(solved == POSES, "track: every sample solved");
    free(qt);
    free(qs);
    free(T);
    free(q);
    free(res);
    free(st);
}

static void single(unsigned* seed)
{
    double* qt = joint_rows(1, seed);
    double* T = poses_of(qt, 1);
    double* q = check_fill(N, 0.0);
    double* res = check_fill(2, 0.0);
    int* st = check_ints(1, -1);
    int* it = check_ints(1, -1);
    irbf_ikn_options o;
    irbf_ikn_default_options(&o);
    check(irbf_ikn_solve(M, TH, LO, HI, &o, T, qt, NULL, q, st, res, it) == IRBF_OK, "solve");
    check_called("irbf_ikn_solve", 1);
    check(*st == IRBF_IKN_CONVERGED && *it == 0, "the seed itself: no step");
    T[3] = 5.0;  /* 5 m away: beyond the reach bound */
    check(irbf_ikn_solve(M, TH, LO, HI, &o, T, qt, NULL, q, st, res, it) == IRBF_OK, "far");
    check_called("irbf_ikn_solve", 1);
    check(*st == IRBF_IKN_UNREACHABLE && res[0] > 3.0, "far: unreachable, residual kept");
    double* keep = check_fill(N, 7.0);
    double* out = check_fill(N, 7.0);
    T[3] = NAN;
    check(irbf_ikn_solve(M, TH, LO, HI, &o, T, qt, NULL, out, st, res, it) == IRBF_ERR_INPUT,
          "NaN pose refused");
    T[3] = 0.3;
    check(irbf_ikn_solve(M, TH, HI, LO, &o, T, qt, NULL, out, st, res, it) == IRBF_ERR_INPUT,
          "lower > upper refused");
    check(irbf_ikn_solve(NULL, TH, LO, HI, &o, T, qt, NULL, out, st, res, it)
          == IRBF_ERR_INPUT, "NULL model refused");
    check(irbf_ikn_solve(M, TH, LO, HI, &o, T, NULL, NULL, out, st, res, it) == IRBF_ERR_INPUT,
          "NULL seed refused");
    o.max_attempts = 0;
    check(irbf_ikn_solve(M, TH, LO, HI, &o, T, qt, NULL, out, st, res, it) == IRBF_ERR_INPUT,
          "zero attempts refused");
    irbf_ikn_default_options(&o);
    o.tol_rotation = NAN;
    check(irbf_ikn_solve(M, TH, LO, HI, &o, T, qt, NULL, out, st, res, it) == IRBF_ERR_INPUT,
          "NaN tolerance refused");
    check_called("irbf_ikn_solve", 6);
    check(check_same(keep, out, N), "refused calls leave q untouched");
    free(keep);
    free(out);
    free(qt);
    free(T);
    free(q);
    free(res);
    free(st);
    free(it);
}

static void garbage(unsigned* seed)
{
    enum { ROWS = 8 };
    double* T = check_doubles(ROWS * 16, 1e6, seed);  /* not rigid, huge: any answer */
    double* seeds = joint_rows(ROWS, seed);
    double* q = check_fill(ROWS * N, 0.0);
    double* res = check_fill(ROWS * 2, 0.0);
    int* st = check_ints(ROWS, -1);
    irbf_ikn_options o;
    irbf_ikn_default_options(&o);
    o.max_attempts = 3;
    check(irbf_ikn_solve_batch(ROWS, M, TH, LO, HI, &o, T, seeds, 0, NULL, q, st, res, NULL)
          == 0, "garbage runs");
    check_called("irbf_ikn_solve_batch", ROWS);
    for (int i = 0; i < ROWS; ++i) check(st[i] != IRBF_IKN_CONVERGED, "garbage unsolved");
    T[16 * 5 + 2] = INFINITY;
    check(irbf_ikn_solve_batch(ROWS, M, TH, LO, HI, &o, T, seeds, 0, NULL, q, st, res, NULL)
          == 6, "inf in row 5 reported as 6");
    check_called("irbf_ikn_solve_batch", 6);
    check(irbf_ikn_solve_batch(0, M, TH, LO, HI, &o, NULL, NULL, 0, NULL, NULL, NULL, NULL,
                               NULL) == 0, "empty batch with NULL buffers");
    free(T);
    free(seeds);
    free(q);
    free(res);
    free(st);
}

int main(void)
{
    unsigned seed = 1414u;
    M = irb140_model();
    TH = check_fill(IRB140_NTHETA, 0.0);  /* exact size: the robot's own model vector */
    for (int k = 0; k < IRB140_NTHETA; ++k) TH[k] = irb140_theta0[k];
    LO = check_fill(N, 0.0);
    HI = check_fill(N, 0.0);
    for (int j = 0; j < N; ++j) {
        LO[j] = LOWER[j];
        HI[j] = UPPER[j];
    }
    check_context("batches");
    batches(&seed);
    check_context("path");
    path(&seed);
    check_context("single poses");
    single(&seed);
    check_context("garbage");
    garbage(&seed);
    free(TH);
    free(LO);
    free(HI);
    return check_report("ikn_driver");
}
