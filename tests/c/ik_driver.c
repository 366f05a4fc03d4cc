/* Memory-safety driver for the generated closed-form IK (irb140_ik.h), run under ASan+UBSan
 * and valgrind (make sanitize). Exact-size heap buffers; poses from the FK of random joint
 * positions (FK of every valid solution must give the pose back), unreachable poses,
 * wrist-singular poses, non-rigid and huge finite matrices (any answer, but no invalid
 * memory access or undefined behaviour), NaN/inf rows (refused, reported as row + 1,
 * outputs untouched), NULL seeds, and empty batches with NULL buffers. */
#include <math.h>
#include <stdlib.h>

#include "check.h"
#include "irb140.h"
#include "irb140_ik.h"

#define N IRB140_NDOF
#define S IRB140_IK_SOLUTIONS
#define POSES 300

/* The run-time model vector (exact size 13n + 15): only its tool slot is read by the IK;
 * the tool is the last joint frame's inverse times the tool frame of fk_all at q = 0. */
static double* TH;

static double* tool_theta(int n, int (*fk_all)(const double*, const double*, double*))
{
    double* q0 = check_fill(n, 0.0);
    double* F = check_fill((n + 1) * 16, 0.0);
    double* th = check_fill(13 * n + 15, 0.0);
    check(fk_all(irb140_theta0, q0, F) == IRBF_OK, "fk_all at q = 0");
    const double* A = F + 16 * (n - 1);
    const double* B = F + 16 * n;
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
            double r = 0.0;
            for (int k = 0; k < 3; ++k) r += A[4 * k + i] * B[4 * k + j];
            th[13 * n + 3 + 3 * i + j] = r;
        }
        double t = 0.0;
        for (int k = 0; k < 3; ++k) t += A[4 * k + i] * (B[4 * k + 3] - A[4 * k + 3]);
        th[13 * n + 12 + i] = t;
    }
    free(q0);
    free(F);
    return th;
}

static const double LOWER[N] = {-3.14159265, -1.57079633, -4.01425728, -3.4906585,
                                -2.00712864, -6.98131701};
static const double UPPER[N] = {3.14159265, 1.91986218, 0.87266463, 3.4906585, 2.00712864,
                                6.98131701};

/* count joint vectors inside the limits (70% of each range, about its centre). */
static double* joint_rows(long count, unsigned* seed)
{
    double* q = check_doubles(count * N, 1.0, seed);
    for (long i = 0; i < count * N; ++i) {
        int j = (int)(i % N);
        q[i] = 0.5 * (LOWER[j] + UPPER[j]) + 0.35 * (UPPER[j] - LOWER[j]) * q[i];
    }
    return q;
}

static double* poses_of(const double* q, long count)
{
    double* T = check_fill(count * 16, 0.0);
    check(irb140_fk_batch(count, irb140_theta0, q, T) == 0, "fk of the sampled joints");
    check_called("irb140_fk_batch", count);
    return T;
}

static double pose_distance(const double* a, const double* b)
{
    double worst = 0.0;
    for (int i = 0; i < 16; ++i) worst = fmax(worst, fabs(a[i] - b[i]));
    return worst;
}

/* Every VALID solution of every pose reproduces it; the nearest solution to the generating
 * joints is those joints (the poses are away from singularities with high probability). */
