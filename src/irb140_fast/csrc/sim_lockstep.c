/* sim_lockstep.c: runs of one plant advanced together, their forward dynamics in lanes
 * (irbf_sim_run_group, see sim.h).
 *
 * A sweep runs thousands of simulations that differ in gains, initial states, noise or the
 * plant's parameters (payloads, masses) but share the compiled plant. Stepped in lockstep,
 * every RK4 stage evaluates the forward dynamics of all of them in one call of the plant's
 * batch kernel, which computes IRBF_W states per vector instruction: about a fifth of the
 * time of one call per state; the flat controllers of one model likewise share one rnea
 * batch per sample. Each run takes the operations of irbf_sim_run in the same order (the RK4
 * expressions and the period's bookkeeping are the same functions), and a batch row equals a
 * single call bit for bit, so every run ends with the state, counters, figures and status
 * irbf_sim_run gives it alone. */
#include <stdlib.h>
#include <string.h>

#include "sim_internal.h"

/* One run's vectors (3n used of each): the step's stage derivatives, stage and candidate
 * states; the sample's measured error, saturation flags and reference. */
typedef struct {
    double k[4][3 * IRBF_MAX_DOF];
    double xs[3 * IRBF_MAX_DOF];
    double xn[3 * IRBF_MAX_DOF];
    double e[IRBF_MAX_DOF];
    double ref[3 * IRBF_MAX_DOF];
    int flags[IRBF_MAX_DOF];
} run_work;

typedef struct {
    const irbf_sim* const* sims;
    irbf_sim_state* const* states;
    long* written;
    run_work* work;
    long* active;  /* run indices still running, in order */
    long live;     /* how many */
    int* drop;     /* per position in `active`: leaves after this phase */
    double *q, *qd, *tau, *qdd;  /* live x n: the batch call's rows */
    const irbf_model* plant;
    const double* theta;  /* the plants' one model vector, or NULL: per run, in `thetas` */
    double* thetas;       /* live x n_theta: row a the model vector of active[a] */
    int n;
    /* Flat controllers on one model and theta (with gravity) compute their torques in one
     * rnea batch: flat[i] marks them; `rows` maps a batch row to its position in `active`. */
    int* flat;
    long* rows;
    const irbf_model* control_model;
    const double* control_theta;
} group;

enum { AT_STATE = -1, AT_STAGE = -2 };  /* derive's input: a run's state x, or its stage xs */

static double* input_of(group* g, long i, int at)
{
    return at == AT_STATE ? g->states[i]->x : g->work[i].xs;
}

/* The time a failure is reported at: the sample's (0), or the end of the step (1), as
 * sim_loop.c computes them (t + dt, not t0 + (steps + 1) dt: the same bits). */
static double fail_time(const irbf_sim* s, const irbf_sim_state* st, int step_end)
{
    const double t = irbfi_now(s, st, 0);
    return step_end ? t + s->dt : t;
}

/* The live run at position a failed (status rc) at state x, time t: it leaves the group with
 * `written` samples. */
static void leave_failed(group* g, long a, const double* x, int rc, double t, long written)
{
    const long i = g->active[a];
    irbfi_mark_failed(g->sims[i], g->states[i], x, rc, t);
    g->written[i] = written;
    g->drop[a] = 1;
}

/* Remove the dropped runs from `active` (and their model vectors), keeping the order. */
static void compact(group* g)
{
    const size_t nt = (size_t)g->plant->n_theta;
    long kept = 0;
    for (long a = 0; a < g->live; ++a) {
        if (!g->drop[a]) {
            if (g->thetas && kept != a)
                memcpy(g->thetas + (size_t)kept * nt, g->thetas + (size_t)a * nt,
                       nt * sizeof(double));
            g->active[kept++] = g->active[a];
        }
        g->drop[a] = 0;
    }
    g->live = kept;
}

/* forward_dynamics of `count` rows from row `from`: 0, or 1 + the first failing row. */
static long dynamics_rows(group* g, long from, long count)
{
    const int n = g->n;
    if (g->theta)
        return g->plant->forward_dynamics_batch(count, g->theta, g->q + from * n,
                                                g->qd + from * n, g->tau + from * n,
                                                g->qdd + from * n);
    return g->plant->forward_dynamics_batch_theta(
        count, g->thetas + (size_t)from * (size_t)g->plant->n_theta, g->q + from * n,
        g->qd + from * n, g->tau + from * n, g->qdd + from * n);
}

