/* sim_loop.c: the simulation loop: sample periods, integrator steps, recording, and the
 * public entry points of the simulator (see sim.h). */
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "sim_internal.h"

/* One integrator step from st->x with the measurement noise of st->noise. k1 (3n): the
 * derivative at the step start if already known, else NULL. The new state is committed only
 * if it is valid, so st->x always holds the last valid state. */
static int integrate_step(const irbf_sim* s, irbf_sim_state* st, const double* tau_held,
                          const double* k1_known)
{
    const int m = 3 * s->plant->n;
    const double t = irbfi_now(s, st, 0);
    double k1[3 * IRBF_MAX_DOF], xs[3 * IRBF_MAX_DOF], xn[3 * IRBF_MAX_DOF];
    double* x = st->x;
    int rc = IRBF_OK;
    memcpy(xs, x, (size_t)m * sizeof(double));
    if (s->integrator == IRBF_INT_SDIRK3) {
        rc = irbfi_sdirk3_step(s, st, tau_held, t, x, xs, xn);
        if (rc == IRBF_SIM_NO_CONVERGENCE || rc == IRBF_SIM_SINGULAR) return rc;  /* recorded */
    } else {
        if (k1_known) memcpy(k1, k1_known, (size_t)m * sizeof(double));
        else rc = irbfi_derivative(s, t, x, st->noise, tau_held, k1, NULL, NULL, NULL);
        if (rc == IRBF_OK)
            rc = s->integrator == IRBF_INT_EULER ? irbfi_step_euler(s, x, k1, xn)
                                                 : irbfi_step_rk4(s, st, tau_held, x, k1, xs, xn);
    }
    if (rc != IRBF_OK)  /* a stage state overflowed the dynamics */
        return irbfi_mark_failed(s, st, xs, rc, t + s->dt);
    if (!irbfi_state_ok(s, xn)) return irbfi_mark_diverged(s, st, xn, -1, t + s->dt);
    memcpy(x, xn, (size_t)m * sizeof(double));
    st->steps += 1;
    irbfi_track_limits(s, st);
    return IRBF_OK;
}

/* Start of a sample period: evaluate the reference into ref (3n), draw the noise, evaluate the
 * controller (into st->tau) and the plant derivative k1 (3n) at the current state.
 * e (n): the measured error (ZOH). */
static int sample(const irbf_sim* s, irbf_sim_state* st, double* k1, double* e, int* flags,
                  double* ref)
{
    const int n = s->plant->n;
    const double t = irbfi_now(s, st, 0);
    int rc = irbf_traj_eval(s->traj, t, ref, ref + n, ref + 2 * n, NULL);
    irbfi_draw_noise(s, st);
    if (rc == IRBF_OK && s->mode == IRBF_CONTROL_ZOH) {
        rc = irbfi_control_torque(s, t, st->x, st->noise, ref, st->tau, e, flags);
        if (rc == IRBF_OK) rc = irbfi_derivative(s, t, st->x, NULL, st->tau, k1, NULL, NULL, NULL);
    } else if (rc == IRBF_OK) {
        rc = irbfi_derivative(s, t, st->x, st->noise, NULL, k1, st->tau, flags, ref);
    }
    if (rc != IRBF_OK) return irbfi_mark_failed(s, st, st->x, rc, t);
    return IRBF_OK;
}

void irbfi_hold_period(const irbf_sim* s, irbf_sim_state* st, const int* flags, const double* e)
{
    const int n = s->plant->n;
    const double period = s->dt * s->substeps;
    for (int j = 0; j < n; ++j) {
        if (flags[j]) st->sat_time[j] += period;
        st->x[2 * n + j] += period * e[j];  /* the discrete controller's integrator */
    }
}

/* Integrate one sample period from the sample taken by `sample` (k1, e, flags). */
static int advance(const irbf_sim* s, irbf_sim_state* st, double* k1, const double* e,
                   int* flags)
{
    const int n = s->plant->n;
    if (s->mode == IRBF_CONTROL_ZOH) {
        irbfi_hold_period(s, st, flags, e);
        for (int sub = 0; sub < s->substeps; ++sub)
            if (integrate_step(s, st, st->tau, sub == 0 ? k1 : NULL) != IRBF_OK)
                return st->status;
        return IRBF_OK;
    }
    for (int sub = 0; sub < s->substeps; ++sub) {
        if (sub > 0) {  /* continuous control: fresh noise and control at every step */
            irbfi_draw_noise(s, st);
            double t = irbfi_now(s, st, 0);
            int rc = irbfi_derivative(s, t, st->x, st->noise, NULL, k1, st->tau, flags, NULL);
            if (rc != IRBF_OK) return irbfi_mark_failed(s, st, st->x, rc, t);
        }
        for (int j = 0; j < n; ++j)
            if (flags[j]) st->sat_time[j] += s->dt;
        if (integrate_step(s, st, NULL, k1) != IRBF_OK) return st->status;
    }
    return IRBF_OK;
}

