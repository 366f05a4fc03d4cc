/* controller_jacobian.c: the Jacobian of the control laws (see sim_internal.h), the
 * controller's part of the closed-loop Jacobian. The joint-space laws are differentiated
 * analytically through the controller model's own derivative kernels (its theta, not the
 * plant's). The task-space law's joint acceleration v(q, qd, z) and tool error are
 * differentiated by central differences (their chain through fk, the Jacobian, Jdot qd, the
 * SO(3) logarithm and J^-1 is not generated); the RNEA that turns v into a torque is
 * chained analytically. */
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "sim_internal.h"

static double gain(const double* k, int j) { return k ? k[j] : 0.0; }

/* dtau (n x 3n) += sign * dG/dq in its q columns: the gravity torque's derivative is the
 * q-derivative of the RNEA at rest (friction at rest does not depend on q). */
static int add_gravity_jacobian(const irbf_model* m, const double* th, const double* q,
                                double sign, double* dtau)
{
    const int n = m->n, w = 3 * n;
    double zero[IRBF_MAX_DOF] = {0.0}, D[2 * IRBF_MAX_DOF * IRBF_MAX_DOF];
    int rc = m->rnea_derivatives(th, q, zero, zero, D);
    if (rc != IRBF_OK) return rc;
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) dtau[i * w + j] += sign * D[i * n + j];
    return IRBF_OK;
}

/* dtau = [dtau/dq + M dv/dq, dtau/dqd + M dv/dqd, M dv/dz] for tau = rnea(q, qd, v(x)):
 * D the RNEA derivatives at (q, qd, v), M the mass matrix, dv (n x 3n). */
static void chain_rnea(int n, const double* D, const double* M, const double* dv,
                       double* dtau)
{
    const int w = 3 * n;
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < w; ++j) {
            double acc = j < n ? D[i * n + j] : j < 2 * n ? D[n * n + i * n + j - n] : 0.0;
            for (int k = 0; k < n; ++k) acc += M[i * n + k] * dv[k * w + j];
            dtau[i * w + j] = acc;
        }
}

/* FLAT: v = qdd* - k1 (qd - qd*) - k0 (q - q*) - ki z, so dv/dx = [-k0, -k1, -ki] (diagonal). */
static int flat_jacobian(const irbf_controller* c, const double* th, const double* q,
                         const double* qd, const double* z, const double* qr,
                         const double* qdr, const double* qddr, double* dtau)
{
    const irbf_model* m = c->model;
    const int n = m->n, w = 3 * n;
    double v[IRBF_MAX_DOF], D[2 * IRBF_MAX_DOF * IRBF_MAX_DOF], M[IRBF_MAX_DOF * IRBF_MAX_DOF];
    double dv[3 * IRBF_MAX_DOF * IRBF_MAX_DOF];
    for (int j = 0; j < n; ++j)
        v[j] = qddr[j] - gain(c->k1, j) * (qd[j] - qdr[j]) - gain(c->k0, j) * (q[j] - qr[j])
             - gain(c->ki, j) * z[j];
    memset(dv, 0, (size_t)(n * w) * sizeof(double));
    for (int j = 0; j < n; ++j) {
        dv[j * w + j] = -gain(c->k0, j);
        dv[j * w + n + j] = -gain(c->k1, j);
        dv[j * w + 2 * n + j] = -gain(c->ki, j);
    }
    int rc = m->rnea_derivatives(th, q, qd, v, D);
    if (rc == IRBF_OK) rc = m->mass_matrix(th, q, M);
    if (rc != IRBF_OK) return rc;
    chain_rnea(n, D, M, dv, dtau);
    return c->gravity ? IRBF_OK : add_gravity_jacobian(m, th, q, -1.0, dtau);
}

/* TASK: v and the tool error by central differences over (q, qd) (step eps^(1/3) max(1, |x|):
 * ~1e-10 relative), forward differences over z (v is affine in z, the error independent of
 * it; none without integral gains), the RNEA chained analytically. The perturbed points skip
 * the condition estimate: the point itself passed it. */
