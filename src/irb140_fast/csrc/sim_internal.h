/* sim_internal.h (private): what the simulator's C files share beyond the public sim.h.
 * Not part of the C interface: the cffi cdef reads only the public headers (irbf_model.h,
 * sim.h). Names start with irbfi_ (internal). x = (q, qd, z) is a closed-loop state (3n). */
#ifndef IRBF_SIM_INTERNAL_H
#define IRBF_SIM_INTERNAL_H

#include "sim.h"

/* The model vector a kernel call runs on: the setup's own, else the description's. */
static inline const double* irbfi_theta(const irbf_model* m, const double* theta)
{
    return theta ? theta : m->theta0;
}

/* trajectory.c, task_path.c: 1 if the reference is well formed, else 0. */
int irbfi_traj_valid(const irbf_traj* tr);
int irbfi_task_path_valid(const irbf_task_path* p);

/* rng.c: draw the measurement noise of one sample into st->noise (from st->rng). */
void irbfi_draw_noise(const irbf_sim* s, irbf_sim_state* st);

/* closed_loop.c ------------------------------------------------------------------------------ */

/* Time after st->steps + extra_steps integrator steps, s. */
double irbfi_now(const irbf_sim* s, const irbf_sim_state* st, long extra_steps);
/* 1 if the setup can run; need_loop: also a controller and a reference (not step_torque). */
int irbfi_setup_valid(const irbf_sim* s, int need_loop);
/* Clamp tau (n) to the effort limits; flags[j] = 1 where clipped (flags may be NULL). */
void irbfi_saturate(const irbf_sim* s, double* tau, int* flags);
/* Saturated controller torque at t for the state x (3n) seen with noise (2n) or NULL; ref
 * (3n): the reference (q*, qd*, qdd*) at t, or NULL to evaluate it; e_meas [out] (n): the
 * measured error, the derivative of z. Returns IRBF_OK or the failing evaluation's status. */
int irbfi_control_torque(const irbf_sim* s, double t, const double* x, const double* noise,
                         const double* ref, double* tau, double* e_meas, int* flags);
/* The controller's view xm (2n) of the state x (3n): q, qd plus the noise (2n, or NULL). */
void irbfi_measure(const irbf_sim* s, const double* x, const double* noise, double* xm);
/* A controller torque tau (n) as applied: IRBF_ERR_OUTPUT if not finite, else saturated
 * (flags as irbfi_saturate) and IRBF_OK. */
int irbfi_applied_torque(const irbf_sim* s, double* tau, int* flags);
/* xdot = (qd, qdd, z') (3n) at (t, x). tau_held != NULL: apply it, z' = 0; else evaluate the
 * controller (continuous control). tau_out (n), flags (n), ref (3n) may be NULL. */
int irbfi_derivative(const irbf_sim* s, double t, const double* x, const double* noise,
                     const double* tau_held, double* xdot, double* tau_out, int* flags,
                     const double* ref);
/* The Jacobian of irbfi_derivative with respect to x (3n), jac [out] (3n x 3n) row-major,
 * element [i, j] = d xdot_i / d x_j, at the same arguments (noise: the controller sees
 * x + noise; tau_held != NULL: the torque is constant). Analytic: the plant's
 * M^-1 (dtau/dx - drnea/dx) at its qdd (rnea_derivatives, mass_matrix, its theta) with the
 * controller's torque Jacobian (irbfi_control_jacobian, the controller model's theta); a
 * saturated joint's torque does not depend on x. Returns IRBF_OK or the failing evaluation's
 * status. */
int irbfi_derivative_jacobian(const irbf_sim* s, double t, const double* x, const double* noise,
                              const double* tau_held, double* jac);
/* The same Jacobian by forward differences of irbfi_derivative (3n + 1 evaluations, step
 * sqrt(eps) max(1, |x_j|)): the reference of s->fd_jacobian. */
int irbfi_derivative_jacobian_fd(const irbf_sim* s, double t, const double* x,
                                 const double* noise, const double* tau_held, double* jac);
/* Is the candidate state x usable? 0 on NaN/inf or |q|, |qd| beyond s->blowup. */
int irbfi_state_ok(const irbf_sim* s, const double* x);
/* Record a divergence at x and time t (what: IRBF_BAD_*, or -1 to find the worst of q, qd);
 * returns st->status. */
int irbfi_mark_diverged(const irbf_sim* s, irbf_sim_state* st, const double* x, int what,
                        double t);