/* Every live run's derivative k[slot] = (qd, qdd, 0) at its state `at` under its held torque,
 * the qdd of all from the plant's batch kernel. A run whose evaluation fails is marked failed
 * at that state, at fail_time(step_end), and leaves with `fail_written` samples. */
static void derive(group* g, int at, int slot, int step_end, long fail_written)
{
    const int n = g->n;
    const size_t bytes = (size_t)n * sizeof(double);
    for (long a = 0; a < g->live; ++a) {
        const long i = g->active[a];
        const double* x = input_of(g, i, at);
        memcpy(g->q + a * n, x, bytes);
        memcpy(g->qd + a * n, x + n, bytes);
        memcpy(g->tau + a * n, g->states[i]->tau, bytes);
    }
    long from = 0;
    while (from < g->live) {
        const long r = dynamics_rows(g, from, g->live - from);
        if (r == 0) break;
        const long bad = from + r - 1;  /* rows before it are computed */
        const double* theta = g->theta ? g->theta
                                       : g->thetas + (size_t)bad * (size_t)g->plant->n_theta;
        const int rc = g->plant->forward_dynamics(theta, g->q + bad * n, g->qd + bad * n,
                                                  g->tau + bad * n, g->qdd + bad * n);
        if (rc != IRBF_OK) {
            const long i = g->active[bad];
            leave_failed(g, bad, input_of(g, i, at), rc, fail_time(g->sims[i], g->states[i],
                                                                   step_end), fail_written);
        }
        from = bad + 1;
    }
    for (long a = 0; a < g->live; ++a) {
        if (g->drop[a]) continue;
        const long i = g->active[a];
        const double* x = input_of(g, i, at);
        double* k = g->work[i].k[slot];
        memcpy(k, x + n, bytes);
        memcpy(k + n, g->qdd + a * n, bytes);
        memset(k + 2 * n, 0, bytes);
    }
    compact(g);
}

/* The controller torque of the live run at position a, alone (irbfi_control_torque); a
 * failure marks the run failed at the sample, with `period` samples. */
static void control_alone(group* g, long a, long period)
{
    const long i = g->active[a];
    const irbf_sim* s = g->sims[i];
    irbf_sim_state* st = g->states[i];
    run_work* w = &g->work[i];
    const double t = irbfi_now(s, st, 0);
    int rc = irbfi_control_torque(s, t, st->x, st->noise, w->ref, st->tau, w->e, w->flags);
    if (rc != IRBF_OK) leave_failed(g, a, st->x, rc, t, period);
}

/* Batch row b of the flat controllers: their measured state and commanded acceleration
 * (irbf_control's FLAT case up to its rnea). */
static void flat_row(group* g, long a, long b)
{
    const int n = g->n;
    const long i = g->active[a];
    const irbf_sim* s = g->sims[i];
    irbf_sim_state* st = g->states[i];
    run_work* w = &g->work[i];
    double xm[2 * IRBF_MAX_DOF];
    irbfi_measure(s, st->x, st->noise, xm);
    for (int j = 0; j < n; ++j) w->e[j] = xm[j] - w->ref[j];
    memcpy(g->q + b * n, xm, (size_t)n * sizeof(double));
    memcpy(g->qd + b * n, xm + n, (size_t)n * sizeof(double));
    irbfi_flat_acceleration(s->control, xm, xm + n, st->x + 2 * n, w->ref, w->ref + n,
                            w->ref + 2 * n, g->tau + b * n);
    g->rows[b] = a;
}

/* The torques M v + C qd + G of `count` flat rows in one rnea batch, then as applied; a row
 * the batch refuses is redone alone (its status, as irbf_sim_run would meet it). */
static void flat_torques(group* g, long count, long period)
{
    const int n = g->n;
    long from = 0;
    while (from < count) {
        const long r = g->control_model->rnea_batch(count - from, g->control_theta,
                                                    g->q + from * n, g->qd + from * n,
                                                    g->tau + from * n, g->qdd + from * n);
        const long stop = r == 0 ? count : from + r - 1;
        for (long b = from; b < stop; ++b) {
            const long a = g->rows[b], i = g->active[a];
            irbf_sim_state* st = g->states[i];
            memcpy(st->tau, g->qdd + b * n, (size_t)n * sizeof(double));
            const int rc = irbfi_applied_torque(g->sims[i], st->tau, g->work[i].flags);
            if (rc != IRBF_OK)
                leave_failed(g, a, st->x, rc, irbfi_now(g->sims[i], st, 0), period);
        }
        if (r == 0) break;
        control_alone(g, g->rows[stop], period);
        from = stop + 1;
    }
}

