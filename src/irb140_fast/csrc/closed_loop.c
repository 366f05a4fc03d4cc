/* closed_loop.c: the closed-loop right-hand side (controller, saturation, plant) and the
 * checks and failure records of a simulation state (see sim_internal.h). */
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "linalg.h"
#include "sim_internal.h"

double irbfi_now(const irbf_sim* s, const irbf_sim_state* st, long extra_steps)
{
    return st->t0 + (double)(st->steps + extra_steps) * s->dt;
}

int irbfi_setup_valid(const irbf_sim* s, int need_loop)
{
    if (!s || !s->plant) return 0;
    const int n = s->plant->n;
    if (n < 1 || n > IRBF_MAX_DOF || !(s->dt > 0.0) || !isfinite(s->dt) || s->substeps < 1)
        return 0;
    if (s->integrator != IRBF_INT_RK4 && s->integrator != IRBF_INT_EULER
        && s->integrator != IRBF_INT_SDIRK3) return 0;
    if (s->mode != IRBF_CONTROL_CONTINUOUS && s->mode != IRBF_CONTROL_ZOH) return 0;
    if (!(s->blowup > 0.0)) return 0;
    if (!(s->newton_tol >= 0.0 && s->newton_tol <= 1e-3)) return 0;  /* NaN refused too */
    if (!need_loop) return 1;
    if (!s->control || !s->control->model || s->control->model->n != n) return 0;
    if (s->control->kind == IRBF_CTRL_EXTERNAL) return 0;
    if (s->control->kind == IRBF_CTRL_TASK && (n != 6 || !irbfi_task_path_valid(s->control->path)))
        return 0;
    if (s->control->kind == IRBF_CTRL_LQR && !irbfi_lqr_valid(s->control)) return 0;
    return irbfi_traj_valid(s->traj) && s->traj->n == n;
}

/* Clamp tau to the effort limits; flags[j] = 1 where it was clipped. */
void irbfi_saturate(const irbf_sim* s, double* tau, int* flags)
{
    const int n = s->plant->n;
    for (int j = 0; j < n; ++j) {
        double lim = s->tau_limit ? s->tau_limit[j] : INFINITY;
        int clipped = 0;
        if (tau[j] > lim) { tau[j] = lim; clipped = 1; }
        else if (tau[j] < -lim) { tau[j] = -lim; clipped = 1; }
        if (flags) flags[j] = clipped;
    }
}

/* Controller torque (saturated) at time t for the state x seen with `noise` (or none).
 * ref (3n): the reference (q*, qd*, qdd*) at t if already evaluated, else NULL.
 * e_meas [out] (n): the measured tracking error, the derivative of z (for TASK the tool
 * error; the joint reference is then only recorded). */
int irbfi_control_torque(const irbf_sim* s, double t, const double* x, const double* noise,
                         const double* ref, double* tau, double* e_meas, int* flags)
{
    const int n = s->plant->n;
    double own[3 * IRBF_MAX_DOF], xm[2 * IRBF_MAX_DOF];  /* reference; measured q, qd */
    if (!ref) {
        int rc = irbf_traj_eval(s->traj, t, own, own + n, own + 2 * n, NULL);
        if (rc != IRBF_OK) return rc;
        ref = own;
    }
    const double *qr = ref, *qdr = ref + n, *qddr = ref + 2 * n;
    int rc;
    irbfi_measure(s, x, noise, xm);
    if (s->control->kind == IRBF_CTRL_TASK) {
        rc = irbf_task_control(s->control, t, xm, xm + n, x + 2 * n, tau, e_meas);
    } else if (s->control->kind == IRBF_CTRL_LQR) {
        for (int j = 0; j < n; ++j) e_meas[j] = xm[j] - qr[j];
        rc = irbf_lqr_control(s->control, t, xm, xm + n, qr, qdr, qddr, tau);
    } else {
        for (int j = 0; j < n; ++j) e_meas[j] = xm[j] - qr[j];
        rc = irbf_control(s->control, xm, xm + n, x + 2 * n, qr, qdr, qddr, tau);
    }
    if (rc != IRBF_OK) return rc;
    return irbfi_applied_torque(s, tau, flags);
}

void irbfi_measure(const irbf_sim* s, const double* x, const double* noise, double* xm)
{
    const int n = s->plant->n;
    memcpy(xm, x, 2 * (size_t)n * sizeof(double));
    if (noise && (s->noise_q || s->noise_qd))
        for (int i = 0; i < 2 * n; ++i) xm[i] += noise[i];
}

