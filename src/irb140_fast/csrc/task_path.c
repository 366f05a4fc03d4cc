/* task_path.c: Cartesian tool paths (lines, arcs, SLERP), quintic in time (see sim.h). */
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "sim_internal.h"

static int vec3_finite(const double* a)
{
    return isfinite(a[0]) && isfinite(a[1]) && isfinite(a[2]);
}

int irbfi_task_path_valid(const irbf_task_path* p)
{
    if (!p || (p->kind != IRBF_PATH_LINE && p->kind != IRBF_PATH_ARC)) return 0;
    if (!isfinite(p->t0) || !(p->duration > 0.0) || !isfinite(p->duration)) return 0;
    if (!vec3_finite(p->p0) || !vec3_finite(p->p1) || !vec3_finite(p->w)) return 0;
    for (int i = 0; i < 9; ++i)
        if (!isfinite(p->R0[i])) return 0;
    return p->kind == IRBF_PATH_LINE || (vec3_finite(p->axis) && isfinite(p->angle));
}

/* The quintic time scaling: s, ds/dt, d2s/dt2 (zero rates outside the planned interval). */
static void quintic_scaling(const irbf_task_path* p, double t, double* out)
{
    double d = p->duration, rel = t - p->t0;
    double u = rel < 0.0 ? 0.0 : (rel > d ? 1.0 : rel / d);
    int inside = rel >= 0.0 && rel <= d;
    out[0] = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
    out[1] = inside ? 30.0 * u * u * (1.0 - u) * (1.0 - u) / d : 0.0;
    out[2] = inside ? 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / (d * d) : 0.0;
}

/* Position and its first two derivatives in the path parameter s. */
static void path_position(const irbf_task_path* p, double s, double* x, double* dx, double* ddx)
{
    if (p->kind == IRBF_PATH_LINE) {
        for (int i = 0; i < 3; ++i) {
            double d = p->p1[i] - p->p0[i];
            x[i] = p->p0[i] + s * d;
            dx[i] = d;
            ddx[i] = 0.0;
        }
        return;
    }
    const double *a = p->axis, *c = p->p1;
    double u[3], v[3], phi = s * p->angle;  /* r(phi) = u cos(phi) + v sin(phi) */
    for (int i = 0; i < 3; ++i) u[i] = p->p0[i] - c[i];
    v[0] = a[1] * u[2] - a[2] * u[1];
    v[1] = a[2] * u[0] - a[0] * u[2];
    v[2] = a[0] * u[1] - a[1] * u[0];
    double cp = cos(phi), sp = sin(phi);
    for (int i = 0; i < 3; ++i) {
        double r = u[i] * cp + v[i] * sp;
        x[i] = c[i] + r;
        dx[i] = p->angle * (-u[i] * sp + v[i] * cp);
        ddx[i] = -p->angle * p->angle * r;
    }
}

/* R(s) = exp(s [w]x) R0 (Rodrigues about the unit axis of w). */
static void path_rotation(const irbf_task_path* p, double s, double* R)
{
    const double* w = p->w;
    double th = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    if (th == 0.0) {
        memcpy(R, p->R0, 9 * sizeof(double));
        return;
    }
    double k[3] = {w[0] / th, w[1] / th, w[2] / th};
    double K[9] = {0.0, -k[2], k[1], k[2], 0.0, -k[0], -k[1], k[0], 0.0}, E[9];
    double sa = sin(s * th), ca = 1.0 - cos(s * th);
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            double kk = 0.0;
            for (int m = 0; m < 3; ++m) kk += K[i * 3 + m] * K[m * 3 + j];
            E[i * 3 + j] = (i == j ? 1.0 : 0.0) + sa * K[i * 3 + j] + ca * kk;
        }
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            R[i * 3 + j] = E[i * 3] * p->R0[j] + E[i * 3 + 1] * p->R0[3 + j]
                         + E[i * 3 + 2] * p->R0[6 + j];
}

int irbf_task_path_eval(const irbf_task_path* p, double t, double* T, double* twist,
                        double* accel)
{
    if (!irbfi_task_path_valid(p) || !isfinite(t)) return IRBF_ERR_INPUT;
    double sc[3], x[3], dx[3], ddx[3];
    quintic_scaling(p, t, sc);
    path_position(p, sc[0], x, dx, ddx);
    if (T) {
        double R[9];
        path_rotation(p, sc[0], R);
        for (int i = 0; i < 3; ++i) {
            for (int j = 0; j < 3; ++j) T[i * 4 + j] = R[i * 3 + j];
            T[i * 4 + 3] = x[i];
        }
        T[12] = T[13] = T[14] = 0.0;
        T[15] = 1.0;
    }
    for (int i = 0; i < 3; ++i) {  /* chain rule: d/dt = s' d/ds */
        if (twist) {
            twist[i] = dx[i] * sc[1];
            twist[3 + i] = p->w[i] * sc[1];
        }
        if (accel) {
            accel[i] = ddx[i] * sc[1] * sc[1] + dx[i] * sc[2];
            accel[3 + i] = p->w[i] * sc[2];
        }
    }
    return IRBF_OK;
}

long irbf_task_path_eval_batch(const irbf_task_path* p, long count, const double* t, double* T,
                               double* twist, double* accel)
{
    if (!irbfi_task_path_valid(p) || !t) return count > 0 ? 1 : 0;
    for (long i = 0; i < count; ++i) {
        size_t o = (size_t)i;
        if (irbf_task_path_eval(p, t[i], T ? T + 16 * o : NULL, twist ? twist + 6 * o : NULL,
                                accel ? accel + 6 * o : NULL) != IRBF_OK)
            return i + 1;
    }
    return 0;
}
