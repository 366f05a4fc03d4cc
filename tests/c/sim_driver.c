/* Memory-safety driver for the simulator C (sim.h), run under ASan+UBSan and valgrind
 * (make sanitize). Every array (trajectory breaks and coefficients, gains, limits, noise,
 * recorded samples, the state itself) is heap-allocated at exactly its documented size.
 * Covers every entry point: trajectory evaluation (inside, before, after, NaN time, NULL
 * outputs, malformed trajectories), every controller kind, full runs for every integrator x
 * control mode x controller, zero and long runs, every rejected setup, divergence to a
 * bound and to inf (stopping early without writing past the last sample), NaN states,
 * torque stepping (NaN torques refused, state kept) and the right-hand side (single, batch,
 * empty, NaN rows), and the task-space controller: Cartesian path evaluation (line, arc,
 * malformed paths), the task acceleration and torque (regular, wrist-singular, NaN), and
 * runs under it (tracking a reachable line; a singular path reported as such); the
 * closed-loop Jacobian (every controller kind, analytic against finite differences, held
 * torque, rejected inputs), the LQR controller (its table, a malformed one) and SDIRK3 on
 * the task and LQR loops with either Newton matrix; runs in lockstep (irbf_sim_run_group)
 * against the same runs alone. */
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "irb140.h"
#include "sim.h"

#define N IRB140_NDOF
#define SEGMENTS 3
#define NCOEF 6

static const double LOWER[N] = {-3.14159265, -1.57079633, -4.01425728, -3.4906585,
                                -2.00712864, -6.98131701};
static const double UPPER[N] = {3.14159265, 1.91986218, 0.87266463, 3.4906585, 2.00712864,
                                6.98131701};
static const double EFFORT[N] = {200, 350, 150, 40, 40, 25};

typedef struct setup {
    irbf_traj traj;
    irbf_controller ctrl;
    irbf_sim sim;
    double *breaks, *coef, *k0, *k1, *ki, *tau_limit, *lower, *upper, *noise_q, *noise_qd;
} setup;

static double* copy_of(const double* src, long count)
{
    double* p = check_fill(count, 0.0);
    memcpy(p, src, sizeof(double) * (size_t)count);
    return p;
}

/* A smooth reference: SEGMENTS segments of small random polynomials about 0.2 rad. */
static void make_setup(setup* s, unsigned* seed, int kind, int integrator, int mode)
{
    memset(s, 0, sizeof *s);
    s->breaks = check_fill(SEGMENTS + 1, 0.0);
    for (int k = 0; k <= SEGMENTS; ++k) s->breaks[k] = 0.05 * k;
    s->coef = check_doubles(SEGMENTS * N * NCOEF, 0.1, seed);
    for (long i = 0; i < SEGMENTS * N * NCOEF; i += NCOEF) s->coef[i] += 0.2;
    s->traj.n = N;
    s->traj.segments = SEGMENTS;
    s->traj.ncoef = NCOEF;
    s->traj.breaks = s->breaks;
    s->traj.coef = s->coef;
    s->k0 = check_fill(N, kind == IRBF_CTRL_PD ? 50.0 : 400.0);
    s->k1 = check_fill(N, kind == IRBF_CTRL_PD ? 0.5 : 40.0);
    s->ki = check_fill(N, 1.0);
    s->ctrl.kind = kind;
    s->ctrl.gravity = 1;
    s->ctrl.model = irb140_model();
    s->ctrl.k0 = s->k0;
    s->ctrl.k1 = s->k1;
    s->ctrl.ki = s->ki;
    s->tau_limit = copy_of(EFFORT, N);
    s->lower = copy_of(LOWER, N);
    s->upper = copy_of(UPPER, N);
    s->noise_q = check_fill(N, 1e-4);
    s->noise_qd = check_fill(N, 1e-3);
    s->sim.plant = irb140_model();
    s->sim.control = &s->ctrl;
    s->sim.traj = &s->traj;
    s->sim.integrator = integrator;
    s->sim.mode = mode;
    s->sim.dt = 5e-4;
    s->sim.substeps = 2;
    s->sim.tau_limit = s->tau_limit;
    s->sim.q_lower = s->lower;
    s->sim.q_upper = s->upper;
    s->sim.noise_q = s->noise_q;
    s->sim.noise_qd = s->noise_qd;
    s->sim.blowup = 1e6;
}

static void free_setup(setup* s)
{
    double* all[] = {s->breaks, s->coef, s->k0, s->k1, s->ki, s->tau_limit, s->lower,
                     s->upper, s->noise_q, s->noise_qd};
    for (size_t i = 0; i < sizeof all / sizeof all[0]; ++i) free(all[i]);
}

static irbf_sim_state* new_state(const double* q0, double t0)
{
    irbf_sim_state* st = malloc(sizeof *st);
    memset(st, 0, sizeof *st);
    st->t0 = t0;
    for (int j = 0; j < N; ++j) st->x[j] = q0 ? q0[j] : 0.2;
    irbf_sim_seed(st, 42u);
    check_called("irbf_sim_seed", 1);
    return st;
}

/* Recorded samples: exactly count rows of each output. */
typedef struct samples {
    long count;
    double *t, *q, *qd, *qdd, *tau, *q_ref;
} samples;

static samples new_samples(long count)
{
    samples r = {count, check_fill(count, -7.0), check_fill(count * N, -7.0),
                 check_fill(count * N, -7.0), check_fill(count * N, -7.0),
                 check_fill(count * N, -7.0), check_fill(count * N, -7.0)};
    return r;
}

static void free_samples(samples* r)
{
    free(r->t);
    free(r->q);
    free(r->qd);
    free(r->qdd);
    free(r->tau);
    free(r->q_ref);
}

static long run(const irbf_sim* s, irbf_sim_state* st, long periods, samples* r)
{
    long written = r ? irbf_sim_run(s, st, periods, r->t, r->q, r->qd, r->qdd, r->tau, r->q_ref)
                     : irbf_sim_run(s, st, periods, NULL, NULL, NULL, NULL, NULL, NULL);
    check_called("irbf_sim_run", written);  /* samples written */
    return written;
}

static int all_finite(const double* a, long count)
{
    for (long i = 0; i < count; ++i)
        if (!isfinite(a[i])) return 0;
    return 1;
}