int irbfi_applied_torque(const irbf_sim* s, double* tau, int* flags)
{
    for (int j = 0; j < s->plant->n; ++j)
        if (!isfinite(tau[j])) return IRBF_ERR_OUTPUT;
    irbfi_saturate(s, tau, flags);
    return IRBF_OK;
}

/* x' = (qd, qdd, z') with qdd from the plant. tau_held != NULL: apply it, z' = 0; else
 * evaluate the controller (continuous control), z' = measured error. */
int irbfi_derivative(const irbf_sim* s, double t, const double* x, const double* noise,
                     const double* tau_held, double* xdot, double* tau_out, int* flags,
                     const double* ref)
{
    const int n = s->plant->n;
    double tau[IRBF_MAX_DOF], e[IRBF_MAX_DOF];
    if (tau_held) {
        memcpy(tau, tau_held, (size_t)n * sizeof(double));
        for (int j = 0; j < n; ++j) e[j] = 0.0;
    } else {
        int rc = irbfi_control_torque(s, t, x, noise, ref, tau, e, flags);
        if (rc != IRBF_OK) return rc;
    }
    int rc = s->plant->forward_dynamics(irbfi_theta(s->plant, s->theta), x, x + n, tau,
                                        xdot + n);
    if (rc != IRBF_OK) return rc;
    memcpy(xdot, x + n, (size_t)n * sizeof(double));
    memcpy(xdot + 2 * n, e, (size_t)n * sizeof(double));
    if (tau_out) memcpy(tau_out, tau, (size_t)n * sizeof(double));
    return IRBF_OK;
}

/* The controller's torque (saturated) and its Jacobian dtau (n x 3n) and de (n x 3n) at x
 * seen with noise; a clipped joint's row of dtau is zero (its torque is the limit). */
static int control_jacobian(const irbf_sim* s, double t, const double* x, const double* noise,
                            double* tau, double* dtau, double* de)
{
    const int n = s->plant->n;
    double ref[3 * IRBF_MAX_DOF], xm[2 * IRBF_MAX_DOF];
    int flags[IRBF_MAX_DOF];
    int rc = irbf_traj_eval(s->traj, t, ref, ref + n, ref + 2 * n, NULL);
    if (rc != IRBF_OK) return rc;
    memcpy(xm, x, 2 * (size_t)n * sizeof(double));
    if (noise && (s->noise_q || s->noise_qd))
        for (int i = 0; i < 2 * n; ++i) xm[i] += noise[i];
    rc = irbfi_control_jacobian(s->control, t, xm, xm + n, x + 2 * n, ref, ref + n, ref + 2 * n,
                                tau, dtau, de);
    if (rc != IRBF_OK) return rc;
    for (int j = 0; j < n; ++j)
        if (!isfinite(tau[j])) return IRBF_ERR_OUTPUT;
    irbfi_saturate(s, tau, flags);
    for (int j = 0; j < n; ++j)
        if (flags[j]) memset(dtau + j * 3 * n, 0, 3 * (size_t)n * sizeof(double));
    return IRBF_OK;
}

/* The plant's part: with qdd = FD(q, qd, tau), rnea(q, qd, qdd) = tau, so
 *   d qdd / dx = M^-1 (dtau/dx - [drnea/dq, drnea/dqd, 0])
 * at that qdd: one rnea_derivatives and one Cholesky solve with 3n right-hand sides, cheaper
 * in generated code than the unrolled forward_dynamics_derivatives. */
int irbfi_derivative_jacobian(const irbf_sim* s, double t, const double* x, const double* noise,
                              const double* tau_held, double* jac)
{
    const int n = s->plant->n, w = 3 * n;
    const double* th = irbfi_theta(s->plant, s->theta);
    double tau[IRBF_MAX_DOF], qdd[IRBF_MAX_DOF], D[2 * IRBF_MAX_DOF * IRBF_MAX_DOF];
    double M[IRBF_MAX_DOF * IRBF_MAX_DOF], de[3 * IRBF_MAX_DOF * IRBF_MAX_DOF];
    double* dqdd = jac + n * w;  /* rows n..2n of jac: first dtau/dx, then solved in place */
    int rc = IRBF_OK;
    if (tau_held) {  /* held torque, frozen integrator: only the plant depends on x */
        memcpy(tau, tau_held, (size_t)n * sizeof(double));
        memset(dqdd, 0, (size_t)(n * w) * sizeof(double));
        memset(de, 0, (size_t)(n * w) * sizeof(double));
    } else {
        rc = control_jacobian(s, t, x, noise, tau, dqdd, de);
        if (rc != IRBF_OK) return rc;
    }
    rc = s->plant->forward_dynamics(th, x, x + n, tau, qdd);
    if (rc == IRBF_OK) rc = s->plant->rnea_derivatives(th, x, x + n, qdd, D);
    if (rc == IRBF_OK) rc = s->plant->mass_matrix(th, x, M);
    if (rc != IRBF_OK) return rc;
    if (!irbfi_cholesky_factor(M, n)) return IRBF_ERR_OUTPUT;
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < 2 * n; ++j)
            dqdd[i * w + j] -= j < n ? D[i * n + j] : D[n * n + i * n + j - n];
    irbfi_cholesky_solve(M, n, dqdd, w);
    memset(jac, 0, (size_t)(n * w) * sizeof(double));  /* q' = qd */
    for (int i = 0; i < n; ++i) jac[i * w + n + i] = 1.0;
    memcpy(jac + 2 * n * w, de, (size_t)(n * w) * sizeof(double));  /* z' = e */
    return IRBF_OK;
}

