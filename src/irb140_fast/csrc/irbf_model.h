/* irbf_model.h: the contract between generated robot kernels and the hand-written C
 * (simulator, controllers) of irb140_fast. Every robot's generated code exports one
 * irbf_model table; code that runs a robot takes `const irbf_model*` and holds no state.
 * All arrays are float64, contiguous, row-major; n = model->n. Every kernel takes the
 * run-time model vector theta (n_theta = 23n + 15 doubles, layout in the generated header:
 * 13n + 15 inputs, then the derived block <prefix>_theta_derive fills) first; theta0 is the
 * description's own, derived. */
#ifndef IRBF_MODEL_H
#define IRBF_MODEL_H

/* Status of a kernel call. Every status code and kind of the C interface (here and in sim.h)
 * is an enum constant with a value no other enum uses (success is 0 everywhere), so a code
 * is never read as another one; Python reads them from the compiled library (cffi). */
enum irbf_status {
    IRBF_OK = 0,
    IRBF_ERR_INPUT = 1,   /* an input is NaN/inf (or malformed) */
    IRBF_ERR_OUTPUT = 2   /* the result is not finite */
};

#define IRBF_MAX_DOF 16

typedef struct irbf_model {
    int n;                /* degrees of freedom */
    int n_theta;          /* length of theta: 23n + 15 */
    const char* name;     /* C prefix of the robot */
    const double* theta0; /* the description's own theta (n_theta) */
    int (*fk)(const double* theta, const double* q, double* T);         /* -> T (16) */
    int (*fk_all)(const double* theta, const double* q, double* T);     /* -> T ((n+1)*16) */
    int (*jacobian)(const double* theta, const double* q, double* J);   /* -> J (6*n) */
    int (*jdot_qdot)(const double* theta, const double* q, const double* qd,
                     double* a);                                        /* -> a (6) */
    int (*rnea)(const double* theta, const double* q, const double* qd, const double* qdd,
                double* tau);                                           /* -> tau (n) */
    int (*mass_matrix)(const double* theta, const double* q, double* M);  /* -> M (n*n) */
    int (*coriolis)(const double* theta, const double* q, const double* qd,
                    double* C);                                         /* -> C (n*n) */
    int (*gravity)(const double* theta, const double* q, double* g);    /* -> g (n) */
    int (*nle)(const double* theta, const double* q, const double* qd,
               double* h);                                              /* -> C qd + G (n) */
    int (*forward_dynamics)(const double* theta, const double* q, const double* qd,
                            const double* tau, double* qdd);            /* -> qdd (n) */
    int (*regressor)(const double* theta, const double* q, const double* qd,
                     const double* qdd, double* Y);                     /* -> Y (n*13n) */
    int (*rnea_derivatives)(const double* theta, const double* q, const double* qd,
                            const double* qdd, double* D);  /* -> dtau/dq, dtau/dqd (2*n*n) */
    int (*forward_dynamics_derivatives)(const double* theta, const double* q,
                                        const double* qd, const double* tau,
                                        double* D);  /* -> dqdd/dq, dqdd/dqd, M^-1 (3*n*n) */
    int (*regressor_base)(const double* theta, const double* q, const double* qd,
                          const double* qdd, double* Yb);  /* -> Yb (n*n_base) */
    /* rnea and forward_dynamics over count states (rows of every argument: count x n): 0, or
     * 1 + the first failing row (rows before it are computed); their rows equal single calls
     * bit for bit (lanes of IRBF_W states where the CPU has the lane instruction set). */
    long (*rnea_batch)(long count, const double* theta, const double* q, const double* qd,
                       const double* qdd, double* tau);
    long (*forward_dynamics_batch)(long count, const double* theta, const double* q,
                                   const double* qd, const double* tau, double* qdd);
    /* forward_dynamics_batch with a model vector per row: theta is count x n_theta. */
    long (*forward_dynamics_batch_theta)(long count, const double* theta, const double* q,
                                         const double* qd, const double* tau, double* qdd);
} irbf_model;

#endif
