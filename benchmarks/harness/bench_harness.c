/* bench_harness.c: C-loop timing of generated kernels, for `irb140-bench`.
 *
 * Compiled at run time into a small shared library and loaded with cffi (ABI mode). Kernels
 * are reached through a robot's irbf_model table, so the code being timed is exactly the one
 * in the Python extension (or in a standalone build of the generated C, when linked in).
 * Each timing call runs `calls` kernel calls cycling over `count` varied states and returns
 * nanoseconds per call (CLOCK_MONOTONIC); one output entry is summed into *checksum so that
 * every call has an observable effect. Status codes are checked: a failing call returns -1.
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <string.h>
#include <time.h>

#include "irbf_model.h"

/* Kernel ids; Python reads them by name (irbf_bench_kernel_name), so c_loop.py retypes none
 * and checks that every kernel of codegen/spec.py has one. */
enum {
    K_FK, K_FK_ALL, K_JACOBIAN, K_JDOT_QDOT, K_RNEA, K_MASS, K_CORIOLIS, K_GRAVITY, K_NLE,
    K_FD, K_REGRESSOR, K_REGRESSOR_BASE, K_RNEA_DERIV, K_FD_DERIV, K_TERMS, K_COUNT
};

static const char* const NAMES[K_COUNT] = {
    [K_FK] = "fk", [K_FK_ALL] = "fk_all", [K_JACOBIAN] = "jacobian",
    [K_JDOT_QDOT] = "jdot_qdot", [K_RNEA] = "rnea", [K_MASS] = "mass_matrix",
    [K_CORIOLIS] = "coriolis", [K_GRAVITY] = "gravity", [K_NLE] = "nle",
    [K_FD] = "forward_dynamics", [K_REGRESSOR] = "regressor",
    [K_REGRESSOR_BASE] = "regressor_base",
    [K_RNEA_DERIV] = "rnea_derivatives", [K_FD_DERIV] = "forward_dynamics_derivatives",
    [K_TERMS] = "terms",
};

int irbf_bench_kernel_count(void) { return K_COUNT; }

/* Name of kernel id k (the names of codegen/spec.py, plus "terms"); "" when out of range. */
const char* irbf_bench_kernel_name(int k)
{
    return (k >= 0 && k < K_COUNT && NAMES[k]) ? NAMES[k] : "";
}

#define SCRATCH (IRBF_MAX_DOF * IRBF_MAX_DOF * 13 + 256)

static double now_ns(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec * 1e9 + (double)t.tv_nsec;
}

/* Kernels run on the description's own model vector (theta0), read at run time. */
static int call_kernel(const irbf_model* m, int k, const double* s, double* out)
{
    const int n = m->n;
    const double *q = s, *qd = s + n, *x = s + 2 * n, *th = m->theta0;
    switch (k) {
    case K_FK: return m->fk(th, q, out);
    case K_FK_ALL: return m->fk_all(th, q, out);
    case K_JACOBIAN: return m->jacobian(th, q, out);
    case K_JDOT_QDOT: return m->jdot_qdot(th, q, qd, out);
    case K_RNEA: return m->rnea(th, q, qd, x, out);
    case K_MASS: return m->mass_matrix(th, q, out);
    case K_CORIOLIS: return m->coriolis(th, q, qd, out);
    case K_GRAVITY: return m->gravity(th, q, out);
    case K_NLE: return m->nle(th, q, qd, out);
    case K_FD: return m->forward_dynamics(th, q, qd, x, out);
    case K_REGRESSOR: return m->regressor(th, q, qd, x, out);
    case K_REGRESSOR_BASE: return m->regressor_base(th, q, qd, x, out);
    case K_RNEA_DERIV: return m->rnea_derivatives(th, q, qd, x, out);
    case K_FD_DERIV: return m->forward_dynamics_derivatives(th, q, qd, x, out);
    case K_TERMS: /* what the naive path evaluates: M, C qd + G, and G */
        return m->mass_matrix(th, q, out) | m->nle(th, q, qd, out + n * n)
               | m->gravity(th, q, out + n * n + n);
    default: return -1;
    }
}