int irbfi_derivative_jacobian_fd(const irbf_sim* s, double t, const double* x,
                                 const double* noise, const double* tau_held, double* jac)
{
    const int m = 3 * s->plant->n;
    double f0[3 * IRBF_MAX_DOF], f1[3 * IRBF_MAX_DOF], xp[3 * IRBF_MAX_DOF];
    int rc = irbfi_derivative(s, t, x, noise, tau_held, f0, NULL, NULL, NULL);
    if (rc != IRBF_OK) return rc;
    memcpy(xp, x, (size_t)m * sizeof(double));
    for (int j = 0; j < m; ++j) {
        double delta = 1.4901161193847656e-08 * (fabs(x[j]) > 1.0 ? fabs(x[j]) : 1.0);
        xp[j] = x[j] + delta;
        rc = irbfi_derivative(s, t, xp, noise, tau_held, f1, NULL, NULL, NULL);
        xp[j] = x[j];
        if (rc != IRBF_OK) return rc;
        for (int i = 0; i < m; ++i) jac[i * m + j] = (f1[i] - f0[i]) / delta;
    }
    return IRBF_OK;
}

/* The joint with the largest |q| or |qd| in x (non-finite counts as infinite), and which. */
static int worst_joint(const irbf_sim* s, const double* x, int* what)
{
    const int n = s->plant->n;
    int best = 0;
    double worst = -1.0;
    for (int i = 0; i < 2 * n; ++i) {
        double a = isfinite(x[i]) ? fabs(x[i]) : INFINITY;
        if (a > worst) { worst = a; best = i; }
    }
    *what = best < n ? IRBF_BAD_Q : IRBF_BAD_QD;
    return best % n;
}

int irbfi_mark_diverged(const irbf_sim* s, irbf_sim_state* st, const double* x, int what,
                        double t)
{
    int which = IRBF_BAD_Q;
    st->status = IRBF_SIM_DIVERGED;
    st->bad_joint = worst_joint(s, x, &which);
    st->bad_what = what < 0 ? which : what;
    st->bad_time = t;
    return st->status;
}

/* A failed evaluation of the loop at x: a singular controller Jacobian is reported as such
 * (the state is fine, the control law is undefined); anything else as diverged dynamics. */
int irbfi_mark_failed(const irbf_sim* s, irbf_sim_state* st, const double* x, int rc, double t)
{
    if (rc != IRBF_TASK_SINGULAR) return irbfi_mark_diverged(s, st, x, IRBF_BAD_DYNAMICS, t);
    st->status = IRBF_SIM_SINGULAR;
    st->bad_joint = -1;
    st->bad_what = IRBF_BAD_SINGULAR;
    st->bad_time = t;
    return st->status;
}

/* Is the candidate state usable? Fails on NaN/inf or |q|, |qd| beyond blowup. */
int irbfi_state_ok(const irbf_sim* s, const double* x)
{
    const int n = s->plant->n;
    for (int i = 0; i < 2 * n; ++i)
        if (!isfinite(x[i]) || fabs(x[i]) > s->blowup) return 0;
    for (int i = 2 * n; i < 3 * n; ++i)
        if (!isfinite(x[i])) return 0;
    return 1;
}

void irbfi_track_limits(const irbf_sim* s, irbf_sim_state* st)
{
    const int n = s->plant->n;
    for (int j = 0; j < n; ++j) {
        double qj = st->x[j];
        int out = (s->q_lower && qj < s->q_lower[j]) || (s->q_upper && qj > s->q_upper[j]);
        if (!out) continue;
        st->limit_time[j] += s->dt;
        if (st->first_limit_joint < 0) {
            st->first_limit_joint = j;
            st->first_limit_time = irbfi_now(s, st, 0);
        }
    }
}
