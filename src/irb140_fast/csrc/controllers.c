/* controllers.c: joint-space and task-space control laws (see sim.h). */
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "linalg.h"
#include "sim_internal.h"

static double gain(const double* k, int j) { return k ? k[j] : 0.0; }

/* tau -= G(q): the kernels return full dynamics; dropping G is the paper's "without gravity". */
static int drop_gravity(const irbf_model* m, const double* th, const double* q, double* tau)
{
    double g[IRBF_MAX_DOF];
    int rc = m->gravity(th, q, g);
    for (int j = 0; j < m->n; ++j) tau[j] -= g[j];
    return rc;
}

void irbfi_flat_acceleration(const irbf_controller* c, const double* q, const double* qd,
                             const double* z, const double* qr, const double* qdr,
                             const double* qddr, double* v)
{
    for (int j = 0; j < c->model->n; ++j)
        v[j] = qddr[j] - gain(c->k1, j) * (qd[j] - qdr[j]) - gain(c->k0, j) * (q[j] - qr[j])
             - gain(c->ki, j) * z[j];
}

int irbf_control(const irbf_controller* c, const double* q, const double* qd, const double* z,
                 const double* qr, const double* qdr, const double* qddr, double* tau)
{
    if (!c || !c->model || c->model->n < 1 || c->model->n > IRBF_MAX_DOF) return IRBF_ERR_INPUT;
    const irbf_model* m = c->model;
    const double* th = irbfi_theta(m, c->theta);
    const int n = m->n;
    double v[IRBF_MAX_DOF];
    int rc = IRBF_OK;
    switch (c->kind) {
    case IRBF_CTRL_ZERO:
        for (int j = 0; j < n; ++j) tau[j] = 0.0;
        return IRBF_OK;
    case IRBF_CTRL_GRAVITY:
        return m->gravity(th, q, tau);
    case IRBF_CTRL_FEEDFORWARD:
        rc = m->rnea(th, qr, qdr, qddr, tau);
        if (rc == IRBF_OK && !c->gravity) rc = drop_gravity(m, th, qr, tau);
        return rc;
    case IRBF_CTRL_FLAT:
        /* Exact linearisation: with the exact model the error obeys
         * e'' + k1 e' + k0 e + ki z = 0; one RNEA gives M v + C qd + G. */
        irbfi_flat_acceleration(c, q, qd, z, qr, qdr, qddr, v);
        rc = m->rnea(th, q, qd, v, tau);
        if (rc == IRBF_OK && !c->gravity) rc = drop_gravity(m, th, q, tau);
        return rc;
    case IRBF_CTRL_PD:
        if (c->gravity) {
            rc = m->gravity(th, q, tau);
            if (rc != IRBF_OK) return rc;
        } else {
            for (int j = 0; j < n; ++j) tau[j] = 0.0;
        }
        for (int j = 0; j < n; ++j)
            tau[j] -= gain(c->k0, j) * (q[j] - qr[j]) + gain(c->k1, j) * (qd[j] - qdr[j])
                    + gain(c->ki, j) * z[j];
        return IRBF_OK;
    default:
        return IRBF_ERR_INPUT;
    }
}

int irbfi_lqr_valid(const irbf_controller* c)
{
    return c && c->kind == IRBF_CTRL_LQR && c->model && c->gains && c->gain_count >= 1
        && c->gain_period > 0.0 && isfinite(c->gain_period) && isfinite(c->gain_t0);
}

const double* irbfi_lqr_gain(const irbf_controller* c, double t)
{
    const int n = c->model->n;
    double k = floor((t - c->gain_t0) / c->gain_period + 1e-6);  /* sample times round off */
    long row = k < 0.0 ? 0 : k >= (double)c->gain_count ? c->gain_count - 1 : (long)k;
    return c->gains + (size_t)row * (size_t)(2 * n * n);
}

int irbf_lqr_control(const irbf_controller* c, double t, const double* q, const double* qd,
                     const double* qr, const double* qdr, const double* qddr, double* tau)
{
    if (!irbfi_lqr_valid(c) || c->model->n < 1 || c->model->n > IRBF_MAX_DOF || !isfinite(t)
        || !q || !qd || !qr || !qdr || !qddr || !tau)
        return IRBF_ERR_INPUT;
    const irbf_model* m = c->model;
    const double* th = irbfi_theta(m, c->theta);
    const int n = m->n;
    int rc = m->rnea(th, qr, qdr, qddr, tau);
    if (rc == IRBF_OK && !c->gravity) rc = drop_gravity(m, th, qr, tau);
    if (rc != IRBF_OK) return rc;
    const double* K = irbfi_lqr_gain(c, t);
    for (int i = 0; i < n; ++i) {
        double u = 0.0;
        for (int j = 0; j < n; ++j)
            u += K[i * 2 * n + j] * (q[j] - qr[j]) + K[i * 2 * n + n + j] * (qd[j] - qdr[j]);
        tau[i] -= u;
    }
    return IRBF_OK;
}