/* ---- Trajectories ------------------------------------------------------------------------ */

static void trajectories(unsigned* seed)
{
    setup s;
    make_setup(&s, seed, IRBF_CTRL_FLAT, IRBF_INT_RK4, IRBF_CONTROL_CONTINUOUS);
    double* q = check_fill(N, -7.0);
    double* qd = check_fill(N, -7.0);
    double* qdd = check_fill(N, -7.0);
    double* qddd = check_fill(N, -7.0);
    static const double TIMES[] = {-1.0, 0.0, 0.01, 0.05, 0.0999999, 0.1, 0.15, 1e300, -1e300};
    for (size_t i = 0; i < sizeof TIMES / sizeof TIMES[0]; ++i) {
        check(irbf_traj_eval(&s.traj, TIMES[i], q, qd, qdd, qddd) == IRBF_OK, "traj_eval");
        check(irbf_traj_eval(&s.traj, TIMES[i], NULL, NULL, NULL, NULL) == IRBF_OK,
              "traj_eval, NULL outputs");
        check(all_finite(q, N) && all_finite(qddd, N), "finite reference");
        check_called("irbf_traj_eval", 1);
        check_called("irbf_traj_eval", 1);
    }
    check(qd[0] == 0.0 && qddd[N - 1] == 0.0, "at rest after the end");
    static const double BAD[] = {NAN, INFINITY, -INFINITY};
    for (int i = 0; i < 3; ++i) {
        check(irbf_traj_eval(&s.traj, BAD[i], q, qd, qdd, qddd) == IRBF_ERR_INPUT, "bad t");
        check_called("irbf_traj_eval", 1);
    }
    const long count = 101;
    double* t = check_doubles(count, 0.2, seed);
    double* Q = check_fill(count * N, -7.0);
    double* QDDD = check_fill(count * N, -7.0);
    check(irbf_traj_eval_batch(&s.traj, count, t, Q, NULL, NULL, QDDD) == 0, "eval_batch");
    check(irbf_traj_eval_batch(&s.traj, 0, NULL, NULL, NULL, NULL, NULL) == 0, "empty batch");
    t[50] = NAN;
    Q[51 * N] = -7.0;
    check(irbf_traj_eval_batch(&s.traj, count, t, Q, NULL, NULL, NULL) == 51, "NaN row 50");
    check(irbf_traj_eval_batch(&s.traj, count, NULL, Q, NULL, NULL, NULL) == 1, "NULL times");
    check_called("irbf_traj_eval_batch", count);
    check_called("irbf_traj_eval_batch", 0);
    check_called("irbf_traj_eval_batch", count);
    check_called("irbf_traj_eval_batch", count);
    /* Malformed trajectories are refused. */
    irbf_traj bad[6];
    for (int i = 0; i < 6; ++i) bad[i] = s.traj;
    bad[0].n = 0;
    bad[1].n = IRBF_MAX_DOF + 1;
    bad[2].segments = 0;
    bad[3].ncoef = 0;
    bad[4].ncoef = IRBF_TRAJ_MAX_COEF + 1;
    bad[5].breaks = NULL;
    for (int i = 0; i < 6; ++i) {
        check(irbf_traj_eval(&bad[i], 0.0, q, qd, qdd, qddd) == IRBF_ERR_INPUT, "bad traj");
        check(irbf_traj_eval_batch(&bad[i], count, t, Q, NULL, NULL, NULL) == 1, "bad traj");
        check_called("irbf_traj_eval", 1);
        check_called("irbf_traj_eval_batch", count);
    }
    check(irbf_traj_eval(NULL, 0.0, q, qd, qdd, qddd) == IRBF_ERR_INPUT, "NULL traj");
    check_called("irbf_traj_eval", 1);
    /* The largest coefficient count. */
    double* big = check_doubles(1 * N * IRBF_TRAJ_MAX_COEF, 1.0, seed);
    double* br = check_fill(2, 0.0);
    br[1] = 1.0;
    irbf_traj wide = {N, 1, IRBF_TRAJ_MAX_COEF, br, big};
    check(irbf_traj_eval(&wide, 0.7, q, qd, qdd, qddd) == IRBF_OK, "16 coefficients");
    check_called("irbf_traj_eval", 1);
    free(big);
    free(br);
    free(q);
    free(qd);
    free(qdd);
    free(qddd);
    free(t);
    free(Q);
    free(QDDD);
    free_setup(&s);
}

/* ---- Controllers ------------------------------------------------------------------------- */

static void controllers(unsigned* seed)
{
    setup s;
    make_setup(&s, seed, IRBF_CTRL_FLAT, IRBF_INT_RK4, IRBF_CONTROL_CONTINUOUS);
    double* x[6];
    for (int i = 0; i < 6; ++i) x[i] = check_doubles(N, 1.0, seed);
    double* tau = check_fill(N, -7.0);
    for (int kind = IRBF_CTRL_ZERO; kind <= IRBF_CTRL_PD; ++kind)
        for (int grav = 0; grav < 2; ++grav)
            for (int gains = 0; gains < 2; ++gains) {
                irbf_controller c = s.ctrl;
                c.kind = kind;
                c.gravity = grav;
                if (!gains) c.k0 = c.k1 = c.ki = NULL;
                check(irbf_control(&c, x[0], x[1], x[2], x[3], x[4], x[5], tau) == IRBF_OK,
                      "control");
                check(all_finite(tau, N), "finite torque");
                check_called("irbf_control", 1);
            }
    irbf_controller c = s.ctrl;
    /* TASK needs a time; the last two are no controller kind (one is an integrator's) */
    int bad_kinds[] = {IRBF_CTRL_EXTERNAL, IRBF_CTRL_TASK, IRBF_CTRL_ZERO - 1, IRBF_INT_RK4};
    for (int i = 0; i < 4; ++i) {
        c.kind = bad_kinds[i];
        check(irbf_control(&c, x[0], x[1], x[2], x[3], x[4], x[5], tau) == IRBF_ERR_INPUT,
              "unknown kind refused");
        check_called("irbf_control", 1);
    }
    c = s.ctrl;
    c.model = NULL;
    check(irbf_control(&c, x[0], x[1], x[2], x[3], x[4], x[5], tau) == IRBF_ERR_INPUT, "model");
    check(irbf_control(NULL, x[0], x[1], x[2], x[3], x[4], x[5], tau) == IRBF_ERR_INPUT, "NULL");
    x[0][1] = NAN;
    c = s.ctrl;
    check(irbf_control(&c, x[0], x[1], x[2], x[3], x[4], x[5], tau) != IRBF_OK, "NaN q");
    check_called("irbf_control", 1);
    check_called("irbf_control", 1);
    check_called("irbf_control", 1);
    for (int i = 0; i < 6; ++i) free(x[i]);
    free(tau);
    free_setup(&s);
}

