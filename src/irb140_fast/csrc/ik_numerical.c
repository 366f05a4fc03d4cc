/* ik_numerical.c: Levenberg-Marquardt IK for any chain (see ik_numerical.h). */
#include <math.h>
#include <string.h>

#include "ik_numerical.h"
#include "linalg.h"
#include "rng.h"

#define NMAX IRBF_MAX_DOF
#define PI 3.14159265358979323846
#define LAMBDA_FLOOR 1e-12  /* keeps J J^T + lambda I positive definite at singularities */
#define MU_START 1.0
#define MU_MAX 1e10         /* a step this damped is no step: the attempt has stalled */

/* The model's kernels, on the robot's run-time model vector theta (its tool slot matters here). */
static int model_fk(const irbf_model* m, const double* theta, const double* q, double* T)
{
    return m->fk(theta, q, T);
}

static int model_fk_all(const irbf_model* m, const double* theta, const double* q, double* T)
{
    return m->fk_all(theta, q, T);
}

static int model_jacobian(const irbf_model* m, const double* theta, const double* q, double* J)
{
    return m->jacobian(theta, q, J);
}

typedef struct {
    const irbf_model* m;
    const double* theta;
    const double* lower;
    const double* upper;
    irbf_ikn_options opt;
    int n;
    double reach;        /* bound on |p - origin of joint 1| over all q (inf if unbounded) */
    double origin[3];    /* the first joint frame's origin at q = 0 */
} context;

typedef struct {
    double q[NMAX];
    double e[6];
    double E;            /* |e|^2 / 2 */
    double ep, er;       /* |position error| m, rotation angle rad */
} point;

void irbf_ikn_default_options(irbf_ikn_options* o)
{
    o->tol_position = 1e-10;
    o->tol_rotation = 1e-10;
    o->max_iterations = 60;
    o->max_attempts = 200;
    o->posture_gain = 0.1;
    o->rng_seed = 0;
}

/* The pose error (the SO(3) log is the simulator's, linalg.h) ---------------------------- */

/* e = (p* - p; log(R* R^T)) at p->q; returns the fk status. */
static int evaluate(const context* c, const double* Td, point* p)
{
    double T[16], D[9];
    int rc = model_fk(c->m, c->theta, p->q, T);
    if (rc != IRBF_OK) return rc;
    for (int i = 0; i < 3; ++i) {
        p->e[i] = Td[4 * i + 3] - T[4 * i + 3];
        for (int j = 0; j < 3; ++j)
            D[3 * i + j] = Td[4 * i] * T[4 * j] + Td[4 * i + 1] * T[4 * j + 1]
                           + Td[4 * i + 2] * T[4 * j + 2];
    }
    irbfi_log_so3(D, p->e + 3);
    double a = 0.0, b = 0.0;
    for (int i = 0; i < 3; ++i) {
        a += p->e[i] * p->e[i];
        b += p->e[3 + i] * p->e[3 + i];
    }
    p->ep = sqrt(a);
    p->er = sqrt(b);
    p->E = 0.5 * (a + b);
    return IRBF_OK;
}

static int converged(const context* c, const point* p)
{
    return p->ep <= c->opt.tol_position && p->er <= c->opt.tol_rotation;
}

/* Damped least squares ----------------------------------------------------------------- */

/* y = (J J^T + lambda I)^-1 r for the 6 x n J (the factor L of J J^T + lambda I given). */
static void solve6(const double* L, const double* r, double* y)
{
    memcpy(y, r, 6 * sizeof *y);
    irbfi_cholesky_solve(L, 6, y, 1);
}

/* The damped step dq for error e with Jacobian J (columns of held joints zeroed), plus
 * for n > 6 the null-space pull g (I - J+ J) z. Returns 0 if the system is not SPD. */