/* Tool error e = x - x* (6) from the measured pose T and the reference pose Td (row-major). */
static void tool_error(const double* T, const double* Td, double* e)
{
    double RRd[9];  /* R Rd^T */
    for (int i = 0; i < 3; ++i) {
        e[i] = T[i * 4 + 3] - Td[i * 4 + 3];
        for (int j = 0; j < 3; ++j)
            RRd[i * 3 + j] = T[i * 4] * Td[j * 4] + T[i * 4 + 1] * Td[j * 4 + 1]
                           + T[i * 4 + 2] * Td[j * 4 + 2];
    }
    irbfi_log_so3(RRd, e + 3);
}

/* 1-norm condition number of the 6 x 6 matrix A from its LU factors (every column of A^-1). */
static double condition_1(const double* A, const double* lu, const int* piv)
{
    double norm_a = 0.0, norm_inv = 0.0;
    for (int j = 0; j < 6; ++j) {
        double col = 0.0, x[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
        for (int i = 0; i < 6; ++i) col += fabs(A[i * 6 + j]);
        if (col > norm_a) norm_a = col;
        x[j] = 1.0;
        irbfi_lu_solve(lu, piv, 6, x);
        col = 0.0;
        for (int i = 0; i < 6; ++i) col += fabs(x[i]);
        if (!(col <= norm_inv)) norm_inv = col;  /* NaN propagates as worst */
    }
    return norm_a * norm_inv;
}

#define TASK_MAX_CONDITION 1e8

/* The task acceleration; check: estimate cond_1(J) and refuse it above the limit. */
static int task_acceleration(const irbf_controller* c, double t, const double* q,
                             const double* qd, const double* z, double* v, double* e,
                             double* condition, int check)
{
    if (!c || c->kind != IRBF_CTRL_TASK || !c->model || c->model->n != 6 || !q || !qd || !v)
        return IRBF_ERR_INPUT;
    const irbf_model* m = c->model;
    const double* th = irbfi_theta(m, c->theta);
    double Td[16], xd[6], ad[6], T[16], J[36], lu[36], jdqd[6], err[6], rhs[6];
    int piv[6];
    int rc = irbf_task_path_eval(c->path, t, Td, xd, ad);
    if (rc == IRBF_OK) rc = m->fk(th, q, T);
    if (rc == IRBF_OK) rc = m->jacobian(th, q, J);
    if (rc == IRBF_OK) rc = m->jdot_qdot(th, q, qd, jdqd);
    if (rc != IRBF_OK) return rc;
    tool_error(T, Td, err);
    if (e) memcpy(e, err, sizeof err);
    for (int i = 0; i < 6; ++i) {
        double xdot = 0.0;  /* J qd: the measured tool twist */
        for (int j = 0; j < 6; ++j) xdot += J[i * 6 + j] * qd[j];
        rhs[i] = ad[i] - gain(c->k1, i) * (xdot - xd[i]) - gain(c->k0, i) * err[i]
               - (z ? gain(c->ki, i) * z[i] : 0.0) - jdqd[i];
    }
    memcpy(lu, J, sizeof J);
    int factored = irbfi_lu_factor(lu, piv, 6);
    if (check) {
        double cond = factored ? condition_1(J, lu, piv) : INFINITY;
        if (condition) *condition = cond;
        double limit = c->max_condition > 0.0 ? c->max_condition : TASK_MAX_CONDITION;
        if (!(cond <= limit)) return IRBF_TASK_SINGULAR;
    } else if (!factored) {
        return IRBF_TASK_SINGULAR;
    }
    irbfi_lu_solve(lu, piv, 6, rhs);
    memcpy(v, rhs, sizeof rhs);
    return IRBF_OK;
}

int irbf_task_acceleration(const irbf_controller* c, double t, const double* q,
                           const double* qd, const double* z, double* v, double* e,
                           double* condition)
{
    return task_acceleration(c, t, q, qd, z, v, e, condition, 1);
}

int irbfi_task_acceleration_unchecked(const irbf_controller* c, double t, const double* q,
                                      const double* qd, const double* z, double* v, double* e)
{
    return task_acceleration(c, t, q, qd, z, v, e, NULL, 0);
}

int irbf_task_control(const irbf_controller* c, double t, const double* q, const double* qd,
                      const double* z, double* tau, double* e)
{
    double v[6];
    if (!tau) return IRBF_ERR_INPUT;
    int rc = irbf_task_acceleration(c, t, q, qd, z, v, e, NULL);
    if (rc != IRBF_OK) return rc;
    const double* th = irbfi_theta(c->model, c->theta);
    rc = c->model->rnea(th, q, qd, v, tau);
    if (rc == IRBF_OK && !c->gravity) rc = drop_gravity(c->model, th, q, tau);
    return rc;
}
