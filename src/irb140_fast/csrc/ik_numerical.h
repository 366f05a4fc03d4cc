/* ik_numerical.h: numerical inverse kinematics for any serial chain (revolute and
 * prismatic joints, any n <= IRBF_MAX_DOF), through a robot's irbf_model table.
 *
 * Levenberg-Marquardt on the 6-D pose error e = (p* - p; log(R* R^T)) (m; rad, base axes)
 * with the generated geometric Jacobian: steps (J^T J + lambda I)^-1 J^T e (n <= 6) or
 * J^T (J J^T + lambda I)^-1 e (n > 6), lambda = mu E + 1e-12 with E = |e|^2 / 2 (mu grows
 * on a rejected step, shrinks on an accepted one), so the last steps are Gauss-Newton
 * steps (quadratic convergence). Joint limits: each step is projected onto the box; a
 * joint at a limit whose step points out of the box is held for that step (its column
 * dropped). Redundant arms (n > 6): a null-space term
 * g min(1, |e|) (I - J+ J)(rest - q) pulls towards a posture (fading as the error
 * vanishes, so it biases which solution is found without slowing the last steps).
 * Restarts: when an attempt stalls or runs out of steps, the next one starts from a
 * uniform random configuration inside the limits (clipped to [-pi, pi]), drawn from a
 * xoshiro256** stream seeded by options.rng_seed + the pose's index: deterministic.
 * Arrays are float64 row-major; T is a 4x4 tool pose in the base frame. Pure, reentrant. */
#ifndef IRBF_IK_NUMERICAL_H
#define IRBF_IK_NUMERICAL_H

#include "irbf_model.h"

/* Status of one pose. CONVERGED: |p* - p| <= tol_position and the angle of R* R^T <=
 * tol_rotation. UNREACHABLE: the position is farther from the first joint than the sum
 * of the link lengths and prismatic strokes (a proof; orientation-only failures are
 * reported as NOT_CONVERGED); q is the seed attempt's end. NOT_CONVERGED: no attempt met
 * the tolerances within the budget; q is the attempt with the smallest error. The values
 * match the closed form's VALID (0) and UNREACHABLE (1); 2 is its JOINT_LIMITS. */
#define IRBF_IKN_CONVERGED 0
#define IRBF_IKN_UNREACHABLE 1
#define IRBF_IKN_NOT_CONVERGED 3

typedef struct irbf_ikn_options {
    double tol_position;        /* m; > 0 */
    double tol_rotation;        /* rad; > 0 */
    int max_iterations;         /* LM steps (accepted or rejected) per attempt; >= 1 */
    int max_attempts;           /* attempts per pose: the seed, then random restarts; >= 1 */
    double posture_gain;        /* null-space gain towards rest, per step (0: off); >= 0 */
    unsigned long long rng_seed;  /* restarts of pose i use the stream rng_seed + i */
} irbf_ikn_options;

/* Defaults: tolerances 1e-10 m and 1e-10 rad, 60 steps per attempt, 200 attempts, posture
 * gain 0.1, rng_seed 0. */
void irbf_ikn_default_options(irbf_ikn_options* options);

/* One pose.
 *   model    [in]  the robot's table (n joints); theta [in] (13n + 15) its model vector
 *   lower, upper [in] (n) joint limits (rad | m; +-inf allowed; lower <= upper)
 *   options  [in]  or NULL (the defaults)
 *   T        [in]  (16) target tool pose
 *   seed     [in]  (n) start (projected onto the limits)
 *   rest     [in]  (n) posture for the null-space term, or NULL (the seed)
 *   q        [out] (n) solution (or best attempt), status [out] (1),
 *   residual [out] (2) position error (m) and rotation angle (rad) at q,
 *   iterations [out] (1) LM steps used (all attempts), or NULL.
 * Returns IRBF_OK, or IRBF_ERR_INPUT (a NULL or non-finite input, bad limits or options,
 * n outside 1..IRBF_MAX_DOF; outputs untouched). */
int irbf_ikn_solve(const irbf_model* model, const double* theta, const double* lower,
                   const double* upper, const irbf_ikn_options* options, const double* T,
                   const double* seed, const double* rest, double* q, int* status,
                   double* residual, int* iterations);

/* A batch of count poses, one call: T (count*16); seed (count*n), or with track != 0 a
 * single (n) start, row i > 0 then seeded with row i-1's answer (a path: the solution
 * stays on the branch of the previous sample); rest (n) shared, or NULL (each row's seed);
 * q (count*n), status (count), residual (count*2), iterations (count) or NULL.
 * A failing pose does not stop the others. Returns 0, or 1 + the index of the first row
 * with an input error (that row and later ones untouched). */
long irbf_ikn_solve_batch(long count, const irbf_model* model, const double* theta,
                          const double* lower, const double* upper,
                          const irbf_ikn_options* options, const double* T,
                          const double* seed, int track, const double* rest, double* q,
                          int* status, double* residual, int* iterations);

#endif
