/* sim.c: trajectories, controllers and integrators of the irb140_fast simulator (see sim.h). */
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "sim.h"

/* ---- Small dense linear algebra ------------------------------------------------------------ */

/* LU with partial pivoting of the m x m row-major matrix a, in place. 0 if singular. */
static int lu_factor(double* a, int* piv, int m)
{
    for (int k = 0; k < m; ++k) {
        int p = k;
        for (int i = k + 1; i < m; ++i)
            if (fabs(a[i * m + k]) > fabs(a[p * m + k])) p = i;
        piv[k] = p;
        if (!(fabs(a[p * m + k]) > 0.0) || !isfinite(a[p * m + k])) return 0;
        if (p != k)
            for (int j = 0; j < m; ++j) {
                double tmp = a[k * m + j]; a[k * m + j] = a[p * m + j]; a[p * m + j] = tmp;
            }
        for (int i = k + 1; i < m; ++i) {
            double l = a[i * m + k] /= a[k * m + k];
            for (int j = k + 1; j < m; ++j) a[i * m + j] -= l * a[k * m + j];
        }
    }
    return 1;
}

/* Solve with the factors of lu_factor: every row swap first (the factorisation swapped whole
 * rows, multipliers included), then L and U. */
static void lu_solve(const double* a, const int* piv, int m, double* b)
{
    for (int k = 0; k < m; ++k) {
        double tmp = b[k]; b[k] = b[piv[k]]; b[piv[k]] = tmp;
    }
    for (int k = 0; k < m; ++k)
        for (int i = k + 1; i < m; ++i) b[i] -= a[i * m + k] * b[k];
    for (int k = m - 1; k >= 0; --k) {
        for (int j = k + 1; j < m; ++j) b[k] -= a[k * m + j] * b[j];
        b[k] /= a[k * m + k];
    }
}

/* ---- Trajectories ------------------------------------------------------------------------ */

static int traj_valid(const irbf_traj* tr)
{
    return tr && tr->breaks && tr->coef && tr->n >= 1 && tr->n <= IRBF_MAX_DOF
        && tr->segments >= 1 && tr->ncoef >= 1 && tr->ncoef <= IRBF_TRAJ_MAX_COEF;
}

/* Index of the segment holding t (breaks are increasing), by bisection. */
static int traj_segment(const irbf_traj* tr, double t)
{
    int lo = 0, hi = tr->segments - 1;
    while (lo < hi) {
        int mid = (lo + hi + 1) / 2;
        if (t >= tr->breaks[mid]) lo = mid; else hi = mid - 1;
    }
    return lo;
}

/* Horner for the polynomial and its first three derivatives at local time s. */
static void poly_eval(const double* c, int ncoef, double s, double* out)
{
    double p0 = 0.0, p1 = 0.0, p2 = 0.0, p3 = 0.0;
    for (int i = ncoef - 1; i >= 0; --i) {
        p3 = p3 * s + p2;
        p2 = p2 * s + p1;
        p1 = p1 * s + p0;
        p0 = p0 * s + c[i];
    }
    out[0] = p0; out[1] = p1; out[2] = 2.0 * p2; out[3] = 6.0 * p3;
}

int irbf_traj_eval(const irbf_traj* tr, double t, double* q, double* qd, double* qdd,
                   double* qddd)
{
    if (!traj_valid(tr) || !isfinite(t)) return IRBF_ERR_INPUT;
    const int n = tr->n, nc = tr->ncoef;
    double t_first = tr->breaks[0], t_last = tr->breaks[tr->segments];
    int hold = (t < t_first) || (t > t_last);
    double tc = t < t_first ? t_first : (t > t_last ? t_last : t);
    int k = traj_segment(tr, tc);
    double s = tc - tr->breaks[k];
    for (int j = 0; j < n; ++j) {
        double v[4];
        poly_eval(tr->coef + ((size_t)k * n + j) * nc, nc, s, v);
        if (hold) v[1] = v[2] = v[3] = 0.0;  /* at rest outside the planned interval */
        if (q) q[j] = v[0];
        if (qd) qd[j] = v[1];
        if (qdd) qdd[j] = v[2];
        if (qddd) qddd[j] = v[3];
    }
    return IRBF_OK;
}

long irbf_traj_eval_batch(const irbf_traj* tr, long count, const double* t, double* q,
                          double* qd, double* qdd, double* qddd)
{
    if (!traj_valid(tr) || !t) return count > 0 ? 1 : 0;
    const size_t n = (size_t)tr->n;
    for (long i = 0; i < count; ++i) {
        size_t o = (size_t)i * n;
        if (irbf_traj_eval(tr, t[i], q ? q + o : NULL, qd ? qd + o : NULL,
                           qdd ? qdd + o : NULL, qddd ? qddd + o : NULL) != IRBF_OK)
            return i + 1;
    }
    return 0;
}

/* ---- Cartesian paths ---------------------------------------------------------------------- */

static int vec3_finite(const double* a)
{
    return isfinite(a[0]) && isfinite(a[1]) && isfinite(a[2]);
}