static void round_trips(unsigned* seed)
{
    double* q = joint_rows(POSES, seed);
    double* T = poses_of(q, POSES);
    double* sols = check_fill(POSES * S * N, -7.0);
    int* status = check_ints(POSES * S, -7);
    double* Tk = check_fill(16, 0.0);
    check(irb140_ik_batch(POSES, TH, T, NULL, sols, status) == 0, "ik_batch, NULL seed");
    check_called("irb140_ik_batch", POSES);
    long valid = 0;
    for (long i = 0; i < POSES * S; ++i) {
        if ((status[i] & 3) != IRB140_IK_VALID) continue;
        ++valid;
        check(irb140_fk(irb140_theta0, sols + i * N, Tk) == IRBF_OK, "fk of a solution");
        check(pose_distance(Tk, T + (i / S) * 16) < 1e-9, "FK(IK(T)) == T");
    }
    check(valid >= POSES, "at least one valid solution per pose");
    double* near = check_fill(POSES * N, -7.0);
    int* branch = check_ints(POSES, -7);
    check(irb140_ik_nearest_batch(POSES, TH, T, q, near, branch) == 0, "nearest_batch");
    check_called("irb140_ik_nearest_batch", POSES);
    long home = 0;
    for (long i = 0; i < POSES; ++i) {
        double d = 0.0;
        for (int j = 0; j < N; ++j) d = fmax(d, fabs(near[i * N + j] - q[i * N + j]));
        home += d < 1e-6;
        check(branch[i] >= 0 && branch[i] < S, "nearest branch in 0..7");
    }
    check(home >= POSES - 3, "the nearest solution is the generating joints");
    /* A path: each row seeded by the previous solution. */
    check(irb140_ik_track(POSES, TH, T, q, near, branch) == 0, "track");
    check_called("irb140_ik_track", POSES);
    for (long i = 0; i < POSES; ++i)
        check(branch[i] >= 0 && irb140_fk(irb140_theta0, near + i * N, Tk) == IRBF_OK
              && pose_distance(Tk, T + i * 16) < 1e-9, "track solutions reproduce poses");
    for (long i = 0; i < POSES; i += 37) {
        double excess = -1.0;
        check(irb140_ik_reach(TH, T + i * 16, &excess) == IRBF_OK && excess == 0.0,
              "reachable pose: zero excess");
        check_called("irb140_ik_reach", 1);
    }
    free(q);
    free(T);
    free(sols);
    free(status);
    free(Tk);
    free(near);
    free(branch);
}

/* Single-pose entry points: unreachable, wrist-singular, NaN / inf, NULL seed. */
static void single_poses(unsigned* seed)
{
    double* q = joint_rows(1, seed);
    double* T = poses_of(q, 1);
    double* sols = check_fill(S * N, -7.0);
    int* status = check_ints(S, -7);
    double* one = check_fill(N, -7.0);
    int* branch = check_ints(1, -7);
    double* excess = check_fill(1, -1.0);
    check(irb140_ik(TH, T, q, sols, status) == IRBF_OK, "ik with a seed");
    check(irb140_ik(TH, T, NULL, sols, status) == IRBF_OK, "ik without a seed");
    check(irb140_ik_nearest(TH, T, NULL, one, branch) == IRBF_ERR_INPUT, "nearest needs a seed");
    check_called("irb140_ik", 1);
    check_called("irb140_ik", 1);
    check_called("irb140_ik_nearest", 1);
    for (int i = 0; i < 16; ++i) {  /* a non-finite entry anywhere is refused */
        double saved = T[i];
        T[i] = i % 2 ? NAN : -INFINITY;
        double* fresh = check_fill(S * N, -7.0);
        check(irb140_ik(TH, T, NULL, fresh, status) == IRBF_ERR_INPUT, "NaN pose refused");
        check(fresh[0] == -7.0 && fresh[S * N - 1] == -7.0, "outputs untouched");
        check(irb140_ik_nearest(TH, T, q, one, branch) == IRBF_ERR_INPUT, "NaN pose, nearest");
        check(irb140_ik_reach(TH, T, excess) == IRBF_ERR_INPUT, "NaN pose, reach");
        check_called("irb140_ik", 1);
        check_called("irb140_ik_nearest", 1);
        check_called("irb140_ik_reach", 1);
        T[i] = saved;
        free(fresh);
    }
    q[2] = NAN;
    check(irb140_ik(TH, T, q, sols, status) == IRBF_ERR_INPUT, "NaN seed refused");
    check_called("irb140_ik", 1);
    /* Far away: every branch UNREACHABLE with NaN joints; nearest says NONE. */
    T[3] = 5.0;
    check(irb140_ik(TH, T, NULL, sols, status) == IRBF_OK, "unreachable pose");
    for (int k = 0; k < S; ++k)
        check((status[k] & 3) == IRB140_IK_UNREACHABLE && isnan(sols[k * N]), "unreachable");
    q[2] = 0.0;
    check(irb140_ik_nearest(TH, T, q, one, branch) == IRB140_IK_NONE && *branch == -1
          && isnan(one[0]) && isnan(one[N - 1]), "nearest: no solution");
    check(irb140_ik_reach(TH, T, excess) == IRBF_OK && *excess > 4.0, "reach excess");
    check_called("irb140_ik", 1);
    check_called("irb140_ik_nearest", 1);
    check_called("irb140_ik_reach", 1);
    /* q5 = 0: the wrist singularity (flagged; q4 from the seed). */
    double* qs = check_fill(N, 0.3);
    qs[4] = 0.0;
    double* Ts = poses_of(qs, 1);
    check(irb140_ik(TH, Ts, qs, sols, status) == IRBF_OK, "wrist-singular pose");
    int flagged = 0;
    for (int k = 0; k < S; ++k) flagged += (status[k] & IRB140_IK_WRIST_SINGULAR) != 0;
    check(flagged > 0, "wrist singularity flagged");
    check(irb140_ik_nearest(TH, Ts, qs, one, branch) == IRBF_OK && fabs(one[3] - 0.3) < 1e-9,
          "singular wrist keeps q4 from the seed");
    check_called("irb140_ik", 1);
    check_called("irb140_ik_nearest", 1);
    free(q);
    free(T);
    free(sols);
    free(status);
    free(one);
    free(branch);
    free(excess);
    free(qs);
    free(Ts);
}