/* ---- Runs ---------------------------------------------------------------------------------- */

static void runs(unsigned* seed)
{
    static const int KINDS[] = {IRBF_CTRL_ZERO, IRBF_CTRL_GRAVITY, IRBF_CTRL_FEEDFORWARD,
                                IRBF_CTRL_FLAT, IRBF_CTRL_PD};
    const long periods = 40;
    for (int integ = IRBF_INT_RK4; integ <= IRBF_INT_SDIRK3; ++integ)
        for (int mode = IRBF_CONTROL_CONTINUOUS; mode <= IRBF_CONTROL_ZOH; ++mode)
            for (int k = 0; k < 5; ++k) {
                setup s;
                make_setup(&s, seed, KINDS[k], integ, mode);
                irbf_sim_state* st = new_state(NULL, 0.0);
                samples r = new_samples(periods + 1);
                long written = run(&s.sim, st, periods, &r);
                check(written == periods + 1 && st->status == IRBF_SIM_OK, "full run");
                check(all_finite(r.q, r.count * N) && all_finite(r.tau, r.count * N)
                      && all_finite(r.qdd, r.count * N), "finite samples");
                check(st->steps == periods * s.sim.substeps, "steps taken");
                for (int j = 0; j < N; ++j)
                    check(fabs(r.tau[periods * N + j]) <= EFFORT[j], "saturated torque");
                check(run(&s.sim, st, 0, NULL) == 1, "zero periods: one sample, NULL outputs");
                free_samples(&r);
                free(st);
                free_setup(&s);
            }
}

/* A long run with every output: 3000 steps of continuous flat control along one smooth
 * segment, started on the reference, so the exact model tracks it to round-off. */
static void long_run(unsigned* seed)
{
    setup s;
    make_setup(&s, seed, IRBF_CTRL_FLAT, IRBF_INT_RK4, IRBF_CONTROL_CONTINUOUS);
    double* breaks = check_fill(2, 0.0);
    double* coef = check_doubles(N * NCOEF, 0.3, seed);
    breaks[1] = 0.3;
    irbf_traj smooth = {N, 1, NCOEF, breaks, coef};
    s.sim.traj = &smooth;
    s.sim.dt = 1e-4;
    s.sim.substeps = 1;
    s.sim.noise_q = s.sim.noise_qd = NULL;
    const long periods = 3000;
    irbf_sim_state* st = new_state(NULL, 0.0);
    check(irbf_traj_eval(&smooth, 0.0, st->x, st->x + N, NULL, NULL) == IRBF_OK, "start");
    check_called("irbf_traj_eval", 1);
    samples r = new_samples(periods + 1);
    check(run(&s.sim, st, periods, &r) == periods + 1, "long run");
    check(fabs(r.t[periods] - 0.3) < 1e-12, "time of the last sample");
    double worst = 0.0;
    for (long i = 0; i < r.count * N; ++i) worst = fmax(worst, fabs(r.q[i] - r.q_ref[i]));
    check(worst < 1e-8, "flat control on the exact model tracks");
    free_samples(&r);
    free(st);
    free(breaks);
    free(coef);
    free_setup(&s);
}

static void rejected(const irbf_sim* s, const char* what)
{
    irbf_sim_state* st = new_state(NULL, 0.0);
    samples r = new_samples(3);
    check(run(s, st, 2, &r) == 0 && st->status == IRBF_SIM_BAD_SETUP, what);
    check(r.t[0] == -7.0 && r.q[0] == -7.0, "nothing recorded");
    free_samples(&r);
    free(st);
}

static void bad_setups(unsigned* seed)
{
    setup s;
    make_setup(&s, seed, IRBF_CTRL_FLAT, IRBF_INT_RK4, IRBF_CONTROL_CONTINUOUS);
    irbf_sim b;
    irbf_controller c;
    irbf_traj t;
    const double dts[] = {0.0, -1e-3, NAN, INFINITY};
    for (int i = 0; i < 4; ++i) {
        b = s.sim;
        b.dt = dts[i];
        rejected(&b, "bad dt");
    }
    b = s.sim; b.substeps = 0; rejected(&b, "substeps 0");
    b = s.sim; b.integrator = IRBF_INT_SDIRK3 + 1; rejected(&b, "unknown integrator");
    b = s.sim; b.mode = IRBF_CONTROL_ZOH + 1; rejected(&b, "unknown mode");
    b = s.sim; b.blowup = 0.0; rejected(&b, "blowup 0");
    b = s.sim; b.blowup = NAN; rejected(&b, "blowup NaN");
    const double tols[] = {-1e-9, 2e-3, NAN, INFINITY};  /* SDIRK3's Newton tolerance */
    for (int i = 0; i < 4; ++i) {
        b = s.sim;
        b.newton_tol = tols[i];
        rejected(&b, "bad newton_tol");
    }
    b = s.sim; b.plant = NULL; rejected(&b, "no plant");
    b = s.sim; b.control = NULL; rejected(&b, "no controller");
    b = s.sim; b.traj = NULL; rejected(&b, "no trajectory");
    c = s.ctrl; c.kind = IRBF_CTRL_EXTERNAL; b = s.sim; b.control = &c;
    rejected(&b, "external controller in a run");
    c = s.ctrl; c.model = NULL; b = s.sim; b.control = &c; rejected(&b, "no controller model");
    t = s.traj; t.n = N - 1; b = s.sim; b.traj = &t; rejected(&b, "trajectory size");
    t = s.traj; t.segments = 0; b = s.sim; b.traj = &t; rejected(&b, "no segments");
    rejected(NULL, "NULL setup");
    irbf_sim_state* st = new_state(NULL, 0.0);
    check(run(&s.sim, st, -1, NULL) == 0 && st->status == IRBF_SIM_BAD_SETUP, "periods < 0");
    check(run(&s.sim, NULL, 5, NULL) == 0, "NULL state");
    free(st);
    free_setup(&s);
}