static int task_jacobian(const irbf_controller* c, double t, const double* q,
                         const double* qd, const double* z, double* tau, double* dtau,
                         double* de)
{
    const int n = 6, w = 18;
    const double* th = irbfi_theta(c->model, c->theta);
    double v[6], e[6], vp[6], ep[6], vm[6], em[6], x[18], dv[6 * 18], D[72], M[36];
    int rc = irbf_task_acceleration(c, t, q, qd, z, v, e, NULL);
    if (rc != IRBF_OK) return rc;
    memcpy(x, q, sizeof v);
    memcpy(x + n, qd, sizeof v);
    memcpy(x + 2 * n, z, sizeof v);
    int integral = 0;  /* v depends on z only through ki */
    for (int i = 0; i < n; ++i) integral |= gain(c->ki, i) != 0.0;
    memset(dv, 0, sizeof dv);  /* de: zeroed by the caller */
    for (int j = 0; j < (integral ? w : 2 * n); ++j) {
        const int central = j < 2 * n;
        const double xj = x[j];
        const double delta = (central ? 6.0554544523933395e-06 : 1.4901161193847656e-08)
                           * (fabs(xj) > 1.0 ? fabs(xj) : 1.0);
        x[j] = xj + delta;
        rc = irbfi_task_acceleration_unchecked(c, t, x, x + n, x + 2 * n, vp, ep);
        x[j] = xj - delta;
        if (rc == IRBF_OK && central)
            rc = irbfi_task_acceleration_unchecked(c, t, x, x + n, x + 2 * n, vm, em);
        x[j] = xj;
        if (rc != IRBF_OK) return rc;
        for (int i = 0; i < n; ++i) {
            dv[i * w + j] = central ? (vp[i] - vm[i]) / (2.0 * delta) : (vp[i] - v[i]) / delta;
            de[i * w + j] = central ? (ep[i] - em[i]) / (2.0 * delta) : 0.0;
        }
    }
    rc = c->model->rnea(th, q, qd, v, tau);
    if (rc == IRBF_OK) rc = c->model->rnea_derivatives(th, q, qd, v, D);
    if (rc == IRBF_OK) rc = c->model->mass_matrix(th, q, M);
    if (rc != IRBF_OK) return rc;
    chain_rnea(n, D, M, dv, dtau);
    if (c->gravity) return IRBF_OK;
    double g[6];
    rc = c->model->gravity(th, q, g);
    for (int i = 0; i < n; ++i) tau[i] -= g[i];
    return rc == IRBF_OK ? add_gravity_jacobian(c->model, th, q, -1.0, dtau) : rc;
}

int irbfi_control_jacobian(const irbf_controller* c, double t, const double* q,
                           const double* qd, const double* z, const double* qr,
                           const double* qdr, const double* qddr, double* tau, double* dtau,
                           double* de)
{
    if (!c || !c->model || c->model->n < 1 || c->model->n > IRBF_MAX_DOF) return IRBF_ERR_INPUT;
    const irbf_model* m = c->model;
    const double* th = irbfi_theta(m, c->theta);
    const int n = m->n, w = 3 * n;
    memset(dtau, 0, (size_t)(n * w) * sizeof(double));
    memset(de, 0, (size_t)(n * w) * sizeof(double));
    if (c->kind == IRBF_CTRL_TASK) return task_jacobian(c, t, q, qd, z, tau, dtau, de);
    for (int j = 0; j < n; ++j) de[j * w + j] = 1.0;  /* e = q - q* */
    if (c->kind == IRBF_CTRL_LQR) {  /* tau = tau* - K_k dx */
        int rc = irbf_lqr_control(c, t, q, qd, qr, qdr, qddr, tau);
        if (rc != IRBF_OK) return rc;
        const double* K = irbfi_lqr_gain(c, t);
        for (int i = 0; i < n; ++i)
            for (int j = 0; j < 2 * n; ++j) dtau[i * w + j] = -K[i * 2 * n + j];
        return IRBF_OK;
    }
    int rc = irbf_control(c, q, qd, z, qr, qdr, qddr, tau);
    if (rc != IRBF_OK) return rc;
    switch (c->kind) {
    case IRBF_CTRL_ZERO:
    case IRBF_CTRL_FEEDFORWARD:  /* the reference only: no dependence on the state */
        return IRBF_OK;
    case IRBF_CTRL_GRAVITY:
        return add_gravity_jacobian(m, th, q, 1.0, dtau);
    case IRBF_CTRL_FLAT:
        return flat_jacobian(c, th, q, qd, z, qr, qdr, qddr, dtau);
    case IRBF_CTRL_PD:
        for (int j = 0; j < n; ++j) {
            dtau[j * w + j] = -gain(c->k0, j);
            dtau[j * w + n + j] = -gain(c->k1, j);
            dtau[j * w + 2 * n + j] = -gain(c->ki, j);
        }
        return c->gravity ? add_gravity_jacobian(m, th, q, 1.0, dtau) : IRBF_OK;
    default:
        return IRBF_ERR_INPUT;
    }
}
