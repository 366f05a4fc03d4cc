/* sdirk3.c: the implicit integrator of the simulator, for stiff loops (see sim.h). */
#include <float.h>
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "linalg.h"
#include "sim_internal.h"

/* ---- SDIRK3: Alexander's 3-stage, L-stable, stiffly accurate, order 3 --------------------
 * Stage i solves Y = base_i + h gamma f(t + c_i h, Y) by simplified Newton with the matrix
 * I - h gamma J, J = df/dx (analytic: irbfi_derivative_jacobian) at a step start. The policy
 * is Hairer & Wanner's (Solving ODEs II, IV.8): the contraction rate theta = |dY_k| / |dY_k-1|
 * gives the error left, eta |dY_k| with eta = theta / (1 - theta), which stops the iteration
 * (the first iteration uses the last stage's eta^0.8); a stage that contracts slower than
 * THETA_REFRESH, or takes more than NEWTON_SLOW iterations, asks for a fresh J (now, at the
 * step start, if J is older than the step; else at the next step), and a stale J that cannot
 * reach the tolerance within NEWTON_MAX iterations at its rate is dropped at once. The
 * Jacobian is cheap next to the iterations it saves: the analytic J costs a few residuals.
 * L-stability damps the unresolved poles (PD on a light wrist) instead of
 * amplifying them as an explicit step does.
 * Torque saturation makes f only piecewise smooth: where a joint's clip switches inside the
 * step, the Jacobian of the step start is wrong on the other side of the kink and simplified
 * Newton can cycle. A stage that does not converge is retried with a fresh Jacobian, then by a
 * damped full Newton (Jacobian at every iterate, backtracking on the residual); a step whose
 * stage still fails is split in halves, each integrated by the same method, up to IRBF_SDIRK_SPLITS
 * levels. The outer grid (dt) is kept, so samples stay at the same times. */

#define SDIRK_GAMMA 0.43586652150845899942
#define NEWTON_MAX 8          /* iterations before refactoring with a fresh Jacobian */
#define NEWTON_SLOW 3         /* more than this: refresh the Jacobian */
#define THETA_REFRESH 0.002   /* a converged stage contracting slower: refresh the Jacobian */
#define NEWTON_TOL 1e-12      /* on |dY| / (1 + |Y|), unless s->newton_tol is set */
/* With a looser s->newton_tol the iteration needs fewer contractions to reach it, so a
 * slower rate is still cheap: a fresh J (a few residuals, a factorisation and an inverse)
 * only pays below this rate. Measured on the robustness study's PID + G at 20 ms with a
 * 1e-9 tolerance: Jacobians 220 -> 70 a run, 2.6 -> 1.8 ms. */
#define THETA_REFRESH_LOOSE 0.05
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

/* Invert I - hg J at (t, x) for the step gamma h = hg (into st->jac_lu, transposed), J the
 * closed-loop Jacobian: analytic (irbfi_derivative_jacobian), or by forward differences when
 * s->fd_jacobian is set.
 * Returns IRBF_OK, the evaluation's status, or IRBF_ERR_OUTPUT for a singular matrix. */
static int sdirk_refactor(const irbf_sim* s, irbf_sim_state* st, const double* tau_held,
                          double t, const double* x, double hg)
{
    const int m = 3 * s->plant->n;
    double a[9 * IRBF_MAX_DOF * IRBF_MAX_DOF];
    st->jac_valid = 0;
    int rc = s->fd_jacobian ? irbfi_derivative_jacobian_fd(s, t, x, st->noise, tau_held, a)
                            : irbfi_derivative_jacobian(s, t, x, st->noise, tau_held, a);
    if (rc != IRBF_OK) return rc;
    for (int i = 0; i < m * m; ++i) a[i] *= -hg;
    for (int i = 0; i < m; ++i) a[i * m + i] += 1.0;
    st->jacobians += 1;
    st->jac_valid = irbfi_lu_factor_perm(a, st->jac_piv, m);
    /* The inverse, not the factors: the Newton iterations outnumber the factorisations
     * about 70 to 1, and a product with the inverse is m independent sums. */
    if (st->jac_valid) irbfi_lu_inverse_t(a, st->jac_piv, m, st->jac_lu);
    st->jac_hg = hg;
    return st->jac_valid ? IRBF_OK : IRBF_ERR_OUTPUT;
}

/* The Newton tolerance of s: its own, or NEWTON_TOL. */
static double newton_tol(const irbf_sim* s)
{
    return s->newton_tol > 0.0 ? s->newton_tol : NEWTON_TOL;
}

/* Largest |v_i| / (tol (1 + |y_i|)) (NaN: infinite); *at receives its index. */
static double scaled_norm(int m, const double* v, const double* y, double tol, int* at)
{
    double worst = 0.0;
    for (int i = 0; i < m; ++i) {
        double w = fabs(v[i]) / (tol * (1.0 + fabs(y[i])));
        if (!(w <= worst)) { worst = isnan(w) ? INFINITY : w; *at = i; }
    }
    return worst;
}