/* Write sample i: time, state, reference, applied torque and plant acceleration. */
static void record(const irbf_sim* s, const irbf_sim_state* st, long i, const double* qdd,
                   const double* ref, double* t_out, double* q_out, double* qd_out,
                   double* qdd_out, double* tau_out, double* qref_out)
{
    const int n = s->plant->n;
    const size_t o = (size_t)i * (size_t)n, bytes = (size_t)n * sizeof(double);
    double t = irbfi_now(s, st, 0);
    if (t_out) t_out[i] = t;
    if (q_out) memcpy(q_out + o, st->x, bytes);
    if (qd_out) memcpy(qd_out + o, st->x + n, bytes);
    if (qdd_out) memcpy(qdd_out + o, qdd, bytes);
    if (tau_out) memcpy(tau_out + o, st->tau, bytes);
    if (qref_out) memcpy(qref_out + o, ref, bytes);
}

void irbfi_add_figures(const irbf_sim* s, irbf_sim_state* st, const double* ref)
{
    const int n = s->plant->n;
    for (int j = 0; j < n; ++j) {
        const double e = st->x[j] - ref[j], a = fabs(e), tau = fabs(st->tau[j]);
        if (a > st->fig_err_max[j]) st->fig_err_max[j] = a;
        st->fig_err_sq[j] += e * e;
        st->fig_err_last[j] = e;
        if (tau > st->fig_tau_max[j]) st->fig_tau_max[j] = tau;
    }
    st->fig_samples += 1;
}

void irbfi_reset_figures(irbf_sim_state* st)
{
    st->fig_samples = 0;
    for (int j = 0; j < IRBF_MAX_DOF; ++j)
        st->fig_err_max[j] = st->fig_err_sq[j] = st->fig_err_last[j] = st->fig_tau_max[j] = 0.0;
}

long irbf_sim_run(const irbf_sim* s, irbf_sim_state* st, long periods, double* t, double* q,
                  double* qd, double* qdd, double* tau, double* q_ref)
{
    if (!st) return 0;
    irbfi_reset_figures(st);
    if (!irbfi_setup_valid(s, 1) || periods < 0) {
        st->status = IRBF_SIM_BAD_SETUP;
        return 0;
    }
    if (st->status != IRBF_SIM_OK) return 0;
    const int n = s->plant->n;
    double k1[3 * IRBF_MAX_DOF], e[IRBF_MAX_DOF], ref[3 * IRBF_MAX_DOF];
    int flags[IRBF_MAX_DOF];
    long k = 0;
    for (; k <= periods; ++k) {
        if (sample(s, st, k1, e, flags, ref) != IRBF_OK) break;
        record(s, st, k, k1 + n, ref, t, q, qd, qdd, tau, q_ref);
        irbfi_add_figures(s, st, ref);
        if (k == periods || advance(s, st, k1, e, flags) != IRBF_OK) { ++k; break; }
    }
    return k;
}

int irbf_sim_step_torque(const irbf_sim* s, irbf_sim_state* st, const double* tau)
{
    if (!st) return IRBF_SIM_BAD_SETUP;
    if (!irbfi_setup_valid(s, 0) || !tau) return st->status = IRBF_SIM_BAD_SETUP;
    if (st->status != IRBF_SIM_OK) return st->status;
    const int n = s->plant->n;
    int flags[IRBF_MAX_DOF];
    for (int j = 0; j < n; ++j)
        if (!isfinite(tau[j])) return IRBF_SIM_BAD_SETUP;  /* refused; the state is untouched */
    for (int j = 0; j < n; ++j) st->tau[j] = tau[j];
    irbfi_saturate(s, st->tau, flags);
    for (int j = 0; j < n; ++j)
        if (flags[j]) st->sat_time[j] += s->dt * s->substeps;
    for (int sub = 0; sub < s->substeps; ++sub)
        if (integrate_step(s, st, st->tau, NULL) != IRBF_OK) return st->status;
    return IRBF_OK;
}

int irbf_sim_rhs(const irbf_sim* s, double t, const double* x, const double* tau_held,
                 double* xdot, double* tau)
{
    if (!irbfi_setup_valid(s, tau_held == NULL) || !x || !xdot) return IRBF_ERR_INPUT;
    return irbfi_derivative(s, t, x, NULL, tau_held, xdot, tau, NULL, NULL);
}

int irbf_sim_rhs_jacobian(const irbf_sim* s, double t, const double* x, const double* tau_held,
                          double* jac)
{
    if (!irbfi_setup_valid(s, tau_held == NULL) || !x || !jac) return IRBF_ERR_INPUT;
    return s->fd_jacobian ? irbfi_derivative_jacobian_fd(s, t, x, NULL, tau_held, jac)
                          : irbfi_derivative_jacobian(s, t, x, NULL, tau_held, jac);
}

long irbf_sim_rhs_batch(const irbf_sim* s, long count, const double* t, const double* x,
                        const double* tau_held, double* xdot, double* tau)
{
    if (!irbfi_setup_valid(s, tau_held == NULL) || !t || !x || !xdot) return count > 0 ? 1 : 0;
    const size_t n = (size_t)s->plant->n, m = 3 * n;
    for (long i = 0; i < count; ++i)
        if (irbfi_derivative(s, t[i], x + i * m, NULL, tau_held, xdot + i * m,
                       tau ? tau + i * n : NULL, NULL, NULL) != IRBF_OK)
            return i + 1;
    return 0;
}
