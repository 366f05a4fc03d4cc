/* explicit.c: the explicit integrator steps, semi-implicit Euler and RK4 (see sim.h). */
#include <stddef.h>

#include "sim_internal.h"

int irbfi_step_euler(const irbf_sim* s, const double* x, const double* k1, double* xn)
{
    const int n = s->plant->n;
    const double h = s->dt;
    for (int i = 0; i < n; ++i) {
        xn[n + i] = x[n + i] + h * k1[n + i];
        xn[i] = x[i] + h * xn[n + i];
        xn[2 * n + i] = x[2 * n + i] + h * k1[2 * n + i];
    }
    return IRBF_OK;
}

int irbfi_step_rk4(const irbf_sim* s, const irbf_sim_state* st, const double* tau_held,
                   const double* x, const double* k1, double* xs, double* xn)
{
    const int m = 3 * s->plant->n;
    const double h = s->dt, t = irbfi_now(s, st, 0);
    double k2[3 * IRBF_MAX_DOF], k3[3 * IRBF_MAX_DOF], k4[3 * IRBF_MAX_DOF];
    for (int i = 0; i < m; ++i) xs[i] = x[i] + 0.5 * h * k1[i];
    int rc = irbfi_derivative(s, t + 0.5 * h, xs, st->noise, tau_held, k2, NULL, NULL, NULL);
    if (rc != IRBF_OK) return rc;
    for (int i = 0; i < m; ++i) xs[i] = x[i] + 0.5 * h * k2[i];
    rc = irbfi_derivative(s, t + 0.5 * h, xs, st->noise, tau_held, k3, NULL, NULL, NULL);
    if (rc != IRBF_OK) return rc;
    for (int i = 0; i < m; ++i) xs[i] = x[i] + h * k3[i];
    rc = irbfi_derivative(s, t + h, xs, st->noise, tau_held, k4, NULL, NULL, NULL);
    if (rc != IRBF_OK) return rc;
    for (int i = 0; i < m; ++i)
        xn[i] = x[i] + (h / 6.0) * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
    return IRBF_OK;
}
