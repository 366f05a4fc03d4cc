/* Memory-safety driver for ANY generated robot, through its irbf_model table (and its IK if
 * it has one), run under ASan+UBSan by tests/codegen/test_sanitize_generated.py on robots
 * the compiler generated for the test (random DH and URDF robots, an OPW-class variant).
 * Compile with -DROBOT_HEADER='"<prefix>.h"' -DPREFIX=<prefix> [-DWITH_IK
 * -DIK_HEADER='"<prefix>_ik.h"']. Exact-size heap
 * buffers sized from model->n; every kernel on random states (checked for consistency:
 * M symmetric, FD(ID(qdd)) = qdd, the last frame of fk_all = fk), NaN refused with outputs
 * untouched, and the simulator (sim.c) run on this robot's n. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "sim.h"
#include ROBOT_HEADER

#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#define FN(suffix) CAT(PREFIX, suffix)

#ifdef WITH_IK
#include IK_HEADER  /* '"<prefix>_ik.h"' */
#endif

#define STATES 200

static int n;

static double rel_gap(double a, double b) { return fabs(a - b) / (1.0 + fabs(a) + fabs(b)); }

static void kernels(const irbf_model* m, unsigned* seed)
{
    const double* th = m->theta0;  /* the description's own model vector */
    double* q = check_doubles(n, 2.0, seed);
    double* qd = check_doubles(n, 2.0, seed);
    double* qdd = check_doubles(n, 2.0, seed);
    double* T = check_fill(16, 0.0);
    double* frames = check_fill((n + 1) * 16, 0.0);
    double* J = check_fill(6 * n, 0.0);
    double* a = check_fill(6, 0.0);
    double* tau = check_fill(n, 0.0);
    double* M = check_fill(n * n, 0.0);
    double* C = check_fill(n * n, 0.0);
    double* g = check_fill(n, 0.0);
    double* h = check_fill(n, 0.0);
    double* back = check_fill(n, 0.0);
    for (int s = 0; s < STATES; ++s) {
        for (int j = 0; j < n; ++j) {
            *seed = *seed * 1103515245u + 12345u;
            q[j] = ((double)(*seed >> 8) / 16777216.0 - 0.5) * 6.0;
            qd[j] = 0.5 * q[(j + 1) % n];
            qdd[j] = -0.7 * q[(j + 2) % n];
        }
        check(m->fk(th, q, T) == IRBF_OK && m->fk_all(th, q, frames) == IRBF_OK, "fk, fk_all");
        check(check_same(T, frames + n * 16, 16), "last frame of fk_all is fk");
        check(m->jacobian(th, q, J) == IRBF_OK && m->jdot_qdot(th, q, qd, a) == IRBF_OK, "J, Jdot qd");
        check(m->mass_matrix(th, q, M) == IRBF_OK && m->coriolis(th, q, qd, C) == IRBF_OK, "M, C");
        check(m->gravity(th, q, g) == IRBF_OK && m->nle(th, q, qd, h) == IRBF_OK, "G, nle");
        for (int i = 0; i < n; ++i)
            for (int j = 0; j < i; ++j) check(M[i * n + j] == M[j * n + i], "M symmetric");
        check(m->rnea(th, q, qd, qdd, tau) == IRBF_OK, "rnea");
        check(m->forward_dynamics(th, q, qd, tau, back) == IRBF_OK, "forward dynamics");
        for (int j = 0; j < n; ++j) check(rel_gap(back[j], qdd[j]) < 1e-8, "FD(ID(qdd))");
        for (int k = 0; k < 10; ++k) check_called("model table", 1);
    }
    double* keep = check_fill(n * n, 0.0);
    memcpy(keep, M, sizeof(double) * (size_t)(n * n));
    for (int j = 0; j < n; ++j) {
        double saved = q[j];
        q[j] = NAN;
        check(m->mass_matrix(th, q, M) == IRBF_ERR_INPUT && check_same(M, keep, n * n), "NaN q");
        check(m->forward_dynamics(th, q, qd, tau, back) == IRBF_ERR_INPUT, "NaN q, FD");
        check(m->fk_all(th, q, frames) == IRBF_ERR_INPUT, "NaN q, fk_all");
        q[j] = saved;
        for (int k = 0; k < 3; ++k) check_called("model table", 1);
    }
    double* all[] = {q, qd, qdd, T, frames, J, a, tau, M, C, g, h, back, keep};
    for (size_t i = 0; i < sizeof all / sizeof all[0]; ++i) free(all[i]);
}

/* Flat control holding a random posture, started on it: the exact model holds it. */
static void simulation(const irbf_model* m, unsigned* seed)
{
    for (int integ = IRBF_INT_RK4; integ <= IRBF_INT_SDIRK3; ++integ) {
        double* breaks = check_fill(2, 0.0);
        double* coef = check_doubles(n, 1.0, seed);
        double* k0 = check_fill(n, 400.0);
        double* k1 = check_fill(n, 40.0);
        breaks[1] = 1.0;
        irbf_traj traj = {n, 1, 1, breaks, coef};
        irbf_controller ctrl;
        memset(&ctrl, 0, sizeof ctrl);
        ctrl.kind = IRBF_CTRL_FLAT;
        ctrl.gravity = 1;
        ctrl.model = m;
        ctrl.k0 = k0;
        ctrl.k1 = k1;
        irbf_sim s;
        memset(&s, 0, sizeof s);
        s.plant = m;
        s.control = &ctrl;
        s.traj = &traj;
        s.integrator = integ;
        s.mode = IRBF_CONTROL_CONTINUOUS;
        s.dt = 1e-3;
        s.substeps = 2;
        s.blowup = 1e6;
        irbf_sim_state* st = malloc(sizeof *st);
        memset(st, 0, sizeof *st);
        memcpy(st->x, coef, sizeof(double) * (size_t)n);
        irbf_sim_seed(st, 1u);
        const long periods = integ == IRBF_INT_SDIRK3 ? 20 : 200;
        double* t = check_fill(periods + 1, 0.0);
        double* qs = check_fill((periods + 1) * n, 0.0);
        double* qref = check_fill((periods + 1) * n, 0.0);
        long written = irbf_sim_run(&s, st, periods, t, qs, NULL, NULL, NULL, qref);
        check(written == periods + 1 && st->status == IRBF_SIM_OK, "run");
        double worst = 0.0;
        for (long i = 0; i < written * n; ++i) worst = fmax(worst, fabs(qs[i] - qref[i]));
        check(worst < 1e-9, "flat control holds the posture");
        check_called("irbf_sim_seed", 1);
        check_called("irbf_sim_run", written);
        free(st);
        free(breaks);
        free(coef);
        free(k0);
        free(k1);
        free(t);
        free(qs);
        free(qref);
    }
}

