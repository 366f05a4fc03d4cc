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

void irbfi_rk4_stage(int m, const double* x, double c, const double* k, double* xs)
{
    for (int i = 0; i < m; ++i) xs[i] = x[i] + c * k[i];
}

void irbfi_rk4_combine(int m, double h, const double* x, const double* k1, const double* k2,
                       const double* k3, const double* k4, double* xn)
{
    for (int i = 0; i < m; ++i)
        xn[i] = x[i] + (h / 6.0) * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
}

int irbfi_step_rk4(const irbf_sim* s, const irbf_sim_state* st, const double* tau_held,
                   const double* x, const double* k1, double* xs, double* xn)
{
    const int m = 3 * s->plant->n;
    const double h = s->dt, t = irbfi_now(s, st, 0);
    double k2[3 * IRBF_MAX_DOF], k3[3 * IRBF_MAX_DOF], k4[3 * IRBF_MAX_DOF];
    irbfi_rk4_stage(m, x, 0.5 * h, k1, xs);
    int rc = irbfi_derivative(s, t + 0.5 * h, xs, st->noise, tau_held, k2, NULL, NULL, NULL);
    if (rc != IRBF_OK) return rc;
    irbfi_rk4_stage(m, x, 0.5 * h, k2, xs);
    rc = irbfi_derivative(s, t + 0.5 * h, xs, st->noise, tau_held, k3, NULL, NULL, NULL);
    if (rc != IRBF_OK) return rc;
    irbfi_rk4_stage(m, x, h, k3, xs);
    rc = irbfi_derivative(s, t + h, xs, st->noise, tau_held, k4, NULL, NULL, NULL);
    if (rc != IRBF_OK) return rc;
    irbfi_rk4_combine(m, h, x, k1, k2, k3, k4, xn);
    return IRBF_OK;
}
