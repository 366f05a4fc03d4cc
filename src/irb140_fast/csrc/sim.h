/* sim.h: the closed loop of irb140_fast in C: reference trajectories in the flat output
 * (the joint angles), model-based controllers, and fixed-step integrators, so that a whole
 * simulation is one C call. Every function takes its model through `const irbf_model*`, so the
 * same code runs any generated robot, and the controller may use a different model from the
 * plant. Arrays are float64, contiguous, row-major; n = plant->n <= IRBF_MAX_DOF.
 * Nothing here allocates; all mutable data lives in the caller's irbf_sim_state.
 * This is the one public header of the simulator (with irbf_model.h, all the cffi cdef sees);
 * the C files implement it one job each (trajectory.c, task_path.c, controllers.c, rng.c,
 * closed_loop.c, explicit.c, sdirk3.c, sim_loop.c, linalg.c) and share the private headers
 * sim_internal.h and linalg.h. */
#ifndef IRBF_SIM_H
#define IRBF_SIM_H

#include "irbf_model.h"

/* ---- Trajectories: piecewise polynomials in time, per joint ------------------------------ */

#define IRBF_TRAJ_MAX_COEF 16

/* Segment k covers [breaks[k], breaks[k+1]]; joint j on it is
 *   q_j(t) = sum_p coef[(k*n + j)*ncoef + p] * (t - breaks[k])^p.
 * Before breaks[0] and after breaks[segments] the trajectory holds its end position with
 * zero derivatives. */
typedef struct irbf_traj {
    int n;                  /* joints */
    int segments;           /* >= 1 */
    int ncoef;              /* coefficients per joint and segment, 1..IRBF_TRAJ_MAX_COEF */
    const double* breaks;   /* (segments + 1) strictly increasing times, s */
    const double* coef;     /* (segments * n * ncoef) ascending powers of local time */
} irbf_traj;

/* Position, velocity, acceleration and jerk at time t; any output may be NULL.
 *   q, qd, qdd, qddd [out] (n) rad, rad/s, rad/s^2, rad/s^3
 * Returns IRBF_OK, or IRBF_ERR_INPUT for a malformed trajectory or non-finite t. */
int irbf_traj_eval(const irbf_traj* tr, double t, double* q, double* qd, double* qdd,
                   double* qddd);
/* `count` times t (count); outputs (count * n) or NULL. Returns 0, or 1 + first failed row. */
long irbf_traj_eval_batch(const irbf_traj* tr, long count, const double* t, double* q,
                          double* qd, double* qdd, double* qddd);

/* ---- Cartesian paths: the tool reference of the task-space controller --------------------- */

/* The enums below take values no other enum of the interface uses (irbf_model.h):
 *   0..2 kernel status, 10.. simulation status, 30.. task controller status,
 *   40.. what failed, 50.. path kinds, 100.. controller kinds, 200.. integrators,
 *   300.. control modes. */
enum irbf_path_kind {
    IRBF_PATH_LINE = 50,         /* p(s) = p0 + s (p1 - p0) */
    IRBF_PATH_ARC = 51           /* p0 turned by s angle about axis through the centre p1 */
};

/* One tool path in the base frame, time-scaled rest-to-rest by the quintic
 * s = 10 u^3 - 15 u^4 + 6 u^5, u = (t - t0) / duration clipped to [0, 1]; the orientation is
 * the SLERP R(s) = exp(s [w]x) R0. Before t0 and after t0 + duration the pose holds at rest. */
typedef struct irbf_task_path {
    int kind;                /* IRBF_PATH_* */
    double t0;               /* start time, s */
    double duration;         /* > 0, s */
    double p0[3];            /* line: start; arc: start point, m */
    double p1[3];            /* line: end; arc: centre, m */
    double axis[3];          /* arc: unit axis (right hand), unused for a line */
    double angle;            /* arc: swept angle, rad */
    double R0[9];            /* orientation at s = 0, row-major rotation matrix */
    double w[3];             /* rotation vector of R1 R0^T, base axes, rad */
} irbf_task_path;

/* Pose, twist and twist rate of the path at time t; any output may be NULL.
 *   T [out] (16) row-major homogeneous pose; twist, accel [out] (6) (linear; angular) in
 *   base axes: m/s, rad/s and m/s^2, rad/s^2.
 * Returns IRBF_OK, or IRBF_ERR_INPUT for a malformed path or non-finite t. */