#ifdef WITH_IK
/* The run-time model vector (exact size 13n + 15) with the tool (last joint frame to tool
 * frame, from fk_all at q = 0) in its tool slot, the only part the IK reads. */
static double* tool_theta(const irbf_model* m)
{
    double* q0 = check_fill(n, 0.0);
    double* F = check_fill((n + 1) * 16, 0.0);
    double* th = check_fill(13 * n + 15, 0.0);
    check(m->fk_all(m->theta0, q0, F) == IRBF_OK, "fk_all at q = 0");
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

static void inverse_kinematics(const irbf_model* m, unsigned* seed)
{
    const double* th = m->theta0;
    const long rows = 50;
    double* TH = tool_theta(m);
    double* q = check_doubles(rows * n, 0.8, seed);
    double* T = check_fill(rows * 16, 0.0);
    double* sols = check_fill(rows * 8 * n, 0.0);
    int* status = check_ints(rows * 8, 0);
    double* near = check_fill(rows * n, 0.0);
    int* branch = check_ints(rows, 0);
    double* Tk = check_fill(16, 0.0);
    for (long i = 0; i < rows; ++i) check(m->fk(th, q + i * n, T + i * 16) == IRBF_OK, "fk");
    check(FN(_ik_batch)(rows, TH, T, NULL, sols, status) == 0, "ik_batch");
    long valid = 0;
    for (long i = 0; i < rows * 8; ++i) {
        if (status[i] & 3) continue;
        ++valid;
        m->fk(th, sols + i * n, Tk);
        double d = 0.0;
        for (int k = 0; k < 16; ++k) d = fmax(d, fabs(Tk[k] - T[(i / 8) * 16 + k]));
        check(d < 1e-9, "FK(IK(T)) == T");
    }
    check(valid >= rows, "a valid solution per pose");
    check(FN(_ik_nearest_batch)(rows, TH, T, q, near, branch) == 0, "nearest_batch");
    check(FN(_ik_track)(rows, TH, T, q, near, branch) == 0, "track");
    check(FN(_ik_batch)(0, TH, NULL, NULL, NULL, NULL) == 0, "empty");
    T[16 * 30 + 7] = NAN;
    check(FN(_ik_batch)(rows, TH, T, q, sols, status) == 31, "NaN row 30");
    check(FN(_ik_nearest_batch)(rows, TH, T, q, near, branch) == 31, "NaN row 30, nearest");
    check_called("ik_batch", rows);
    check_called("ik_nearest_batch", rows);
    check_called("ik_track", rows);
    check_called("ik_batch", 0);
    check_called("ik_batch", rows);
    check_called("ik_nearest_batch", rows);
    /* Every solution: count, then an exact-size buffer; each reproduces its pose. */
    T[16 * 30 + 7] = 0.0;
    for (long i = 0; i < rows; ++i) check(m->fk(th, q + i * n, T + i * 16) == IRBF_OK, "fk");
    int* counts = check_ints(rows, -7);
    check(FN(_ik_all_batch)(rows, TH, T, q, 0, NULL, counts) == 0, "all: count only");
    int kmax = 0;
    for (long i = 0; i < rows; ++i) kmax = counts[i] > kmax ? counts[i] : kmax;
    double* all = check_fill(rows * kmax * n, -7.0);
    check(FN(_ik_all_batch)(rows, TH, T, q, kmax, all, counts) == 0, "all_batch");
    for (long i = 0; i < rows; ++i) {
        check(counts[i] >= 1, "a solution per pose");
        for (int k = 0; k < counts[i]; ++k) {
            m->fk(th, all + (i * kmax + k) * n, Tk);
            double d = 0.0;
            for (int j = 0; j < 16; ++j) d = fmax(d, fabs(Tk[j] - T[i * 16 + j]));
            check(d < 1e-9, "FK(every solution) == T");
        }
    }
    check_called("ik_all_batch", rows);
    check_called("ik_all_batch", rows);
    free(counts);
    free(all);
    free(TH);
    free(q);
    free(T);
    free(sols);
    free(status);
    free(near);
    free(branch);
    free(Tk);
}
#endif

int main(void)
{
    unsigned seed = 99u;
    const irbf_model* m = FN(_model)();
    n = m->n;
    check(n >= 1 && n <= IRBF_MAX_DOF, "model size");
    check_context("kernels");
    kernels(m, &seed);
    check_context("simulation");
    simulation(m, &seed);
#ifdef WITH_IK
    check_context("inverse kinematics");
    inverse_kinematics(m, &seed);
#endif
    return check_report(m->name);
}