static int task_path_valid(const irbf_task_path* p)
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
    if (!task_path_valid(p) || !isfinite(t)) return IRBF_ERR_INPUT;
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
    if (!task_path_valid(p) || !t) return count > 0 ? 1 : 0;
    for (long i = 0; i < count; ++i) {
        size_t o = (size_t)i;
        if (irbf_task_path_eval(p, t[i], T ? T + 16 * o : NULL, twist ? twist + 6 * o : NULL,
                                accel ? accel + 6 * o : NULL) != IRBF_OK)
            return i + 1;
    }
    return 0;
}

/* Rotation vector (|w| <= pi) of the row-major rotation R, as cartesian.log_so3. */
static void log_so3(const double* R, double* w)
{
    double v[3] = {0.5 * (R[7] - R[5]), 0.5 * (R[2] - R[6]), 0.5 * (R[3] - R[1])};
    double s = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);  /* sin(theta) */
    double c = 0.5 * (R[0] + R[4] + R[8] - 1.0);                /* cos(theta) */
    double th = atan2(s, c);
    if (c > -0.9) {  /* well away from pi: the skew part is accurate */
        double f = s > 1e-300 ? th / s : 1.0;
        for (int i = 0; i < 3; ++i) w[i] = f * v[i];
        return;
    }
    /* Near pi the axis comes from the symmetric part: R + R^T = 2c I + 2(1 - c) a a^T. */
    double B[9];
    int k = 0;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            B[i * 3 + j] = 0.5 * (R[i * 3 + j] + R[j * 3 + i]) - (i == j ? c : 0.0);
    if (B[4] > B[k * 4]) k = 1;
    if (B[8] > B[k * 4]) k = 2;
    double scale = sqrt(B[k * 4] * (1.0 - c)), a[3], norm = 0.0, dot = 0.0;
    for (int i = 0; i < 3; ++i) {
        a[i] = B[i * 3 + k] / scale;
        norm += a[i] * a[i];
    }
    norm = sqrt(norm);
    for (int i = 0; i < 3; ++i) {
        a[i] /= norm;
        dot += a[i] * v[i];
    }
    for (int i = 0; i < 3; ++i) w[i] = (dot < 0.0 ? -a[i] : a[i]) * th;
}

/* ---- Controllers --------------------------------------------------------------------------- */

static double gain(const double* k, int j) { return k ? k[j] : 0.0; }

/* tau -= G(q): the kernels return full dynamics; dropping G is the paper's "without gravity". */
/* TODO(params phase 2): the plant and the controller get their own theta pointers
 * (ABI.md); until then every kernel call runs on its model's own theta0. */
static int drop_gravity(const irbf_model* m, const double* q, double* tau)
{
    double g[IRBF_MAX_DOF];
    int rc = m->gravity(m->theta0, q, g);
    for (int j = 0; j < m->n; ++j) tau[j] -= g[j];
    return rc;
}