/* ---- Faults -------------------------------------------------------------------------------- */

static void divergence(unsigned* seed)
{
    const double bounds[] = {1e6, DBL_MAX};  /* the blow-up bound, then only inf/NaN */
    for (int integ = IRBF_INT_RK4; integ <= IRBF_INT_EULER; ++integ)
        for (int b = 0; b < 2; ++b) {
            setup s;
            make_setup(&s, seed, IRBF_CTRL_PD, integ, IRBF_CONTROL_CONTINUOUS);
            for (int j = 0; j < N; ++j) s.k1[j] = 400.0;  /* explicit steps cannot take it */
            s.sim.tau_limit = NULL;
            s.sim.blowup = bounds[b];
            s.sim.dt = 1e-3;
            s.sim.substeps = 1;
            const long periods = 2000;
            irbf_sim_state* st = new_state(NULL, 0.0);
            samples r = new_samples(periods + 1);
            long written = run(&s.sim, st, periods, &r);
            check(st->status == IRBF_SIM_DIVERGED && written > 0 && written < periods,
                  "diverges early");
            check(st->bad_joint >= 0 && st->bad_joint < N && st->bad_time > 0.0,
                  "where and when");
            check(all_finite(r.q, written * N) && all_finite(st->x, 2 * N), "valid prefix");
            check(r.t[written] == -7.0 && r.q[written * N] == -7.0, "nothing past it");
            check(run(&s.sim, st, 5, &r) == 0, "a diverged state does not run on");
            free_samples(&r);
            free(st);
            free_setup(&s);
        }
    /* A NaN initial state: diverged at t0 before the first sample. */
    setup s;
    make_setup(&s, seed, IRBF_CTRL_FLAT, IRBF_INT_SDIRK3, IRBF_CONTROL_ZOH);
    double q0[N] = {0, 0, NAN, 0, 0, 0};
    irbf_sim_state* st = new_state(q0, 1.5);
    samples r = new_samples(11);
    check(run(&s.sim, st, 10, &r) == 0 && st->status == IRBF_SIM_DIVERGED
          && st->bad_what == IRBF_BAD_DYNAMICS && st->bad_time == 1.5, "NaN state");
    free_samples(&r);
    free(st);
    free_setup(&s);
    /* An absurd implicit step (1000 s from 50 rad/s): Newton cannot converge even on dt/32;
     * reported as such at the step start, the state kept valid, never as non-finite. */
    make_setup(&s, seed, IRBF_CTRL_PD, IRBF_INT_SDIRK3, IRBF_CONTROL_CONTINUOUS);
    s.sim.dt = 1000.0;
    s.sim.substeps = 1;
    s.sim.noise_q = s.sim.noise_qd = NULL;
    s.sim.blowup = DBL_MAX;
    st = new_state(NULL, 2.0);
    for (int j = 0; j < N; ++j) st->x[N + j] = 50.0;
    r = new_samples(3);
    check(run(&s.sim, st, 2, &r) == 1 && st->status == IRBF_SIM_NO_CONVERGENCE,
          "Newton failure status");
    check(st->bad_time == 2.0 && st->bad_joint >= 0 && st->bad_joint < N
          && st->bad_what >= IRBF_BAD_Q && st->bad_what <= IRBF_BAD_Z, "where and when");
    check(st->splits == IRBF_SDIRK_SPLITS && st->steps == 0 && all_finite(st->x, 3 * N)
          && st->x[N] == 50.0, "split, then kept the valid state");
    check(run(&s.sim, st, 2, &r) == 0, "a failed run does not run on");
    free_samples(&r);
    free(st);
    free_setup(&s);
}

static void torque_steps(unsigned* seed)
{
    for (int integ = IRBF_INT_RK4; integ <= IRBF_INT_SDIRK3; ++integ) {
        setup s;
        make_setup(&s, seed, IRBF_CTRL_EXTERNAL, integ, IRBF_CONTROL_ZOH);
        s.sim.control = NULL;
        s.sim.traj = NULL;
        s.sim.noise_q = s.sim.noise_qd = NULL;
        irbf_sim_state* st = new_state(NULL, 0.0);
        double* tau = check_fill(N, 0.0);
        double* g = check_fill(N, 0.0);
        for (int i = 0; i < 50; ++i) {
            irb140_gravity(irb140_theta0, st->x, g);
            for (int j = 0; j < N; ++j) tau[j] = g[j] + (j == 5 ? 1e3 : 0.0);
            check(irbf_sim_step_torque(&s.sim, st, tau) == IRBF_SIM_OK, "step");
            check_called("irbf_sim_step_torque", 1);
        }
        check(st->steps == 100 && st->sat_time[5] > 0.0 && st->sat_time[0] == 0.0,
              "steps and saturation time");
        double kept[3 * N];
        memcpy(kept, st->x, sizeof kept);
        tau[2] = NAN;
        check(irbf_sim_step_torque(&s.sim, st, tau) == IRBF_SIM_BAD_SETUP, "NaN torque");
        check(memcmp(kept, st->x, sizeof kept) == 0 && st->status == IRBF_SIM_OK, "kept");
        check(irbf_sim_step_torque(&s.sim, NULL, tau) == IRBF_SIM_BAD_SETUP, "NULL state");
        check(irbf_sim_step_torque(&s.sim, st, NULL) == IRBF_SIM_BAD_SETUP, "NULL torque");
        check_called("irbf_sim_step_torque", 1);
        check_called("irbf_sim_step_torque", 1);
        check_called("irbf_sim_step_torque", 1);
        free(tau);
        free(g);
        free(st);
        free_setup(&s);
    }
}