/* Record a failed evaluation (status rc) of the loop at x: IRBF_SIM_SINGULAR for
 * IRBF_TASK_SINGULAR, else diverged dynamics; returns st->status. */
int irbfi_mark_failed(const irbf_sim* s, irbf_sim_state* st, const double* x, int rc, double t);
/* Add one step dt to the time outside the joint limits of st->x. */
void irbfi_track_limits(const irbf_sim* s, irbf_sim_state* st);

/* sim_loop.c: add sample (st->x, st->tau) with reference ref (3n) to the st->fig_* figures;
 * reset them (what irbf_sim_run does first). */
void irbfi_add_figures(const irbf_sim* s, irbf_sim_state* st, const double* ref);
/* sim_loop.c: the start of a zero-order-hold period after its sample: the saturation time of
 * the clipped joints (flags, n) and the controller's integrator z += period e (e, n). */
void irbfi_hold_period(const irbf_sim* s, irbf_sim_state* st, const int* flags, const double* e);
void irbfi_reset_figures(irbf_sim_state* st);

/* controllers.c: the flat controller's commanded acceleration v (n) at the measured q, qd,
 * the error integral z and the reference qr, qdr, qddr: v = qdd* - k1 e' - k0 e - ki z. */
void irbfi_flat_acceleration(const irbf_controller* c, const double* q, const double* qd,
                             const double* z, const double* qr, const double* qdr,
                             const double* qddr, double* v);
/* controllers.c: 1 if c is an LQR controller with a well-formed gain table, else 0. */
int irbfi_lqr_valid(const irbf_controller* c);
/* The gain K_k (n x 2n) of the LQR table in force at time t (c valid). */
const double* irbfi_lqr_gain(const irbf_controller* c, double t);
/* controllers.c: irbf_task_acceleration without its condition estimate (6 more solves): J is
 * only refused when exactly singular. For the finite differences of the task Jacobian, at
 * points next to one the full check accepted. */
int irbfi_task_acceleration_unchecked(const irbf_controller* c, double t, const double* q,
                                      const double* qd, const double* z, double* v, double* e);

/* controller_jacobian.c: the controller torque tau [out] (n, before saturation) of
 * irbf_control (or, for TASK, irbf_task_control at time t) and its Jacobians with respect to
 * the measured state x = (q, qd, z): dtau [out] (n x 3n) and de [out] (n x 3n), that of the
 * measured error (the derivative of z; for TASK the tool error). Joint-space laws: analytic
 * (the controller model's rnea_derivatives and mass matrix); TASK: its acceleration and tool
 * error by central differences, the RNEA analytic. Returns IRBF_OK or the failing status. */
int irbfi_control_jacobian(const irbf_controller* c, double t, const double* q,
                           const double* qd, const double* z, const double* qr,
                           const double* qdr, const double* qddr, double* tau, double* dtau,
                           double* de);

/* explicit.c, sdirk3.c: one step dt from x (3n) at the current time; k1 (3n): the derivative
 * at the step start; candidate xn (3n); xs receives the last stage state (where a failed
 * evaluation is reported). Return IRBF_OK or the failing evaluation's status. */
int irbfi_step_euler(const irbf_sim* s, const double* x, const double* k1, double* xn);
/* RK4's stage state xs = x + c k (c: h/2 or h) and its combination xn = x + h/6 (k1 + 2 (k2 +
 * k3) + k4), all m entries: the expressions of irbfi_step_rk4, shared by the lockstep runs
 * (sim_lockstep.c) so that both round alike. */
void irbfi_rk4_stage(int m, const double* x, double c, const double* k, double* xs);
void irbfi_rk4_combine(int m, double h, const double* x, const double* k1, const double* k2,
                       const double* k3, const double* k4, double* xn);
int irbfi_step_rk4(const irbf_sim* s, const irbf_sim_state* st, const double* tau_held,
                   const double* x, const double* k1, double* xs, double* xn);
/* SDIRK3 from (t, x), splitting a step whose Newton iteration fails. Returns as the explicit
 * steps, or, when Newton gives up even on the smallest substep, the status it recorded in st:
 * IRBF_SIM_NO_CONVERGENCE (or IRBF_SIM_SINGULAR for a singular Jacobian at an iterate). */
int irbfi_sdirk3_step(const irbf_sim* s, irbf_sim_state* st, const double* tau_held, double t,
                      const double* x, double* xs, double* xn);

#endif