/* Time `calls` calls of kernel k; states holds `count` rows of 3n doubles (q, qd, qdd|tau). */
double irbf_bench_kernel(const void* model, int k, const double* states, long count,
                         long calls, double* checksum)
{
    const irbf_model* m = (const irbf_model*)model;
    double out[SCRATCH];
    double acc = 0.0;
    const long stride = 3L * m->n;
    if (k < 0 || k >= K_COUNT || count <= 0 || calls <= 0) return -1.0;
    memset(out, 0, sizeof out);
    const double t0 = now_ns();
    for (long i = 0, r = 0; i < calls; ++i) {
        if (call_kernel(m, k, states + r * stride, out) != IRBF_OK) return -1.0;
        acc += out[0];
        if (++r == count) r = 0;
    }
    const double t1 = now_ns();
    *checksum += acc;
    return (t1 - t0) / (double)calls;
}

/* A kernel's batch entry point, `<prefix>_<kernel>_batch(count, theta, in..., out)` with
 * nin (1-3) state inputs: `reps` calls on the same `rows` rows (inputs ins[0..nin), each
 * rows x its row size, contiguous; out big enough for rows outputs). Returns ns per row, or
 * -1 if a call reported a failed row; out[0] of every call is summed into *checksum. */
typedef long (*batch1_fn)(long, const double*, const double*, double*);
typedef long (*batch2_fn)(long, const double*, const double*, const double*, double*);
typedef long (*batch3_fn)(long, const double*, const double*, const double*, const double*,
                          double*);

double irbf_bench_batch(const void* fn, int nin, const double* theta, const double* in0,
                        const double* in1, const double* in2, double* out, long rows,
                        long reps, double* checksum)
{
    double acc = 0.0;
    if (nin < 1 || nin > 3 || rows <= 0 || reps <= 0) return -1.0;
    const double t0 = now_ns();
    for (long r = 0; r < reps; ++r) {
        long rc;
        if (nin == 1) rc = ((batch1_fn)fn)(rows, theta, in0, out);
        else if (nin == 2) rc = ((batch2_fn)fn)(rows, theta, in0, in1, out);
        else rc = ((batch3_fn)fn)(rows, theta, in0, in1, in2, out);
        if (rc != 0) return -1.0;
        acc += out[0];
    }
    const double t1 = now_ns();
    *checksum += acc;
    return (t1 - t0) / ((double)reps * (double)rows);
}

/* Closed-form IK, when the robot has one:
 * int ik(const double* theta, const double* T, <up to 3 pointers>).
 * theta is the run-time model vector (the IK reads its tool); every argument after the pose
 * gets its own zeroed scratch buffer; nptr is their number.
 * The return value (a status or a solution count) is summed into *checksum. */
typedef int (*ik1_fn)(const double*, const double*, void*);
typedef int (*ik2_fn)(const double*, const double*, void*, void*);
typedef int (*ik3_fn)(const double*, const double*, void*, void*, void*);

double irbf_bench_ik(const void* fn, int nptr, const double* theta, const double* poses,
                     long count, long calls, double* checksum)
{
    static double b1[4096], b2[4096], b3[4096];
    long acc = 0;
    if (nptr < 1 || nptr > 3 || count <= 0 || calls <= 0) return -1.0;
    const double t0 = now_ns();
    for (long i = 0, r = 0; i < calls; ++i) {
        const double* T = poses + 16 * r;
        int rc;
        if (nptr == 1) rc = ((ik1_fn)fn)(theta, T, b1);
        else if (nptr == 2) rc = ((ik2_fn)fn)(theta, T, b1, b2);
        else rc = ((ik3_fn)fn)(theta, T, b1, b2, b3);
        acc += rc;
        if (++r == count) r = 0;
    }
    const double t1 = now_ns();
    *checksum += (double)acc + b1[0];
    return (t1 - t0) / (double)calls;
}

/* The numerical IK (csrc/ik_numerical.h), one pose per call, each call timed alone so that
 * the caller gets the distribution (the median), not only the mean:
 * fn is irbf_ikn_solve of a robot's extension, called with default options and no rest;
 * seeds (count*n); ns (count) the time of each call; status (count); *checksum gets q[0]s.
 * Returns the total time in ns, or -1 if a call refused its inputs. */
typedef int (*ikn_fn)(const void*, const double*, const double*, const double*, const void*,
                      const double*, const double*, const double*, double*, int*, double*,
                      int*);