static void right_hand_sides(unsigned* seed)
{
    setup s;
    make_setup(&s, seed, IRBF_CTRL_FLAT, IRBF_INT_RK4, IRBF_CONTROL_CONTINUOUS);
    const long count = 64;
    double* t = check_doubles(count, 0.2, seed);
    double* x = check_doubles(count * 3 * N, 1.0, seed);
    double* xdot = check_fill(count * 3 * N, -7.0);
    double* tau = check_fill(count * N, -7.0);
    double* held = check_fill(N, 1.0);
    check(irbf_sim_rhs(&s.sim, 0.01, x, NULL, xdot, tau) == IRBF_OK, "rhs");
    check(irbf_sim_rhs(&s.sim, 0.01, x, held, xdot, NULL) == IRBF_OK, "rhs, held torque");
    check(irbf_sim_rhs(&s.sim, 0.01, NULL, NULL, xdot, tau) == IRBF_ERR_INPUT, "NULL x");
    check(irbf_sim_rhs(&s.sim, 0.01, x, NULL, NULL, tau) == IRBF_ERR_INPUT, "NULL xdot");
    check(irbf_sim_rhs(&s.sim, NAN, x, NULL, xdot, tau) != IRBF_OK, "NaN time");
    for (int i = 0; i < 5; ++i) check_called("irbf_sim_rhs", 1);
    check(irbf_sim_rhs_batch(&s.sim, count, t, x, NULL, xdot, tau) == 0, "rhs_batch");
    check(irbf_sim_rhs_batch(&s.sim, count, t, x, held, xdot, NULL) == 0, "held, no tau");
    check(irbf_sim_rhs_batch(&s.sim, 0, NULL, NULL, NULL, NULL, NULL) == 0, "empty");
    x[40 * 3 * N + N + 1] = INFINITY;
    check(irbf_sim_rhs_batch(&s.sim, count, t, x, NULL, xdot, tau) == 41, "inf in row 40");
    check_called("irbf_sim_rhs_batch", count);
    check_called("irbf_sim_rhs_batch", count);
    check_called("irbf_sim_rhs_batch", 0);
    check_called("irbf_sim_rhs_batch", count);
    irbf_sim loose = s.sim;  /* torque only: no controller or trajectory needed */
    loose.control = NULL;
    loose.traj = NULL;
    check(irbf_sim_rhs(&loose, 0.0, x, held, xdot, tau) == IRBF_OK, "held, no controller");
    check(irbf_sim_rhs(&loose, 0.0, x, NULL, xdot, tau) == IRBF_ERR_INPUT, "no controller");
    check_called("irbf_sim_rhs", 1);
    check_called("irbf_sim_rhs", 1);
    free(t);
    free(x);
    free(xdot);
    free(tau);
    free(held);
    free_setup(&s);
}

/* ---- Task space ---------------------------------------------------------------------------- */

/* A line (or an arc) of the tool from its pose at q0, over [0, 0.3] s. */
static irbf_task_path* new_path(const double* q0, int kind)
{
    irbf_task_path* p = malloc(sizeof *p);
    memset(p, 0, sizeof *p);
    double* T = check_fill(16, 0.0);
    check(irb140_fk(irb140_theta0, q0, T) == IRBF_OK, "fk of the start");
    p->kind = kind;
    p->t0 = 0.0;
    p->duration = 0.3;
    for (int i = 0; i < 3; ++i) {
        p->p0[i] = T[4 * i + 3];
        for (int j = 0; j < 3; ++j) p->R0[3 * i + j] = T[4 * i + j];
    }
    static const double STEP[3] = {0.05, 0.02, -0.03};
    for (int i = 0; i < 3; ++i) p->p1[i] = p->p0[i] + STEP[i];  /* line end / arc centre */
    p->axis[2] = 1.0;
    p->angle = 0.5;
    p->w[2] = 0.2;
    free(T);
    return p;
}

static const double TASK_Q0[N] = {0.1, 0.3, -0.4, 0.2, 0.7, -0.1};

static void task_paths(unsigned* seed)
{
    double* T = check_fill(16, -7.0);
    double* tw = check_fill(6, -7.0);
    double* acc = check_fill(6, -7.0);
    static const double TIMES[] = {-1.0, 0.0, 0.1, 0.2999, 0.3, 5.0};
    for (int kind = IRBF_PATH_LINE; kind <= IRBF_PATH_ARC; ++kind) {
        irbf_task_path* p = new_path(TASK_Q0, kind);
        for (size_t i = 0; i < sizeof TIMES / sizeof TIMES[0]; ++i) {
            check(irbf_task_path_eval(p, TIMES[i], T, tw, acc) == IRBF_OK, "path eval");
            check(all_finite(T, 16) && all_finite(tw, 6) && all_finite(acc, 6), "finite");
            check(irbf_task_path_eval(p, TIMES[i], NULL, NULL, NULL) == IRBF_OK, "NULL outs");
            check_called("irbf_task_path_eval", 1);
            check_called("irbf_task_path_eval", 1);
        }
        check(tw[0] == 0.0 && acc[5] == 0.0, "at rest after the end");
        check(irbf_task_path_eval(p, NAN, T, tw, acc) == IRBF_ERR_INPUT, "NaN time");
        check_called("irbf_task_path_eval", 1);
        const long count = 50;
        double* t = check_doubles(count, 0.5, seed);
        double* Ts = check_fill(count * 16, -7.0);
        double* tws = check_fill(count * 6, -7.0);
        double* accs = check_fill(count * 6, -7.0);
        check(irbf_task_path_eval_batch(p, count, t, Ts, tws, accs) == 0, "path batch");
        check(irbf_task_path_eval_batch(p, count, t, NULL, tws, NULL) == 0, "some NULL");
        check(irbf_task_path_eval_batch(p, 0, NULL, NULL, NULL, NULL) == 0, "empty");
        t[20] = INFINITY;
        check(irbf_task_path_eval_batch(p, count, t, Ts, tws, accs) == 21, "inf row 20");
        check_called("irbf_task_path_eval_batch", count);
        check_called("irbf_task_path_eval_batch", count);
        check_called("irbf_task_path_eval_batch", 0);
        check_called("irbf_task_path_eval_batch", count);
        irbf_task_path bad[6];
        for (int i = 0; i < 6; ++i) bad[i] = *p;
        bad[0].kind = IRBF_PATH_ARC + 1;
        bad[1].duration = 0.0;
        bad[2].duration = NAN;
        bad[3].R0[4] = NAN;
        bad[4].p1[1] = INFINITY;
        bad[5].w[0] = NAN;
        for (int i = 0; i < 6; ++i) {
            check(irbf_task_path_eval(&bad[i], 0.1, T, tw, acc) == IRBF_ERR_INPUT, "bad path");
            check(irbf_task_path_eval_batch(&bad[i], count, t, Ts, NULL, NULL) == 1, "bad path");
            check_called("irbf_task_path_eval", 1);
            check_called("irbf_task_path_eval_batch", count);
        }
        if (kind == IRBF_PATH_ARC) {
            irbf_task_path arc = *p;
            arc.angle = NAN;
            check(irbf_task_path_eval(&arc, 0.1, T, tw, acc) == IRBF_ERR_INPUT, "bad arc");
            check_called("irbf_task_path_eval", 1);
        }
        check(irbf_task_path_eval(NULL, 0.1, T, tw, acc) == IRBF_ERR_INPUT, "NULL path");
        check_called("irbf_task_path_eval", 1);
        free(p);
        free(t);
        free(Ts);
        free(tws);
        free(accs);
    }
    free(T);
    free(tw);
    free(acc);
}