/* The stage residual r = base + hg f(t, y) - y; ref (3n): the reference at t, or NULL (the
 * derivative evaluates it). Returns the derivative's status. */
static int stage_residual(const irbf_sim* s, irbf_sim_state* st, const double* tau_held,
                          const double* ref, double t, double hg, const double* base,
                          const double* y, double* r)
{
    const int m = 3 * s->plant->n;
    double f[3 * IRBF_MAX_DOF];
    int rc = irbfi_derivative(s, t, y, st->noise, tau_held, f, NULL, NULL, ref);
    if (rc != IRBF_OK) return rc;
    for (int i = 0; i < m; ++i) r[i] = base[i] + hg * f[i] - y[i];
    return IRBF_OK;
}

/* Simplified Newton on stage Y = base + hg f(t, Y) from the guess in y, with the stored
 * factors. Returns the iterations used (> 0) once converged, SDIRK_FAILED if not (or stalled
 * on a stale Jacobian, or a loop evaluation failed at an iterate: *rc_out gets its status).
 * Converged: the error left (eta |dY|, or |dY| when that is smaller) is below tolerance, or,
 * with a fresh Jacobian, the update has stalled at the round-off floor of f (the wrist's
 * M^-1 is ~1e5, so f carries absolute round-off far above eps |Y|). *theta: the last
 * contraction rate (0 after one iteration); *worst: the component farthest from convergence. */
static int sdirk_newton(const irbf_sim* s, irbf_sim_state* st, const double* tau_held,
                        const double* ref, double t, double hg, const double* base, double* y,
                        int fresh, double* theta_out, int* worst_at, int* rc_out)
{
    const int m = 3 * s->plant->n;
    double r[3 * IRBF_MAX_DOF], previous = INFINITY;
    double eta = pow(fmax(st->newton_eta, DBL_EPSILON), 0.8);  /* H & W's first estimate */
    *theta_out = 0.0;
    for (int it = 1; it <= NEWTON_MAX; ++it) {
        int rc = stage_residual(s, st, tau_held, ref, t, hg, base, y, r);
        if (rc != IRBF_OK) { *rc_out = rc; return SDIRK_FAILED; }
        st->newton_iterations += 1;
        double d[3 * IRBF_MAX_DOF];
        irbfi_inverse_t_apply(st->jac_lu, m, r, d);
        for (int i = 0; i < m; ++i) y[i] += d[i];
        double worst = scaled_norm(m, d, y, newton_tol(s), worst_at);
        if (it > 1) {
            double theta = worst / previous;
            *theta_out = theta;
            if (!(theta <= 0.5))  /* stalled: round-off if J is fresh, else J is stale */
                return fresh && worst <= NEWTON_FLOOR ? it : SDIRK_FAILED;
            eta = theta / (1.0 - theta);
            /* A stale J that cannot reach the tolerance in the iterations left: drop it now. */
            if (!fresh && pow(theta, NEWTON_MAX - it) * eta * worst > 1.0) return SDIRK_FAILED;
        }
        if (worst <= 1.0 || eta * worst <= 1.0) {
            st->newton_eta = eta;
            return it;
        }
        previous = worst;
    }
    return SDIRK_FAILED;
}

/* Damped full Newton from y: the Jacobian at every iterate (the active side of each torque
 * clip), the update halved until the residual decreases, so a piecewise-smooth f cannot make
 * it cycle. Returns the iterations (> 0) or SDIRK_FAILED (as sdirk_newton). */