int irbf_task_path_eval(const irbf_task_path* p, double t, double* T, double* twist,
                        double* accel);
/* `count` times t; outputs (count * 16), (count * 6), (count * 6) or NULL. Returns 0 or
 * 1 + the first failed row. */
long irbf_task_path_eval_batch(const irbf_task_path* p, long count, const double* t, double* T,
                               double* twist, double* accel);

/* ---- Controllers -------------------------------------------------------------------------- */

enum irbf_controller_kind {
    IRBF_CTRL_ZERO = 100,        /* tau = 0 */
    IRBF_CTRL_GRAVITY = 101,     /* tau = G(q) at the measured q */
    IRBF_CTRL_FEEDFORWARD = 102, /* tau = M(q*) qdd* + C(q*, qd*) qd* [+ G(q*)], reference only */
    IRBF_CTRL_FLAT = 103,        /* tau = M(q) v + C(q, qd) qd [+ G(q)],
                                  * v = qdd* - k1 e' - k0 e - ki z */
    IRBF_CTRL_PD = 104,          /* tau = -k0 e - k1 e' - ki z [+ G(q)] */
    IRBF_CTRL_EXTERNAL = 105,    /* the caller supplies tau (irbf_sim_step_torque) */
    IRBF_CTRL_TASK = 106,        /* tau = M(q) v + C(q, qd) qd [+ G(q)], v from the tool error */
    IRBF_CTRL_LQR = 107          /* tau = tau*(t) - K_k (q - q*, qd - qd*), a gain table */
};

enum irbf_task_status {
    IRBF_TASK_SINGULAR = 30      /* the controller model's Jacobian is (near) singular */
};

/* e = q - q*, e' = qd - qd*, z = integral of e. `gravity` selects the bracketed G terms.
 * Gains are per joint: for FLAT k0 in 1/s^2, k1 in 1/s, ki in 1/s^3 (error dynamics
 * e'' + k1 e' + k0 e + ki z = 0); for PD k0 in N m/rad, k1 in N m s/rad, ki in N m/(rad s).
 *
 * TASK (n = 6) closes the loop on the tool error instead, through the inverse Jacobian of the
 * controller model: with x the tool pose, e = (p - p*; log(R R*^T)) (m; rad, base axes),
 * e' = J qd - xd*, z = integral of e,
 *   v = J^-1 (xdd* - k1 e' - k0 e - ki z - Jdot qd),
 * gains per task axis (x, y, z linear; x, y, z angular) in the FLAT units; on the exact model
 * e'' + k1 e' + k0 e + ki z = 0 to first order in the rotation error. J is solved by LU with
 * partial pivoting; when it is exactly singular, or its 1-norm condition number exceeds
 * max_condition (<= 0: 1e8, half the digits lost), the controller returns IRBF_TASK_SINGULAR
 * and computes nothing. */
typedef struct irbf_controller {
    int kind;                  /* IRBF_CTRL_* */
    int gravity;               /* 1: include the controller model's G */
    const irbf_model* model;   /* the controller's model of the robot (may differ from plant) */
    const double* theta;       /* its model vector (model->n_theta), NULL: model->theta0 */
    const double* k0;          /* (n) or NULL (zero) */
    const double* k1;          /* (n) or NULL */
    const double* ki;          /* (n) or NULL */
    const irbf_task_path* path;  /* TASK: the tool reference; NULL otherwise */
    double max_condition;      /* TASK: singularity threshold on cond_1(J), see above */
    const double* gains;       /* LQR: gain table (gain_count x n x 2n), row-major K_k */
    long gain_count;           /* LQR: gains in the table, >= 1 */
    double gain_t0;            /* LQR: time of K_0, s */
    double gain_period;        /* LQR: K_k holds on [t0 + k period, t0 + (k+1) period), s */
} irbf_controller;

/* Controller torque from the measured state and the reference.
 *   q, qd, z [in] (n) measured position, velocity, error integral
 *   qr, qdr, qddr [in] (n) reference position, velocity, acceleration
 *   tau [out] (n) N m (before saturation)
 * Returns IRBF_OK, IRBF_ERR_INPUT (bad controller, or TASK: see irbf_task_control) or the
 * model kernel's status. */