static irbf_controller task_controller(const irbf_task_path* p, const setup* s)
{
    irbf_controller c = s->ctrl;
    c.kind = IRBF_CTRL_TASK;
    c.path = p;
    c.max_condition = 0.0;  /* the default threshold */
    return c;
}

static void task_control(unsigned* seed)
{
    setup s;
    make_setup(&s, seed, IRBF_CTRL_FLAT, IRBF_INT_RK4, IRBF_CONTROL_CONTINUOUS);
    irbf_task_path* p = new_path(TASK_Q0, IRBF_PATH_LINE);
    irbf_controller c = task_controller(p, &s);
    double* q = copy_of(TASK_Q0, N);
    double* qd = check_fill(N, 0.0);
    double* z = check_fill(N, 0.01);
    double* v = check_fill(N, -7.0);
    double* e = check_fill(6, -7.0);
    double* tau = check_fill(N, -7.0);
    double cond = -1.0;
    check(irbf_task_acceleration(&c, 0.0, q, qd, z, v, e, &cond) == IRBF_OK, "task accel");
    check(all_finite(v, N) && cond >= 1.0 && cond < 1e8, "regular: finite, conditioned");
    double err = 0.0;
    for (int i = 0; i < 6; ++i) err = fmax(err, fabs(e[i]));
    check(err < 1e-12, "on the path at its start: zero tool error");
    check(irbf_task_acceleration(&c, 0.1, q, qd, NULL, v, NULL, NULL) == IRBF_OK, "NULL z, e");
    check(irbf_task_control(&c, 0.1, q, qd, z, tau, e) == IRBF_OK && all_finite(tau, N),
          "task torque");
    check(irbf_task_control(&c, 0.1, q, qd, z, NULL, e) == IRBF_ERR_INPUT, "NULL tau");
    check(irbf_task_acceleration(&c, 0.1, q, qd, z, NULL, e, NULL) == IRBF_ERR_INPUT, "NULL v");
    check(irbf_task_acceleration(&c, NAN, q, qd, z, v, e, NULL) == IRBF_ERR_INPUT, "NaN t");
    irbf_controller flat = s.ctrl;
    check(irbf_task_acceleration(&flat, 0.1, q, qd, z, v, e, NULL) == IRBF_ERR_INPUT,
          "not a task controller");
    for (int i = 0; i < 6; ++i) check_called("irbf_task_acceleration", 1);
    check_called("irbf_task_control", 1);
    check_called("irbf_task_control", 1);
    q[4] = 0.0;  /* q5 = 0: the wrist singularity */
    double* kept = copy_of(v, N);
    check(irbf_task_acceleration(&c, 0.1, q, qd, z, v, e, &cond) == IRBF_TASK_SINGULAR
          && cond > 1e8 && check_same(v, kept, N), "singular wrist refused, v untouched");
    check(irbf_task_control(&c, 0.1, q, qd, z, tau, e) == IRBF_TASK_SINGULAR, "singular");
    q[4] = NAN;
    check(irbf_task_acceleration(&c, 0.1, q, qd, z, v, e, &cond) == IRBF_ERR_INPUT, "NaN q");
    check_called("irbf_task_acceleration", 1);
    check_called("irbf_task_control", 1);
    check_called("irbf_task_acceleration", 1);
    free(q);
    free(qd);
    free(z);
    free(v);
    free(e);
    free(tau);
    free(kept);
    free(p);
    free_setup(&s);
}

static void task_runs(unsigned* seed)
{
    for (int mode = IRBF_CONTROL_CONTINUOUS; mode <= IRBF_CONTROL_ZOH; ++mode)
        for (int kind = IRBF_PATH_LINE; kind <= IRBF_PATH_ARC; ++kind) {
            setup s;
            make_setup(&s, seed, IRBF_CTRL_FLAT, IRBF_INT_RK4, mode);
            irbf_task_path* p = new_path(TASK_Q0, kind);
            irbf_controller c = task_controller(p, &s);
            s.sim.control = &c;  /* the joint trajectory only sets the recorded q_ref */
            s.sim.noise_q = s.sim.noise_qd = NULL;
            const long periods = 200;
            irbf_sim_state* st = new_state(TASK_Q0, 0.0);
            samples r = new_samples(periods + 1);
            long written = run(&s.sim, st, periods, &r);
            check(written == periods + 1 && st->status == IRBF_SIM_OK, "task run");
            check(all_finite(r.q, r.count * N) && all_finite(r.tau, r.count * N), "finite");
            free_samples(&r);
            free(st);
            free(p);
            free_setup(&s);
        }
    /* Starting in the wrist singularity (no noise to move it): the run stops at once,
     * reported as singular. */
    setup s;
    make_setup(&s, seed, IRBF_CTRL_FLAT, IRBF_INT_RK4, IRBF_CONTROL_CONTINUOUS);
    s.sim.noise_q = s.sim.noise_qd = NULL;
    double q0[N];
    memcpy(q0, TASK_Q0, sizeof q0);
    q0[4] = 0.0;
    irbf_task_path* p = new_path(q0, IRBF_PATH_LINE);
    irbf_controller c = task_controller(p, &s);
    s.sim.control = &c;
    irbf_sim_state* st = new_state(q0, 0.0);
    samples r = new_samples(11);
    check(run(&s.sim, st, 10, &r) == 0 && st->status == IRBF_SIM_SINGULAR
          && st->bad_what == IRBF_BAD_SINGULAR && st->bad_joint == -1, "singular run");
    check(r.t[0] == -7.0, "nothing recorded");
    irbf_controller broken = c;
    irbf_task_path nan_path = *p;
    nan_path.duration = NAN;
    broken.path = &nan_path;
    s.sim.control = &broken;
    rejected(&s.sim, "malformed task path");
    broken.path = NULL;
    rejected(&s.sim, "task controller without a path");
    free_samples(&r);
    free(st);
    free(p);
    free_setup(&s);
}