static int dls_step(int n, const double* J, const double* e, double lambda, const double* z,
                    double g, double* dq)
{
    double A[NMAX * NMAX];
    if (n <= 6) {  /* (J^T J + lambda I) dq = J^T e */
        for (int i = 0; i < n; ++i) {
            for (int j = 0; j <= i; ++j) {
                double s = 0.0;
                for (int r = 0; r < 6; ++r) s += J[n * r + i] * J[n * r + j];
                A[n * i + j] = A[n * j + i] = s + (i == j ? lambda : 0.0);
            }
            double b = 0.0;
            for (int r = 0; r < 6; ++r) b += J[n * r + i] * e[r];
            dq[i] = b;
        }
        if (!irbfi_cholesky_factor(A, n)) return 0;
        irbfi_cholesky_solve(A, n, dq, 1);
        return 1;
    }
    for (int r = 0; r < 6; ++r)  /* dq = J^T (J J^T + lambda I)^-1 e */
        for (int s = 0; s <= r; ++s) {
            double acc = 0.0;
            for (int j = 0; j < n; ++j) acc += J[n * r + j] * J[n * s + j];
            A[6 * r + s] = A[6 * s + r] = acc + (r == s ? lambda : 0.0);
        }
    if (!irbfi_cholesky_factor(A, 6)) return 0;
    double y[6], Jz[6];
    for (int r = 0; r < 6; ++r) {
        double acc = 0.0;
        for (int j = 0; j < n; ++j) acc += J[n * r + j] * z[j];
        Jz[r] = acc;
    }
    solve6(A, e, y);
    double yz[6];
    solve6(A, Jz, yz);
    for (int j = 0; j < n; ++j) {
        double a = 0.0, b = 0.0;
        for (int r = 0; r < 6; ++r) {
            a += J[n * r + j] * y[r];
            b += J[n * r + j] * yz[r];
        }
        dq[j] = a + g * (z[j] - b);
    }
    return 1;
}