int irbf_control(const irbf_controller* c, const double* q, const double* qd, const double* z,
                 const double* qr, const double* qdr, const double* qddr, double* tau);

/* The LQR controller's torque at time t: tau = tau* - K_k dx, with the feedforward
 * tau* = M(q*) qdd* + C(q*, qd*) qd* + G(q*) of the controller model (its theta; without G
 * when c->gravity is 0), dx = (q - q*, qd - qd*) (2n) and k = floor((t - gain_t0) /
 * gain_period) clipped to the table (its first gain before it, its last after it: the
 * reference holds at rest there). irbf_control refuses LQR (it has no time).
 *   q, qd, qr, qdr, qddr [in] (n); tau [out] (n) N m.
 * Returns IRBF_OK, IRBF_ERR_INPUT (not an LQR controller, malformed table, NaN t) or the
 * model kernel's status. */
int irbf_lqr_control(const irbf_controller* c, double t, const double* q, const double* qd,
                     const double* qr, const double* qdr, const double* qddr, double* tau);

/* The TASK controller's joint acceleration at time t (its reference is c->path).
 *   q, qd [in] (6) measured state; z [in] (6) integral of the tool error, or NULL (zero)
 *   v [out] (6) rad/s^2 (untouched unless IRBF_OK); e [out] (6) tool error x - x* (m; rad),
 *   or NULL; condition [out] cond_1(J) (inf when exactly singular), or NULL
 * Returns IRBF_OK, IRBF_ERR_INPUT (not a TASK controller, n != 6, bad path or time),
 * IRBF_TASK_SINGULAR, or the model kernel's status. */
int irbf_task_acceleration(const irbf_controller* c, double t, const double* q,
                           const double* qd, const double* z, double* v, double* e,
                           double* condition);
/* Its torque: tau = M v + C qd [+ G] (one RNEA of the controller model); e as above. */
int irbf_task_control(const irbf_controller* c, double t, const double* q, const double* qd,
                      const double* z, double* tau, double* e);

/* ---- Simulation ---------------------------------------------------------------------------- */

enum irbf_integrator {
    IRBF_INT_RK4 = 200,          /* classical 4th-order Runge-Kutta */
    IRBF_INT_EULER = 201,        /* semi-implicit (symplectic) Euler: qd first, then q */
    IRBF_INT_SDIRK3 = 202        /* 3-stage L-stable SDIRK (Alexander), order 3: stiff loops */
};
/* SDIRK3 halves a step whose Newton fails up to this many times (an integer #define with
 * nothing after it reaches the cdef, so Python reads it from the library). */
#define IRBF_SDIRK_SPLITS 5

enum irbf_control_mode {
    IRBF_CONTROL_CONTINUOUS = 300, /* control evaluated at every integrator stage */
    IRBF_CONTROL_ZOH = 301         /* control sampled once per period, held (zero-order hold) */
};

enum irbf_sim_status {
    IRBF_SIM_OK = IRBF_OK,
    IRBF_SIM_DIVERGED = 10,      /* a state became non-finite or exceeded `blowup` */
    IRBF_SIM_BAD_SETUP = 11,     /* NULL pointer, size mismatch, dt <= 0, unknown mode... */
    IRBF_SIM_SINGULAR = 12,      /* the task-space controller met a singular Jacobian */
    /* SDIRK3's Newton iteration failed even on the smallest substep: the state is valid, the
     * step unsolved; bad_time is that substep's start, bad_joint and bad_what
     * (IRBF_BAD_Q/QD/Z) its least converged component. */
    IRBF_SIM_NO_CONVERGENCE = 13
};

/* What blew up: position, velocity, error integral (consecutive, in the order of the state
 * x = (q, qd, z)), or the dynamics (non-finite acceleration or torque), or the controller's
 * Jacobian (bad_joint = -1). */
enum irbf_bad_what {
    IRBF_BAD_Q = 40,
    IRBF_BAD_QD = 41,
    IRBF_BAD_Z = 42,
    IRBF_BAD_DYNAMICS = 43,
    IRBF_BAD_SINGULAR = 44
};

/* One simulation setup (constant during a run). The sample period is substeps * dt: in ZOH
 * mode it is the control period; in both modes it is the recording period. */