/* ---- Closed-loop Jacobian ------------------------------------------------------------------ */

/* Largest |a - b| over the row's largest |b|, all rows of the m x m matrices. */
static double row_relative_gap(const double* a, const double* b, int m)
{
    double worst = 0.0;
    for (int i = 0; i < m; ++i) {
        double scale = 0.0, gap = 0.0;
        for (int j = 0; j < m; ++j) {
            scale = fmax(scale, fabs(b[i * m + j]));
            gap = fmax(gap, fabs(a[i * m + j] - b[i * m + j]));
        }
        worst = fmax(worst, scale > 0.0 ? gap / scale : gap);
    }
    return worst;
}

/* The LQR controller: its torque before, inside and after its table (runs over 0.2 s, the
 * table covers 0.1 s), refused by irbf_control (no time) and with a malformed table. */
static void lqr_checks(setup* s, irbf_controller* c, unsigned* seed)
{
    double* x = check_doubles(3 * N, 0.1, seed);
    double* tau = check_fill(N, -7.0);
    for (int i = 0; i < 4; ++i) {
        double t = -0.05 + 0.07 * i;
        check(irbf_lqr_control(c, t, x, x + N, x, x + N, x + 2 * N, tau) == IRBF_OK
              && all_finite(tau, N), "lqr torque");
        check_called("irbf_lqr_control", 1);
    }
    check(irbf_lqr_control(c, NAN, x, x + N, x, x + N, x + 2 * N, tau) == IRBF_ERR_INPUT,
          "NaN time");
    check(irbf_lqr_control(c, 0.0, x, x + N, x, x + N, x + 2 * N, NULL) == IRBF_ERR_INPUT,
          "NULL tau");
    check(irbf_control(c, x, x + N, x, x, x + N, x + 2 * N, tau) == IRBF_ERR_INPUT,
          "irbf_control has no time for LQR");
    for (int i = 0; i < 2; ++i) check_called("irbf_lqr_control", 1);
    check_called("irbf_control", 1);
    irbf_controller bad = *c;
    s->sim.control = &bad;
    bad.gain_count = 0;
    rejected(&s->sim, "empty LQR table");
    bad = *c;
    bad.gains = NULL;
    rejected(&s->sim, "no LQR table");
    bad = *c;
    bad.gain_period = 0.0;
    rejected(&s->sim, "LQR period 0");
    s->sim.control = c;
    free(x);
    free(tau);
}

/* irbf_sim_rhs_jacobian for every controller kind (the task one at a regular posture), with
 * the controller evaluated and with a held torque: analytic and forward differences agree
 * (to the differences' own error); the rejected inputs; an SDIRK3 run on the task loop. */
static void jacobians(unsigned* seed)
{
    static const int KINDS[] = {IRBF_CTRL_ZERO, IRBF_CTRL_GRAVITY, IRBF_CTRL_FEEDFORWARD,
                                IRBF_CTRL_FLAT, IRBF_CTRL_PD, IRBF_CTRL_TASK, IRBF_CTRL_LQR};
    const int m = 3 * N;
    const long gain_count = 5;  /* an LQR table: small gains, 20 ms each */
    double* gains = check_doubles(gain_count * N * 2 * N, 2.0, seed);
    double* jac = check_fill(m * m, -7.0);
    double* fd = check_fill(m * m, -7.0);
    double* held = check_fill(N, 1.0);
    irbf_task_path* p = new_path(TASK_Q0, IRBF_PATH_LINE);
    for (int k = 0; k < 7; ++k) {
        setup s;
        const int special = KINDS[k] == IRBF_CTRL_TASK || KINDS[k] == IRBF_CTRL_LQR;
        make_setup(&s, seed, special ? IRBF_CTRL_FLAT : KINDS[k], IRBF_INT_SDIRK3,
                   IRBF_CONTROL_CONTINUOUS);
        irbf_controller c = KINDS[k] == IRBF_CTRL_TASK ? task_controller(p, &s) : s.ctrl;
        if (KINDS[k] == IRBF_CTRL_LQR) {
            c.kind = IRBF_CTRL_LQR;
            c.gains = gains;
            c.gain_count = gain_count;
            c.gain_period = 0.02;
        }
        s.sim.control = &c;
        double* x = check_doubles(m, 0.05, seed);
        for (int j = 0; j < N; ++j) x[j] += TASK_Q0[j];
        for (int h = 0; h < 2; ++h) {
            const double* tau_held = h ? held : NULL;
            s.sim.fd_jacobian = 0;
            check(irbf_sim_rhs_jacobian(&s.sim, 0.02, x, tau_held, jac) == IRBF_OK
                  && all_finite(jac, m * m), "analytic Jacobian");
            s.sim.fd_jacobian = 1;
            check(irbf_sim_rhs_jacobian(&s.sim, 0.02, x, tau_held, fd) == IRBF_OK
                  && all_finite(fd, m * m), "finite-difference Jacobian");
            check(row_relative_gap(jac, fd, m) < 1e-4, "analytic = finite differences");
            check_called("irbf_sim_rhs_jacobian", 1);
            check_called("irbf_sim_rhs_jacobian", 1);
        }
        s.sim.fd_jacobian = 0;
        check(irbf_sim_rhs_jacobian(&s.sim, 0.02, NULL, NULL, jac) == IRBF_ERR_INPUT, "NULL x");
        check(irbf_sim_rhs_jacobian(&s.sim, 0.02, x, NULL, NULL) == IRBF_ERR_INPUT, "NULL jac");
        check(irbf_sim_rhs_jacobian(&s.sim, NAN, x, NULL, jac) != IRBF_OK, "NaN time");
        x[N + 2] = NAN;
        check(irbf_sim_rhs_jacobian(&s.sim, 0.02, x, NULL, jac) != IRBF_OK, "NaN state");
        for (int i = 0; i < 4; ++i) check_called("irbf_sim_rhs_jacobian", 1);
        irbf_sim loose = s.sim;  /* torque only: no controller or trajectory needed */
        loose.control = NULL;
        loose.traj = NULL;
        x[N + 2] = 0.0;
        check(irbf_sim_rhs_jacobian(&loose, 0.0, x, held, jac) == IRBF_OK, "held, no control");
        check(irbf_sim_rhs_jacobian(&loose, 0.0, x, NULL, jac) == IRBF_ERR_INPUT, "no control");
        check_called("irbf_sim_rhs_jacobian", 1);
        check_called("irbf_sim_rhs_jacobian", 1);
        if (KINDS[k] == IRBF_CTRL_LQR) lqr_checks(&s, &c, seed);
        if (special) {  /* SDIRK3 on the task and LQR loops, both Newton matrices */
            s.sim.noise_q = s.sim.noise_qd = NULL;
            for (int f = 0; f < 2; ++f) {
                s.sim.fd_jacobian = f;
                irbf_sim_state* st = new_state(TASK_Q0, 0.0);
                samples r = new_samples(21);
                check(run(&s.sim, st, 20, &r) == 21 && st->status == IRBF_SIM_OK
                      && st->jacobians >= 1 && all_finite(r.q, r.count * N), "SDIRK3 run");
                free_samples(&r);
                free(st);
            }
        }
        free(x);
        free_setup(&s);
    }
    free(p);
    free(jac);
    free(fd);
    free(held);
    free(gains);
}

