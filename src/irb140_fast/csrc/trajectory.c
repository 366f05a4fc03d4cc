/* trajectory.c: joint reference trajectories, piecewise polynomials (see sim.h). */
#include <math.h>
#include <stddef.h>

#include "sim_internal.h"

int irbfi_traj_valid(const irbf_traj* tr)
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
static void poly_eval3(const double* c, int ncoef, double s, double* out)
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

/* The same recurrences without the third derivative (p3 feeds none of p0..p2, so these are
 * the same numbers): what the simulator's loop asks for at every sample. */
static void poly_eval2(const double* c, int ncoef, double s, double* out)
{
    double p0 = 0.0, p1 = 0.0, p2 = 0.0;
    for (int i = ncoef - 1; i >= 0; --i) {
        p2 = p2 * s + p1;
        p1 = p1 * s + p0;
        p0 = p0 * s + c[i];
    }
    out[0] = p0; out[1] = p1; out[2] = 2.0 * p2; out[3] = 0.0;
}

int irbf_traj_eval(const irbf_traj* tr, double t, double* q, double* qd, double* qdd,
                   double* qddd)
{
    if (!irbfi_traj_valid(tr) || !isfinite(t)) return IRBF_ERR_INPUT;
    const int n = tr->n, nc = tr->ncoef;
    double t_first = tr->breaks[0], t_last = tr->breaks[tr->segments];
    int hold = (t < t_first) || (t > t_last);
    double tc = t < t_first ? t_first : (t > t_last ? t_last : t);
    int k = traj_segment(tr, tc);
    double s = tc - tr->breaks[k];
    for (int j = 0; j < n; ++j) {
        double v[4];
        const double* c = tr->coef + ((size_t)k * n + j) * nc;
        if (qddd) poly_eval3(c, nc, s, v);
        else poly_eval2(c, nc, s, v);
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
    if (!irbfi_traj_valid(tr) || !t) return count > 0 ? 1 : 0;
    const size_t n = (size_t)tr->n;
    for (long i = 0; i < count; ++i) {
        size_t o = (size_t)i * n;
        if (irbf_traj_eval(tr, t[i], q ? q + o : NULL, qd ? qd + o : NULL,
                           qdd ? qdd + o : NULL, qddd ? qddd + o : NULL) != IRBF_OK)
            return i + 1;
    }
    return 0;
}