typedef struct irbf_sim {
    const irbf_model* plant;         /* the simulated robot */
    const double* theta;             /* the plant's model vector (plant->n_theta), or NULL:
                                        plant->theta0; a payload or a mismatch between plant
                                        and controller is a different vector, not a model */
    const irbf_controller* control;  /* NULL only for irbf_sim_step_torque */
    const irbf_traj* traj;           /* reference; NULL only for irbf_sim_step_torque */
    int integrator;                  /* IRBF_INT_* */
    int mode;                        /* IRBF_CONTROL_* */
    double dt;                       /* integrator step, s */
    int substeps;                    /* integrator steps per sample period, >= 1 */
    const double* tau_limit;         /* (n) |tau_j| <= tau_limit[j] (saturation), or NULL */
    const double* q_lower;           /* (n) joint limits, reported not enforced, or NULL */
    const double* q_upper;           /* (n) or NULL */
    const double* noise_q;           /* (n) std of measurement noise on q, rad, or NULL */
    const double* noise_qd;          /* (n) std on qd, rad/s, or NULL */
    double blowup;                   /* |q_j| or |qd_j| above this means divergence */
    int fd_jacobian;                 /* SDIRK3's Newton Jacobian and irbf_sim_rhs_jacobian:
                                        0 analytic (default), 1 forward differences of the
                                        right-hand side (3n + 1 evaluations; the reference) */
    double newton_tol;               /* SDIRK3's Newton tolerance on |dY| / (1 + |Y|), in
                                        (0, 1e-3], or 0: 1e-12 (the default, far below any
                                        step's truncation error). A looser one, for a long
                                        step whose truncation error is far above it, also
                                        keeps the Newton matrix while the iteration contracts
                                        faster than 0.05 (else 0.002; see sdirk3.c) */
} irbf_sim;

/* Everything that changes during a run. Set t0, steps = 0 and x, then call irbf_sim_seed. */
typedef struct irbf_sim_state {
    double t0;                       /* time of step 0, s; t = t0 + steps * dt */
    long steps;                      /* integrator steps taken */
    int status;                      /* IRBF_SIM_* */
    int bad_joint;                   /* joint index that blew up, or -1 */
    int bad_what;                    /* IRBF_BAD_* */
    double bad_time;                 /* time of the failed step, s */
    double x[3 * IRBF_MAX_DOF];      /* q, qd, z (n each; z: integral of the controller error,
                                      * the tool error for TASK): the last valid state */
    double tau[IRBF_MAX_DOF];        /* last applied (saturated) torque, N m */
    double noise[2 * IRBF_MAX_DOF];  /* current measurement noise on q, qd */
    double sat_time[IRBF_MAX_DOF];   /* time spent saturated, per joint, s */
    double limit_time[IRBF_MAX_DOF]; /* time spent outside the joint limits, per joint, s */
    double first_limit_time;         /* first joint-limit violation, s (or -1) */
    int first_limit_joint;           /* its joint, or -1 */
    unsigned long long rng[4];       /* xoshiro256** state for the noise */
    /* SDIRK3 only: the inverse of I - h gamma J, transposed (J = df/dx, see fd_jacobian;
     * reused while the simplified Newton iteration contracts fast), and counters. */
    double jac_lu[9 * IRBF_MAX_DOF * IRBF_MAX_DOF];
    int jac_piv[3 * IRBF_MAX_DOF];   /* the row order of its LU factorisation */
    int jac_valid;                   /* 0: refactor before the next implicit stage */
    double jac_hg;                   /* h gamma of the factors (a split step changes h) */
    double newton_eta;               /* theta / (1 - theta) of the last converged stage */
    int k_valid;                     /* 1: k_last predicts the next step's first stage */
    double k_last[3 * IRBF_MAX_DOF]; /* last stage derivative of the previous step */
    long jacobians;                  /* Jacobians computed */
    long newton_iterations;          /* Newton iterations (residual evaluations), all stages */
    long splits;                     /* steps halved because Newton did not converge */
    /* Figures of the samples the last irbf_sim_run took, accumulated whether or not it was
     * given arrays (a sweep keeps no trace), reset by it; per joint, e = q - q*: max |e|, the
     * sum of e^2 in sample order (as numpy sums a column), the last e, max |tau|. */
    long fig_samples;
    double fig_err_max[IRBF_MAX_DOF];
    double fig_err_sq[IRBF_MAX_DOF];
    double fig_err_last[IRBF_MAX_DOF];
    double fig_tau_max[IRBF_MAX_DOF];
} irbf_sim_state;

