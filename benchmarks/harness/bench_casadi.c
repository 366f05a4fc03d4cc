/* bench_casadi.c: C-loop timing of CasADi-generated kernels (the `casadi` peer rows).
 *
 * Linked with irbf_casadi.c, the C that CasADi's CodeGenerator writes for three functions
 * built from the robot's URDF through adam-robotics (benchmarks/casadi_peer.py):
 *   irbf_cs_rnea(q, qd, qdd) -> tau,  irbf_cs_mass_matrix(q) -> M,
 *   irbf_cs_forward_dynamics(q, qd, tau) -> qdd.
 * The loop is irbf_bench_kernel's (bench_harness.c): `calls` calls cycling over `count` states
 * of 3n doubles (q, qd, qdd|tau), out[0] summed into *checksum, ns per call returned. The
 * work arrays are allocated once per timing call, outside the timed loop. */
#define _POSIX_C_SOURCE 199309L
#include <stdlib.h>
#include <time.h>

#include "irbf_casadi.h"

typedef int (*cs_fn)(const casadi_real** arg, casadi_real** res, casadi_int* iw,
                     casadi_real* w, int mem);
typedef int (*cs_work)(casadi_int* sz_arg, casadi_int* sz_res, casadi_int* sz_iw,
                       casadi_int* sz_w);

static double now_ns(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec * 1e9 + (double)t.tv_nsec;
}

/* k: 0 rnea, 1 mass_matrix, 2 forward_dynamics. Returns ns per call, -1 on failure. */
double irbf_casadi_bench(int k, int n, const double* states, long count, long calls,
                         double* checksum)
{
    static const cs_fn FN[3] = {irbf_cs_rnea, irbf_cs_mass_matrix, irbf_cs_forward_dynamics};
    static const cs_work WORK[3] = {irbf_cs_rnea_work, irbf_cs_mass_matrix_work,
                                    irbf_cs_forward_dynamics_work};
    if (k < 0 || k > 2 || count <= 0) return -1.0;
    casadi_int sz_arg, sz_res, sz_iw, sz_w;
    if (WORK[k](&sz_arg, &sz_res, &sz_iw, &sz_w)) return -1.0;
    const casadi_real** arg = malloc(sizeof(*arg) * (size_t)(sz_arg > 3 ? sz_arg : 3));
    casadi_real** res = malloc(sizeof(*res) * (size_t)(sz_res > 1 ? sz_res : 1));
    casadi_int* iw = malloc(sizeof(*iw) * (size_t)(sz_iw > 1 ? sz_iw : 1));
    casadi_real* w = malloc(sizeof(*w) * (size_t)(sz_w > 1 ? sz_w : 1));
    double out[64];
    if (!arg || !res || !iw || !w || n * n > 64) {
        free(arg); free(res); free(iw); free(w);
        return -1.0;
    }
    res[0] = out;
    const long stride = 3L * n;
    double acc = 0.0;
    int failed = 0;
    const double t0 = now_ns();
    for (long i = 0, r = 0; i < calls; ++i) {
        const double* s = states + r * stride;
        arg[0] = s;
        arg[1] = s + n;
        arg[2] = s + 2 * n;
        failed |= FN[k](arg, res, iw, w, 0);
        acc += out[0];
        if (++r == count) r = 0;
    }
    const double ns = (now_ns() - t0) / (double)calls;
    *checksum += acc;
    free(arg); free(res); free(iw); free(w);
    return failed ? -1.0 : ns;
}