/* The sample of period `period` (sim_loop.c's `sample` in ZOH): reference, noise, controller
 * torque, then the plant derivative k[0] at the state. */
static void sample_all(group* g, long period)
{
    const int n = g->n;
    long flat_rows = 0;
    for (long a = 0; a < g->live; ++a) {
        const long i = g->active[a];
        const irbf_sim* s = g->sims[i];
        irbf_sim_state* st = g->states[i];
        run_work* w = &g->work[i];
        const double t = irbfi_now(s, st, 0);
        int rc = irbf_traj_eval(s->traj, t, w->ref, w->ref + n, w->ref + 2 * n, NULL);
        irbfi_draw_noise(s, st);
        if (rc != IRBF_OK) {
            leave_failed(g, a, st->x, rc, t, period);
        } else if (g->flat[i]) {
            flat_row(g, a, flat_rows++);
        } else {
            control_alone(g, a, period);
        }
    }
    flat_torques(g, flat_rows, period);
    compact(g);
    derive(g, AT_STATE, 0, 0, period);
}

/* Stage states xs = x + c h k[slot] (c = 1/2 or 1) of every live run. */
static void stage(group* g, int slot, double c)
{
    for (long a = 0; a < g->live; ++a) {
        const long i = g->active[a];
        irbfi_rk4_stage(3 * g->n, g->states[i]->x, c * g->sims[i]->dt, g->work[i].k[slot],
                        g->work[i].xs);
    }
}

/* One RK4 step of every live run from its k[0] (sim_loop.c's integrate_step, explicit.c's
 * irbfi_step_rk4); a run that fails or diverges leaves with `fail_written` samples. */
static void step_all(group* g, long fail_written)
{
    const int m = 3 * g->n;
    stage(g, 0, 0.5);
    derive(g, AT_STAGE, 1, 1, fail_written);
    stage(g, 1, 0.5);
    derive(g, AT_STAGE, 2, 1, fail_written);
    stage(g, 2, 1.0);
    derive(g, AT_STAGE, 3, 1, fail_written);
    for (long a = 0; a < g->live; ++a) {
        const long i = g->active[a];
        const irbf_sim* s = g->sims[i];
        irbf_sim_state* st = g->states[i];
        run_work* w = &g->work[i];
        irbfi_rk4_combine(m, s->dt, st->x, w->k[0], w->k[1], w->k[2], w->k[3], w->xn);
        if (!irbfi_state_ok(s, w->xn)) {
            irbfi_mark_diverged(s, st, w->xn, -1, fail_time(s, st, 1));
            g->written[i] = fail_written;
            g->drop[a] = 1;
            continue;
        }
        memcpy(st->x, w->xn, (size_t)m * sizeof(double));
        st->steps += 1;
        irbfi_track_limits(s, st);
    }
    compact(g);
}

/* The sample period after sample `period` (sim_loop.c's `advance` in ZOH). */
static void advance_all(group* g, long period)
{
    const int n = g->n;
    for (long a = 0; a < g->live; ++a) {
        const long i = g->active[a];
        irbfi_hold_period(g->sims[i], g->states[i], g->work[i].flags, g->work[i].e);
    }
    const int substeps = g->live ? g->sims[g->active[0]]->substeps : 0;
    for (int sub = 0; sub < substeps && g->live; ++sub) {
        if (sub > 0) {
            for (long a = 0; a < g->live; ++a) {  /* integrate_step's failure point */
                const long i = g->active[a];
                memcpy(g->work[i].xs, g->states[i]->x, 3 * (size_t)n * sizeof(double));
            }
            derive(g, AT_STAGE, 0, 1, period + 1);
        }
        step_all(g, period + 1);
    }
}

/* 1 if the runs can share batch calls: valid setups, RK4 under ZOH, one plant (its model
 * vectors may differ), one step and sample period. */
static int group_valid(const irbf_sim* const* sims, irbf_sim_state* const* states, long count)
{
    const irbf_sim* s0 = sims[0];
    if (!s0 || !states[0] || !irbfi_setup_valid(s0, 1) || !s0->plant->forward_dynamics_batch
        || !s0->plant->forward_dynamics_batch_theta)
        return 0;
    for (long i = 0; i < count; ++i) {
        const irbf_sim* s = sims[i];
        if (!s || !states[i] || !irbfi_setup_valid(s, 1) || s->plant != s0->plant
            || s->integrator != IRBF_INT_RK4 || s->mode != IRBF_CONTROL_ZOH
            || s->dt != s0->dt || s->substeps != s0->substeps)
            return 0;
    }
    return 1;
}