static int sdirk_newton_damped(const irbf_sim* s, irbf_sim_state* st, const double* tau_held,
                               const double* ref, double t, double hg, const double* base,
                               double* y, int* worst_at, int* rc_out)
{
    const int m = 3 * s->plant->n;
    double r[3 * IRBF_MAX_DOF], dy[3 * IRBF_MAX_DOF], yt[3 * IRBF_MAX_DOF];
    double rt[3 * IRBF_MAX_DOF];
    int at = 0, rc = stage_residual(s, st, tau_held, ref, t, hg, base, y, r);
    if (rc != IRBF_OK) { *rc_out = rc; return SDIRK_FAILED; }
    double res = scaled_norm(m, r, y, newton_tol(s), &at);
    for (int it = 1; it <= NEWTON_DAMPED_MAX; ++it) {
        if ((rc = sdirk_refactor(s, st, tau_held, t, y, hg)) != IRBF_OK) {
            *rc_out = rc;
            return SDIRK_FAILED;
        }
        irbfi_inverse_t_apply(st->jac_lu, m, r, dy);
        double lambda = 1.0, res_t = INFINITY;
        for (int k = 0; k <= NEWTON_BACKTRACK; ++k, lambda *= 0.5) {
            for (int i = 0; i < m; ++i) yt[i] = y[i] + lambda * dy[i];
            st->newton_iterations += 1;
            rc = stage_residual(s, st, tau_held, ref, t, hg, base, yt, rt);
            res_t = rc == IRBF_OK ? scaled_norm(m, rt, yt, newton_tol(s), &at) : INFINITY;
            if (res_t < res) break;
        }
        double step = lambda * scaled_norm(m, dy, y, newton_tol(s), worst_at);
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
    const int n = s->plant->n, m = 3 * n;
    const double hg = h * SDIRK_GAMMA;
    double k[3][3 * IRBF_MAX_DOF], base[3 * IRBF_MAX_DOF];
    int jac_here = 0, refresh_next = 0;  /* J factored at (t, x); a fresh J wanted next step */
    for (int stage = 0; stage < 3; ++stage) {
        for (int i = 0; i < m; ++i) {
            base[i] = x[i];
            for (int j = 0; j < stage; ++j) base[i] += h * SDIRK_A[stage][j] * k[j][i];
            const double* kp = stage ? k[stage - 1] : (st->k_valid ? st->k_last : NULL);
            xs[i] = base[i] + (kp ? hg * kp[i] : 0.0);  /* predictor */
        }
        double ts = t + SDIRK_C[stage] * h, ref_at[3 * IRBF_MAX_DOF];
        /* The stage time is fixed through its Newton iterations: the reference once (a
         * failed evaluation is left to the derivative, which reports it as before). */
        const double* ref = !tau_held && irbf_traj_eval(s->traj, ts, ref_at, ref_at + n,
                                                        ref_at + 2 * n, NULL) == IRBF_OK
                          ? ref_at : NULL;
        int used = SDIRK_FAILED;
        double theta = 0.0;
        for (int attempt = 0; attempt < 2 && used == SDIRK_FAILED; ++attempt) {
            int fresh = !st->jac_valid || st->jac_hg != hg || attempt, rc = IRBF_OK;
            if (fresh && (rc = sdirk_refactor(s, st, tau_held, t, x, hg)) != IRBF_OK)
                return rc;  /* the loop fails at the (valid) step start itself */
            jac_here |= fresh;
            if (attempt) memcpy(xs, base, (size_t)m * sizeof(double));
            used = sdirk_newton(s, st, tau_held, ref, ts, hg, base, xs, fresh, &theta,
                                worst_at, rc_out);
        }
        if (used == SDIRK_FAILED) {  /* simplified Newton fails even with a fresh J */
            memcpy(xs, base, (size_t)m * sizeof(double));
            *rc_out = IRBF_OK;
            used = sdirk_newton_damped(s, st, tau_held, ref, ts, hg, base, xs, worst_at,
                                       rc_out);
            st->jac_valid = 0;  /* factored at a stage iterate: not for the next stage */
            jac_here = 0;
            if (used == SDIRK_FAILED) return SDIRK_FAILED;
        }
        *rc_out = IRBF_OK;
        const double refresh = s->newton_tol > NEWTON_TOL ? THETA_REFRESH_LOOSE : THETA_REFRESH;
        if (used > NEWTON_SLOW || theta > refresh) {  /* J has aged */
            if (jac_here) refresh_next = 1;  /* already at this step start: at the next one */
            else st->jac_valid = 0;          /* refresh it for the next stage */
        }
        for (int i = 0; i < m; ++i) k[stage][i] = (xs[i] - base[i]) / hg;
    }
    if (refresh_next) st->jac_valid = 0;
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
    if (!irbfi_state_ok(s, mid)) {  /* an intermediate state blew up: reported by the caller */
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
    if (rc == IRBF_TASK_SINGULAR) return irbfi_mark_failed(s, st, st->x, rc, t);
    const int n = s->plant->n;
    st->status = IRBF_SIM_NO_CONVERGENCE;
    st->bad_joint = worst_at % n;
    st->bad_what = IRBF_BAD_Q + worst_at / n;  /* _Q, _QD or _Z: the least converged part */
    st->bad_time = t;
    return st->status;
}

int irbfi_sdirk3_step(const irbf_sim* s, irbf_sim_state* st, const double* tau_held, double t,
                      const double* x, double* xs, double* xn)
{
    int worst_at = 0, rc_iter = IRBF_OK;
    double t_fail = t;
    int rc = sdirk_span(s, st, tau_held, t, s->dt, x, xs, xn, IRBF_SDIRK_SPLITS, &worst_at,
                        &rc_iter, &t_fail);
    return rc == SDIRK_FAILED ? mark_no_convergence(s, st, worst_at, rc_iter, t_fail) : rc;
}