/* Finite but arbitrary matrices (not rotations) and huge or tiny entries: any status, but
 * no out-of-bounds access or undefined behaviour (UBSan: no float-to-int overflow). */
static void garbage(unsigned* seed)
{
    static const double SCALE[6] = {1.0, 1e-300, 1e154, 1e300, 1.7e308, 4.9e-324};
    for (int s = 0; s < 6; ++s) {
        double* T = check_doubles(40 * 16, SCALE[s], seed);
        double* sd = check_doubles(40 * N, SCALE[s], seed);
        double* sols = check_fill(40 * S * N, 0.0);
        int* status = check_ints(40 * S, 0);
        double* near = check_fill(40 * N, 0.0);
        int* branch = check_ints(40, 0);
        check(irb140_ik_batch(40, TH, T, sd, sols, status) == 0, "garbage poses are finite");
        check(irb140_ik_batch(40, TH, T, NULL, sols, status) == 0, "garbage, NULL seed");
        irb140_ik_nearest_batch(40, TH, T, sd, near, branch);
        irb140_ik_track(40, TH, T, sd, near, branch);
        for (long i = 0; i < 40; ++i) {
            double excess;
            irb140_ik_reach(TH, T + 16 * i, &excess);
            check(branch[i] >= -1 && branch[i] < S, "branch in -1..7");
        }
        for (long i = 0; i < 40 * S; ++i) check(status[i] >= 0 && status[i] < 16, "status");
        check_called("irb140_ik_batch", 40);
        check_called("irb140_ik_batch", 40);
        check_called("irb140_ik_nearest_batch", 40);
        check_called("irb140_ik_track", 40);
        for (int i = 0; i < 40; ++i) check_called("irb140_ik_reach", 1);
        free(T);
        free(sd);
        free(sols);
        free(status);
        free(near);
        free(branch);
    }
}