/* The plants' model vectors: g->theta if they are all equal, else one row per run in
 * g->thetas (live order). 0 if out of memory. */
static int plant_thetas(group* g, long count)
{
    const size_t nt = (size_t)g->plant->n_theta;
    const double* first = irbfi_theta(g->plant, g->sims[0]->theta);
    int same = 1;
    for (long i = 1; i < count && same; ++i)
        same = memcmp(irbfi_theta(g->plant, g->sims[i]->theta), first, nt * sizeof(double)) == 0;
    g->theta = same ? first : NULL;
    if (same) return 1;
    g->thetas = malloc((size_t)count * nt * sizeof(double));
    if (!g->thetas) return 0;
    for (long a = 0; a < g->live; ++a)
        memcpy(g->thetas + (size_t)a * nt, irbfi_theta(g->plant, g->sims[g->active[a]]->theta),
               nt * sizeof(double));
    return 1;
}

/* Mark the runs whose flat controller (with gravity) shares the first one's model, its
 * theta values and that model's rnea batch. */
static void find_flat(group* g, long count)
{
    for (long i = 0; i < count; ++i) {
        const irbf_controller* c = g->sims[i]->control;
        if (c->kind != IRBF_CTRL_FLAT || !c->gravity || !c->model->rnea_batch
            || c->model->n != g->n)
            continue;
        const double* theta = irbfi_theta(c->model, c->theta);
        if (!g->control_model) {
            g->control_model = c->model;
            g->control_theta = theta;
        }
        g->flat[i] = c->model == g->control_model
                     && memcmp(theta, g->control_theta,
                               (size_t)c->model->n_theta * sizeof(double)) == 0;
    }
}

static int group_alloc(group* g, long count)
{
    const size_t rows = (size_t)count * (size_t)g->n;
    g->work = malloc((size_t)count * sizeof(run_work));
    g->active = malloc((size_t)count * sizeof(long));
    g->drop = calloc((size_t)count, sizeof(int));
    g->flat = calloc((size_t)count, sizeof(int));
    g->rows = malloc((size_t)count * sizeof(long));
    g->q = malloc(4 * rows * sizeof(double));
    if (!g->work || !g->active || !g->drop || !g->flat || !g->rows || !g->q) return 0;
    g->qd = g->q + rows;
    g->tau = g->qd + rows;
    g->qdd = g->tau + rows;
    return 1;
}

static void group_free(group* g)
{
    free(g->work);
    free(g->active);
    free(g->drop);
    free(g->flat);
    free(g->rows);
    free(g->thetas);
    free(g->q);
}

int irbf_sim_run_group(const irbf_sim* const* sims, irbf_sim_state* const* states, long count,
                        long periods, long* written)
{
    if (!sims || !states || !written || count < 0 || periods < 0) return IRBF_SIM_BAD_SETUP;
    if (count == 0) return IRBF_SIM_OK;
    if (!group_valid(sims, states, count)) return IRBF_SIM_BAD_SETUP;
    group g = {.sims = sims, .states = states, .written = written, .plant = sims[0]->plant,
               .n = sims[0]->plant->n};
    int ok = group_alloc(&g, count);
    for (long i = 0; ok && i < count; ++i)
        if (states[i]->status == IRBF_SIM_OK) g.active[g.live++] = i;
    if (!ok || !plant_thetas(&g, count)) {
        group_free(&g);
        return IRBF_SIM_BAD_SETUP;
    }
    find_flat(&g, count);
    for (long i = 0; i < count; ++i) {
        written[i] = 0;
        irbfi_reset_figures(states[i]);
    }
    for (long k = 0; k <= periods && g.live; ++k) {
        sample_all(&g, k);
        for (long a = 0; a < g.live; ++a) {
            const long i = g.active[a];
            irbfi_add_figures(sims[i], states[i], g.work[i].ref);
            if (k == periods) {
                written[i] = k + 1;
                g.drop[a] = 1;
            }
        }
        compact(&g);
        advance_all(&g, k);
    }
    group_free(&g);
    return IRBF_SIM_OK;
}