int irbf_control(const irbf_controller* c, const double* q, const double* qd, const double* z,
                 const double* qr, const double* qdr, const double* qddr, double* tau)
{
    if (!c || !c->model || c->model->n < 1 || c->model->n > IRBF_MAX_DOF) return IRBF_ERR_INPUT;
    const irbf_model* m = c->model;
    const int n = m->n;
    double v[IRBF_MAX_DOF];
    int rc = IRBF_OK;
    switch (c->kind) {
    case IRBF_CTRL_ZERO:
        for (int j = 0; j < n; ++j) tau[j] = 0.0;
        return IRBF_OK;
    case IRBF_CTRL_GRAVITY:
        return m->gravity(m->theta0, q, tau);
    case IRBF_CTRL_FEEDFORWARD:
        rc = m->rnea(m->theta0, qr, qdr, qddr, tau);
        if (rc == IRBF_OK && !c->gravity) rc = drop_gravity(m, qr, tau);
        return rc;
    case IRBF_CTRL_FLAT:
        /* Exact linearisation: with the exact model the error obeys
         * e'' + k1 e' + k0 e + ki z = 0; one RNEA gives M v + C qd + G. */
        for (int j = 0; j < n; ++j)
            v[j] = qddr[j] - gain(c->k1, j) * (qd[j] - qdr[j]) - gain(c->k0, j) * (q[j] - qr[j])
                 - gain(c->ki, j) * z[j];
        rc = m->rnea(m->theta0, q, qd, v, tau);
        if (rc == IRBF_OK && !c->gravity) rc = drop_gravity(m, q, tau);
        return rc;
    case IRBF_CTRL_PD:
        if (c->gravity) {
            rc = m->gravity(m->theta0, q, tau);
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
    log_so3(RRd, e + 3);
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
        lu_solve(lu, piv, 6, x);
        col = 0.0;
        for (int i = 0; i < 6; ++i) col += fabs(x[i]);
        if (!(col <= norm_inv)) norm_inv = col;  /* NaN propagates as worst */
    }
    return norm_a * norm_inv;
}

#define TASK_MAX_CONDITION 1e8

int irbf_task_acceleration(const irbf_controller* c, double t, const double* q,
                           const double* qd, const double* z, double* v, double* e,
                           double* condition)
{
    if (!c || c->kind != IRBF_CTRL_TASK || !c->model || c->model->n != 6 || !q || !qd || !v)
        return IRBF_ERR_INPUT;
    const irbf_model* m = c->model;
    double Td[16], xd[6], ad[6], T[16], J[36], lu[36], jdqd[6], err[6], rhs[6];
    int piv[6];
    int rc = irbf_task_path_eval(c->path, t, Td, xd, ad);
    if (rc == IRBF_OK) rc = m->fk(m->theta0, q, T);
    if (rc == IRBF_OK) rc = m->jacobian(m->theta0, q, J);
    if (rc == IRBF_OK) rc = m->jdot_qdot(m->theta0, q, qd, jdqd);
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
    double cond = lu_factor(lu, piv, 6) ? condition_1(J, lu, piv) : INFINITY;
    if (condition) *condition = cond;
    double limit = c->max_condition > 0.0 ? c->max_condition : TASK_MAX_CONDITION;
    if (!(cond <= limit)) return IRBF_TASK_SINGULAR;
    lu_solve(lu, piv, 6, rhs);
    memcpy(v, rhs, sizeof rhs);
    return IRBF_OK;
}

int irbf_task_control(const irbf_controller* c, double t, const double* q, const double* qd,
                      const double* z, double* tau, double* e)
{
    double v[6];
    if (!tau) return IRBF_ERR_INPUT;
    int rc = irbf_task_acceleration(c, t, q, qd, z, v, e, NULL);
    if (rc != IRBF_OK) return rc;
    rc = c->model->rnea(c->model->theta0, q, qd, v, tau);
    if (rc == IRBF_OK && !c->gravity) rc = drop_gravity(c->model, q, tau);
    return rc;
}

/* ---- Noise: xoshiro256** seeded by splitmix64, Gaussian by Box-Muller ----------------------- */

static unsigned long long rotl(unsigned long long x, int k) { return (x << k) | (x >> (64 - k)); }

static unsigned long long rng_next(unsigned long long* s)
{
    unsigned long long result = rotl(s[1] * 5, 7) * 9, t = s[1] << 17;
    s[2] ^= s[0]; s[3] ^= s[1]; s[1] ^= s[2]; s[0] ^= s[3];
    s[2] ^= t; s[3] = rotl(s[3], 45);
    return result;
}

static double rng_uniform(unsigned long long* s)  /* in (0, 1) */
{
    return ((double)(rng_next(s) >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}

static double rng_normal(unsigned long long* s)
{
    double u1 = rng_uniform(s), u2 = rng_uniform(s);
    return sqrt(-2.0 * log(u1)) * cos(6.283185307179586 * u2);
}

void irbf_sim_seed(irbf_sim_state* st, unsigned long long seed)
{
    for (int i = 0; i < 4; ++i) {  /* splitmix64 */
        unsigned long long z = (seed += 0x9E3779B97F4A7C15ULL);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
        st->rng[i] = z ^ (z >> 31);
    }
    st->steps = 0;
    st->status = IRBF_SIM_OK;
    st->bad_joint = -1;
    st->bad_what = IRBF_BAD_Q;
    st->bad_time = 0.0;
    st->first_limit_time = -1.0;
    st->first_limit_joint = -1;
    memset(st->tau, 0, sizeof st->tau);
    memset(st->noise, 0, sizeof st->noise);
    memset(st->sat_time, 0, sizeof st->sat_time);
    memset(st->limit_time, 0, sizeof st->limit_time);
    st->jac_valid = 0;
    st->k_valid = 0;
    st->jacobians = 0;
    st->newton_iterations = 0;
    st->splits = 0;
    st->jac_hg = 0.0;
}

static void draw_noise(const irbf_sim* s, irbf_sim_state* st)
{
    const int n = s->plant->n;
    for (int j = 0; j < n; ++j) {
        st->noise[j] = s->noise_q ? s->noise_q[j] * rng_normal(st->rng) : 0.0;
        st->noise[n + j] = s->noise_qd ? s->noise_qd[j] * rng_normal(st->rng) : 0.0;
    }
}

/* ---- The closed loop ------------------------------------------------------------------------ */

static double now(const irbf_sim* s, const irbf_sim_state* st, long extra_steps)
{
    return st->t0 + (double)(st->steps + extra_steps) * s->dt;
}

static int setup_valid(const irbf_sim* s, int need_loop)
{
    if (!s || !s->plant) return 0;
    const int n = s->plant->n;
    if (n < 1 || n > IRBF_MAX_DOF || !(s->dt > 0.0) || !isfinite(s->dt) || s->substeps < 1)
        return 0;
    if (s->integrator != IRBF_INT_RK4 && s->integrator != IRBF_INT_EULER
        && s->integrator != IRBF_INT_SDIRK3) return 0;
    if (s->mode != IRBF_CONTROL_CONTINUOUS && s->mode != IRBF_CONTROL_ZOH) return 0;
    if (!(s->blowup > 0.0)) return 0;
    if (!need_loop) return 1;
    if (!s->control || !s->control->model || s->control->model->n != n) return 0;
    if (s->control->kind == IRBF_CTRL_EXTERNAL) return 0;
    if (s->control->kind == IRBF_CTRL_TASK && (n != 6 || !task_path_valid(s->control->path)))
        return 0;
    return traj_valid(s->traj) && s->traj->n == n;
}

/* Clamp tau to the effort limits; flags[j] = 1 where it was clipped. */
static void saturate(const irbf_sim* s, double* tau, int* flags)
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
static int control_torque(const irbf_sim* s, double t, const double* x, const double* noise,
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
    memcpy(xm, x, 2 * (size_t)n * sizeof(double));
    if (noise && (s->noise_q || s->noise_qd))
        for (int i = 0; i < 2 * n; ++i) xm[i] += noise[i];
    if (s->control->kind == IRBF_CTRL_TASK) {
        rc = irbf_task_control(s->control, t, xm, xm + n, x + 2 * n, tau, e_meas);
    } else {
        for (int j = 0; j < n; ++j) e_meas[j] = xm[j] - qr[j];
        rc = irbf_control(s->control, xm, xm + n, x + 2 * n, qr, qdr, qddr, tau);
    }
    if (rc != IRBF_OK) return rc;
    for (int j = 0; j < n; ++j)
        if (!isfinite(tau[j])) return IRBF_ERR_OUTPUT;
    saturate(s, tau, flags);
    return IRBF_OK;
}

/* x' = (qd, qdd, z') with qdd from the plant. tau_held != NULL: apply it, z' = 0; else
 * evaluate the controller (continuous control), z' = measured error. */
static int derivative(const irbf_sim* s, double t, const double* x, const double* noise,
                      const double* tau_held, double* xdot, double* tau_out, int* flags,
                      const double* ref)
{
    const int n = s->plant->n;
    double tau[IRBF_MAX_DOF], e[IRBF_MAX_DOF];
    if (tau_held) {
        memcpy(tau, tau_held, (size_t)n * sizeof(double));
        for (int j = 0; j < n; ++j) e[j] = 0.0;
    } else {
        int rc = control_torque(s, t, x, noise, ref, tau, e, flags);
        if (rc != IRBF_OK) return rc;
    }
    int rc = s->plant->forward_dynamics(s->plant->theta0, x, x + n, tau, xdot + n);
    if (rc != IRBF_OK) return rc;
    memcpy(xdot, x + n, (size_t)n * sizeof(double));
    memcpy(xdot + 2 * n, e, (size_t)n * sizeof(double));
    if (tau_out) memcpy(tau_out, tau, (size_t)n * sizeof(double));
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

static int mark_diverged(const irbf_sim* s, irbf_sim_state* st, const double* x, int what,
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
static int mark_failed(const irbf_sim* s, irbf_sim_state* st, const double* x, int rc, double t)
{
    if (rc != IRBF_TASK_SINGULAR) return mark_diverged(s, st, x, IRBF_BAD_DYNAMICS, t);
    st->status = IRBF_SIM_SINGULAR;
    st->bad_joint = -1;
    st->bad_what = IRBF_BAD_SINGULAR;
    st->bad_time = t;
    return st->status;
}

/* Is the candidate state usable? Fails on NaN/inf or |q|, |qd| beyond blowup. */
static int state_ok(const irbf_sim* s, const double* x)
{
    const int n = s->plant->n;
    for (int i = 0; i < 2 * n; ++i)
        if (!isfinite(x[i]) || fabs(x[i]) > s->blowup) return 0;
    for (int i = 2 * n; i < 3 * n; ++i)
        if (!isfinite(x[i])) return 0;
    return 1;
}

static void track_limits(const irbf_sim* s, irbf_sim_state* st)
{
    const int n = s->plant->n;
    for (int j = 0; j < n; ++j) {
        double qj = st->x[j];
        int out = (s->q_lower && qj < s->q_lower[j]) || (s->q_upper && qj > s->q_upper[j]);
        if (!out) continue;
        st->limit_time[j] += s->dt;
        if (st->first_limit_joint < 0) {
            st->first_limit_joint = j;
            st->first_limit_time = now(s, st, 0);
        }
    }
}

/* ---- Explicit steps: candidate xn from x; xs receives the last stage state ----------------- */

static int step_euler(const irbf_sim* s, const double* x, const double* k1, double* xn)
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

static int step_rk4(const irbf_sim* s, const irbf_sim_state* st, const double* tau_held,
                    const double* x, const double* k1, double* xs, double* xn)
{
    const int m = 3 * s->plant->n;
    const double h = s->dt, t = now(s, st, 0);
    double k2[3 * IRBF_MAX_DOF], k3[3 * IRBF_MAX_DOF], k4[3 * IRBF_MAX_DOF];
    for (int i = 0; i < m; ++i) xs[i] = x[i] + 0.5 * h * k1[i];
    int rc = derivative(s, t + 0.5 * h, xs, st->noise, tau_held, k2, NULL, NULL, NULL);
    if (rc != IRBF_OK) return rc;
    for (int i = 0; i < m; ++i) xs[i] = x[i] + 0.5 * h * k2[i];
    rc = derivative(s, t + 0.5 * h, xs, st->noise, tau_held, k3, NULL, NULL, NULL);
    if (rc != IRBF_OK) return rc;
    for (int i = 0; i < m; ++i) xs[i] = x[i] + h * k3[i];
    rc = derivative(s, t + h, xs, st->noise, tau_held, k4, NULL, NULL, NULL);
    if (rc != IRBF_OK) return rc;
    for (int i = 0; i < m; ++i)
        xn[i] = x[i] + (h / 6.0) * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
    return IRBF_OK;
}

/* ---- SDIRK3: Alexander's 3-stage, L-stable, stiffly accurate, order 3 --------------------
 * Stage i solves Y = base_i + h gamma f(t + c_i h, Y) by simplified Newton with the matrix
 * I - h gamma J, J = df/dx by forward differences, kept while Newton converges in a few
 * iterations. L-stability damps the unresolved poles (PD on a light wrist) instead of
 * amplifying them as an explicit step does.
 * Torque saturation makes f only piecewise smooth: where a joint's clip switches inside the
 * step, the Jacobian of the step start is wrong on the other side of the kink and simplified
 * Newton can cycle. A stage that does not converge is retried with a fresh Jacobian, then by a
 * damped full Newton (Jacobian at every iterate, backtracking on the residual); a step whose
 * stage still fails is split in halves, each integrated by the same method, up to IRBF_SDIRK_SPLITS
 * levels. The outer grid (dt) is kept, so samples stay at the same times. */

#define SDIRK_GAMMA 0.43586652150845899942
#define NEWTON_MAX 8          /* iterations before refactoring with a fresh Jacobian */
#define NEWTON_SLOW 4         /* more than this: refresh the Jacobian for the next stage */
#define NEWTON_TOL 1e-12      /* on |dY| / (1 + |Y|) */
#define NEWTON_FLOOR 1e3      /* a stalled iteration below NEWTON_FLOOR * tol is round-off */
#define NEWTON_DAMPED_MAX 20  /* full-Newton iterations of the last attempt of a stage */
#define NEWTON_BACKTRACK 6    /* halvings of a damped Newton update */
#define SDIRK_FAILED (-1)     /* private: Newton did not converge (the state is fine) */

static const double SDIRK_C[3] = {SDIRK_GAMMA, 0.71793326075422949971, 1.0};
static const double SDIRK_A[3][2] = {
    {0.0, 0.0},
    {0.28206673924577050029, 0.0},
    {1.20849664917601007033, -0.64436317068446906975},
};

/* Factor I - hg J at (t, x) for the step gamma h = hg, J by forward differences of the
 * closed-loop derivative. Returns IRBF_OK, the derivative's status, or IRBF_ERR_OUTPUT for a
 * singular matrix. */
static int sdirk_refactor(const irbf_sim* s, irbf_sim_state* st, const double* tau_held,
                          double t, const double* x, double hg)
{
    const int m = 3 * s->plant->n;
    double f0[3 * IRBF_MAX_DOF], f1[3 * IRBF_MAX_DOF], xp[3 * IRBF_MAX_DOF];
    double* a = st->jac_lu;
    st->jac_valid = 0;
    int rc = derivative(s, t, x, st->noise, tau_held, f0, NULL, NULL, NULL);
    if (rc != IRBF_OK) return rc;
    memcpy(xp, x, (size_t)m * sizeof(double));
    for (int j = 0; j < m; ++j) {
        double delta = 1.4901161193847656e-08 * (fabs(x[j]) > 1.0 ? fabs(x[j]) : 1.0);
        xp[j] = x[j] + delta;
        rc = derivative(s, t, xp, st->noise, tau_held, f1, NULL, NULL, NULL);
        xp[j] = x[j];
        if (rc != IRBF_OK) return rc;
        for (int i = 0; i < m; ++i)
            a[i * m + j] = (i == j ? 1.0 : 0.0) - hg * (f1[i] - f0[i]) / delta;
    }
    st->jacobians += 1;
    st->jac_valid = lu_factor(a, st->jac_piv, m);
    st->jac_hg = hg;
    return st->jac_valid ? IRBF_OK : IRBF_ERR_OUTPUT;
}

/* Largest |v_i| / (tol (1 + |y_i|)) (NaN: infinite); *at receives its index. */
static double scaled_norm(int m, const double* v, const double* y, int* at)
{
    double worst = 0.0;
    for (int i = 0; i < m; ++i) {
        double w = fabs(v[i]) / (NEWTON_TOL * (1.0 + fabs(y[i])));
        if (!(w <= worst)) { worst = isnan(w) ? INFINITY : w; *at = i; }
    }
    return worst;
}

/* The stage residual r = base + hg f(t, y) - y. Returns the derivative's status. */
static int stage_residual(const irbf_sim* s, irbf_sim_state* st, const double* tau_held,
                          double t, double hg, const double* base, const double* y, double* r)
{
    const int m = 3 * s->plant->n;
    double f[3 * IRBF_MAX_DOF];
    int rc = derivative(s, t, y, st->noise, tau_held, f, NULL, NULL, NULL);
    if (rc != IRBF_OK) return rc;
    for (int i = 0; i < m; ++i) r[i] = base[i] + hg * f[i] - y[i];
    return IRBF_OK;
}

/* Simplified Newton on stage Y = base + hg f(t, Y) from the guess in y, with the stored
 * factors. Returns the iterations used (> 0) once converged, SDIRK_FAILED if not (or stalled
 * on a stale Jacobian, or a loop evaluation failed at an iterate: *rc_out gets its status).
 * Converged: the update is below tolerance, or, with a fresh Jacobian, it has stalled at the
 * round-off floor of f (the wrist's M^-1 is ~1e5, so f carries absolute round-off far above
 * eps |Y|). *worst: the component farthest from convergence. */
static int sdirk_newton(const irbf_sim* s, irbf_sim_state* st, const double* tau_held,
                        double t, double hg, const double* base, double* y, int fresh,
                        int* worst_at, int* rc_out)
{
    const int m = 3 * s->plant->n;
    double r[3 * IRBF_MAX_DOF], previous = INFINITY;
    for (int it = 1; it <= NEWTON_MAX; ++it) {
        int rc = stage_residual(s, st, tau_held, t, hg, base, y, r);
        if (rc != IRBF_OK) { *rc_out = rc; return SDIRK_FAILED; }
        st->newton_iterations += 1;
        lu_solve(st->jac_lu, st->jac_piv, m, r);
        for (int i = 0; i < m; ++i) y[i] += r[i];
        double worst = scaled_norm(m, r, y, worst_at);
        if (worst <= 1.0) return it;
        if (worst > 0.5 * previous)  /* stalled: round-off if J is fresh, else J is stale */
            return fresh && worst <= NEWTON_FLOOR ? it : SDIRK_FAILED;
        previous = worst;
    }
    return SDIRK_FAILED;
}

/* Damped full Newton from y: the Jacobian at every iterate (the active side of each torque
 * clip), the update halved until the residual decreases, so a piecewise-smooth f cannot make
 * it cycle. Returns the iterations (> 0) or SDIRK_FAILED (as sdirk_newton). */
static int sdirk_newton_damped(const irbf_sim* s, irbf_sim_state* st, const double* tau_held,
                               double t, double hg, const double* base, double* y,
                               int* worst_at, int* rc_out)
{
    const int m = 3 * s->plant->n;
    double r[3 * IRBF_MAX_DOF], dy[3 * IRBF_MAX_DOF], yt[3 * IRBF_MAX_DOF];
    double rt[3 * IRBF_MAX_DOF];
    int at = 0, rc = stage_residual(s, st, tau_held, t, hg, base, y, r);
    if (rc != IRBF_OK) { *rc_out = rc; return SDIRK_FAILED; }
    double res = scaled_norm(m, r, y, &at);
    for (int it = 1; it <= NEWTON_DAMPED_MAX; ++it) {
        if ((rc = sdirk_refactor(s, st, tau_held, t, y, hg)) != IRBF_OK) {
            *rc_out = rc;
            return SDIRK_FAILED;
        }
        memcpy(dy, r, (size_t)m * sizeof(double));
        lu_solve(st->jac_lu, st->jac_piv, m, dy);
        double lambda = 1.0, res_t = INFINITY;
        for (int k = 0; k <= NEWTON_BACKTRACK; ++k, lambda *= 0.5) {
            for (int i = 0; i < m; ++i) yt[i] = y[i] + lambda * dy[i];
            st->newton_iterations += 1;
            rc = stage_residual(s, st, tau_held, t, hg, base, yt, rt);
            res_t = rc == IRBF_OK ? scaled_norm(m, rt, yt, &at) : INFINITY;
            if (res_t < res) break;
        }
        double step = lambda * scaled_norm(m, dy, y, worst_at);
        if (!(res_t < res)) {  /* no decrease along the Newton direction */
            *worst_at = at;
            if (rc != IRBF_OK) *rc_out = rc;
            return res <= NEWTON_FLOOR ? it : SDIRK_FAILED;  /* at the round-off floor */
        }
        memcpy(y, yt, (size_t)m * sizeof(double));
        memcpy(r, rt, (size_t)m * sizeof(double));
        res = res_t;
        if (step <= 1.0 || res <= 1.0) return it;
    }
    return SDIRK_FAILED;
}

/* One SDIRK3 step of size h from (t, x) into xn; xs receives the last stage state.
 * Returns IRBF_OK, SDIRK_FAILED (*worst_at: the component, *rc_out: a failed evaluation at an
 * iterate, else IRBF_OK), or the status of a failed loop evaluation at the step start. */
static int step_sdirk3(const irbf_sim* s, irbf_sim_state* st, const double* tau_held,
                       double t, double h, const double* x, double* xs, double* xn,
                       int* worst_at, int* rc_out)
{
    const int m = 3 * s->plant->n;
    const double hg = h * SDIRK_GAMMA;
    double k[3][3 * IRBF_MAX_DOF], base[3 * IRBF_MAX_DOF];
    for (int stage = 0; stage < 3; ++stage) {
        for (int i = 0; i < m; ++i) {
            base[i] = x[i];
            for (int j = 0; j < stage; ++j) base[i] += h * SDIRK_A[stage][j] * k[j][i];
            const double* kp = stage ? k[stage - 1] : (st->k_valid ? st->k_last : NULL);
            xs[i] = base[i] + (kp ? hg * kp[i] : 0.0);  /* predictor */
        }
        double ts = t + SDIRK_C[stage] * h;
        int used = SDIRK_FAILED;
        for (int attempt = 0; attempt < 2 && used == SDIRK_FAILED; ++attempt) {
            int fresh = !st->jac_valid || st->jac_hg != hg || attempt, rc = IRBF_OK;
            if (fresh && (rc = sdirk_refactor(s, st, tau_held, t, x, hg)) != IRBF_OK)
                return rc;  /* the loop fails at the (valid) step start itself */
            if (attempt) memcpy(xs, base, (size_t)m * sizeof(double));
            used = sdirk_newton(s, st, tau_held, ts, hg, base, xs, fresh, worst_at, rc_out);
        }
        if (used == SDIRK_FAILED) {  /* simplified Newton fails even with a fresh J */
            memcpy(xs, base, (size_t)m * sizeof(double));
            *rc_out = IRBF_OK;
            used = sdirk_newton_damped(s, st, tau_held, ts, hg, base, xs, worst_at, rc_out);
            st->jac_valid = 0;  /* factored at a stage iterate: not for the next stage */
            if (used == SDIRK_FAILED) return SDIRK_FAILED;
        }
        *rc_out = IRBF_OK;
        if (used > NEWTON_SLOW) st->jac_valid = 0;  /* J has aged: refresh it next stage */
        for (int i = 0; i < m; ++i) k[stage][i] = (xs[i] - base[i]) / hg;
    }
    memcpy(xn, xs, (size_t)m * sizeof(double));  /* stiffly accurate: x_n+1 = Y_3 */
    memcpy(st->k_last, k[2], (size_t)m * sizeof(double));
    st->k_valid = 1;
    return IRBF_OK;
}

/* Integrate [t, t + h] from x into xn by SDIRK3, halving a failing step up to `levels` more
 * times. On SDIRK_FAILED, *t_fail is the start of the smallest substep that failed. */
static int sdirk_span(const irbf_sim* s, irbf_sim_state* st, const double* tau_held,
                      double t, double h, const double* x, double* xs, double* xn, int levels,
                      int* worst_at, int* rc_out, double* t_fail)
{
    const int m = 3 * s->plant->n;
    int rc = step_sdirk3(s, st, tau_held, t, h, x, xs, xn, worst_at, rc_out);
    if (rc == IRBF_OK || rc != SDIRK_FAILED || levels == 0) {
        if (rc == SDIRK_FAILED) *t_fail = t;
        return rc;
    }
    double mid[3 * IRBF_MAX_DOF];
    st->splits += 1;
    st->k_valid = 0;  /* the predictor came from the failed attempt's step size */
    rc = sdirk_span(s, st, tau_held, t, 0.5 * h, x, xs, mid, levels - 1, worst_at, rc_out,
                    t_fail);
    if (rc != IRBF_OK) return rc;
    if (!state_ok(s, mid)) {  /* an intermediate state blew up: reported by the caller */
        memcpy(xn, mid, (size_t)m * sizeof(double));
        return IRBF_OK;
    }
    return sdirk_span(s, st, tau_held, t + 0.5 * h, 0.5 * h, mid, xs, xn, levels - 1,
                      worst_at, rc_out, t_fail);
}

/* The implicit solver gave up at t: the state is valid, the step could not be solved. A
 * singular task Jacobian met at an iterate is still reported as singular. */
static int mark_no_convergence(const irbf_sim* s, irbf_sim_state* st, int worst_at, int rc,
                               double t)
{
    if (rc == IRBF_TASK_SINGULAR) return mark_failed(s, st, st->x, rc, t);
    const int n = s->plant->n;
    st->status = IRBF_SIM_NO_CONVERGENCE;
    st->bad_joint = worst_at % n;
    st->bad_what = worst_at / n;  /* IRBF_BAD_Q, _QD or _Z: the least converged component */
    st->bad_time = t;
    return st->status;
}

/* One integrator step from st->x with the measurement noise of st->noise. k1 (3n): the
 * derivative at the step start if already known, else NULL. The new state is committed only
 * if it is valid, so st->x always holds the last valid state. */
static int integrate_step(const irbf_sim* s, irbf_sim_state* st, const double* tau_held,
                          const double* k1_known)
{
    const int m = 3 * s->plant->n;
    const double t = now(s, st, 0);
    double k1[3 * IRBF_MAX_DOF], xs[3 * IRBF_MAX_DOF], xn[3 * IRBF_MAX_DOF];
    double* x = st->x;
    int rc = IRBF_OK;
    memcpy(xs, x, (size_t)m * sizeof(double));
    if (s->integrator == IRBF_INT_SDIRK3) {
        int worst_at = 0, rc_iter = IRBF_OK;
        double t_fail = t;
        rc = sdirk_span(s, st, tau_held, t, s->dt, x, xs, xn, IRBF_SDIRK_SPLITS, &worst_at,
                        &rc_iter, &t_fail);
        if (rc == SDIRK_FAILED) return mark_no_convergence(s, st, worst_at, rc_iter, t_fail);
    } else {
        if (k1_known) memcpy(k1, k1_known, (size_t)m * sizeof(double));
        else rc = derivative(s, t, x, st->noise, tau_held, k1, NULL, NULL, NULL);
        if (rc == IRBF_OK)
            rc = s->integrator == IRBF_INT_EULER ? step_euler(s, x, k1, xn)
                                                 : step_rk4(s, st, tau_held, x, k1, xs, xn);
    }
    if (rc != IRBF_OK)  /* a stage state overflowed the dynamics */
        return mark_failed(s, st, xs, rc, t + s->dt);
    if (!state_ok(s, xn)) return mark_diverged(s, st, xn, -1, t + s->dt);
    memcpy(x, xn, (size_t)m * sizeof(double));
    st->steps += 1;
    track_limits(s, st);
    return IRBF_OK;
}

/* Start of a sample period: evaluate the reference into ref (3n), draw the noise, evaluate the
 * controller (into st->tau) and the plant derivative k1 (3n) at the current state.
 * e (n): the measured error (ZOH). */
static int sample(const irbf_sim* s, irbf_sim_state* st, double* k1, double* e, int* flags,
                  double* ref)
{
    const int n = s->plant->n;
    const double t = now(s, st, 0);
    int rc = irbf_traj_eval(s->traj, t, ref, ref + n, ref + 2 * n, NULL);
    draw_noise(s, st);
    if (rc == IRBF_OK && s->mode == IRBF_CONTROL_ZOH) {
        rc = control_torque(s, t, st->x, st->noise, ref, st->tau, e, flags);
        if (rc == IRBF_OK) rc = derivative(s, t, st->x, NULL, st->tau, k1, NULL, NULL, NULL);
    } else if (rc == IRBF_OK) {
        rc = derivative(s, t, st->x, st->noise, NULL, k1, st->tau, flags, ref);
    }
    if (rc != IRBF_OK) return mark_failed(s, st, st->x, rc, t);
    return IRBF_OK;
}

/* Integrate one sample period from the sample taken by `sample` (k1, e, flags). */
static int advance(const irbf_sim* s, irbf_sim_state* st, double* k1, const double* e,
                   int* flags)
{
    const int n = s->plant->n;
    if (s->mode == IRBF_CONTROL_ZOH) {
        const double period = s->dt * s->substeps;
        for (int j = 0; j < n; ++j) {
            if (flags[j]) st->sat_time[j] += period;
            st->x[2 * n + j] += period * e[j];  /* the discrete controller's integrator */
        }
        for (int sub = 0; sub < s->substeps; ++sub)
            if (integrate_step(s, st, st->tau, sub == 0 ? k1 : NULL) != IRBF_OK)
                return st->status;
        return IRBF_OK;
    }
    for (int sub = 0; sub < s->substeps; ++sub) {
        if (sub > 0) {  /* continuous control: fresh noise and control at every step */
            draw_noise(s, st);
            double t = now(s, st, 0);
            int rc = derivative(s, t, st->x, st->noise, NULL, k1, st->tau, flags, NULL);
            if (rc != IRBF_OK) return mark_failed(s, st, st->x, rc, t);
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
    double t = now(s, st, 0);
    if (t_out) t_out[i] = t;
    if (q_out) memcpy(q_out + o, st->x, bytes);
    if (qd_out) memcpy(qd_out + o, st->x + n, bytes);
    if (qdd_out) memcpy(qdd_out + o, qdd, bytes);
    if (tau_out) memcpy(tau_out + o, st->tau, bytes);
    if (qref_out) memcpy(qref_out + o, ref, bytes);
}

long irbf_sim_run(const irbf_sim* s, irbf_sim_state* st, long periods, double* t, double* q,
                  double* qd, double* qdd, double* tau, double* q_ref)
{
    if (!st) return 0;
    if (!setup_valid(s, 1) || periods < 0) {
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
        if (k == periods || advance(s, st, k1, e, flags) != IRBF_OK) { ++k; break; }
    }
    return k;
}

int irbf_sim_step_torque(const irbf_sim* s, irbf_sim_state* st, const double* tau)
{
    if (!st) return IRBF_SIM_BAD_SETUP;
    if (!setup_valid(s, 0) || !tau) return st->status = IRBF_SIM_BAD_SETUP;
    if (st->status != IRBF_SIM_OK) return st->status;
    const int n = s->plant->n;
    int flags[IRBF_MAX_DOF];
    for (int j = 0; j < n; ++j)
        if (!isfinite(tau[j])) return IRBF_SIM_BAD_SETUP;  /* refused; the state is untouched */
    for (int j = 0; j < n; ++j) st->tau[j] = tau[j];
    saturate(s, st->tau, flags);
    for (int j = 0; j < n; ++j)
        if (flags[j]) st->sat_time[j] += s->dt * s->substeps;
    for (int sub = 0; sub < s->substeps; ++sub)
        if (integrate_step(s, st, st->tau, NULL) != IRBF_OK) return st->status;
    return IRBF_OK;
}

int irbf_sim_rhs(const irbf_sim* s, double t, const double* x, const double* tau_held,
                 double* xdot, double* tau)
{
    if (!setup_valid(s, tau_held == NULL) || !x || !xdot) return IRBF_ERR_INPUT;
    return derivative(s, t, x, NULL, tau_held, xdot, tau, NULL, NULL);
}

long irbf_sim_rhs_batch(const irbf_sim* s, long count, const double* t, const double* x,
                        const double* tau_held, double* xdot, double* tau)
{
    if (!setup_valid(s, tau_held == NULL) || !t || !x || !xdot) return count > 0 ? 1 : 0;
    const size_t n = (size_t)s->plant->n, m = 3 * n;
    for (long i = 0; i < count; ++i)
        if (derivative(s, t[i], x + i * m, NULL, tau_held, xdot + i * m,
                       tau ? tau + i * n : NULL, NULL, NULL) != IRBF_OK)
            return i + 1;
    return 0;
}