/* Every solution: count (kmax 0, q NULL), then an exact-size buffer; too small: MORE. */
static void every_solution(unsigned* seed)
{
    const long rows = 40;
    double* q = joint_rows(rows, seed);
    double* T = poses_of(q, rows);
    int* counts = check_ints(rows, -7);
    double* Tk = check_fill(16, 0.0);
    check(irb140_ik_all_batch(rows, TH, T, q, 0, NULL, counts) == 0, "count only");
    check_called("irb140_ik_all_batch", rows);
    int kmax = 0;
    for (long i = 0; i < rows; ++i) kmax = counts[i] > kmax ? counts[i] : kmax;
    check(kmax >= 8 && kmax <= IRB140_IK_ALL_MAX, "solution counts");
    double* all = check_fill(rows * kmax * N, -7.0);
    check(irb140_ik_all_batch(rows, TH, T, q, kmax, all, counts) == 0, "all_batch");
    check_called("irb140_ik_all_batch", rows);
    for (long i = 0; i < rows; ++i) {
        for (int k = 0; k < kmax; ++k) {
            const double* x = all + (i * kmax + k) * N;
            if (k >= counts[i]) {
                check(isnan(x[0]) && isnan(x[N - 1]), "padding rows are NaN");
                continue;
            }
            check(irb140_fk(irb140_theta0, x, Tk) == IRBF_OK
                  && pose_distance(Tk, T + 16 * i) < 1e-9,
                  "every solution reproduces the pose");
        }
    }
    int count = -1;
    double* small = check_fill(2 * N, -7.0);
    check(irb140_ik_all(TH, T, NULL, 2, small, &count) == IRB140_IK_MORE && count > 2
          && isnan(small[0]) && isnan(small[2 * N - 1]), "kmax too small: MORE, NaN");
    check(irb140_ik_all(TH, T, NULL, 2, NULL, &count) == IRBF_ERR_INPUT, "q NULL, kmax 2");
    check(irb140_ik_all(TH, T, NULL, -1, small, &count) == IRBF_ERR_INPUT, "kmax < 0");
    T[3] = NAN;
    check(irb140_ik_all_batch(rows, TH, T, NULL, 0, NULL, counts) == 1, "NaN row 0");
    check_called("irb140_ik_all_batch", rows);
    check_called("irb140_ik_all", 1);
    check_called("irb140_ik_all", 1);
    check_called("irb140_ik_all", 1);
    check_called("irb140_ik_all_batch", rows);
    free(q);
    free(T);
    free(counts);
    free(Tk);
    free(all);
    free(small);
}

/* Batches: empty with NULL buffers; a NaN row is reported as row + 1, rows after it left. */
static void batch_edges(unsigned* seed)
{
    check(irb140_ik_batch(0, TH, NULL, NULL, NULL, NULL) == 0, "empty ik_batch");
    check(irb140_ik_nearest_batch(0, TH, NULL, NULL, NULL, NULL) == 0, "empty nearest_batch");
    check(irb140_ik_track(0, TH, NULL, NULL, NULL, NULL) == 0, "empty track");
    check_called("irb140_ik_batch", 0);
    check_called("irb140_ik_nearest_batch", 0);
    check_called("irb140_ik_track", 0);
    const long rows = 20;
    double* q = joint_rows(rows, seed);
    double* T = poses_of(q, rows);
    double* sols = check_fill(rows * S * N, -7.0);
    int* status = check_ints(rows * S, -7);
    double* near = check_fill(rows * N, -7.0);
    int* branch = check_ints(rows, -7);
    T[11 * 16 + 5] = NAN;
    check(irb140_ik_batch(rows, TH, T, q, sols, status) == 12, "NaN pose row 11");
    check(sols[12 * S * N] == -7.0 && status[rows * S - 1] == -7, "later rows untouched");
    check(irb140_ik_nearest_batch(rows, TH, T, q, near, branch) == 12, "nearest: NaN row 11");
    check(near[12 * N] == -7.0 && branch[rows - 1] == -7, "later rows untouched");
    check(irb140_ik_track(rows, TH, T, q, near, branch) == 12, "track: NaN row 11");
    check(irb140_ik_track(rows, TH, T, NULL, near, branch) == 1, "track without a seed");
    T[11 * 16 + 5] = 0.0;
    q[(rows - 1) * N] = INFINITY;
    check(irb140_ik_batch(rows - 1, TH, T, q, sols, status) == 0, "seed row past count unread");
    check_called("irb140_ik_batch", rows);
    check_called("irb140_ik_batch", rows - 1);
    check_called("irb140_ik_nearest_batch", rows);
    check_called("irb140_ik_track", rows);
    check_called("irb140_ik_track", rows);
    free(q);
    free(T);
    free(sols);
    free(status);
    free(near);
    free(branch);
}

int main(void)
{
    unsigned seed = 2024u;
    TH = tool_theta(N, irb140_fk_all);
    check_context("round trips");
    round_trips(&seed);
    check_context("single poses");
    single_poses(&seed);
    check_context("garbage matrices");
    garbage(&seed);
    check_context("batch edges");
    batch_edges(&seed);
    check_context("every solution");
    every_solution(&seed);
    free(TH);
    return check_report("ik_driver");
}