double irbf_bench_ikn(const void* fn, const void* model, int n, const double* theta,
                      const double* lower, const double* upper, const double* poses,
                      const double* seeds, long count, double* ns, int* status,
                      double* checksum)
{
    double q[IRBF_MAX_DOF], residual[2];
    int iterations;
    double total = 0.0;
    if (n < 1 || n > IRBF_MAX_DOF || count <= 0) return -1.0;
    for (long i = 0; i < count; ++i) {
        const double t0 = now_ns();
        int rc = ((ikn_fn)fn)(model, theta, lower, upper, NULL, poses + 16 * i, seeds + n * i,
                              NULL, q, status + i, residual, &iterations);
        const double t1 = now_ns();
        if (rc != IRBF_OK) return -1.0;
        ns[i] = t1 - t0;
        total += ns[i];
        *checksum += q[0];
    }
    return total;
}

/* The tracking scenario, the same work as the Python loops in scenario.py:
 * reference q*(t) = q0 + dq * s(t/T), s the rest-to-rest quintic 10τ³ − 15τ⁴ + 6τ⁵;
 * flat feedback held over each step, tau = rnea(q, qd, qdd* − k1 ė − k0 e) (one rnea);
 * RK4 on (q, qd) with tau fixed (four forward_dynamics). Starts at rest at q0.
 * Writes q, qd after `steps` steps (2n doubles) and returns the wall time in ns. */
static void reference(int n, const double* q0, const double* dq, double T, double t,
                      double* q, double* qd, double* qdd)
{
    const double u = t / T, u2 = u * u, u3 = u2 * u;
    const double s = u3 * (10.0 - 15.0 * u + 6.0 * u2);
    const double ds = 30.0 * u2 * (1.0 - 2.0 * u + u2) / T;
    const double dds = 60.0 * u * (1.0 - 3.0 * u + 2.0 * u2) / (T * T);
    for (int i = 0; i < n; ++i) {
        q[i] = q0[i] + dq[i] * s;
        qd[i] = dq[i] * ds;
        qdd[i] = dq[i] * dds;
    }
}

double irbf_bench_tracking(const void* model, const double* q0, const double* dq,
                           double duration, long steps, double k1, double k0, double* state)
{
    const irbf_model* m = (const irbf_model*)model;
    const int n = m->n;
    const double dt = duration / (double)steps;
    double q[IRBF_MAX_DOF], v[IRBF_MAX_DOF], r[IRBF_MAX_DOF], rd[IRBF_MAX_DOF];
    double rdd[IRBF_MAX_DOF], cmd[IRBF_MAX_DOF], tau[IRBF_MAX_DOF];
    double kq[4][IRBF_MAX_DOF], kv[4][IRBF_MAX_DOF], qs[IRBF_MAX_DOF], vs[IRBF_MAX_DOF];
    static const double stage[4] = {0.0, 0.5, 0.5, 1.0};
    if (n > IRBF_MAX_DOF || steps <= 0) return -1.0;
    for (int i = 0; i < n; ++i) { q[i] = q0[i]; v[i] = 0.0; }
    const double t0 = now_ns();
    for (long k = 0; k < steps; ++k) {
        reference(n, q0, dq, duration, (double)k * dt, r, rd, rdd);
        for (int i = 0; i < n; ++i) cmd[i] = rdd[i] - k1 * (v[i] - rd[i]) - k0 * (q[i] - r[i]);
        if (m->rnea(m->theta0, q, v, cmd, tau) != IRBF_OK) return -1.0;
        for (int j = 0; j < 4; ++j) {
            for (int i = 0; i < n; ++i) {
                const double h = j ? stage[j] * dt : 0.0;
                qs[i] = q[i] + h * (j ? kq[j - 1][i] : 0.0);
                vs[i] = v[i] + h * (j ? kv[j - 1][i] : 0.0);
                kq[j][i] = vs[i];
            }
            if (m->forward_dynamics(m->theta0, qs, vs, tau, kv[j]) != IRBF_OK) return -1.0;
        }
        for (int i = 0; i < n; ++i) {
            q[i] += dt / 6.0 * (kq[0][i] + 2.0 * kq[1][i] + 2.0 * kq[2][i] + kq[3][i]);
            v[i] += dt / 6.0 * (kv[0][i] + 2.0 * kv[1][i] + 2.0 * kv[2][i] + kv[3][i]);
        }
    }
    const double t1 = now_ns();
    for (int i = 0; i < n; ++i) { state[i] = q[i]; state[n + i] = v[i]; }
    return t1 - t0;
}