/* Runs in lockstep (irbf_sim_run_group) against each run alone: 11 setups, so lane groups
 * and a remainder, half on another plant theta, with tracking, diverging (stiff PD, no
 * saturation) and NaN-start runs; the
 * states, counters, figures and statuses must be equal bit for bit. Then refused groups. */
static void lockstep(unsigned* seed)
{
    enum { RUNS = 11 };
    setup s[RUNS];
    const irbf_sim* sims[RUNS];
    irbf_sim_state *group[RUNS], *alone[RUNS];
    double* thetas[RUNS] = {NULL};
    long written[RUNS];
    for (int i = 0; i < RUNS; ++i) {
        make_setup(&s[i], seed, i % 4 == 3 ? IRBF_CTRL_PD : IRBF_CTRL_FLAT, IRBF_INT_RK4,
                   IRBF_CONTROL_ZOH);
        for (int j = 0; j < N; ++j) s[i].k1[j] *= 1.0 + 0.1 * i;
        if (i % 4 == 3) {
            for (int j = 0; j < N; ++j) s[i].k1[j] = 400.0;
            s[i].sim.tau_limit = NULL;
        }
        double q0[N] = {0.2, 0.2, 0.2, 0.2, 0.2, 0.2};
        q0[i % N] += 0.01 * i;
        if (i == 5) q0[2] = NAN;
        if (i % 2) {  /* another plant model vector: a heavier link 6 (mass, first moments) */
            double* th = copy_of(irb140_model()->theta0, irb140_model()->n_theta);
            for (int k = 0; k < 4; ++k) th[10 * (N - 1) + k] *= 1.0 + 0.05 * i;
            irb140_theta_derive(th); /* the dynamics kernels read the derived block */
            thetas[i] = th;
            s[i].sim.theta = th;
        }
        group[i] = new_state(q0, 0.0);
        alone[i] = new_state(q0, 0.0);
        irbf_sim_seed(group[i], 42u + (unsigned)i);
        irbf_sim_seed(alone[i], 42u + (unsigned)i);
        sims[i] = &s[i].sim;
    }
    const long periods = 60;
    check(irbf_sim_run_group(sims, group, RUNS, periods, written) == IRBF_SIM_OK, "group runs");
    check_called("irbf_sim_run_group", 1);
    int diverged = 0;
    for (int i = 0; i < RUNS; ++i) {
        long w = run(sims[i], alone[i], periods, NULL);
        check(written[i] == w, "samples as alone");
        check(memcmp(group[i], alone[i], sizeof *group[i]) == 0, "state as alone, bit for bit");
        diverged += group[i]->status == IRBF_SIM_DIVERGED;
    }
    check(diverged >= 3 && group[0]->status == IRBF_SIM_OK, "some diverge, some track");
    s[1].sim.dt = 1e-3;  /* groups that do not qualify: nothing runs */
    check(irbf_sim_run_group(sims, group, RUNS, periods, written) == IRBF_SIM_BAD_SETUP,
          "mixed steps refused");
    s[1].sim.dt = s[0].sim.dt;
    s[2].sim.integrator = IRBF_INT_EULER;
    check(irbf_sim_run_group(sims, group, 3, periods, written) == IRBF_SIM_BAD_SETUP,
          "mixed integrators refused");
    s[2].sim.integrator = IRBF_INT_RK4;
    check(irbf_sim_run_group(NULL, group, RUNS, periods, written) == IRBF_SIM_BAD_SETUP
          && irbf_sim_run_group(sims, group, RUNS, -1, written) == IRBF_SIM_BAD_SETUP
          && irbf_sim_run_group(sims, group, 0, periods, written) == IRBF_SIM_OK, "NULL, < 0, 0");
    for (int i = 0; i < RUNS; ++i) {
        free(group[i]);
        free(alone[i]);
        free(thetas[i]);
        free_setup(&s[i]);
    }
}

int main(void)
{
    unsigned seed = 777u;
    check_context("trajectories");
    trajectories(&seed);
    check_context("controllers");
    controllers(&seed);
    check_context("runs");
    runs(&seed);
    check_context("long run");
    long_run(&seed);
    check_context("bad setups");
    bad_setups(&seed);
    check_context("divergence");
    divergence(&seed);
    check_context("torque steps");
    torque_steps(&seed);
    check_context("right-hand sides");
    right_hand_sides(&seed);
    check_context("task paths");
    task_paths(&seed);
    check_context("task control");
    task_control(&seed);
    check_context("task runs");
    task_runs(&seed);
    check_context("closed-loop Jacobian");
    jacobians(&seed);
    check_context("lockstep runs");
    lockstep(&seed);
    return check_report("sim_driver");
}