static double clampd(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

/* One projected step from cur: joints at a limit whose step points outwards are held
 * (their columns dropped) and the step re-solved once. Returns 0 if no step exists. */
static int projected_step(const context* c, const point* cur, const double* J,
                          const double* rest, double lambda, double* qn)
{
    const int n = c->n;
    double Jm[6 * NMAX], dq[NMAX], z[NMAX];
    double g = n > 6 && rest ? c->opt.posture_gain * (cur->ep + cur->er < 1.0
                                                      ? cur->ep + cur->er : 1.0) : 0.0;
    for (int j = 0; j < n; ++j) z[j] = rest ? rest[j] - cur->q[j] : 0.0;
    memcpy(Jm, J, 6 * n * sizeof *J);
    for (int pass = 0; pass < 2; ++pass) {
        if (!dls_step(n, Jm, cur->e, lambda, z, g, dq)) return 0;
        int held = 0;
        for (int j = 0; j < n; ++j) {
            double x = cur->q[j] + dq[j];
            int out = (x > c->upper[j] && cur->q[j] >= c->upper[j])
                      || (x < c->lower[j] && cur->q[j] <= c->lower[j]);
            if (out && pass == 0) {
                for (int r = 0; r < 6; ++r) Jm[n * r + j] = 0.0;
                z[j] = 0.0;
                held = 1;
            }
        }
        if (!held) break;
    }
    for (int j = 0; j < n; ++j) qn[j] = clampd(cur->q[j] + dq[j], c->lower[j], c->upper[j]);
    return 1;
}

/* One LM attempt from p->q (inside the limits): returns 1 on convergence; *used counts the
 * steps. p ends at the best point reached. */
static int attempt(const context* c, const double* Td, const double* rest, point* p,
                   int budget, int* used)
{
    double J[6 * NMAX];
    double mu = MU_START;
    int accepted = 0;
    point trial;
    if (evaluate(c, Td, p) != IRBF_OK) return 0;
    double window = p->E;  /* the error 10 accepted steps ago: the progress check */
    while (*used < budget) {
        if (converged(c, p)) return 1;
        if (model_jacobian(c->m, c->theta, p->q, J) != IRBF_OK) return 0;
        for (;;) {  /* retry with more damping until the error decreases */
            if (*used >= budget) return 0;
            ++*used;
            if (!projected_step(c, p, J, rest, mu * p->E + LAMBDA_FLOOR, trial.q)) return 0;
            if (evaluate(c, Td, &trial) == IRBF_OK && trial.E < p->E) {
                *p = trial;
                mu = mu * 0.25 > 1e-6 ? mu * 0.25 : 1e-6;
                break;
            }
            if (converged(c, p)) return 1;
            mu *= 8.0;
            if (mu > MU_MAX) return 0;  /* a local minimum (or a limit) holds it */
        }
        if (++accepted % 10 == 0) {  /* stalled: less than a 2x gain over 10 steps */
            if (p->E > 0.5 * window && !converged(c, p)) return 0;
            window = p->E;
        }
    }
    return converged(c, p);
}

/* Reach ------------------------------------------------------------------------------------ */

/* Sum of the distances between consecutive joint origins (and the tool) at q = 0, plus
 * every prismatic stroke: no configuration puts the tool farther from joint 1's origin.
 * Prismatic joints are those whose Jacobian column has no angular part. */
static int reach_bound(context* c)
{
    const int n = c->n;
    double q0[NMAX], F[(NMAX + 1) * 16], J[6 * NMAX];
    for (int j = 0; j < n; ++j) q0[j] = 0.0;
    if (model_fk_all(c->m, c->theta, q0, F) != IRBF_OK) return 0;
    if (model_jacobian(c->m, c->theta, q0, J) != IRBF_OK) return 0;
    double sum = 0.0;
    for (int i = 0; i < n; ++i) {
        double d2 = 0.0, w2 = 0.0;
        for (int k = 0; k < 3; ++k) {
            double d = F[16 * (i + 1) + 4 * k + 3] - F[16 * i + 4 * k + 3];
            d2 += d * d;
            w2 += J[n * (3 + k) + i] * J[n * (3 + k) + i];
        }
        sum += sqrt(d2);
        if (w2 < 1e-24) sum += fmax(fabs(c->lower[i]), fabs(c->upper[i]));
    }
    for (int k = 0; k < 3; ++k) c->origin[k] = F[4 * k + 3];
    c->reach = sum;
    return 1;
}

static int out_of_reach(const context* c, const double* Td)
{
    double d2 = 0.0;
    for (int k = 0; k < 3; ++k) {
        double d = Td[4 * k + 3] - c->origin[k];
        d2 += d * d;
    }
    return sqrt(d2) > c->reach * (1.0 + 1e-9) + 1e-9;
}

/* Setup and checks ----------------------------------------------------------------------- */

static int finite_all(const double* a, int k)
{
    for (int i = 0; i < k; ++i) if (!isfinite(a[i])) return 0;
    return 1;
}

static int options_valid(const irbf_ikn_options* o)
{
    return o->tol_position > 0.0 && o->tol_rotation > 0.0 && isfinite(o->tol_position)
           && isfinite(o->tol_rotation) && o->max_iterations >= 1 && o->max_attempts >= 1
           && o->posture_gain >= 0.0 && isfinite(o->posture_gain);
}

static int setup(context* c, const irbf_model* m, const double* theta, const double* lower,
                 const double* upper, const irbf_ikn_options* o)
{
    if (!m || !theta || !lower || !upper || m->n < 1 || m->n > NMAX) return 0;
    if (!m->fk || !m->fk_all || !m->jacobian) return 0;
    c->m = m;
    c->theta = theta;
    c->lower = lower;
    c->upper = upper;
    c->n = m->n;
    if (o) c->opt = *o; else irbf_ikn_default_options(&c->opt);
    if (!options_valid(&c->opt)) return 0;
    for (int j = 0; j < c->n; ++j)
        if (isnan(lower[j]) || isnan(upper[j]) || !(lower[j] <= upper[j])
            || lower[j] == INFINITY || upper[j] == -INFINITY) return 0;
    return reach_bound(c);
}

static void random_configuration(const context* c, unsigned long long* s, double* q)
{
    for (int j = 0; j < c->n; ++j) {
        double lo = fmax(c->lower[j], -PI), hi = fmin(c->upper[j], PI);
        if (lo > hi) lo = hi = clampd(0.0, c->lower[j], c->upper[j]);  /* range beyond +-pi */
        q[j] = lo + (hi - lo) * irbfi_rng_uniform(s);
    }
}

/* The pose's attempts: the seed, then random restarts; the best point in *best. */
static int solve_pose(const context* c, const double* Td, const double* seed,
                      const double* rest, unsigned long long stream, point* best, int* used)
{
    const int n = c->n;
    unsigned long long s[4];
    point p;
    int far = out_of_reach(c, Td);
    int attempts = far ? 1 : c->opt.max_attempts;
    irbfi_rng_seed(s, stream);
    *used = 0;
    best->E = INFINITY;
    for (int j = 0; j < n; ++j) p.q[j] = clampd(seed[j], c->lower[j], c->upper[j]);
    for (int a = 0; a < attempts; ++a) {
        int budget = *used + c->opt.max_iterations;
        if (a > 0) random_configuration(c, s, p.q);
        int ok = attempt(c, Td, rest ? rest : seed, &p, budget, used);
        if (p.E < best->E || (ok && !converged(c, best))) *best = p;
        if (ok) return IRBF_IKN_CONVERGED;
    }
    if (best->E == INFINITY) {  /* every evaluation failed: report the projected seed */
        for (int j = 0; j < n; ++j) best->q[j] = clampd(seed[j], c->lower[j], c->upper[j]);
        best->ep = best->er = NAN;
    }
    return far ? IRBF_IKN_UNREACHABLE : IRBF_IKN_NOT_CONVERGED;
}

static void write_result(int n, const point* p, int st, int used, double* q, int* status,
                         double* residual, int* iterations)
{
    memcpy(q, p->q, n * sizeof *q);
    *status = st;
    residual[0] = p->ep;
    residual[1] = p->er;
    if (iterations) *iterations = used;
}

int irbf_ikn_solve(const irbf_model* m, const double* theta, const double* lower,
                   const double* upper, const irbf_ikn_options* options, const double* T,
                   const double* seed, const double* rest, double* q, int* status,
                   double* residual, int* iterations)
{
    context c;
    if (!T || !seed || !q || !status || !residual) return IRBF_ERR_INPUT;
    if (!setup(&c, m, theta, lower, upper, options)) return IRBF_ERR_INPUT;
    if (!finite_all(T, 16) || !finite_all(seed, c.n) || (rest && !finite_all(rest, c.n)))
        return IRBF_ERR_INPUT;
    point best;
    int used;
    int st = solve_pose(&c, T, seed, rest, c.opt.rng_seed, &best, &used);
    write_result(c.n, &best, st, used, q, status, residual, iterations);
    return IRBF_OK;
}

long irbf_ikn_solve_batch(long count, const irbf_model* m, const double* theta,
                          const double* lower, const double* upper,
                          const irbf_ikn_options* options, const double* T,
                          const double* seed, int track, const double* rest, double* q,
                          int* status, double* residual, int* iterations)
{
    context c;
    if (count <= 0) return 0;
    if (!T || !seed || !q || !status || !residual) return 1;
    if (!setup(&c, m, theta, lower, upper, options)) return 1;
    const int n = c.n;
    if (rest && !finite_all(rest, n)) return 1;
    for (long i = 0; i < count; ++i) {
        const double* Ti = T + 16 * i;
        const double* si = track ? (i ? q + n * (i - 1) : seed) : seed + n * i;
        if (!finite_all(Ti, 16) || ((i == 0 || !track) && !finite_all(si, n))) return i + 1;
        point best;
        int used;
        int st = solve_pose(&c, Ti, si, rest, c.opt.rng_seed + (unsigned long long)i,
                            &best, &used);
        write_result(n, &best, st, used, q + n * i, status + i, residual + 2 * i,
                     iterations ? iterations + i : NULL);
    }
    return 0;
}