/* Reset counters, status and noise generator (x, t0 are kept). */
void irbf_sim_seed(irbf_sim_state* st, unsigned long long seed);

/* Run `periods` sample periods, recording periods + 1 samples (the first at the current
 * state): t (count), q, qd, qdd, tau, q_ref (count * n); qdd and tau are the plant
 * acceleration and the applied torque at the sample. Stops early on divergence, a singular
 * task Jacobian or an unsolved implicit step (st->status,
 * st->bad_*) without recording the failed step; st->x keeps the last valid state.
 * Any output may be NULL (none: only the st->fig_* figures of the samples).
 * Returns the number of samples written. */
long irbf_sim_run(const irbf_sim* s, irbf_sim_state* st, long periods, double* t, double* q,
                  double* qd, double* qdd, double* tau, double* q_ref);

/* Run count setups, sims[i] from states[i], for `periods` sample periods each as
 * irbf_sim_run(sims[i], states[i], periods, NULL, ...) would (no arrays: the figures only),
 * with the same results bit for bit; written[i] [out] receives what irbf_sim_run returns.
 * The runs advance in lockstep and every RK4 stage evaluates all their forward dynamics in one
 * call of the plant's forward_dynamics_batch (forward_dynamics_batch_theta if their theta
 * values differ); flat controllers of one model and theta share one rnea_batch per sample.
 * They must share the plant, dt and substeps, with integrator IRBF_INT_RK4 and mode
 * IRBF_CONTROL_ZOH (plant theta, controllers, references, gains, noise, limits and states
 * may differ). Returns IRBF_SIM_OK, or
 * IRBF_SIM_BAD_SETUP (nothing run, no state touched) for a group that does not qualify, a
 * NULL pointer or negative count or periods, or no memory. */
int irbf_sim_run_group(const irbf_sim* const* sims, irbf_sim_state* const* states, long count,
                        long periods, long* written);

/* Advance one sample period with the torque tau (n) held (saturated first). Returns st->status,
 * or IRBF_SIM_BAD_SETUP without touching the state when tau holds NaN/inf. */
int irbf_sim_step_torque(const irbf_sim* s, irbf_sim_state* st, const double* tau);

/* Closed-loop derivative for external integrators: x = (q, qd, z) (3n) at time t, noise-free.
 * tau_held (n): torque to apply, or NULL to evaluate the controller (continuous control).
 * xdot [out] (3n); tau [out] (n) applied torque, or NULL. Returns IRBF_OK or an error status. */
int irbf_sim_rhs(const irbf_sim* s, double t, const double* x, const double* tau_held,
                 double* xdot, double* tau);
/* `count` states x (count * 3n) at times t (count); xdot (count * 3n); tau (count * n) or
 * NULL. tau_held: one torque (n) for every row, or NULL. Returns 0 or 1 + the failed row. */
long irbf_sim_rhs_batch(const irbf_sim* s, long count, const double* t, const double* x,
                        const double* tau_held, double* xdot, double* tau);

/* Jacobian of irbf_sim_rhs at the same arguments: jac [out] (3n x 3n) row-major, element
 * [i, j] = d xdot_i / d x_j. Analytic unless s->fd_jacobian: the plant's acceleration
 * derivative M^-1 (dtau/dx - drnea/dx) at its forward-dynamics qdd (its theta: rnea_derivatives
 * and mass_matrix) with the controller's torque Jacobian dtau/dx through the controller
 * model's rnea_derivatives and mass matrix (its theta); the task-space controller's
 * joint acceleration and tool error by central differences, its RNEA analytic. A saturated
 * joint's torque, and a held torque (tau_held != NULL), do not depend on x; Coulomb friction's
 * sign has zero derivative. Returns IRBF_OK or an error status. */
int irbf_sim_rhs_jacobian(const irbf_sim* s, double t, const double* x, const double* tau_held,
                          double* jac);

#endif
